"""Export throughput: frames per second writing 1920×1080 PNG sequences.

Run ``python -m benchmarks.export`` from the repository root. The frames are those of the
largest bundled sample when the scene loader and the engine are there (all its frames,
computed once before timing), else a generated set of frames of 300 strokes and 40 fills
each. Timed, on the same frames in the same run:

- ``export_sequence`` with 1 and with 2 jobs (render, encode, atomic write);
- a bare loop: skia-python draws the same paths on a raster surface and encodes the PNG
  with skia's own encoder, nothing else: the floor the exporter's overhead is measured
  against;
- the two stages of the exporter alone (``render_frame``, ``encode_png``).

Not part of the test run.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from dilight_review.engine.types import Drawable, Frame
from dilight_review.export.paint import hex_rgb
from dilight_review.export.png import encode_png
from dilight_review.export.render import render_frame, resolve_renderer
from dilight_review.export.sequence import ExportOptions, export_sequence
from dilight_review.scene.model import Key, Layer, Scene

WIDTH, HEIGHT = 1920, 1080
GENERATED_STROKES = 300
GENERATED_FILLS = 40
SAMPLES = Path(__file__).resolve().parent.parent / "dilight_review" / "samples"


def hex_colour(channels: np.ndarray) -> str:
    """``#rrggbb`` from three 0–255 channel values."""
    r, g, b = (int(value) for value in channels)
    return f"#{r:02x}{g:02x}{b:02x}"


def random_blob(rng: np.random.Generator, cx: float, cy: float, radius: float,
                sides: int = 5) -> np.ndarray:
    """A closed bulging polygon of ``sides`` cubic segments around ``(cx, cy)``, shape
    ``(3·sides + 1, 2)`` in canvas units: a stand-in for a drawn fill."""
    angles = np.sort(rng.uniform(0, 2 * math.pi, sides))
    radii = radius * rng.uniform(0.7, 1.0, sides)
    corners = np.stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)], axis=1)
    points = [corners[0]]
    for k in range(sides):
        p, q = corners[k], corners[(k + 1) % sides]
        d = q - p
        bulge = np.array([d[1], -d[0]]) * 0.2
        points.extend([p + d / 3 + bulge, p + 2 * d / 3 + bulge, q])
    return np.array(points)


