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

When the searched motion beats no motion outright (:meth:`MotionJudge.decisive`) the others
are not built.

Each candidate's similarity carries key i's whole final art (points at equal steps along
every curve, :func:`art_samples`); its cost is the truncated symmetric nearest-point
distance to key j's art (:func:`alignment_cost`: a stroke in one key only costs at most the
cap, whatever the motion), multiplied by a prior against rotation and scale change
(:func:`motion_prior`), so that a large rotation or scale change wins only when the drawings
show it clearly. When the key pair's files keep each stroke's drawn direction
(``art_matching.directions_trusted``) the judge is *directed*: a point's nearest partner
counts only where the two strokes run the same way (tangents within
:data:`DIRECTION_TOLERANCE_DEG`), so a motion that fits only by laying strokes onto their
partners backwards (a half-turn that maps a swinging tail onto itself reversed) pays the cap
for them. When the two drawings differ in size by under 10 % (:data:`SAME_SIZE`), a
candidate scaling by 1.5× or more either way (:data:`MAX_SCALE_DEPARTURE`) cannot be the
layer's motion and is never chosen (:func:`plausible_scale`).

All functions take and return plain arrays (canvas units) and :class:`Similarity` values.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dilight_review.engine.articulation import (
    TOUCH_SHARE,
    largest_connected,
    touching_strokes,
)
from dilight_review.engine.curves import Curves
from dilight_review.engine.types import IDENTITY, Similarity

if TYPE_CHECKING:  # scipy loads only when a layer without guidelines is corresponded
    from scipy.spatial import cKDTree

FloatArray = npt.NDArray[np.float64]
NDIntArray = npt.NDArray[np.intp]

#: Samples per curve (equal steps of arc length along each; each weighs its share of the
#: curve's length).
SAMPLES_PER_CURVE = 16
#: At most this many curves per side are sampled (spread evenly over the document).
MAX_SAMPLED_CURVES = 1000
#: The cap of one point's distance in :func:`alignment_cost`, as a share of key j's drawing
#: size (:func:`drawing_size`): beyond it a point counts as unexplained, whatever the motion.
COST_CAP_SHARE = 0.25
#: The prior's weight of a rotation: the cost is multiplied by ``1 + ROTATION_PRIOR·|θ|/90°``.
ROTATION_PRIOR = 0.25
#: The prior's weight of a scale change: the cost is multiplied by ``1 + SCALE_PRIOR·|log2 s|``.
SCALE_PRIOR = 0.5
#: Directed costs: a point and its nearest partner run the same way when their tangents are
#: within this angle (the strokes' drawn directions agree; a stroke that bends between keys
#: keeps agreeing, one laid on its partner backwards is 180° off) ...
DIRECTION_TOLERANCE_DEG = 90.0
#: ... and a point's partner is the nearest such among this many nearest points within the
#: cap (as many as one curve has samples, so that a stroke running the other way close by
#: does not hide the partner behind it).
DIRECTED_NEIGHBOURS = SAMPLES_PER_CURVE
#: Drawings whose sizes differ by a factor under this are of one size.
SAME_SIZE = 1.1
#: A similarity between drawings of one size scales by less than this factor either way.
MAX_SCALE_DEPARTURE = 1.5
#: The searched motion wins outright, without the other hypotheses being built, when its
#: cost (prior included) is under this share of no motion's.
DECISIVE_SHARE = 0.5
#: Trimmed alignment: at most this many rounds ...
TRANSLATION_ROUNDS = 10
#: ... keeping this share of the nearest-point pairs in each ...
TRANSLATION_KEEP = 0.7
#: ... until a round moves less than this (canvas units).
TRANSLATION_SETTLED = 0.01
#: The weight of the point-to-point term in each alignment step, per pair.
POINT_TO_POINT_WEIGHT = 0.01
#: The offset vote that gives the alignment a third start: at most this many points of
#: each side, spread along its samples ...
VOTE_POINTS = 96
#: ... their pairwise offsets counted in square cells of this share of the drawings' larger
#: extent.
VOTE_CELL_SHARE = 0.02


