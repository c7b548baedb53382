"""How well the matches' confidence finds the wrong ones: the review's doubt order.

    python -m benchmarks.doubt [REALART] [--seeds N] [--corpora abc] [--fit]

For every corpus, every key pair and layer is corresponded (automatic threshold unless said
otherwise) and each automatic match is scored right or wrong against the corpus' ground
truth; then, with the confidence as the score of being right, printed for the engine's
confidence (``engine.confidence``, ``[confidence]``) and, for comparison, for the nearest
rival's gap alone (``engine.thresholds.confidences``, ``[rival gap]``):

* ``AUC``: the area under the ROC curve for "wrong" (1: every wrong match is less confident
  than every right one; 0.5: chance), ties counted half;
* ``wrong in 5 %`` / ``wrong in 10 %``: how many of the wrong matches are among the 5 % and
  10 % least confident (ties broken against the wrong ones: pessimistic);
* a reliability table: matches by confidence band, their mean confidence and the share that
  is right (a calibrated confidence has the two alike).

Corpora:

(a) generated scenes (``benchmarks.scenes``) with broad and extreme motion on layers of 60
    strokes and broad motion on layers of 10, 10 % of the strokes in one key only, at the
    automatic threshold (the scenes' natural errors), at 100 % (a perturbed threshold:
    strokes that only one key has are forced into wrong pairs), with 3 % of the
    matches' partners (at least one per layer) swapped with their nearest match's (forced
    wrong pairs), and with 15 % of the last key's strokes traced twice
    (:func:`with_doubles`); seeds :data:`TEST_SEED_BASE` ``…``, ground truth from the
    generator;
(b) the bundled samples, ground truth from their ``data-dilight-truth`` attributes;
(c) the realart corpus (``REALART``, default ``../shared/corpora/realart`` from the
    repository): curve ids are stable per layer there, so a match pairing two different ids
    is wrong. The key pairs are matched as the engine matches them: where the files keep
    ids (``art_matching.ids_trusted``) ids are evidence in the matching and in the
    confidence. So on this corpus the ids are both the ground truth and evidence; the
    ``[shape only]`` line gives the confidence without the ids' likelihood ratio
    (``engine.confidence.id_likelihood_ratios``) for the same matches.

``--fit`` refits the confidence's weights (``engine.confidence.WEIGHTS``, ``BIASES``)
on generated scenes of other seeds (:data:`FIT_SEED_BASE` ``…``, never the samples or
realart) and prints them to paste into ``engine/confidence.py``.

Not part of the test run.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize
from scipy.stats import rankdata

from benchmarks.correspondence import SAMPLES, curve_truth, svg_truth
from benchmarks.scenes import (
    POINT_JITTER_SIGMA,
    STROKE_SHIFT_SIGMA,
    GroundTruth,
    generate_scene,
)
from dilight_review.engine.art_matching import ID_AGREEMENT, solve_layer
from dilight_review.engine.confidence import (
    EVIDENCE,
    EVIDENCE_SENSE,
    calibrated,
    match_confidences,
    match_evidence,
)
from dilight_review.engine.correspond import (
    _ordered_layers,
    _parent_path,
    ids_evidence,
    prepare_layer_cached,
)
from dilight_review.engine.prepared import PreparedLayer, PreparedLayers
from dilight_review.engine.thresholds import (
    confidences,
    nearest_rivals_dense,
    nearest_rivals_sparse,
)
from dilight_review.engine.types import LayerCorrespondence
from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene
from dilight_review.scene.model import Scene

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

REPOSITORY = Path(__file__).resolve().parent.parent
DEFAULT_REALART = REPOSITORY.parent / "shared" / "corpora" / "realart"

#: Generated scenes: (name, rotation per key in degrees, warp amplitude, layers, guidelines
#: and strokes per layer and key): two motions on layers of 60 strokes, and small layers of
#: 10 strokes as real drawings often have (a letter, a hand).
MOTIONS = (("broad", 45.0, 0.1, 3, 6, 60), ("extreme", 120.0, 0.2, 3, 6, 60),
           ("small", 45.0, 0.1, 8, 3, 10))

#: How the generated scenes' errors come: (label, threshold, share of swapped partners,
#: share of doubled strokes): the automatic threshold's natural errors, everything allowed
#: (strokes that only one key has forced into wrong pairs), neighbouring strokes' partners
#: swapped, and strokes of the last key drawn twice (:func:`with_doubles`).
GENERATED_CASES: tuple[tuple[str, float | None, float, float], ...] = (
    ("auto", None, 0.0, 0.0), ("100 %", 100.0, 0.0, 0.0), ("swapped", None, 0.03, 0.0),
    ("doubled", None, 0.0, 0.15))

#: Suffix of the id of a stroke's second tracing (:func:`with_doubles`).
DOUBLE_SUFFIX = "~again"

#: Seeds of the held-out generated scenes the figures are given for, and of those the
#: confidence is fitted on (``--fit``).
TEST_SEED_BASE = 1000
FIT_SEED_BASE = 2000

#: The fit's ridge on the confidence's weights (a weak pull towards 0).
RIDGE = 0.5

#: Confidence bands of the reliability table.
BANDS = np.linspace(0.0, 1.0, 11)

Judge = Callable[[str, int, int, str, str], bool | None]


@dataclass
class Observations:
    """Automatic matches of one corpus: the engine's confidence ``(P,)``, the rival gap's
    ``(P,)``, wrong ``(P,)`` and the evidence ``(P, F)`` (``engine.confidence``)."""

    confidence: list[float] = field(default_factory=list)
    shape: list[float] = field(default_factory=list)
    gap: list[float] = field(default_factory=list)
    wrong: list[bool] = field(default_factory=list)
    evidence: list[FloatArray] = field(default_factory=list)

    def add(self, other: Observations) -> None:
        self.confidence += other.confidence
        self.shape += other.shape
        self.gap += other.gap
        self.wrong += other.wrong
        self.evidence += other.evidence

    def arrays(self) -> tuple[FloatArray, FloatArray, BoolArray, FloatArray]:
        """``(confidence, gap, wrong, evidence)`` as arrays."""
        features = (np.vstack(self.evidence) if self.evidence
                    else np.zeros((0, len(EVIDENCE))))
        return (np.asarray(self.confidence), np.asarray(self.gap),
                np.asarray(self.wrong, dtype=bool), features)


def _layers(scene: Scene, key_i: int, key_j: int, threshold: float | None,
            cache: PreparedLayers, ids: bool
            ) -> Iterator[tuple[PreparedLayer, LayerCorrespondence]]:
    """Every layer's prepared layer and correspondence for one key pair (as
    ``correspond_pair`` does it, keeping the prepared layers for the evidence); ``ids``:
    whether curve ids are evidence for the pair (``correspond.ids_evidence``)."""
    compute, _ = _ordered_layers(scene, key_i, key_j, None)
    done: dict[str, LayerCorrespondence] = {}
    for path in compute:
        parent_path = _parent_path(scene, path)
        parent = done.get(parent_path) if parent_path is not None else None
        prepared = prepare_layer_cached(cache, path, key_i, key_j, parent)
        done[path] = solve_layer(prepared, threshold, ids=ids)
        yield prepared, done[path]


def observe(scene: Scene, judge: Judge, threshold: float | None = None,
            swaps: float = 0.0, seed: int = 0) -> Observations:
    """Every automatic match of a scene, judged by ``judge(layer, key_i, key_j, a, b)``
    (``None``: no ground truth for that match, left out).

    ``swaps``: the share of each layer's matches whose partner is swapped with that of the
    match nearest to it (forced wrong pairs that look like a matcher's confusions of two
    neighbouring strokes); their confidences are worked out from their evidence as the
    engine does (``engine.confidence.match_confidences``).
    """
    found = Observations()
    cache = PreparedLayers(scene)
    rng = np.random.default_rng(seed)
    for key_i, key_j in scene.pairs:
        ids = ids_evidence(cache, key_i, key_j)
        agreement = ID_AGREEMENT if ids else None
        for prepared, result in _layers(scene, key_i, key_j, threshold, cache, ids):
            matches = [m for m in result.matches if m.source == "auto"]
            if not matches:
                continue
            rows = np.array([prepared.index("a", m.a) for m in matches], dtype=np.intp)
            columns = np.array([prepared.index("b", m.b) for m in matches], dtype=np.intp)
            confidence = np.array([m.confidence for m in matches])
            if swaps > 0.0 and rows.shape[0] >= 4:
                columns = _swapped(prepared, rows, columns, swaps, rng)
            distances, _ = prepared.pairs(rows, columns)
            shape = (len(prepared.ids_a), len(prepared.ids_b))
            if prepared.distance is not None:
                rivals = nearest_rivals_dense(prepared.distance, rows, columns, ())
            else:
                assert prepared.candidates is not None
                rivals = nearest_rivals_sparse(prepared.candidates, rows, columns, shape, ())
            evidence = match_evidence(prepared, rows, columns, distances, rivals)
            gap = confidences(distances, rivals, prepared.floor)
            shape_only = match_confidences(prepared, rows, columns, distances, rivals)
            if swaps > 0.0:
                confidence = match_confidences(prepared, rows, columns, distances, rivals,
                                               id_agreement=agreement)
            for k, (row, column) in enumerate(zip(rows.tolist(), columns.tolist(),
                                                  strict=True)):
                verdict = judge(prepared.layer, key_i, key_j, prepared.ids_a[row],
                                prepared.ids_b[column])
                if verdict is None:
                    continue
                found.confidence.append(float(confidence[k]))
                found.shape.append(float(shape_only[k]))
                found.gap.append(float(gap[k]))
                found.wrong.append(not verdict)
                found.evidence.append(evidence[k:k + 1])
    return found


def _swapped(prepared: PreparedLayer, rows: npt.NDArray[np.intp],
             columns: npt.NDArray[np.intp], share: float,
             rng: np.random.Generator) -> npt.NDArray[np.intp]:
    """``columns`` with ``share`` of the matches' partners swapped with their nearest
    match's (by the carried centroids of key i's curves)."""
    centroids = prepared.art_a.centroids()[rows]
    columns = columns.copy()
    count = max(1, round(share * rows.shape[0]))
    for k in rng.choice(rows.shape[0], size=count, replace=False):
        gaps = ((centroids - centroids[k]) ** 2).sum(axis=1)
        gaps[k] = np.inf
        other = int(np.argmin(gaps))
        columns[k], columns[other] = columns[other], columns[k]
    return columns


def with_doubles(scene: Scene, share: float, rng: np.random.Generator) -> Scene:
    """``scene`` with ``share`` of each layer's strokes in the last key (at least one per
    layer) traced a second time: a copy shifted as a whole and jittered point by point as
    the generator's hand-drawn noise does (``benchmarks.scenes.STROKE_SHIFT_SIGMA``,
    ``POINT_JITTER_SIGMA``), its id the original's plus :data:`DOUBLE_SUFFIX`. Matching a
    stroke of the key before to the copy is wrong: two tracings a noise apart, one of them
    the partner."""
    last = scene.keys[-1]
    layers = dict(last.layers)
    for path, content in last.layers.items():
        if not content.curves:
            continue
        count = max(1, round(share * len(content.curves)))
        picked = rng.choice(len(content.curves), size=count, replace=False)
        copies = []
        for k in picked.tolist():
            curve = content.curves[k]
            moved = (curve.points + rng.normal(0.0, STROKE_SHIFT_SIGMA, 2)
                     + rng.normal(0.0, POINT_JITTER_SIGMA, curve.points.shape))
            copies.append(replace(curve.with_points(moved), id=curve.id + DOUBLE_SUFFIX))
        layers[path] = replace(content, curves=(*content.curves, *copies))
    return replace(scene, keys=(*scene.keys[:-1], replace(last, layers=layers)))


def generated(seed_base: int, seeds: int) -> Iterator[tuple[str, Observations]]:
    """Generated scenes' observations, by motion and case (:data:`GENERATED_CASES`)."""
    for name, rotation, warp, layers, guides, strokes in MOTIONS:
        for label, threshold, swaps, doubles in GENERATED_CASES:
            total = Observations()
            for seed in range(seeds):
                scene, truth = generate_scene(layers, guides, strokes, 3, 4,
                                              rotation_deg=rotation,
                                              warp=warp, extra_fraction=0.1,
                                              seed=seed_base + seed)
                if doubles > 0.0:
                    scene = with_doubles(scene, doubles, np.random.default_rng(seed_base + seed))

                def judge(layer: str, key_i: int, key_j: int, a: str, b: str,
                          truth: GroundTruth = truth) -> bool:
                    return (a, b) in truth.for_pair(layer, key_i, key_j)

                total.add(observe(scene, judge, threshold, swaps, seed_base + seed))
            yield f"generated {name} {label}", total


