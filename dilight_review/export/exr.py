"""OpenEXR frames for compositing (Nuke, Fusion, Natron): half floats, linear light,
premultiplied alpha, one layer per animation layer.

A frame's EXR holds the composite as the default layer (channels ``R``, ``G``, ``B``, ``A``)
and every animation layer as a layer of its own, its path with ``/`` turned into ``.`` as
the channel prefix (``arm.forearm.R`` … ``arm.forearm.A``); names keep letters, digits, ``_``
and ``-`` (anything else becomes ``_``) and are made unique. Every scene layer is present in
every frame (transparent where it draws nothing), so a compositor sees the same channels all
along the sequence.

The renders are sRGB-encoded with straight alpha (:mod:`dilight_review.export.render`);
EXR holds linear light premultiplied by alpha, so each colour sample is decoded with the sRGB
transfer function (IEC 61966-2-1) and multiplied by its alpha, then stored as ``HALF``.
Compression is ZIP (lossless), written by the ``OpenEXR`` package.
"""

from __future__ import annotations

import io
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

LAYER_SEPARATOR = "."
_UNSAFE = re.compile(r"[^A-Za-z0-9_\-]+")


def srgb_to_linear(encoded: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The sRGB transfer function's inverse: encoded values in [0, 1] to linear light."""
    return np.where(encoded <= 0.04045, encoded / 12.92, ((encoded + 0.055) / 1.055) ** 2.4)


def linear_premultiplied(pixels: npt.NDArray[Any]) -> npt.NDArray[np.float64]:
    """``(H, W, 4)`` straight sRGB RGBA (``uint8`` or ``uint16``) as linear premultiplied
    RGBA in [0, 1], float64 of the same shape."""
    top = float(np.iinfo(pixels.dtype).max)
    values = pixels.astype(np.float64) / top
    alpha = values[:, :, 3:4]
    colour = srgb_to_linear(values[:, :, :3]) * alpha
    return np.concatenate([colour, alpha], axis=2)


def channel_prefixes(paths: Sequence[str]) -> list[str]:
    """A unique EXR layer name per layer path (``arm/forearm`` → ``arm.forearm``)."""
    used: set[str] = {""}
    names = []
    for path in paths:
        parts = [_UNSAFE.sub("_", part).strip("_") or "layer" for part in path.split("/")]
        base = LAYER_SEPARATOR.join(parts)
        name, number = base, 2
        while name in used or name.upper() in ("R", "G", "B", "A"):
            name = f"{base}_{number}"
            number += 1
        used.add(name)
        names.append(name)
    return names


def encode_exr(composite: npt.NDArray[Any],
               layers: Sequence[tuple[str, npt.NDArray[Any]]] = (),
               attributes: Mapping[str, str] | None = None) -> bytes:
    """The bytes of one EXR frame.

    Args:
        composite: ``(H, W, 4)`` straight sRGB RGBA, ``uint8`` or ``uint16``: the default
            layer ``R``, ``G``, ``B``, ``A``.
        layers: ``(prefix, pixels)`` per animation layer, same shape and type; channels
            ``prefix.R`` … ``prefix.A``.
        attributes: string attributes added to the header.

    Returns:
        A single-part scanline EXR, ``HALF`` channels, linear premultiplied, ZIP compressed.
    """
    import OpenEXR

    channels: dict[str, npt.NDArray[np.float16]] = {}
    for prefix, pixels in [("", composite), *layers]:
        values = linear_premultiplied(np.asarray(pixels)).astype(np.float16)
        for index, name in enumerate("RGBA"):
            key = f"{prefix}{LAYER_SEPARATOR}{name}" if prefix else name
            channels[key] = np.ascontiguousarray(values[:, :, index])
    header: dict[str, Any] = {"compression": OpenEXR.ZIP_COMPRESSION,
                              "type": OpenEXR.scanlineimage, **(attributes or {})}
    stream = io.BytesIO()
    OpenEXR.File(header, channels).write(stream)
    return stream.getvalue()