@dataclass(frozen=True)
class ArtSamples:
    """Points along a drawing's curves.

    Attributes:
        points: ``(K, 2)`` canvas units, :data:`SAMPLES_PER_CURVE` per curve.
        weights: ``(K,)`` each point's share of its curve's arc length, canvas units (all 1
            for a drawing of no length).
        normals: ``(K, 2)`` unit normals of the curves there (``(0, 0)`` where a curve has
            no direction).
    """

    points: FloatArray
    weights: FloatArray
    normals: FloatArray

    @property
    def tangents(self) -> FloatArray:
        """``(K, 2)`` unit tangents, the way each curve was drawn (``(0, 0)`` where it has no
        direction)."""
        return np.stack((self.normals[:, 1], -self.normals[:, 0]), axis=-1)


def art_samples(curves: Sequence[FloatArray]) -> ArtSamples:
    """:class:`ArtSamples` of curves given as control points ``(3n+1, 2)`` each (at most
    :data:`MAX_SAMPLED_CURVES` of them, spread evenly over the list)."""
    chosen = [np.asarray(curve, dtype=np.float64) for curve in curves]
    if len(chosen) > MAX_SAMPLED_CURVES:
        keep = np.unique(np.linspace(0, len(chosen) - 1, MAX_SAMPLED_CURVES).round())
        chosen = [chosen[int(k)] for k in keep]
    if not chosen:
        return ArtSamples(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)))
    stacked = Curves(chosen)
    samples = stacked.samples(SAMPLES_PER_CURVE)  # (N, n, 2)
    tangents = np.gradient(samples, axis=1)
    lengths = np.hypot(tangents[..., 0], tangents[..., 1])[..., None]
    unit = np.divide(tangents, lengths, out=np.zeros_like(tangents), where=lengths > 0.0)
    normals = np.stack((-unit[..., 1], unit[..., 0]), axis=-1)
    weights = np.repeat(stacked.lengths() / SAMPLES_PER_CURVE, SAMPLES_PER_CURVE)
    if not weights.sum() > 0.0:
        weights = np.ones_like(weights)
    return ArtSamples(samples.reshape(-1, 2), weights, normals.reshape(-1, 2))


def drawing_size(samples: ArtSamples) -> float:
    """The size of a drawing: the length-weighted RMS distance of its points to their
    weighted mean (invariant under rotation, proportional to scale), canvas units."""
    if samples.points.shape[0] == 0:
        return 0.0
    centre = np.average(samples.points, axis=0, weights=samples.weights)
    spread = np.sum((samples.points - centre) ** 2, axis=1)
    return float(np.sqrt(np.average(spread, weights=samples.weights)))


def _rotated(vectors: FloatArray, angle: float) -> FloatArray:
    """Vectors ``(K, 2)`` turned by ``angle`` radians."""
    cosine, sine = math.cos(angle), math.sin(angle)
    return np.stack((cosine * vectors[:, 0] - sine * vectors[:, 1],
                     sine * vectors[:, 0] + cosine * vectors[:, 1]), axis=-1)


def _nearest(tree: cKDTree, partners: ArtSamples, points: FloatArray,
             tangents: FloatArray | None, bound: float) -> FloatArray:
    """The distance ``(K,)`` of each of ``points`` ``(K, 2)`` to its nearest point of
    ``partners`` (``tree``: their k-d tree), infinite beyond ``bound``. With ``tangents``
    ``(K, 2)`` (the points' own, in the partners' frame) only a partner whose tangent is
    within :data:`DIRECTION_TOLERANCE_DEG` counts (a point or partner without direction
    agrees with any), looked for among the :data:`DIRECTED_NEIGHBOURS` nearest."""
    if tangents is None:
        distances, _ = tree.query(points, distance_upper_bound=bound)
        return np.asarray(distances, dtype=np.float64)
    count = partners.points.shape[0]
    distances, index = tree.query(points, k=min(DIRECTED_NEIGHBOURS, count),
                                  distance_upper_bound=bound)
    distances = np.asarray(distances, dtype=np.float64).reshape(points.shape[0], -1)
    index = np.minimum(np.asarray(index).reshape(points.shape[0], -1), count - 1)
    agrees = _same_way(tangents[:, None, :], partners.tangents[index])
    return np.asarray(np.where(agrees, distances, np.inf).min(axis=1), dtype=np.float64)