def samples() -> Iterator[tuple[str, Observations]]:
    """The bundled samples' observations (ground truth from the SVGs)."""
    for folder in sorted(SAMPLES.iterdir()):
        paths = sorted(folder.glob("*.svg"))
        if not folder.is_dir() or not paths:
            continue
        scene = load_scene(paths)
        truths = [svg_truth(Path(key.source)) if key.source else {} for key in scene.keys]

        def judge(layer: str, key_i: int, key_j: int, a: str, b: str,
                  truths: list[dict[str, str]] = truths) -> bool | None:
            truth_a, truth_b = curve_truth(a, truths[key_i]), curve_truth(b, truths[key_j])
            if truth_a is None or truth_b is None:
                return None
            return truth_a == truth_b

        yield f"sample {folder.name}", observe(scene, judge)


def realart(root: Path) -> Iterator[tuple[str, Observations]]:
    """The realart corpus' observations (stable ids: different ids are a wrong match)."""
    for folder in sorted(path for path in root.iterdir() if path.is_dir()):
        paths = sorted(folder.glob("*.svg"))
        if len(paths) < 2:
            continue
        try:
            scene = load_scene(paths)
        except InputError as error:
            print(f"    {folder.name}: not loaded ({error})", file=sys.stderr)
            continue
        yield f"realart {folder.name}", observe(scene, lambda layer, i, j, a, b: a == b)


