"""Loading a shot from key-frame files, and saving it as a JSON scene.

``load_scene`` takes SVG key frames (one key each) and JSON scenes (any number of keys each),
numbers the keys, merges their layers and returns one :class:`Scene` (docs/format.md).
Anything wrong with the files is an :class:`InputError`; nothing else escapes for bad input.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from itertools import pairwise
from pathlib import Path

from dilight_review.errors import InputError
from dilight_review.fsutil import atomic_write_text
from dilight_review.output_guard import OutputGuard
from dilight_review.scene.json_format import dumps_scene, loads_scene
from dilight_review.scene.kra import read_kra
from dilight_review.scene.model import DEFAULT_FPS, Key, Layer, Scene
from dilight_review.scene.svg import SvgDrawing, parse_svg
from dilight_review.scene.svg_xml import MAX_SVG_BYTES

MAX_SCENE_BYTES = 64 * 1024 * 1024
"""Largest JSON scene file read, in bytes."""
MAX_FRAME = 1_000_000_000
"""Largest absolute frame number accepted."""
MAX_FPS = 1000.0
MAX_CANVAS = 1e9
"""Largest canvas side accepted, in canvas units (as for SVG coordinates)."""
SUFFIXES = (".svg", ".kra", ".json")
"""File name suffixes ``load_scene`` reads (any case)."""

_DIGITS = re.compile(r"\d+")
_CANVAS_RE = re.compile(r"\s*([0-9]*\.?[0-9]+)\s*[x×X*]\s*([0-9]*\.?[0-9]+)\s*")
#: Frames named in one warning line before "and N more".
_LISTED = 3


def read_limited(path: Path, limit: int) -> bytes:
    """The bytes of ``path``, refusing a file larger than ``limit`` bytes before reading it.

    Raises:
        InputError: when the file is missing, unreadable or too large.
    """
    try:
        size = path.stat().st_size
        if size > limit:
            raise InputError(path, "", f"the file is {size:,} bytes; the limit is {limit:,}")
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except OSError as error:
        raise InputError(path, "", f"cannot read the file: {error.strerror or error}") from None
    if len(data) > limit:
        raise InputError(path, "", f"the file is larger than the limit of {limit:,} bytes")
    return data


def read_svg(path: Path) -> SvgDrawing:
    """One key-frame SVG file (at most :data:`~dilight_review.scene.svg_xml.MAX_SVG_BYTES`).

    Raises:
        InputError: when the file cannot be read or is not a drawing this program accepts.
    """
    return parse_svg(read_limited(Path(path), MAX_SVG_BYTES), str(path))


def read_scene_json(path: Path) -> Scene:
    """One JSON scene file (at most :data:`MAX_SCENE_BYTES`), keys in frame order.

    Raises:
        InputError: when the file cannot be read or is not a valid version-1 scene.
    """
    return loads_scene(read_limited(Path(path), MAX_SCENE_BYTES), str(path))


def frame_from_name(path: Path) -> int | None:
    """The frame number in a file name: its last run of digits (``walk.0007.svg`` → 7), or
    ``None`` when the name (without its suffix) has no digit.

    A minus sign right before the digits is part of the number when it starts the name or
    follows a separator (``.``, ``_`` or ``-``), as Nuke writes negative frames
    (``arm.-003.svg`` → −3, ``arm_-12.svg`` → −12); after a letter or digit it is a
    separator (``walk-0003.svg`` → 3).
    """
    stem = Path(path).stem
    runs = list(_DIGITS.finditer(stem))
    if not runs:
        return None
    last = runs[-1]
    number = int(last.group())
    start = last.start()
    if start >= 1 and stem[start - 1] == "-" and (start == 1 or stem[start - 2] in "._-"):
        return -number
    return number


def parse_canvas(text: str) -> tuple[float, float]:
    """A canvas size as the user writes it, ``1920x1080`` (also ``×`` or ``*``), in canvas
    units.

    Raises:
        InputError: naming ``--canvas`` when the text is no size or a side is not positive.
    """
    match = _CANVAS_RE.fullmatch(text)
    if match is None:
        raise InputError("--canvas", text, "not a canvas size; write WIDTHxHEIGHT such as "
                                           "1920x1080")
    return checked_canvas((float(match.group(1)), float(match.group(2))), text)


def checked_canvas(size: tuple[float, float], text: str = "") -> tuple[float, float]:
    """``size`` as floats when each side is finite, above 0 and at most :data:`MAX_CANVAS`.

    Raises:
        InputError: naming ``--canvas`` otherwise.
    """
    width, height = float(size[0]), float(size[1])
    if not (0 < width <= MAX_CANVAS and 0 < height <= MAX_CANVAS):
        raise InputError("--canvas", text or f"{width:g}x{height:g}",
                         f"each side must be above 0 and at most {MAX_CANVAS:g}")
    return width, height


@dataclass(frozen=True)
class _Source:
    """What one file contributes: its keys (frames assigned), layers and canvas."""

    path: Path
    keys: tuple[Key, ...]
    layers: tuple[Layer, ...]
    width: float
    height: float
    fps: float | None
    canvas_given: bool = True
    bounds: tuple[float, float, float, float] | None = None
    warnings: tuple[str, ...] = ()


def _read_source(path: Path, position: int, frame: int | None) -> _Source:
    suffix = path.suffix.lower()
    if suffix in (".svg", ".kra"):
        drawing = read_svg(path) if suffix == ".svg" else read_kra(path)
        if frame is None:
            frame = frame_from_name(path)
        if frame is None:
            frame = position
        if abs(frame) > MAX_FRAME:
            raise InputError(path, "", f"the frame number {frame} is beyond ±{MAX_FRAME:,}")
        key = Key(frame, str(path), drawing.layer_keys)
        return _Source(path, (key,), drawing.layers, drawing.width, drawing.height, None,
                       drawing.canvas_given, drawing.bounds, drawing.warnings)
    if suffix == ".json":
        scene = read_scene_json(path)
        keys = scene.keys
        if frame is not None:
            if len(keys) != 1:
                raise InputError(path, "", "a frame number can only be given for a JSON scene "
                                           f"with exactly one key; this one has {len(keys)}")
            keys = (replace(keys[0], frame=frame),)
        return _Source(path, keys, scene.layers, scene.width, scene.height, scene.fps)
    raise InputError(path, "", f"unsupported file type {path.suffix or '(none)'!r}: key frames "
                               f"are {' or '.join(SUFFIXES)} files")


def _merged_layers(sources: Sequence[_Source]) -> tuple[Layer, ...]:
    """The union of the sources' layers, first seen first; hidden only where every source
    that has the layer hides it."""
    order: dict[str, Layer] = {}
    for source in sources:
        for layer in source.layers:
            seen = order.get(layer.path)
            if seen is None:
                order[layer.path] = layer
            elif seen.hidden and not layer.hidden:
                order[layer.path] = replace(seen, hidden=False)
    return tuple(order.values())


def load_scene(paths: Sequence[Path], frames: Sequence[int] | None = None,
               fps: float | None = None,
               canvas: tuple[float, float] | None = None) -> Scene:
    """Load a shot from key-frame files.

    Args:
        paths: ``.svg`` and Krita ``.kra`` files (one key each) and ``.json`` scenes (their
            keys), in any order.
        frames: an explicit frame number per path, replacing the numbers taken from the file
            names (the last run of digits, else the position 1, 2, 3 … in ``paths``).
        fps: frames per second; by default the first JSON scene's, else 24.
        canvas: the canvas ``(width, height)`` in canvas units, replacing the first key's
            (and the guess made for files that give no size).

    Returns:
        The scene: keys in frame order; layers the union over the keys, first seen first
        (parents before children), hidden only when hidden in every file that has them; the
        canvas of the first key (or ``canvas``; for a first key without any size, the union
        of all keys' drawings); ``warnings`` for what was guessed or looks wrong.

    Raises:
        InputError: for any file that cannot be read, two keys with one frame number (naming
            both files), or arguments that do not fit.
    """
    paths = [Path(path) for path in paths]
    if not paths:
        raise InputError("", "", "no key-frame files were given")
    if frames is not None:
        frames = list(frames)
        if len(frames) != len(paths):
            raise InputError("", "frames", f"{len(frames)} frame numbers for {len(paths)} files")
        for number, frame in enumerate(frames):
            if isinstance(frame, bool) or not isinstance(frame, int) or abs(frame) > MAX_FRAME:
                raise InputError("", f"frames[{number}]", f"{frame!r} is not a frame number")
    if fps is not None and (isinstance(fps, bool) or not (
            isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= MAX_FPS)):
        raise InputError("", "fps", f"{fps!r} is not a frame rate (0 < fps ≤ {MAX_FPS:g})")

    sources = [
        _read_source(path, position, frames[position - 1] if frames is not None else None)
        for position, path in enumerate(paths, start=1)
    ]
    owners: dict[int, Path] = {}
    for source in sources:
        for key in source.keys:
            other = owners.get(key.frame)
            if other is not None:
                raise InputError(source.path, "", f"frame {key.frame} is also the frame of "
                                                  f"{other}")
            owners[key.frame] = source.path

    def first_frame(source: _Source) -> float:
        return min((key.frame for key in source.keys), default=math.inf)

    ordered = sorted(sources, key=first_frame)
    keys = sorted((key for source in sources for key in source.keys), key=lambda key: key.frame)
    first = ordered[0]
    if fps is None:
        fps = next((source.fps for source in ordered if source.fps is not None), DEFAULT_FPS)
    warnings = _file_warnings(ordered)
    width, height = first.width, first.height
    if canvas is not None:
        width, height = checked_canvas(canvas)
    elif not first.canvas_given:
        width, height = _union_canvas(ordered)
        warnings.append(
            f"{first.path}: the file gives no width, height or viewBox (as OpenToonz writes "
            f"SVG), so the canvas is guessed from the union of all keys' drawings: "
            f"{width:g}×{height:g}; each such drawing may also have been moved into its own "
            "box, which hides moves between keys. Give --canvas WIDTHxHEIGHT to set it")
    warnings.extend(_layer_warnings(keys))
    return Scene(width, height, float(fps), _merged_layers(ordered), tuple(keys),
                 tuple(warnings))


def _union_canvas(sources: Sequence[_Source]) -> tuple[float, float]:
    """The canvas from the origin to the far corner of every key's drawing (at least 1 × 1)."""
    boxes = [source.bounds for source in sources if source.bounds is not None]
    if not boxes:
        return sources[0].width, sources[0].height
    return (max(1.0, max(box[2] for box in boxes)), max(1.0, max(box[3] for box in boxes)))


def _file_warnings(sources: Sequence[_Source]) -> list[str]:
    """The files' own warnings, one line per distinct warning, naming the files it is about."""
    files: dict[str, list[Path]] = {}
    for source in sources:
        for warning in dict.fromkeys(source.warnings):
            files.setdefault(warning, []).append(source.path)
    lines = []
    for warning, paths in files.items():
        who = str(paths[0]) if len(paths) == 1 else f"{paths[0]} and {len(paths) - 1} more"
        lines.append(f"{who}: {warning}")
    return lines


def _key_name(key: Key) -> str:
    return f"frame {key.frame} ({key.source})" if key.source else f"frame {key.frame}"


def _listed(items: Sequence[str]) -> str:
    shown = ", ".join(items[:_LISTED])
    return shown if len(items) <= _LISTED else f"{shown} and {len(items) - _LISTED} more"


def _layer_warnings(keys: Sequence[Key]) -> list[str]:
    """Consecutive keys that share no layer (nothing of one can match the other); else each
    layer missing in some keys."""
    lines = []
    for first, second in pairwise(keys):
        if first.layers and second.layers and not set(first.layers) & set(second.layers):
            lines.append(
                f"{_key_name(first)} and {_key_name(second)} share no layer "
                f"({_listed(list(first.layers))} against {_listed(list(second.layers))}): "
                "nothing in one can match the other; name their layers alike")
    if lines or len(keys) < 2:
        return lines
    seen: dict[str, None] = {}
    for key in keys:
        seen.update(dict.fromkeys(key.layers))
    for path in seen:
        missing = [key for key in keys if path not in key.layers]
        if len(missing) == 1:
            lines.append(f"layer {path} is missing in {_key_name(missing[0])} of {len(keys)} "
                         "keys: it appears or vanishes there")
        elif missing:
            lines.append(f"layer {path} is missing in {len(missing)} of {len(keys)} keys "
                         f"(frames {_listed([str(key.frame) for key in missing])}): it appears "
                         "or vanishes there")
    return lines


def write_scene_json(scene: Scene, path: Path, guard: OutputGuard | None = None,
                     option: str = "") -> None:
    """Save ``scene`` as a JSON scene file, atomically (the old file or the new, never half).

    Raises:
        InputError: when ``path`` is a key file of the scene or an input ``guard`` names.
    """
    atomic_write_text(Path(path), dumps_scene(scene),
                      guard=OutputGuard.for_shot(scene).joined(guard), option=option)