def _same_way(own: FloatArray, theirs: FloatArray) -> npt.NDArray[np.bool_]:
    """Whether unit tangents ``own`` and ``theirs`` (``(..., 2)``, broadcast) are within
    :data:`DIRECTION_TOLERANCE_DEG` of each other, or either has no direction (``(0, 0)``):
    ``(...)``."""
    agreement = np.sum(own * theirs, axis=-1)
    undirected = (np.abs(own).sum(axis=-1) == 0.0) | (np.abs(theirs).sum(axis=-1) == 0.0)
    return np.asarray((agreement > math.cos(math.radians(DIRECTION_TOLERANCE_DEG)))
                      | undirected)


def alignment_cost(samples_a: ArtSamples, tree_a: cKDTree, samples_b: ArtSamples,
                   tree_b: cKDTree, similarity: Similarity, cap: float,
                   directed: bool = False) -> float:
    """Truncated symmetric nearest-point distance between key i's art carried by
    ``similarity`` and key j's (``tree_a``, ``tree_b``: k-d trees of their points): the
    length-weighted mean of ``min(d, cap)`` from each side to the other, averaged; canvas
    units. Key j's points are measured against key i's through the inverse similarity
    (distances scale by ``s``), so no tree is built per candidate. ``directed``: a point's
    partner must run its way (:func:`_nearest`; the cap otherwise), the files keeping each
    stroke's drawn direction."""
    if samples_a.points.shape[0] == 0 or samples_b.points.shape[0] == 0:
        return cap
    tangents_a = _rotated(samples_a.tangents, similarity.angle) if directed else None
    tangents_b = _rotated(samples_b.tangents, -similarity.angle) if directed else None
    forward = _nearest(tree_b, samples_b, similarity.apply(samples_a.points), tangents_a, cap)
    backward = _nearest(tree_a, samples_a, similarity.inverse().apply(samples_b.points),
                        tangents_b, cap / similarity.scale)
    return 0.5 * (float(np.average(np.minimum(forward, cap), weights=samples_a.weights))
                  + float(np.average(np.minimum(similarity.scale * backward, cap),
                                     weights=samples_b.weights)))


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


def _spread_points(points: FloatArray, count: int) -> FloatArray:
    """Up to ``count`` of ``points`` ``(N, 2)`` at even steps through them ordered by x,
    then y: the same choice whatever order the points come in."""
    ordered = points[np.lexsort((points[:, 1], points[:, 0]))]
    return ordered[np.unique(np.linspace(0, ordered.shape[0] - 1, count).astype(int))]


def voted_offset(points_a: FloatArray, points_b: FloatArray) -> FloatArray:
    """The offset most pairs of points agree on: of up to :data:`VOTE_POINTS` points of
    each side ``(N, 2)``, ``(M, 2)`` (taken at even steps through the points ordered by x,
    then y, so that the vote does not depend on the order the strokes were drawn in), every
    pairwise offset ``b − a`` counted in cells of :data:`VOTE_CELL_SHARE` of the larger
    extent; the mean offset of the fullest cell.

    Strokes that only one key has add votes spread over many cells, so they do not move
    the peak the way they move a median.
    """
    pick_a = _spread_points(points_a, VOTE_POINTS)
    pick_b = _spread_points(points_b, VOTE_POINTS)
    offsets = (pick_b[np.newaxis, :, :] - pick_a[:, np.newaxis, :]).reshape(-1, 2)
    extent = max(float(np.ptp(points_a, axis=0).max()), float(np.ptp(points_b, axis=0).max()))
    cell = VOTE_CELL_SHARE * extent if extent > 0.0 else 1.0
    cells = np.floor(offsets / cell).astype(np.int64)
    cells -= cells.min(axis=0)
    # one number per cell, ordered as the cells (x, then y): ties go to the same cell
    codes = cells[:, 0] * (int(cells[:, 1].max()) + 1) + cells[:, 1]
    _, which, counts = np.unique(codes, return_inverse=True, return_counts=True)
    fullest = int(np.argmax(counts))
    return np.asarray(offsets[which.reshape(-1) == fullest].mean(axis=0), dtype=np.float64)


