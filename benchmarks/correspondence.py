"""Correspondence benchmark: speed on the bundled samples, accuracy on generated scenes.

    python -m benchmarks.correspondence [--quick] [--large N]

(a) every layer of every key pair of each scene under ``dilight_review/samples/`` is
    corresponded and timed; where the SVGs carry ``data-dilight-truth`` (the bundled samples
    do), the matches are also scored against it.
(b) generated scenes with large motion (``broad``: 45–90° per key, ``extreme``: 120–180°
    and a strong warp), shuffled and reversed strokes and strokes present in one key
    only, matched three ways with the same automatic threshold rule:

    * ``dilight``: this method (guidelines → A, M; final art warped, then matched);
    * ``raw art``: Eq. (1) bipartite matching of the final art as drawn, no transform;
    * ``order``: the k-th stroke of key i with the k-th of key j (drawing order).

    Scores: precision (matches that are true), recall (true pairs found) and ``correct``,
    the share of all curves of both keys whose outcome is right (matched to their true
    partner, or left unmatched when they have none).
(c) a large layer (``--large`` curves per key, 10,000 by default) through the sparse path:
    time and peak memory.

Not part of the test run.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
import xml.etree.ElementTree as ElementTree
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from benchmarks.scenes import GroundTruth, generate_scene
from dilight_review.engine.correspond import (
    correspond_pair,
    prepare_with_transform,
    solve_layer,
)
from dilight_review.engine.types import LayerCorrespondence, Match
from dilight_review.scene.model import Scene
from dilight_review.scene.project import Project

SAMPLES = Path(__file__).resolve().parent.parent / "dilight_review" / "samples"
TRUTH_ATTRIBUTE = "data-dilight-truth"

#: Generated scenarios: (name, rotation range per key in degrees, warp amplitude).
SCENARIOS = (
    ("broad", (45.0, 90.0), 0.10),
    ("extreme", (120.0, 180.0), 0.20),
)

Method = Callable[[Scene, str, int, int], LayerCorrespondence]


def match_dilight(scene: Scene, layer: str, key_i: int, key_j: int) -> LayerCorrespondence:
    return correspond_pair(scene, key_i, key_j, Project(), layers=[layer]).layers[layer]


def match_raw_art(scene: Scene, layer: str, key_i: int, key_j: int) -> LayerCorrespondence:
    return solve_layer(prepare_with_transform(scene, layer, key_i, key_j))


def match_drawing_order(scene: Scene, layer: str, key_i: int,
                        key_j: int) -> LayerCorrespondence:
    curves_i = scene.keys[key_i].layer(layer).curves
    curves_j = scene.keys[key_j].layer(layer).curves
    pairs = tuple(Match(a.id, b.id, 0.0) for a, b in zip(curves_i, curves_j, strict=False))
    return LayerCorrespondence(layer, key_i, key_j, matches=pairs)


METHODS: tuple[tuple[str, Method], ...] = (
    ("dilight", match_dilight),
    ("raw art", match_raw_art),
    ("order", match_drawing_order),
)


@dataclass
class Score:
    """Counts over many layers and key pairs."""

    true_positive: int = 0
    predicted: int = 0
    truth: int = 0
    correct: int = 0
    curves: int = 0
    seconds: float = 0.0

    def add(self, other: Score) -> None:
        for name in ("true_positive", "predicted", "truth", "correct", "curves"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.seconds += other.seconds

    @property
    def precision(self) -> float:
        return self.true_positive / self.predicted if self.predicted else 1.0

    @property
    def recall(self) -> float:
        return self.true_positive / self.truth if self.truth else 1.0

    @property
    def correct_share(self) -> float:
        return self.correct / self.curves if self.curves else 1.0


def score_layer(result: LayerCorrespondence, truth: Iterable[tuple[str, str]],
                ids_i: Iterable[str], ids_j: Iterable[str]) -> Score:
    """Precision/recall counts and per-curve outcomes of one layer's matches."""
    true_pairs = set(truth)
    predicted = {(match.a, match.b) for match in result.matches}
    partner_a = dict(true_pairs)
    partner_b = {b: a for a, b in true_pairs}
    found_a = {match.a: match.b for match in result.matches}
    found_b = {match.b: match.a for match in result.matches}
    correct = sum(found_a.get(curve) == partner_a.get(curve) for curve in ids_i)
    correct += sum(found_b.get(curve) == partner_b.get(curve) for curve in ids_j)
    curves = len(list(ids_i)) + len(list(ids_j))
    return Score(len(predicted & true_pairs), len(predicted), len(true_pairs), correct, curves)


def score_scene(scene: Scene, truth: GroundTruth, method: Method) -> Score:
    total = Score()
    for (layer, key_i, key_j), pairs in truth.pairs.items():
        started = time.perf_counter()
        result = method(scene, layer, key_i, key_j)
        elapsed = time.perf_counter() - started
        ids_i = [curve.id for curve in scene.keys[key_i].layer(layer).curves]
        ids_j = [curve.id for curve in scene.keys[key_j].layer(layer).curves]
        part = score_layer(result, pairs, ids_i, ids_j)
        part.seconds = elapsed
        total.add(part)
    return total


# (a) samples -------------------------------------------------------------------------------


def svg_truth(path: Path) -> dict[str, str]:
    """Element id → ``data-dilight-truth`` of one SVG (empty when it has none)."""
    found: dict[str, str] = {}
    for element in ElementTree.parse(path).iter():
        identity, truth = element.get("id"), element.get(TRUTH_ATTRIBUTE)
        if identity is not None and truth is not None:
            found[identity] = truth
    return found


