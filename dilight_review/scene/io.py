"""Loading a shot from key-frame files, and saving it as a JSON scene.

``load_scene`` takes SVG key frames (one key each) and JSON scenes (any number of keys each),
numbers the keys, merges their layers and returns one :class:`Scene` (DESIGN.md §3,
docs/format.md). Anything wrong with the files is an :class:`InputError`; nothing else escapes
for bad input.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from dilight_review.errors import InputError
from dilight_review.fsutil import atomic_write_text
from dilight_review.output_guard import OutputGuard
from dilight_review.scene.json_format import dumps_scene, loads_scene
from dilight_review.scene.model import DEFAULT_FPS, Key, Layer, Scene
from dilight_review.scene.svg import MAX_SVG_BYTES, SvgDrawing, parse_svg

MAX_SCENE_BYTES = 64 * 1024 * 1024
"""Largest JSON scene file read, in bytes."""
MAX_FRAME = 1_000_000_000
"""Largest absolute frame number accepted."""
MAX_FPS = 1000.0
SUFFIXES = (".svg", ".json")
"""File name suffixes ``load_scene`` reads (any case)."""

_DIGITS = re.compile(r"\d+")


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
    """One key-frame SVG file (at most :data:`~dilight_review.scene.svg.MAX_SVG_BYTES`).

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
    ``None`` when the name (without its suffix) has no digit."""
    runs = _DIGITS.findall(Path(path).stem)
    return int(runs[-1]) if runs else None


@dataclass(frozen=True)
class _Source:
    """What one file contributes: its keys (frames assigned), layers and canvas."""

    path: Path
    keys: tuple[Key, ...]
    layers: tuple[Layer, ...]
    width: float
    height: float
    fps: float | None


def _read_source(path: Path, position: int, frame: int | None) -> _Source:
    suffix = path.suffix.lower()
    if suffix == ".svg":
        drawing = read_svg(path)
        if frame is None:
            frame = frame_from_name(path)
        if frame is None:
            frame = position
        if abs(frame) > MAX_FRAME:
            raise InputError(path, "", f"the frame number {frame} is beyond ±{MAX_FRAME:,}")
        key = Key(frame, str(path), drawing.layer_keys)
        return _Source(path, (key,), drawing.layers, drawing.width, drawing.height, None)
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
               fps: float | None = None) -> Scene:
    """Load a shot from key-frame files.

    Args:
        paths: ``.svg`` files (one key each) and ``.json`` scenes (their keys), in any order.
        frames: an explicit frame number per path, replacing the numbers taken from the file
            names (the last run of digits, else the position 1, 2, 3 … in ``paths``).
        fps: frames per second; by default the first JSON scene's, else 24.

    Returns:
        The scene: keys in frame order; layers the union over the keys, first seen first
        (parents before children), hidden only when hidden in every file that has them; the
        canvas of the first key.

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
    return Scene(first.width, first.height, float(fps), _merged_layers(ordered), tuple(keys))


def write_scene_json(scene: Scene, path: Path, guard: OutputGuard | None = None,
                     option: str = "") -> None:
    """Save ``scene`` as a JSON scene file, atomically (the old file or the new, never half).

    Raises:
        InputError: when ``path`` is a key file of the scene or an input ``guard`` names.
    """
    atomic_write_text(Path(path), dumps_scene(scene),
                      guard=OutputGuard.for_shot(scene).joined(guard), option=option)