def translation_hypothesis(samples_a: ArtSamples, tree_a: cKDTree, samples_b: ArtSamples,
                           tree_b: cKDTree) -> Similarity:
    """A translation carrying key i's art onto key j's (``tree_a``, ``tree_b``: k-d trees
    of their points).

    Trimmed point-to-line alignment (translation only), from no move, from the move of
    the medians and from :func:`voted_offset` (the one ending closest wins): each round
    pairs every point of either side with its nearest on the other, keeps the
    :data:`TRANSLATION_KEEP` closest pairs and moves by the least-squares step along the
    pairs' normals (a point may slide along its partner's curve; a small point-to-point
    term keeps the step defined for straight drawings).
    Identity when a side is empty.
    """
    points_a, points_b = samples_a.points, samples_b.points
    normals_a, normals_b = samples_a.normals, samples_b.normals
    if points_a.shape[0] == 0 or points_b.shape[0] == 0:
        return IDENTITY

    def trimmed(shift: FloatArray) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        """The trimmed mean distance under ``shift``, and the kept pairs' offsets and
        normals."""
        moved = points_a + shift
        forward, nearest_b = tree_b.query(moved)
        backward, nearest_a = tree_a.query(points_b - shift)
        offsets = np.concatenate((points_b[nearest_b] - moved, points_b - moved[nearest_a]))
        normals = np.concatenate((normals_b[nearest_b], normals_a[nearest_a]))
        distances = np.concatenate((forward, backward))
        limit = np.partition(distances, int(TRANSLATION_KEEP * (distances.shape[0] - 1)))[
            int(TRANSLATION_KEEP * (distances.shape[0] - 1))]
        kept = distances <= limit
        return float(np.mean(distances[kept])), offsets[kept], normals[kept], kept

    best: tuple[float, FloatArray] | None = None
    for start in (np.zeros(2), np.median(points_b, axis=0) - np.median(points_a, axis=0),
                  voted_offset(points_a, points_b)):
        shift = start.copy()
        for _ in range(TRANSLATION_ROUNDS):
            _, d, n, kept = trimmed(shift)
            system = n.T @ n + POINT_TO_POINT_WEIGHT * np.eye(2) * kept.sum()
            rhs = n.T @ np.sum(n * d, axis=1) + POINT_TO_POINT_WEIGHT * d.sum(axis=0)
            step = np.linalg.solve(system, rhs)
            shift = shift + step
            if float(np.hypot(*step)) < TRANSLATION_SETTLED:
                break
        residual = trimmed(shift)[0]
        if best is None or residual < best[0]:
            best = (residual, shift)
    assert best is not None
    return Similarity(1.0, 0.0, float(best[1][0]), float(best[1][1]))