def mean_abs_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-channel mean absolute difference of two ``(H, W, 4)`` images in 0–255 units,
    shape ``(4,)``."""
    scale = 255.0 / np.iinfo(a.dtype).max
    return np.abs(a.astype(np.float64) - b.astype(np.float64)).mean(axis=(0, 1)) * scale


def generated_frame(number: int, strokes: int = GENERATED_STROKES,
                    fills: int = GENERATED_FILLS) -> Frame:
    """A 1920×1080 frame of ``strokes`` bent strokes (1–4 segments, 1.5–6 units wide) over
    ``fills`` flat regions, on four layers."""
    rng = np.random.default_rng(number)
    drawables = []
    for index in range(fills):
        paths = (random_blob(rng, rng.uniform(150, WIDTH - 150),
                             rng.uniform(150, HEIGHT - 150), rng.uniform(40, 160), sides=6),)
        color = hex_colour(rng.integers(0, 256, 3))
        drawables.append(Drawable(f"layer{index % 4}", "fill", paths, color,
                                  fill_rule="evenodd" if index % 2 else "nonzero",
                                  z=float(index % 4)))
    for index in range(strokes):
        x, y = rng.uniform(50, WIDTH - 50), rng.uniform(50, HEIGHT - 50)
        heading = rng.uniform(0, 2 * math.pi)
        points = [(x, y)]
        for _ in range(int(rng.integers(1, 5))):
            step = rng.uniform(30, 110)
            heading += rng.uniform(-0.8, 0.8)
            x2, y2 = x + step * math.cos(heading), y + step * math.sin(heading)
            bend = rng.uniform(-0.25, 0.25) * step
            nx, ny = -math.sin(heading) * bend, math.cos(heading) * bend
            points += [(x + (x2 - x) / 3 + nx, y + (y2 - y) / 3 + ny),
                       (x + 2 * (x2 - x) / 3 + nx, y + 2 * (y2 - y) / 3 + ny), (x2, y2)]
            x, y = x2, y2
        color = hex_colour(rng.integers(0, 160, 3))
        drawables.append(Drawable(f"layer{index % 4}", "stroke", (np.array(points),), color,
                                  opacity=0.6 if index % 9 == 0 else 1.0,
                                  stroke_width=float(rng.uniform(1.5, 6.0)),
                                  z=float(index % 4)))
    drawables.sort(key=lambda d: (d.z, d.kind == "stroke"))
    return Frame(number, (0, 1), 0.5, None, tuple(drawables),
                 tuple((f"layer{k}", float(k)) for k in range(4)))


def generated_frames(count: int) -> tuple[str, Scene, list[Frame]]:
    """``count`` generated frames and a scene that spans them."""
    scene = Scene(WIDTH, HEIGHT, 24.0, tuple(Layer(f"layer{k}", f"layer{k}") for k in range(4)),
                  (Key(1), Key(count)))
    return (f"generated: {GENERATED_STROKES} strokes + {GENERATED_FILLS} fills per frame",
            scene, [generated_frame(n) for n in range(1, count + 1)])


def sample_frames() -> tuple[str, Scene, list[Frame]] | None:
    """Every frame of the largest bundled sample through the engine, or ``None`` when the
    samples, the loader or the engine are not there."""
    try:
        from dilight_review.engine.correspond import correspond_pair
        from dilight_review.engine.inbetween import scene_frames
        from dilight_review.scene.io import load_scene
    except ImportError:
        return None
    folders = [folder for folder in sorted(SAMPLES.iterdir()) if any(folder.glob("*.svg"))] \
        if SAMPLES.is_dir() else []
    if not folders:
        return None
    largest = max(folders, key=lambda folder: sum(p.stat().st_size
                                                  for p in folder.glob("*.svg")))
    scene = load_scene(sorted(largest.glob("*.svg")))
    from dilight_review.scene.project import Project

    project = Project()
    pairs = [correspond_pair(scene, key_i, key_j, project) for key_i, key_j in scene.pairs]
    frames = list(scene_frames(scene, project, pairs))
    strokes = sum(d.kind == "stroke" for f in frames for d in f.drawables) / len(frames)
    fills = sum(d.kind == "fill" for f in frames for d in f.drawables) / len(frames)
    return (f"sample {largest.name}: {len(frames)} frames, {strokes:.0f} strokes + "
            f"{fills:.0f} fills per frame", scene, frames)


def bare_skia(frames: Sequence[Frame], scene_size: tuple[float, float]) -> None:
    """Draw and encode each frame with skia-python alone: the floor."""
    import skia

    surface = skia.Surface(WIDTH, HEIGHT)
    canvas = surface.getCanvas()
    for frame in frames:
        canvas.clear(skia.ColorTRANSPARENT)
        canvas.save()
        canvas.scale(WIDTH / scene_size[0], HEIGHT / scene_size[1])
        for drawable in frame.drawables:
            if drawable.guide:
                continue
            path = skia.Path()
            for points in drawable.paths:
                rows = points.tolist()
                path.moveTo(*rows[0])
                for k in range(1, len(rows) - 2, 3):
                    path.cubicTo(*rows[k], *rows[k + 1], *rows[k + 2])
                if drawable.kind == "fill" or drawable.closed:
                    path.close()
            r, g, b = hex_rgb(drawable.color)
            paint = skia.Paint(AntiAlias=True, Color=skia.Color(r, g, b,
                                                                 round(255 * drawable.opacity)))
            if drawable.kind == "stroke":
                paint.setStyle(skia.Paint.kStroke_Style)
                paint.setStrokeWidth(drawable.stroke_width)
                paint.setStrokeCap(skia.Paint.kRound_Cap)
                paint.setStrokeJoin(skia.Paint.kRound_Join)
            elif drawable.fill_rule == "evenodd":
                path.setFillType(skia.PathFillType.kEvenOdd)
            canvas.drawPath(path, paint)
        canvas.restore()
        data = surface.makeImageSnapshot().encodeToData()
        assert data is not None and len(bytes(data)) > 0


def timed(action: Callable[[], object], repeats: int) -> float:
    """The best of ``repeats`` wall-clock times of ``action``, seconds."""
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        best = min(best, time.perf_counter() - start)
    return best


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.export", description=__doc__)
    parser.add_argument("--frames", type=int, default=24,
                        help="generated frames when no sample is used (default 24)")
    parser.add_argument("--repeats", type=int, default=2, help="best of N runs (default 2)")
    parser.add_argument("--generated", action="store_true",
                        help="use generated frames even when a sample is there")
    args = parser.parse_args(argv)

    source = None if args.generated else sample_frames()
    label, scene, frames = source if source is not None else generated_frames(args.frames)
    provided = {frame.number: frame for frame in frames}
    numbers = tuple(sorted(provided))
    scene_size = (float(scene.width), float(scene.height))
    scale = WIDTH / scene_size[0]

    def provider(wanted: Sequence[int]) -> list[Frame]:
        return [provided[n] for n in wanted]

    renderer = resolve_renderer("auto")
    folder = Path(tempfile.mkdtemp(prefix="dilight-bench-"))
    rows: list[tuple[str, float]] = []
    try:
        for jobs in (1, 2):
            options = ExportOptions("png", "shot.####.png", frames=numbers, width=WIDTH,
                                    base_dir=folder, jobs=jobs, overwrite=True,
                                    renderer=renderer)

            def run(options: ExportOptions = options) -> None:
                result = export_sequence(scene, provider, options)
                assert result.ok and len(result.written) == len(numbers), result.failed

            rows.append((f"export_sequence, {jobs} job{'s' if jobs > 1 else ''}",
                         timed(run, args.repeats)))
        height = round(WIDTH * scene_size[1] / scene_size[0])
        rendered: list[np.ndarray] = []
        rows.append(("  render_frame alone (skia)", timed(
            lambda: rendered.__setitem__(slice(None), [
                render_frame(f, scene_size, WIDTH, height, renderer="skia") for f in frames]),
            args.repeats)))
        rows.append(("  encode_png alone", timed(
            lambda: [encode_png(p) for p in rendered], args.repeats)))
        rows.append(("bare skia draw + skia PNG encode", timed(
            lambda: bare_skia(frames, scene_size), args.repeats)))
        rows.append(("export_sequence via resvg, 1 job", timed(
            lambda: export_sequence(scene, provider, ExportOptions(
                "png", "shot.####.png", frames=numbers, width=WIDTH, base_dir=folder,
                overwrite=True, renderer="resvg")), 1)))
        agreement = np.max([mean_abs_error(skia_pixels, render_frame(
            frame, scene_size, WIDTH, round(WIDTH * scene_size[1] / scene_size[0]),
            renderer="resvg")) for frame, skia_pixels in zip(frames, rendered, strict=True)],
            axis=0)
    finally:
        shutil.rmtree(folder, ignore_errors=True)

    count = len(frames)
    bare = dict(rows)["bare skia draw + skia PNG encode"]
    height = round(WIDTH * scene_size[1] / scene_size[0])
    print(f"export benchmark: {count} frames at {WIDTH}×{height} (scale {scale:g}); {label}")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, renderer {renderer}; best of {args.repeats}")
    print(f"{'what':<40} {'seconds':>8} {'frames/s':>9} {'ms/frame':>9} {'vs bare':>8}")
    for name, seconds in rows:
        print(f"{name:<40} {seconds:8.2f} {count / seconds:9.2f} {1000 * seconds / count:9.1f} "
              f"{seconds / bare:7.2f}×")
    channels = ", ".join(f"{name} {value:.2f}" for name, value in zip("RGBA", agreement,
                                                                        strict=True))
    print(f"skia against resvg, mean absolute error per channel (0–255), worst frame: "
          f"{channels}")


if __name__ == "__main__":
    main()