def auc_wrong(confidence: FloatArray, wrong: BoolArray) -> float:
    """Area under the ROC curve for "wrong" with ``-confidence`` as its score (ties half);
    NaN without both kinds."""
    bad, good = int(wrong.sum()), int((~wrong).sum())
    if bad == 0 or good == 0:
        return float("nan")
    ranks = rankdata(-confidence)
    return float((ranks[wrong].sum() - bad * (bad + 1) / 2) / (bad * good))


def wrong_among_least(confidence: FloatArray, wrong: BoolArray, share: float) -> int:
    """How many wrong matches are among the ``share`` least confident (ties broken against
    the wrong ones)."""
    count = int(np.ceil(share * confidence.shape[0]))
    order = np.lexsort((wrong, confidence))  # by confidence, right before wrong at a tie
    return int(wrong[order[:count]].sum())


def summary(name: str, confidence: FloatArray, wrong: BoolArray) -> str:
    bad = int(wrong.sum())
    return (f"    {name:<40}{confidence.shape[0]:>8}{bad:>7}{auc_wrong(confidence, wrong):>8.3f}"
            f"{wrong_among_least(confidence, wrong, 0.05):>6}/{bad:<4}"
            f"{wrong_among_least(confidence, wrong, 0.10):>6}/{bad:<4}")