class MotionJudge:
    """The competition of motions for one layer and key pair: both drawings sampled once.

    Args:
        curves_a: key i's final art (control points ``(3n+1, 2)`` each), after the parent's
            similarity; non-empty.
        curves_b: key j's final art; non-empty.
        directed: whether the files keep each stroke's drawn direction (the costs are then
            :func:`alignment_cost`'s directed ones).
    """

    def __init__(self, curves_a: Sequence[FloatArray], curves_b: Sequence[FloatArray],
                 directed: bool = False) -> None:
        from scipy.spatial import cKDTree

        self.directed = directed
        self.samples_a, self.samples_b = art_samples(curves_a), art_samples(curves_b)
        size_a, size_b = drawing_size(self.samples_a), drawing_size(self.samples_b)
        self.size_ratio = size_b / size_a if size_a > 0.0 and size_b > 0.0 else 0.0
        self.cap = COST_CAP_SHARE * size_b if size_b > 0.0 else 1.0
        self.tree_a = cKDTree(self.samples_a.points)
        self.tree_b = cKDTree(self.samples_b.points)

    def with_directions(self) -> MotionJudge:
        """This judge with directed costs (the same samples and trees)."""
        judge = copy.copy(self)
        judge.directed = True
        return judge

    def misdirected(self, similarity: Similarity) -> bool:
        """Whether some point of either drawing, under ``similarity``, has its nearest point
        of the other (within the cap) running the other way. When none has, the directed
        :func:`alignment_cost` of ``similarity`` is its undirected one (it is never below:
        a directed partner is never nearer than the nearest)."""
        sides = ((self.samples_a, similarity.apply(self.samples_a.points), similarity.angle,
                  self.tree_b, self.samples_b, self.cap),
                 (self.samples_b, similarity.inverse().apply(self.samples_b.points),
                  -similarity.angle, self.tree_a, self.samples_a, self.cap / similarity.scale))
        for own, points, turn, tree, partners, bound in sides:
            if own.points.shape[0] == 0 or partners.points.shape[0] == 0:
                continue
            distances, index = tree.query(points, distance_upper_bound=bound)
            found = np.isfinite(distances)
            if not _same_way(_rotated(own.tangents[found], turn),
                             partners.tangents[np.asarray(index)[found]]).all():
                return True
        return False

    def hypotheses(self) -> list[Similarity]:
        """The motions that compete with the searched one as they are and as starts of the
        matching-and-fitting rounds: the identity and :func:`translation_hypothesis`."""
        return [IDENTITY, translation_hypothesis(self.samples_a, self.tree_a, self.samples_b,
                                                 self.tree_b)]

    def costs(self, candidates: Sequence[Similarity]) -> list[float]:
        """For each candidate similarity ``A``: :func:`alignment_cost` of key i's whole art
        carried by ``A``, times :func:`motion_prior` of ``A``; infinite for a candidate
        failing :func:`plausible_scale` (unless all fail) or not finite."""
        allowed = [plausible_scale(similarity, self.size_ratio) for similarity in candidates]
        if not any(allowed):
            allowed = [True] * len(candidates)
        costs = []
        for similarity, possible in zip(candidates, allowed, strict=True):
            finite = (math.isfinite(similarity.scale) and similarity.scale > 0.0
                      and math.isfinite(similarity.angle) and math.isfinite(similarity.tx)
                      and math.isfinite(similarity.ty))
            costs.append(alignment_cost(self.samples_a, self.tree_a, self.samples_b,
                                        self.tree_b, similarity, self.cap, self.directed)
                         * motion_prior(similarity) if possible and finite else math.inf)
        return costs

    def decisive(self, searched: Similarity) -> bool:
        """Whether the searched similarity beats no motion so clearly (its cost under
        :data:`DECISIVE_SHARE` of the identity's, its scale plausible) that no other
        hypothesis need be built: a layer that turns or travels far as a whole."""
        searched_cost, identity_cost = self.costs([searched, IDENTITY])
        return searched_cost < DECISIVE_SHARE * identity_cost

    def choose(self, candidates: Sequence[Similarity]) -> int:
        """The index of the candidate with the smallest :meth:`costs`, ties to the earlier.

        The cost measures the art carried by ``A`` alone: the similarity is what the
        inbetweens move the layer by (turns on arcs, growth), and a warp fitted after a
        wrong similarity can hide it at the keys but not between them (on a figure that
        stretches as it hops and raises its arms, the searched motion's warp, fitted while
        the rounds paired each arm with the other one, lays key i's art on key j's closer
        than a translation does, and its inbetweens swing the arms through the body).
        """
        if len(candidates) <= 1:
            return 0
        costs = self.costs(candidates)
        return min(range(len(candidates)), key=lambda index: (costs[index], index))


#: A group: at least this many of key i's strokes that one similarity carries onto key j's.
MIN_GROUP_STROKES = 3
#: At most this many strokes per side take part in the group search (the longest).
MAX_GROUP_STROKES = 16
#: At most this many groups per layer and key pair.
MAX_GROUPS = 3
#: Samples per stroke in the group search (equal steps of the curve parameter, as Eq. 1).
GROUP_SAMPLES = 12
#: A group's starting similarity scales by less than this factor either way.
MAX_GROUP_SCALE = 8.0
#: Strokes per side whose distances each hypothesis is scored on, at most.
MAX_SCORED_STROKES = 48
#: Hypotheses scored together (bounds the memory of one step: about 16 MB).
HYPOTHESES_PER_BLOCK = 8
#: The best hypotheses by member count refined as affine maps ...
REFINED_HYPOTHESES = 4
#: ... in this many rounds of fitting on the members.
AFFINE_ROUNDS = 2


