"""Inbetweening time: every inbetween of each bundled sample, split by stage.

Run ``python -m benchmarks.inbetween`` from the repository root. For each folder under
``dilight_review/samples/`` holding ``NAME.####.svg`` key files:

- the scene is loaded (``dilight_review.scene.io.load_scene``);
- every consecutive key pair is corresponded (``dilight_review.engine.correspond.
  correspond_pair``), timed as "correspondence" (every call prepares every layer: no cache
  of prepared layers is passed);
- every frame of the shot is computed (``dilight_review.engine.inbetween.scene_frames``),
  timed as a whole and by stage: "equalisation" (Sederberg–Greenwood correspondence and the
  cuts, including region runs), "preparation" (everything else done once per span) and
  "interpolation" (blending, placing and building the drawables of each frame).

Then a synthetic layered scene (``benchmarks.scenes.generate_scene``: 100 final-art strokes
per key) gives the cost per curve pair, and a bare ``equalise_many`` over 100 random pairs
the cost of the equalisation alone. Other figures are the best of ``--repeat`` runs.

Not part of the test run.
"""

from __future__ import annotations

import argparse
import functools
import platform
import re
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dilight_review.engine.equalise import equalise_many
from dilight_review.engine.inbetween import scene_frames
from dilight_review.scene.model import Scene
from dilight_review.scene.project import Project

SAMPLES = Path(__file__).resolve().parent.parent / "dilight_review" / "samples"
KEY_FILE = re.compile(r".+\.\d+\.svg$")


def _best(repeat: int, run: Callable[[], Any]) -> tuple[float, Any]:
    """Fastest wall time of ``repeat`` runs, and the last result."""
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - start)
    return best, result


def _correspond_all(scene: Scene, project: Project) -> list[Any]:
    from dilight_review.engine.correspond import correspond_pair

    return [correspond_pair(scene, key_i, key_j, project) for key_i, key_j in scene.pairs]


def _stage_times(scene: Scene, project: Project, pairs: Sequence[Any],
                 repeat: int) -> tuple[float, dict[str, float], int, int]:
    """Best total time of ``scene_frames`` and the stage split of that run."""
    best_total, best_stages, frame_count, drawables = float("inf"), {}, 0, 0
    for _ in range(repeat):
        stages: dict[str, float] = {}
        start = time.perf_counter()
        frames = scene_frames(scene, project, pairs, timings=stages)
        total = time.perf_counter() - start
        if total < best_total:
            best_total, best_stages = total, stages
            frame_count = len(frames)
            drawables = sum(len(frame.drawables) for frame in frames)
    return best_total, best_stages, frame_count, drawables


def _matched_pairs(pairs: Sequence[Any]) -> int:
    return sum(len(layer.matches) + len(layer.guides) for pair in pairs
               for layer in pair.layers.values())


def _report(name: str, scene: Scene, correspondence: float, pairs: Sequence[Any],
            repeat: int) -> None:
    project = Project()
    total, stages, frames, drawables = _stage_times(scene, project, pairs, repeat)
    inbetweens = frames - len(scene.keys)
    print(f"{name:<16} keys {len(scene.keys):>2}  layers {len(scene.layers):>3}  "
          f"matched pairs {_matched_pairs(pairs):>4}  frames {frames:>3} "
          f"({inbetweens} inbetweens, {drawables} drawables)")
    print(f"{'':<16} correspondence {1e3 * correspondence:8.1f} ms   inbetweens "
          f"{1e3 * total:8.1f} ms = equalisation {1e3 * stages.get('equalisation', 0):7.1f}"
          f" + preparation {1e3 * stages.get('preparation', 0):6.1f}"
          f" + interpolation {1e3 * stages.get('interpolation', 0):6.1f} ms"
          f" ({1e3 * stages.get('interpolation', 0) / max(inbetweens, 1):.2f} ms/frame)")


def bench_samples(repeat: int) -> None:
    """Every sample folder under ``dilight_review/samples/``."""
    try:
        from dilight_review.scene.io import load_scene
    except ImportError:
        print("samples: dilight_review.scene.io.load_scene is not available; skipped")
        return
    folders = sorted(folder for folder in SAMPLES.iterdir() if folder.is_dir()) \
        if SAMPLES.is_dir() else []
    for folder in folders:
        paths = sorted(path for path in folder.iterdir() if KEY_FILE.match(path.name))
        if len(paths) < 2:
            continue
        scene = load_scene(paths)
        correspondence, pairs = _best(1, functools.partial(_correspond_all, scene, Project()))
        _report(folder.name, scene, correspondence, pairs, repeat)


def bench_generated(repeat: int) -> None:
    """A synthetic scene: 4 layers × 25 strokes per key, 3 keys, 11 inbetweens per span."""
    try:
        from benchmarks.scenes import generate_scene
    except ImportError:
        print("generated: benchmarks.scenes is not available; skipped")
        return
    scene, _ = generate_scene(layers=4, guides_per_key=5, curves_per_key=25, keys=3,
                              inbetweens=11, seed=7)
    correspondence, pairs = _best(1, lambda: _correspond_all(scene, Project()))
    _report("generated 100", scene, correspondence, pairs, repeat)


def bench_equalise(repeat: int) -> None:
    """``equalise_many`` alone on 100 random pairs of 2–7 cubic segments."""
    rng = np.random.default_rng(0)
    curves = [np.cumsum(rng.normal(size=(3 * int(rng.integers(2, 8)) + 1, 2)), axis=0)
              for _ in range(200)]
    pairs = [(curves[2 * k], curves[2 * k + 1]) for k in range(100)]
    seconds, _ = _best(repeat, lambda: equalise_many(pairs))
    print(f"{'equalise_many':<16} 100 random pairs of 2–7 segments: {1e3 * seconds:.1f} ms "
          f"({1e3 * seconds / 100:.2f} ms per pair)")


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure (best kept)")
    arguments = parser.parse_args(argv)
    print(f"python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}, best of {arguments.repeat}")
    bench_samples(arguments.repeat)
    bench_generated(arguments.repeat)
    bench_equalise(arguments.repeat)


if __name__ == "__main__":
    main()