def reliability(confidence: FloatArray, wrong: BoolArray) -> list[str]:
    lines = [f"    {'band':<12}{'matches':>8}{'mean conf':>11}{'right':>9}"]
    band = np.clip(np.digitize(confidence, BANDS[1:-1]), 0, len(BANDS) - 2)
    for k in range(len(BANDS) - 1):
        inside = band == k
        if not inside.any():
            continue
        lines.append(f"    {BANDS[k]:.1f}–{BANDS[k + 1]:.1f}     {int(inside.sum()):>8}"
                     f"{confidence[inside].mean():>11.3f}"
                     f"{1.0 - wrong[inside].mean():>9.3f}")
    return lines


def fit_confidence(features: FloatArray, wrong: BoolArray,
                   ) -> tuple[tuple[float, ...], tuple[float, float]]:
    """Weights ``(F,)`` and the two biases of ``engine.confidence.calibrated`` by maximum
    likelihood of ``features`` ``(P, F)`` being right (``wrong`` ``(P,)``), with a ridge
    (:data:`RIDGE`) on the weights, each weight held to its evidence's sense
    (``engine.confidence.EVIDENCE_SENSE``: for a match, at least 0; against, at most 0) so
    that evidence against a match never raises its confidence whatever the training
    scenes."""
    count = features.shape[1]

    def loss(theta: FloatArray) -> float:
        right = np.clip(calibrated(features, theta[:count], theta[count:]), 1e-12, 1 - 1e-12)
        likelihood = np.where(wrong, np.log1p(-right), np.log(right)).sum()
        return float(-likelihood + RIDGE * theta[:count] @ theta[:count])

    start = np.array([float(sense) for sense in EVIDENCE_SENSE] + [0.0, 0.0])
    bounds = [(0.0, None) if sense > 0 else (None, 0.0) for sense in EVIDENCE_SENSE]
    result = minimize(loss, start, method="L-BFGS-B", bounds=[*bounds, (None, None),
                                                              (None, None)])
    return (tuple(float(w) for w in result.x[:count]),
            (float(result.x[count]), float(result.x[count + 1])))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.doubt",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("realart", nargs="?", type=Path, default=DEFAULT_REALART,
                        help="the realart corpus (default ../shared/corpora/realart)")
    parser.add_argument("--seeds", type=int, default=4, help="generated scenes per case")
    parser.add_argument("--corpora", default="abc",
                        help="which corpora: letters of a (generated), b (samples), c (realart)")
    parser.add_argument("--fit", action="store_true",
                        help="refit the confidence's weights on generated scenes and print them")
    arguments = parser.parse_args(argv)
    if arguments.fit:
        total = Observations()
        for _, found in generated(FIT_SEED_BASE, arguments.seeds):
            total.add(found)
        _, _, wrong, features = total.arrays()
        weights, biases = fit_confidence(features, wrong)
        print(f"fitted on {wrong.shape[0]} generated matches, {int(wrong.sum())} wrong "
              f"(seeds {FIT_SEED_BASE}–{FIT_SEED_BASE + arguments.seeds - 1})")
        print("WEIGHTS = (" + ", ".join(f"{w:.3f}" for w in weights) + ")")
        print("BIASES = (" + ", ".join(f"{b:.3f}" for b in biases) + ")")
        return 0
    if "c" in arguments.corpora and not arguments.realart.is_dir():
        print(f"{arguments.realart}: no such folder (the realart corpus); pass its path",
              file=sys.stderr)
        return 2
    corpora: dict[str, Iterator[tuple[str, Observations]]] = {
        "(a) generated": generated(TEST_SEED_BASE, arguments.seeds),
        "(b) samples": samples(),
        "(c) realart": realart(arguments.realart),
    }
    header = (f"    {'scene':<40}{'matches':>8}{'wrong':>7}{'AUC':>8}{'in 5 %':>11}"
              f"{'in 10 %':>11}")
    for title, parts in corpora.items():
        if title[1] not in arguments.corpora:
            continue
        print(f"{title}: AUC of 'wrong', wrong matches among the 5 % and 10 % least confident")
        print(header, flush=True)
        total = Observations()
        for name, found in parts:
            total.add(found)
            confidence, gap, wrong, _ = found.arrays()
            shape = np.asarray(found.shape)
            print(summary(f"{name} [rival gap]", gap, wrong))
            if not np.array_equal(shape, confidence):
                print(summary(f"{name} [shape only]", shape, wrong))
            print(summary(f"{name} [confidence]", confidence, wrong), flush=True)
        confidence, gap, wrong, _ = total.arrays()
        shape = np.asarray(total.shape)
        if confidence.shape[0]:
            print(summary("all [rival gap]", gap, wrong))
            if not np.array_equal(shape, confidence):
                print(summary("all [shape only]", shape, wrong))
            print(summary("all [confidence]", confidence, wrong))
            print("  reliability of the engine's confidence")
            print("\n".join(reliability(confidence, wrong)))
        print(flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