@dataclass(frozen=True)
class GroupMotion:
    """Strokes of key i that move together, and how.

    Attributes:
        transform: the affine map ``(2, 3)`` carrying the members onto their partners in
            key j (``p ↦ transform[:, :2] @ p + transform[:, 2]``, canvas units): a
            similarity fitted on one pair of strokes, refined on all the members (a shape
            may squash as it grows).
        members: indices of the member strokes in the curves searched, increasing.
    """

    transform: FloatArray
    members: tuple[int, ...]

    def apply(self, points: FloatArray) -> FloatArray:
        """Points ``(..., 2)`` carried by :attr:`transform`."""
        return np.asarray(points) @ self.transform[:, :2].T + self.transform[:, 2]


def _fitted_similarities(points_a: npt.NDArray[np.complex128],
                         points_b: npt.NDArray[np.complex128],
                         ) -> tuple[npt.NDArray[np.complex128], npt.NDArray[np.complex128]]:
    """The least-squares similarity ``z ↦ s·z + t`` carrying each stroke of ``a`` ``(A, n)``
    onto each of ``b`` ``(B, n)`` (samples in order): ``s`` and ``t``, ``(A, B)`` each; ``s``
    is 0 where a stroke of ``a`` has no extent."""
    mean_a, mean_b = points_a.mean(axis=1), points_b.mean(axis=1)
    centred_a = points_a - mean_a[:, None]
    centred_b = points_b - mean_b[:, None]
    spread = np.sum(np.abs(centred_a) ** 2, axis=1)
    cross = np.conj(centred_a) @ centred_b.T
    factor = np.divide(cross, spread[:, None], out=np.zeros_like(cross),
                       where=spread[:, None] > 1e-18)
    return factor, mean_b[None, :] - factor * mean_a[:, None]


def group_prior(transform: FloatArray) -> float:
    """:func:`motion_prior` of the similarity part of a group's affine map ``(2, 3)`` (the
    nearest similarity to its linear part, in key j's space: relative to the layer's
    motion)."""
    factor = complex(0.5 * (transform[0, 0] + transform[1, 1]),
                     0.5 * (transform[1, 0] - transform[0, 1]))
    if not abs(factor) > 0.0:
        return math.inf
    return motion_prior(Similarity(abs(factor), math.atan2(factor.imag, factor.real)))


def _members(carried: npt.NDArray[np.complex128], ways: npt.NDArray[np.complex128],
             columns: NDIntArray, scored: NDIntArray, remaining: FloatArray, cut: float,
             priors: FloatArray) -> list[tuple[int, float, NDIntArray, NDIntArray]]:
    """For each hypothesis's carried strokes ``(H, A', n)`` (rows ``scored`` of key i)
    against ``ways`` ``(2W, n)`` (key j's strokes ``columns``, each both ways), each distance
    weighed by the hypothesis's :func:`motion_prior` (``priors`` ``(H,)``): the member
    count (members with distinct partners), their total weighed distance, the members and
    the partners' way rows."""
    gaps = np.abs(carried[:, :, None, :] - ways[None, None, :, :]).mean(axis=3)
    gaps *= np.asarray(priors, dtype=np.float64)[:, None, None]
    nearest, way = gaps.min(axis=2), gaps.argmin(axis=2)
    inside = (nearest <= cut) & (nearest < remaining[scored][None, :])
    result = []
    for h in range(nearest.shape[0]):
        members = scored[inside[h]]
        partners = np.unique(columns[way[h][inside[h]] % columns.shape[0]])
        result.append((min(members.shape[0], partners.shape[0]),
                       float(nearest[h][inside[h]].sum()), members, way[h][inside[h]]))
    return result