def curve_truth(curve_id: str, truth: dict[str, str]) -> str | None:
    """The truth of a curve id: its element's, ``.k`` kept for subpath ``k``."""
    if curve_id in truth:
        return truth[curve_id]
    base, _, suffix = curve_id.rpartition(".")
    if base in truth and suffix.isdigit():
        return f"{truth[base]}.{suffix}"
    return None


def sample_scenes() -> list[tuple[str, list[Path]]]:
    if not SAMPLES.is_dir():
        return []
    return [(folder.name, sorted(folder.glob("*.svg"))) for folder in sorted(SAMPLES.iterdir())
            if folder.is_dir() and any(folder.glob("*.svg"))]


def run_samples() -> None:
    from dilight_review.scene.io import load_scene

    scenes = sample_scenes()
    print("(a) bundled samples: every layer of every key pair, this method")
    if not scenes:
        print("    no SVG scenes under dilight_review/samples/")
        return
    print(f"    {'scene':<16}{'keys':>5}{'layers':>7}{'curves':>8}{'time ms':>9}"
          f"{'ms/pair':>9}{'truth correct':>15}")
    for name, paths in scenes:
        scene = load_scene(paths)
        truth_by_frame = {key.frame: svg_truth(Path(key.source)) for key in scene.keys
                          if key.source and Path(key.source).exists()}
        started = time.perf_counter()
        results = [correspond_pair(scene, i, j, Project()) for i, j in scene.pairs]
        elapsed = time.perf_counter() - started
        total = Score()
        for (i, j), pair in zip(scene.pairs, results, strict=True):
            truth_i = truth_by_frame.get(scene.keys[i].frame, {})
            truth_j = truth_by_frame.get(scene.keys[j].frame, {})
            for layer, result in pair.layers.items():
                ids_i = [c.id for c in scene.keys[i].layer(layer).curves]
                ids_j = [c.id for c in scene.keys[j].layer(layer).curves]
                by_truth_j = {curve_truth(c, truth_j): c for c in ids_j}
                true_pairs = [(c, by_truth_j[t]) for c in ids_i
                              if (t := curve_truth(c, truth_i)) is not None and t in by_truth_j]
                total.add(score_layer(result, true_pairs, ids_i, ids_j))
        curves = sum(len(layer.curves) for key in scene.keys for layer in key.layers.values())
        pairs = max(len(scene.pairs), 1)
        verdict = f"{100 * total.correct_share:.1f} %" if total.truth else "n/a"
        print(f"    {name:<16}{len(scene.keys):>5}{len(scene.layers):>7}{curves:>8}"
              f"{1000 * elapsed:>9.1f}{1000 * elapsed / pairs:>9.1f}{verdict:>15}")


# (b) generated scenes ----------------------------------------------------------------------


def run_generated(seeds: int, layers: int, guides: int, curves: int, keys: int) -> None:
    print()
    print(f"(b) generated scenes: {seeds} seeds x {layers} layers x {keys - 1} key pairs, "
          f"{guides} guidelines and {curves} strokes per layer and key, 8 % of strokes in "
          "one key only, shuffled, half reversed")
    print(f"    {'motion':<10}{'method':<10}{'precision':>11}{'recall':>9}{'correct':>9}"
          f"{'ms/layer':>10}")
    for name, (low, high), warp in SCENARIOS:
        totals = {method_name: Score() for method_name, _ in METHODS}
        for seed in range(seeds):
            rotation = low + (high - low) * seed / max(seeds - 1, 1)
            scene, truth = generate_scene(layers, guides, curves, keys, 4,
                                          rotation_deg=rotation, warp=warp,
                                          extra_fraction=0.08, seed=1000 + seed)
            for method_name, method in METHODS:
                totals[method_name].add(score_scene(scene, truth, method))
        for method_name, _ in METHODS:
            score = totals[method_name]
            runs = max(seeds * layers * (keys - 1), 1)
            print(f"    {name:<10}{method_name:<10}{100 * score.precision:>10.2f}%"
                  f"{100 * score.recall:>8.2f}%{100 * score.correct_share:>8.2f}%"
                  f"{1000 * score.seconds / runs:>10.1f}")


# (c) a large layer -------------------------------------------------------------------------


def run_large(curves: int) -> None:
    print()
    print(f"(c) one layer with {curves} strokes per key (sparse path), 12 guidelines, 60°")
    scene, truth = generate_scene(1, 12, curves, 2, 4, rotation_deg=60.0, warp=0.1,
                                  extra_fraction=0.05, seed=7)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    started = time.perf_counter()
    result = correspond_pair(scene, 0, 1, Project()).layers["part0"]
    elapsed = time.perf_counter() - started
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    ids_i = [c.id for c in scene.keys[0].layer("part0").curves]
    ids_j = [c.id for c in scene.keys[1].layer("part0").curves]
    score = score_layer(result, truth.for_pair("part0", 0, 1), ids_i, ids_j)
    print(f"    time {elapsed:.2f} s, peak memory {peak / 1024:.0f} MB "
          f"(before: {before / 1024:.0f} MB), precision {100 * score.precision:.2f} %, "
          f"recall {100 * score.recall:.2f} %, correct {100 * score.correct_share:.2f} %")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.correspondence",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer generated scenes")
    parser.add_argument("--large", type=int, default=10_000,
                        help="strokes per key of the large layer (0: skip)")
    arguments = parser.parse_args(argv)
    run_samples()
    seeds = 3 if arguments.quick else 10
    run_generated(seeds, layers=4, guides=6, curves=60, keys=3)
    if arguments.large > 0:
        run_large(arguments.large)
    return 0


if __name__ == "__main__":
    sys.exit(main())
