"""Strokes that split or merge between keys, on generated scenes.

    python -m benchmarks.splits [--seeds N] [--share S]

Each case is a generated two-key scene (``benchmarks.scenes``: guidelines, motion, a mild
warp, hand-drawn noise, shuffled and reversed strokes, strokes in one key only) in which key j
draws a share of the strokes key i shares with it as 2 or 3 strokes end to end (cut at
random arc-length fractions, a gap of 2 % of the stroke between pieces, each piece drawn on
its own); the same scene played backwards gives merges. Printed per direction:

* runs: found right (the single stroke and its members in order), wrong, and missed;
* the one-to-one matches of the other strokes: precision and recall against the truth;
* the inbetween at α = 0.5 against the one made from the scene without splits: the symmetric
  Chamfer distance of the final art's outlines sampled every pixel (``benchmarks.realart``),
  mean over layers, with the run search and without it (every stroke matched one to one or
  left to the unmatched policy).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import replace
from unittest import mock

import numpy as np

from benchmarks.realart import chamfer, frame_outlines, outline_samples
from benchmarks.scenes import generate_scene
from dilight_review.engine import stroke_runs
from dilight_review.engine.correspond import correspond_pair
from dilight_review.engine.inbetween import plan_span
from dilight_review.engine.stroke_runs import split_by_length
from dilight_review.scene.model import Curve, Key, LayerKey, Scene
from dilight_review.scene.project import Project

#: The gap left between consecutive pieces, share of the stroke's length.
GAP_SHARE = 0.02
#: Layers, guidelines and strokes per layer and key of each generated scene.
LAYERS, GUIDES, CURVES = 3, 6, 40

Runs = set[tuple[str, tuple[str, ...], tuple[str, ...]]]


def split_key(content: LayerKey, chosen: set[str], rng: np.random.Generator,
              ) -> tuple[LayerKey, dict[str, tuple[str, ...]]]:
    """``content`` with each curve of ``chosen`` drawn as 2 or 3 pieces with gaps; returns
    it and each split curve's pieces' ids in order along it."""
    curves: list[Curve] = []
    pieces_of: dict[str, tuple[str, ...]] = {}
    for curve in content.curves:
        if curve.id not in chosen:
            curves.append(curve)
            continue
        count = int(rng.integers(2, 4))
        cuts = np.sort(rng.uniform(0.2, 0.8, count - 1))
        while count == 3 and cuts[1] - cuts[0] < 0.2:
            cuts = np.sort(rng.uniform(0.2, 0.8, count - 1))
        edges = [fraction + offset for fraction in cuts.tolist()
                 for offset in (-GAP_SHARE / 2, GAP_SHARE / 2)]
        parts = split_by_length(curve.points, edges)[::2]
        names = tuple(f"{curve.id}#{k}" for k in range(count))
        curves += [replace(curve, id=name, points=part)
                   for name, part in zip(names, parts, strict=True)]
        pieces_of[curve.id] = names
    return replace(content, curves=tuple(curves)), pieces_of


def _along_truth(a: tuple[str, ...], b: tuple[str, ...], expected: Runs, path: str,
                 ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """A run's ids with its members in the order the truth lists them when they are the
    truth's run turned round."""
    if (path, a, b[::-1]) in expected:
        return a, b[::-1]
    if (path, a[::-1], b) in expected:
        return a[::-1], b
    return a, b


def layer_error(scene: Scene, reference: Scene, layer: str, project: Project) -> float:
    """Chamfer distance of the layer's α = 0.5 inbetween to the reference scene's."""
    def outlines(of: Scene) -> np.ndarray:
        frame = plan_span(of, project, correspond_pair(of, 0, 1, project)).frame(0.5, 0)
        return outline_samples(entry for entry in frame_outlines(frame) if entry[0] == layer)

    return chamfer(outlines(scene), outlines(reference), math.hypot(scene.width, scene.height))