def _refined(transform: FloatArray, samples: npt.NDArray[np.complex128],
             ways: npt.NDArray[np.complex128], columns: NDIntArray, scored: NDIntArray,
             remaining: FloatArray, cut: float,
             ) -> tuple[int, float, NDIntArray, NDIntArray, FloatArray] | None:
    """A hypothesis's members, then :data:`AFFINE_ROUNDS` rounds of the least-squares affine
    map of the members' samples onto their partners' and the members again (kept while the
    count does not fall): ``(count, total, members, partner columns, transform)``."""
    best = None
    for _ in range(AFFINE_ROUNDS + 1):
        linear = transform[0, 0] + 1j * transform[1, 0], transform[0, 1] + 1j * transform[1, 1]
        points = samples[scored]
        carried = (linear[0] * points.real + linear[1] * points.imag
                   + (transform[0, 2] + 1j * transform[1, 2]))
        count, total, members, way_rows = _members(carried[None], ways, columns, scored,
                                                   remaining, cut,
                                                   np.array([group_prior(transform)]))[0]
        if best is not None and (count, -total) <= (best[0], -best[1]):
            break
        best = (count, total, members, columns[way_rows % columns.shape[0]], transform)
        if count < MIN_GROUP_STROKES:
            break
        source = samples[members].ravel()
        target = ways[way_rows].ravel()
        design = np.stack((source.real, source.imag, np.ones(source.shape[0])), axis=1)
        solution, _, rank, _ = np.linalg.lstsq(
            design, np.stack((target.real, target.imag), axis=1), rcond=None)
        if rank < 3:
            break
        transform = np.asarray(solution.T, dtype=np.float64)
    return best


