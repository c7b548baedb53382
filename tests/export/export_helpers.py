"""Frames built by hand for the export tests, and a PNG reader independent of the writer.

The frames look like cel line art: a few flat-colour regions (some with holes, both fill
rules) under a few dozen bent strokes of 1.5 to 5 canvas units, on several layers.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from benchmarks.export import hex_colour, random_blob
from dilight_review.engine.types import Drawable, Frame
from dilight_review.scene.model import Key, Layer, Scene

SCENE_WIDTH = 640.0
SCENE_HEIGHT = 360.0


def line(start: tuple[float, float], end: tuple[float, float]) -> np.ndarray:
    """A straight segment as one cubic, shape ``(4, 2)``."""
    p, q = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    return np.array([p, p + (q - p) / 3, p + 2 * (q - p) / 3, q])


def polygon(*corners: tuple[float, float]) -> np.ndarray:
    """A closed polygon as cubics, shape ``(3n+1, 2)`` with the last point the first."""
    points = [np.asarray(corners[0], dtype=float)]
    for k, corner in enumerate(corners):
        points.extend(line(corner, corners[(k + 1) % len(corners)])[1:])
    return np.array(points)


def rectangle(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """An axis-aligned rectangle as a closed cubic path."""
    return polygon((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def line_art_frame(seed: int = 0, *, width: float = SCENE_WIDTH, height: float = SCENE_HEIGHT,
                   strokes: int = 60, fills: int = 8, number: int = 1, layers: int = 3,
                   key_index: int | None = None, guides: int = 0) -> Frame:
    """A frame of cel-like line art in a ``width × height`` canvas (see the module doc)."""
    rng = np.random.default_rng(seed)
    drawables: list[Drawable] = []
    for index in range(fills):
        cx, cy = rng.uniform(0.15 * width, 0.85 * width), rng.uniform(0.15 * height,
                                                                      0.85 * height)
        radius = rng.uniform(0.04, 0.12) * width
        paths: tuple[np.ndarray, ...] = (random_blob(rng, cx, cy, radius),)
        if index % 3 == 0:
            paths += (random_blob(rng, cx, cy, radius * 0.3),)
        color = hex_colour(rng.integers(0, 256, 3))
        drawables.append(Drawable(
            f"layer{index % layers}", "fill", paths, color,
            opacity=0.7 if index % 4 == 3 else 1.0,
            fill_rule="evenodd" if index % 2 else "nonzero",
            source_a=f"region{index}", source_b=f"region{index}.b", z=float(index % layers)))
    for index in range(strokes + guides):
        x, y = rng.uniform(0.05 * width, 0.95 * width), rng.uniform(0.05 * height, 0.95 * height)
        heading = rng.uniform(0, 2 * math.pi)
        points = [(x, y)]
        for _ in range(int(rng.integers(1, 4))):
            step = rng.uniform(0.03, 0.1) * width
            heading += rng.uniform(-0.8, 0.8)
            x2, y2 = x + step * math.cos(heading), y + step * math.sin(heading)
            bend = rng.uniform(-0.25, 0.25) * step
            nx, ny = -math.sin(heading) * bend, math.cos(heading) * bend
            points += [(x + (x2 - x) / 3 + nx, y + (y2 - y) / 3 + ny),
                       (x + 2 * (x2 - x) / 3 + nx, y + 2 * (y2 - y) / 3 + ny), (x2, y2)]
            x, y = x2, y2
        is_guide = index >= strokes
        color = "#4fa3ff" if is_guide else hex_colour(rng.integers(0, 160, 3))
        drawables.append(Drawable(
            f"layer{index % layers}", "stroke", (np.array(points),), color,
            opacity=0.6 if index % 9 == 0 else 1.0,
            stroke_width=float(rng.uniform(1.5, 5.0) * width / SCENE_WIDTH),
            closed=index % 13 == 0, source_a=f"curve{index}",
            source_b=None if index % 7 == 0 else f"curve{index}.b", z=float(index % layers),
            guide=is_guide))
    drawables.sort(key=lambda d: (d.z, d.kind == "stroke"))
    order = tuple((f"layer{k}", float(k)) for k in range(layers))
    return Frame(number, (0, 1), 0.5, key_index, tuple(drawables), order)


def make_scene(first: int = 1, last: int = 9, layers: int = 3,
               width: float = SCENE_WIDTH, height: float = SCENE_HEIGHT) -> Scene:
    """A scene with empty keys at ``first`` and ``last`` (one key when they are equal) and
    flat layers ``layerK``."""
    keys = (Key(first),) if first == last else (Key(first), Key(last))
    return Scene(width, height, 24.0,
                 tuple(Layer(f"layer{k}", f"layer{k}") for k in range(layers)), keys)


def line_art_provider(seed: int = 0, **kwargs: Any) -> Callable[[Sequence[int]], list[Frame]]:
    """A frames provider: frame ``n`` is ``line_art_frame(seed + n, number=n)``."""
    def provide(numbers: Sequence[int]) -> list[Frame]:
        return [line_art_frame(seed + n, number=n, **kwargs) for n in numbers]
    return provide


def read_png(data: bytes) -> tuple[np.ndarray, dict[str, Any]]:
    """Decode a PNG by the specification alone (zlib and struct; no imaging library).

    Returns:
        ``(pixels, info)``: pixels ``(H, W, channels)`` uint8 or uint16 (big-endian samples
        turned native), and info with ``bit_depth``, ``color_type``, ``chunks`` (the chunk
        types in order) and the payload of each ancillary chunk by type.

    Raises:
        AssertionError: for a bad signature, CRC or length.
    """
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    position = 8
    chunks: list[str] = []
    payloads: dict[str, bytes] = {}
    idat = bytearray()
    while position < len(data):
        (length,) = struct.unpack(">I", data[position:position + 4])
        kind = data[position + 4:position + 8]
        payload = data[position + 8:position + 8 + length]
        (crc,) = struct.unpack(">I", data[position + 8 + length:position + 12 + length])
        assert zlib.crc32(kind + payload) & 0xFFFFFFFF == crc, f"bad CRC in {kind!r}"
        name = kind.decode("ascii")
        chunks.append(name)
        if name == "IDAT":
            idat += payload
        else:
            payloads[name] = payload
        position += 12 + length
        if name == "IEND":
            break
    assert position == len(data), "bytes after IEND"
    width, height, depth, color_type, _, _, interlace = struct.unpack(">IIBBBBB",
                                                                      payloads["IHDR"])
    assert interlace == 0
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[color_type]
    bpp = channels * depth // 8
    raw = zlib.decompress(bytes(idat))
    stride = width * bpp
    assert len(raw) == height * (stride + 1)
    previous = bytearray(stride)
    rows = []
    for y in range(height):
        kind = raw[y * (stride + 1)]
        line_bytes = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride if kind != 0 else 0):
            left = line_bytes[i - bpp] if i >= bpp else 0
            up = previous[i]
            up_left = previous[i - bpp] if i >= bpp else 0
            if kind == 1:
                line_bytes[i] = (line_bytes[i] + left) & 0xFF
            elif kind == 2:
                line_bytes[i] = (line_bytes[i] + up) & 0xFF
            elif kind == 3:
                line_bytes[i] = (line_bytes[i] + (left + up) // 2) & 0xFF
            elif kind == 4:
                p = left + up - up_left
                pa, pb, pc = abs(p - left), abs(p - up), abs(p - up_left)
                predictor = left if pa <= pb and pa <= pc else (up if pb <= pc else up_left)
                line_bytes[i] = (line_bytes[i] + predictor) & 0xFF
            else:
                raise AssertionError(f"unknown filter {kind}")
        assert kind <= 4, f"unknown filter {kind}"
        rows.append(bytes(line_bytes))
        previous = line_bytes
    buffer = b"".join(rows)
    pixels: np.ndarray
    if depth == 16:
        pixels = np.frombuffer(buffer, dtype=">u2").astype(np.uint16)
    else:
        pixels = np.frombuffer(buffer, dtype=np.uint8).copy()
    info: dict[str, Any] = {"bit_depth": depth, "color_type": color_type, "chunks": chunks}
    info.update(payloads)
    return pixels.reshape(height, width, channels), info


def _region_loops(contour: Sequence[np.ndarray], closed: Sequence[bool]) -> list[np.ndarray]:
    """A region's loops from its contour curves: a closed curve is a loop of its own, a run of
    open curves is chained into one loop with straight bridges (the model's rule)."""
    loops: list[np.ndarray] = []
    run: list[np.ndarray] = []

    def finish() -> None:
        if not run:
            return
        points = [run[0][0]]
        for curve in run:
            if not np.allclose(points[-1], curve[0]):
                points.extend(line(tuple(points[-1]), tuple(curve[0]))[1:])
            points.extend(curve[1:])
        if not np.allclose(points[-1], points[0]):
            points.extend(line(tuple(points[-1]), tuple(points[0]))[1:])
        loops.append(np.array(points))
        run.clear()

    for points, is_closed in zip(contour, closed, strict=True):
        if is_closed:
            finish()
            loops.append(np.asarray(points))
        else:
            run.append(np.asarray(points))
    finish()
    return loops


def key_frames(scene: Scene) -> list[Frame]:
    """Each key of a scene as a frame, built from the model alone (no engine): per layer in
    z order its regions, then its final-art strokes, then its guidelines."""
    frames = []
    for index, key in enumerate(scene.keys):
        drawables: list[Drawable] = []
        order = sorted(((layer.path, key.layer(layer.path).z) for layer in scene.layers
                        if layer.path in key.layers), key=lambda item: item[1])
        for path, z in order:
            content = key.layer(path)
            if content.hidden:
                continue
            curves = {curve.id: curve for curve in content.curves}
            for region in content.regions:
                members = [curves[name] for name in region.contour if name in curves]
                if not members:
                    continue
                loops = _region_loops([c.points for c in members], [c.closed for c in members])
                drawables.append(Drawable(path, "fill", tuple(loops), region.fill,
                                          region.opacity, fill_rule=region.fill_rule,
                                          source_a=region.id, z=z))
            for curve in content.curves:
                if curve.stroke is not None:
                    drawables.append(Drawable(path, "stroke", (curve.points,), curve.stroke,
                                              curve.opacity, curve.stroke_width, curve.closed,
                                              source_a=curve.id, z=z))
            for guide in content.guides:
                drawables.append(Drawable(path, "stroke", (guide.points,),
                                          guide.stroke or "#4fa3ff", guide.opacity,
                                          guide.stroke_width, guide.closed, source_a=guide.id,
                                          z=z, guide=True))
        span = (index, index + 1) if index + 1 < len(scene.keys) else (max(0, index - 1), index)
        frames.append(Frame(key.frame, span, 0.0 if span[0] == index else 1.0, index,
                            tuple(drawables), tuple(order)))
    return frames