def case(seed: int, share: float, merge: bool) -> dict[str, float]:
    """One generated scene's figures (counts, and summed errors over its layers)."""
    rng = np.random.default_rng(seed)
    scene, truth = generate_scene(LAYERS, GUIDES, CURVES, 2, 7, seed=seed)
    key_i, key_j = scene.keys
    layers_j: dict[str, LayerKey] = {}
    expected: Runs = set()
    one_to_one: set[tuple[str, str, str]] = set()
    for path, content in key_j.layers.items():
        pairs = truth.for_pair(path, 0, 1)
        shared = sorted(b for _, b in pairs)
        chosen = set(rng.choice(shared, size=round(share * len(shared)), replace=False)) \
            if shared else set()
        layers_j[path], pieces_of = split_key(content, {str(b) for b in chosen}, rng)
        for a, b in pairs:
            if b in pieces_of:
                expected.add((path, (a,), pieces_of[b]) if not merge
                             else (path, pieces_of[b], (a,)))
            else:
                one_to_one.add((path, a, b) if not merge else (path, b, a))
    split_j = Key(key_j.frame, key_j.source, layers_j)
    if merge:  # played backwards: the pieces come first
        keys = (Key(key_i.frame, "", layers_j), Key(key_j.frame, "", key_i.layers))
        reference_keys = (Key(key_i.frame, "", key_j.layers), Key(key_j.frame, "", key_i.layers))
    else:
        keys, reference_keys = (key_i, split_j), (key_i, key_j)
    split_scene = Scene(scene.width, scene.height, scene.fps, scene.layers, keys)
    reference = Scene(scene.width, scene.height, scene.fps, scene.layers, reference_keys)
    project = Project()
    pair = correspond_pair(split_scene, 0, 1, project)
    # the members are listed along the single stroke, which may run either way
    found: Runs = {(path, *_along_truth(run.a, run.b, expected, path))
                   for path, layer in pair.layers.items() for run in layer.runs}
    matched = {(path, match.a, match.b) for path, layer in pair.layers.items()
               for match in layer.matches}
    in_runs = {(path, name) for path, a, b in expected for name in (*a, *b)}
    judged = {entry for entry in matched if (entry[0], entry[1]) not in in_runs}
    figures = {"right": len(found & expected), "wrong": len(found - expected),
               "missed": len(expected - found), "matched": len(judged),
               "correct": len(judged & one_to_one), "true": len(one_to_one),
               "with": 0.0, "without": 0.0, "layers": 0}
    for layer in scene.layers:
        figures["with"] += layer_error(split_scene, reference, layer.path, project)
        with mock.patch.object(stroke_runs, "find_runs", lambda *args, **kwargs: []):
            figures["without"] += layer_error(split_scene, reference, layer.path, project)
        figures["layers"] += 1
    return figures


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4, help="generated scenes per direction")
    parser.add_argument("--share", type=float, default=0.15,
                        help="share of the shared strokes drawn split")
    arguments = parser.parse_args(argv)
    print(f"generated scenes: {arguments.seeds} seeds x {LAYERS} layers, {CURVES} strokes per "
          f"layer and key, {arguments.share:.0%} of the shared strokes split in 2 or 3 "
          f"(gaps of {GAP_SHARE:.0%})")
    print(f"{'kind':<6} {'runs right':>10} {'wrong':>6} {'missed':>7} {'precision':>10} "
          f"{'recall':>7} {'error with runs':>16} {'without':>8}")
    for merge in (False, True):
        total: dict[str, float] = {}
        for seed in range(arguments.seeds):
            for name, value in case(seed, arguments.share, merge).items():
                total[name] = total.get(name, 0) + value
        precision = total["correct"] / max(total["matched"], 1)
        recall = total["correct"] / max(total["true"], 1)
        print(f"{'merge' if merge else 'split':<6} {int(total['right']):>10} "
              f"{int(total['wrong']):>6} {int(total['missed']):>7} {precision:>10.2%} "
              f"{recall:>7.2%} {total['with'] / total['layers']:>13.2f} px "
              f"{total['without'] / total['layers']:>5.2f} px")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