def group_motions(curves_a: Sequence[FloatArray], curves_b: Sequence[FloatArray],
                  cut: float, lone_a: npt.ArrayLike, lone_b: npt.ArrayLike,
                  current: FloatArray) -> list[GroupMotion]:
    """Groups of key i's strokes that a motion of their own carries onto key j's strokes (a
    shape that grows, shrinks, squashes or turns as a whole inside a layer that does not).

    Each hypothesis is the similarity fitted on one pair of strokes that the layer's motion
    leaves far from a partner (``lone_a`` × ``lone_b``, the :data:`MAX_GROUP_STROKES`
    longest of each), either way along the second. Its members are the strokes of key i (the
    :data:`MAX_SCORED_STROKES` farthest from a partner when there are more) that it carries
    to within ``cut`` of some stroke of key j (the mean distance of corresponding samples,
    the better way along, as Eq. 1, times :func:`group_prior` of the hypothesis: the prior
    of layer motions against rotation and scale change, relative to the layer's motion) and
    nearer than ``current``, so that a far-fetched map (strokes of a waving arm turned 137°
    and grown 1.35× onto a leg that does not move) must fit far closer than a small move to
    win the same members; they are measured against
    key j's lone strokes and its :data:`MAX_SCORED_STROKES` longest. The
    :data:`REFINED_HYPOTHESES` with the most members with distinct partners (then the
    smallest total distance) are refined into affine maps fitted on their members
    (:func:`_refined`, so that a squash is followed too); the best keeps the largest set of
    its members that touch one another (``articulation.touching_strokes``, within ``cut``
    and :data:`~.articulation.TOUCH_SHARE` of the drawing's size, as articulated groups:
    a group is one part, not strokes of both arms and a leg that one map happens to carry
    near partners) and is a group when that has at least :data:`MIN_GROUP_STROKES`
    members; its strokes and their partners leave the search and the next group is
    sought, up to :data:`MAX_GROUPS`.

    Args:
        curves_a: key i's strokes, control points ``(3n+1, 2)`` each, in key j's space.
        curves_b: key j's strokes.
        cut: the largest distance of a member to its partner, canvas units.
        lone_a: indices of key i's strokes far from a partner under the layer's motion.
        lone_b: indices of key j's strokes far from one.
        current: each of key i's strokes' distance ``(A,)`` to its nearest stroke of key j
            under the layer's motion.

    Returns:
        the groups, member indices into ``curves_a``.
    """
    lone_rows = np.asarray(lone_a, dtype=np.intp)
    lone_columns = np.asarray(lone_b, dtype=np.intp)
    if (lone_rows.shape[0] < MIN_GROUP_STROKES or lone_columns.shape[0] < MIN_GROUP_STROKES
            or not cut > 0.0):
        return []
    stacked_a, stacked_b = Curves(curves_a), Curves(curves_b)
    remaining = np.asarray(current, dtype=np.float64).copy()
    scored = np.sort(np.argsort(-remaining, kind="stable")[:MAX_SCORED_STROKES])
    samples = stacked_a.complex_samples(GROUP_SAMPLES)
    forward = stacked_b.complex_samples(GROUP_SAMPLES)
    columns_scored = np.sort(np.union1d(
        lone_columns, np.argsort(-stacked_b.lengths(), kind="stable")[:MAX_SCORED_STROKES]))
    ways = np.concatenate((forward[columns_scored], forward[columns_scored][:, ::-1]))
    live_a = lone_rows[np.argsort(-stacked_a.lengths()[lone_rows],
                                  kind="stable")[:MAX_GROUP_STROKES]]
    live_b = lone_columns[np.argsort(-stacked_b.lengths()[lone_columns],
                                     kind="stable")[:MAX_GROUP_STROKES]]
    size = float(np.sqrt(np.mean(np.abs(samples - samples.mean()) ** 2)))
    reach = cut + TOUCH_SHARE * size
    groups: list[GroupMotion] = []
    while (len(groups) < MAX_GROUPS and live_a.shape[0] >= MIN_GROUP_STROKES
           and live_b.shape[0] >= MIN_GROUP_STROKES):
        factor, shift = _fitted_similarities(
            samples[live_a], np.concatenate((forward[live_b], forward[live_b][:, ::-1])))
        rows, columns = np.nonzero((np.abs(factor) > 1.0 / MAX_GROUP_SCALE)
                                   & (np.abs(factor) < MAX_GROUP_SCALE))
        if rows.shape[0] == 0:
            break
        factors, shifts = factor[rows, columns], shift[rows, columns]
        candidates: list[tuple[int, float, int]] = []
        for first in range(0, factors.shape[0], HYPOTHESES_PER_BLOCK):
            block = slice(first, first + HYPOTHESES_PER_BLOCK)
            carried = (factors[block, None, None] * samples[scored][None]
                       + shifts[block, None, None])
            priors = np.array([group_prior(np.array([[z.real, -z.imag, 0.0],
                                                      [z.imag, z.real, 0.0]]))
                               for z in factors[block]])
            for h, (count, total, _, _) in enumerate(_members(carried, ways, columns_scored,
                                                                scored, remaining, cut,
                                                                priors)):
                candidates.append((count, total, first + h))
        candidates.sort(key=lambda entry: (-entry[0], entry[1], entry[2]))
        best: tuple[int, float, NDIntArray, NDIntArray, FloatArray] | None = None
        for count, _, index in candidates[:REFINED_HYPOTHESES]:
            if count < MIN_GROUP_STROKES:
                break
            s, t = complex(factors[index]), complex(shifts[index])
            transform = np.array([[s.real, -s.imag, t.real], [s.imag, s.real, t.imag]])
            found = _refined(transform, samples, ways, columns_scored, scored, remaining, cut)
            if found is not None and (best is None or (found[0], -found[1])
                                      > (best[0], -best[1])):
                best = found
        if best is None or best[0] < MIN_GROUP_STROKES:
            break
        _, _, members, partners, transform = best
        # one part: the members that touch one another, the most of them
        joined = largest_connected(np.arange(members.shape[0]),
                                   touching_strokes(samples[members], reach))
        if joined.shape[0] < MIN_GROUP_STROKES:
            break
        members, partners = members[joined], partners[joined]
        groups.append(GroupMotion(transform, tuple(int(k) for k in members)))
        remaining[members] = 0.0  # taken: no later group claims them
        live_a = live_a[~np.isin(live_a, members)]
        live_b = live_b[~np.isin(live_b, partners)]
    return groups
