"""Motion of a layer without guidelines: competing hypotheses, judged on the whole final art.

A layer drawn without guidelines gets its similarity A (and warp M) from its final art
(``correspond``: the longest strokes stand in for guidelines, then matching and fitting
alternate). On real drawings that search can settle on a wild transform: two legs in one
layer read as one shape turned on its side, a closing eyelid read as a shrink and a turn.
Here the searched motion competes with motions that make no such claim:

* the identity (no motion);
* a translation, found by trimmed point-to-line alignment of the two drawings
  (:func:`translation_hypothesis`), robust to strokes present in one key only;
* the matching-and-fitting rounds started from each of those (the caller runs them).

Each candidate's similarity carries key i's whole final art (points every
:func:`sampling_step` of arc length); its cost is the truncated symmetric nearest-point
distance to key j's art (:func:`alignment_cost`: a stroke in one key only costs at most the
cap, whatever the motion), multiplied by a prior against rotation and scale change
(:func:`motion_prior`), so that a large rotation or scale change wins only when the drawings
show it clearly. When the two drawings differ in size by under 10 % (:data:`SAME_SIZE`), a
candidate scaling by 1.5× or more either way (:data:`MAX_SCALE_DEPARTURE`) cannot be the
layer's motion and is never chosen (:func:`plausible_scale`).

All functions take and return plain arrays (canvas units) and :class:`Similarity` values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from dilight_review.engine.bezier import sample_uniform, segment_lengths
from dilight_review.engine.types import IDENTITY, Similarity

FloatArray = npt.NDArray[np.float64]

#: Points per drawing for the alignment cost: the sampling step is the drawings' total arc
#: length over this (every curve gets at least two points).
COST_POINTS = 1000
#: The cap of one point's distance in :func:`alignment_cost`, as a share of key j's drawing
#: size (:func:`drawing_size`): beyond it a point counts as unexplained, whatever the motion.
COST_CAP_SHARE = 0.25
#: The prior's weight of a rotation: the cost is multiplied by ``1 + ROTATION_PRIOR·|θ|/90°``.
ROTATION_PRIOR = 0.25
#: The prior's weight of a scale change: the cost is multiplied by ``1 + SCALE_PRIOR·|log2 s|``.
SCALE_PRIOR = 0.5
#: Drawings whose sizes differ by a factor under this are of one size.
SAME_SIZE = 1.1
#: A similarity between drawings of one size scales by less than this factor either way.
MAX_SCALE_DEPARTURE = 1.5
#: Trimmed alignment: rounds, and the share of nearest-point pairs kept in each.
TRANSLATION_ROUNDS = 12
#: Points per drawing for the translation hypothesis (its steps are along the normals, so
#: it needs fewer points than the cost).
TRANSLATION_POINTS = 300
TRANSLATION_KEEP = 0.7
#: A round moving less than this (canvas units) ends the alignment.
TRANSLATION_SETTLED = 0.01
#: The weight of the point-to-point term in each alignment step, per pair.
POINT_TO_POINT_WEIGHT = 0.01


def sampling_step(curves_a: Sequence[FloatArray], curves_b: Sequence[FloatArray]) -> float:
    """The arc-length step (canvas units) giving about :data:`COST_POINTS` points to the
    longer of the two drawings."""
    total = max(_total_length(curves_a), _total_length(curves_b))
    return total / COST_POINTS if total > 0.0 else 1.0


def _total_length(curves: Sequence[FloatArray]) -> float:
    return float(sum(segment_lengths(curve).sum() for curve in curves if curve.shape[0] > 1))


def art_points(curves: Sequence[FloatArray], step: float) -> FloatArray:
    """Points along every curve (control points ``(3n+1, 2)`` each) about ``step`` apart in
    arc length, at least two per curve (one for a single-point curve); shape ``(K, 2)``."""
    pieces = []
    for curve in curves:
        if curve.shape[0] == 1:
            pieces.append(curve)
            continue
        length = float(segment_lengths(curve).sum())
        count = int(min(max(math.ceil(length / step) + 1, 2), COST_POINTS))
        pieces.append(sample_uniform(curve, count))
    return np.concatenate(pieces) if pieces else np.zeros((0, 2))


def drawing_size(points: FloatArray) -> float:
    """The size of a drawing: the RMS distance of its points ``(K, 2)`` to their mean
    (invariant under rotation, proportional to scale), canvas units."""
    if points.shape[0] == 0:
        return 0.0
    return float(np.sqrt(np.mean(np.sum((points - points.mean(axis=0)) ** 2, axis=1))))


def alignment_cost(points_a: FloatArray, tree_a: cKDTree, points_b: FloatArray,
                   tree_b: cKDTree, similarity: Similarity, cap: float) -> float:
    """Truncated symmetric nearest-point distance between key i's art ``(K, 2)`` carried by
    ``similarity`` and key j's ``(L, 2)`` (``tree_a``, ``tree_b``: their k-d trees): the
    mean of ``min(d, cap)`` from each side to the other, averaged; canvas units. Key j's
    points are measured against key i's through the inverse similarity (distances scale by
    ``s``), so no tree is built per candidate."""
    if points_a.shape[0] == 0 or points_b.shape[0] == 0:
        return cap
    forward, _ = tree_b.query(similarity.apply(points_a), distance_upper_bound=cap)
    backward, _ = tree_a.query(similarity.inverse().apply(points_b),
                               distance_upper_bound=cap / similarity.scale)
    return 0.5 * (float(np.mean(np.minimum(forward, cap)))
                  + float(np.mean(np.minimum(similarity.scale * backward, cap))))


def motion_prior(similarity: Similarity) -> float:
    """The factor (≥ 1) by which a candidate's cost is multiplied: ``1 + ROTATION_PRIOR ·
    |θ|/90° + SCALE_PRIOR · |log2 s|``."""
    turn = abs(similarity.angle_deg) / 90.0
    return 1.0 + ROTATION_PRIOR * turn + SCALE_PRIOR * abs(math.log2(similarity.scale))


def plausible_scale(similarity: Similarity, size_ratio: float) -> bool:
    """Whether the candidate's scale is possible for drawings whose sizes are in the ratio
    ``size_ratio`` (key j's over key i's, :func:`drawing_size`): when they differ by under
    :data:`SAME_SIZE` the scale must lie within :data:`MAX_SCALE_DEPARTURE` of 1; any scale
    is possible otherwise (or when a size is unknown)."""
    if size_ratio <= 0.0 or not math.isfinite(size_ratio):
        return True
    if abs(math.log(size_ratio)) >= math.log(SAME_SIZE):
        return True
    return 1.0 / MAX_SCALE_DEPARTURE <= similarity.scale <= MAX_SCALE_DEPARTURE


def art_normals(curves: Sequence[FloatArray], step: float) -> FloatArray:
    """Unit normals of the curves at the points of :func:`art_points` (same order), shape
    ``(K, 2)``; a point whose curve has no direction there gets ``(0, 0)``."""
    pieces = []
    for curve in curves:
        points = art_points([curve], step)
        if points.shape[0] < 2:
            pieces.append(np.zeros((points.shape[0], 2)))
            continue
        tangents = np.gradient(points, axis=0)
        lengths = np.hypot(tangents[:, 0], tangents[:, 1])
        unit = np.divide(tangents, lengths[:, None], out=np.zeros_like(tangents),
                         where=lengths[:, None] > 0.0)
        pieces.append(np.stack((-unit[:, 1], unit[:, 0]), axis=1))
    return np.concatenate(pieces) if pieces else np.zeros((0, 2))


def translation_hypothesis(points_a: FloatArray, points_b: FloatArray, normals_a: FloatArray,
                           normals_b: FloatArray) -> Similarity:
    """A translation carrying key i's art ``(K, 2)`` onto key j's ``(L, 2)`` (with the
    curves' unit normals at those points, :func:`art_normals`).

    Trimmed point-to-line alignment (translation only), from no move and from the move of
    the means: each round pairs every point of either side with its nearest on the other,
    keeps the :data:`TRANSLATION_KEEP` closest pairs and moves by the least-squares step
    along the pairs' normals (a point may slide along its partner's curve; a small
    point-to-point term keeps the step defined for straight drawings); the start with the
    smaller final trimmed distance wins. Identity when a side is empty.
    """
    if points_a.shape[0] == 0 or points_b.shape[0] == 0:
        return IDENTITY
    tree_a, tree_b = cKDTree(points_a), cKDTree(points_b)
    best: tuple[float, FloatArray] | None = None
    for start in (np.zeros(2), points_b.mean(axis=0) - points_a.mean(axis=0)):
        shift = start.copy()
        residual = math.inf
        for _ in range(TRANSLATION_ROUNDS):
            moved = points_a + shift
            forward, nearest_b = tree_b.query(moved)
            backward, nearest_a = tree_a.query(points_b - shift)
            offsets = np.concatenate((points_b[nearest_b] - moved, points_b - moved[nearest_a]))
            normals = np.concatenate((normals_b[nearest_b], normals_a[nearest_a]))
            distances = np.concatenate((forward, backward))
            kept = distances <= np.quantile(distances, TRANSLATION_KEEP)
            n, d = normals[kept], offsets[kept]
            system = n.T @ n + POINT_TO_POINT_WEIGHT * np.eye(2) * kept.sum()
            rhs = n.T @ np.sum(n * d, axis=1) + POINT_TO_POINT_WEIGHT * d.sum(axis=0)
            step = np.linalg.solve(system, rhs)
            residual = float(np.mean(distances[kept]))
            shift = shift + step
            if float(np.hypot(*step)) < TRANSLATION_SETTLED:
                break
        if best is None or residual < best[0]:
            best = (residual, shift)
    assert best is not None
    return Similarity(1.0, 0.0, float(best[1][0]), float(best[1][1]))


def start_hypotheses(curves_a: Sequence[FloatArray], curves_b: Sequence[FloatArray],
                     ) -> list[Similarity]:
    """The motions that compete with the searched one as they are and as starts of the
    matching-and-fitting rounds: the identity and :func:`translation_hypothesis`."""
    step = sampling_step(curves_a, curves_b) * COST_POINTS / TRANSLATION_POINTS
    return [IDENTITY, translation_hypothesis(art_points(curves_a, step),
                                             art_points(curves_b, step),
                                             art_normals(curves_a, step),
                                             art_normals(curves_b, step))]


def choose_motion(curves_a: Sequence[FloatArray], curves_b: Sequence[FloatArray],
                  candidates: Sequence[Similarity]) -> int:
    """The index of the candidate similarity ``A`` that best carries key i's art
    (``curves_a``, after the parent's similarity) onto key j's (``curves_b``).

    The cost is :func:`alignment_cost` of the whole art carried by ``A`` alone, times
    :func:`motion_prior` of ``A``: the similarity is what the inbetweens move the layer by
    (turns on arcs, growth), and a warp fitted after a wrong similarity can hide it at the
    keys but not between them. Candidates failing :func:`plausible_scale` are left out
    (unless all fail, then the prior alone judges). Ties go to the earlier candidate.
    """
    if len(candidates) <= 1 or not curves_a or not curves_b:
        return 0
    step = sampling_step(curves_a, curves_b)
    points_a, points_b = art_points(curves_a, step), art_points(curves_b, step)
    size_a, size_b = drawing_size(points_a), drawing_size(points_b)
    size_ratio = size_b / size_a if size_a > 0.0 and size_b > 0.0 else 0.0
    cap = max(COST_CAP_SHARE * size_b, step)
    tree_a, tree_b = cKDTree(points_a), cKDTree(points_b)
    allowed = [plausible_scale(similarity, size_ratio) for similarity in candidates]
    if not any(allowed):
        allowed = [True] * len(candidates)
    best_index, best_cost = 0, math.inf
    for index, similarity in enumerate(candidates):
        if not allowed[index]:
            continue
        if not (math.isfinite(similarity.scale) and similarity.scale > 0.0
                and math.isfinite(similarity.angle) and math.isfinite(similarity.tx)
                and math.isfinite(similarity.ty)):
            continue
        cost = (alignment_cost(points_a, tree_a, points_b, tree_b, similarity, cap)
                * motion_prior(similarity))
        if cost < best_cost:
            best_index, best_cost = index, cost
    return best_index
