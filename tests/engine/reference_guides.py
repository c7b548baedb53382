"""The guideline search of ``engine.similarity.match_guides`` written with numpy, step by
step: a reference the compiled search (``kernels.guides.search_guides``) is compared with,
within a tolerance (tests only).

The same steps as the compiled search: normalisation on every curve's control points, the
trial rotations and single-pair hypotheses on the longest curves, each candidate matched,
refitted once and matched again, the best refined on every curve (or on the searched ones).
Distances come from the distance module, matchings from ``match_dense`` and fits from
``fit_similarity``; the compiled search adds sums in order where numpy adds pairwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from dilight_review.engine.bezier import segment_lengths
from dilight_review.engine.curves import SAMPLES_PER_SEGMENT, Curves, as_curves
from dilight_review.engine.distance import moved_distance_matrices
from dilight_review.engine.kernels.compiled import curves as curve_kernels
from dilight_review.engine.kernels.compiled import matching as match_kernels
from dilight_review.engine.kernels.interface import DEGENERATE_SPREAD, MIN_SCALE
from dilight_review.engine.matching import match_dense
from dilight_review.engine.similarity import (
    HYPOTHESIS_CURVES,
    HYPOTHESIS_SAMPLES,
    REFINE_ROUNDS,
    REFINED_TRIALS,
    SCORING_CURVES,
    GuideMatching,
    _trial_count,
    fit_similarity,
)
from dilight_review.engine.types import IDENTITY, Similarity

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]


def _points_bounds(curves: Sequence[FloatArray]) -> tuple[FloatArray, float]:
    """Barycentre of all control points ``(2,)`` and ``max(w, h)`` of their bounding box."""
    points = np.concatenate([np.asarray(c).reshape(-1, 2) for c in curves])
    size = float((points.max(axis=0) - points.min(axis=0)).max())
    return points.mean(axis=0), size


def paired_samples(curves_a: Sequence[FloatArray] | Curves,
                   curves_b: Sequence[FloatArray] | Curves,
                   pairs: Sequence[tuple[int, int]], flipped: Sequence[bool],
                   ) -> tuple[FloatArray, FloatArray]:
    """The Eq. (1) samples of matched pairs, stacked: ``(P, 2)`` from ``a``, ``(P, 2)`` from ``b``.

    Each pair contributes ``n = 5·max(n_a, n_b)`` samples per side, ``b``'s in reverse where
    ``flipped`` says the pair runs the other way.
    """
    sampler_a, sampler_b = as_curves(curves_a), as_curves(curves_b)
    if not pairs:
        return np.zeros((0, 2)), np.zeros((0, 2))
    rows = np.array([r for r, _ in pairs], dtype=np.intp)
    columns = np.array([c for _, c in pairs], dtype=np.intp)
    back = np.asarray(flipped, dtype=bool)
    counts = SAMPLES_PER_SEGMENT * np.maximum(np.maximum(sampler_a.segment_counts[rows],
                                                         sampler_b.segment_counts[columns]), 1)
    # grouped by count, pairs in order within a group
    order = np.argsort(counts, kind="stable")
    batch_a, factor_a, shift_a = sampler_a.placed_batch()
    batch_b, factor_b, shift_b = sampler_b.placed_batch()
    return curve_kernels.paired_samples(*batch_a, factor_a, shift_a,
                                         *batch_b, factor_b, shift_b, rows[order],
                                         columns[order], counts[order], back[order])


def _longest(curves: Sequence[FloatArray], limit: int) -> IntArray:
    """Indices of at most ``limit`` longest curves (by arc length), in their original order."""
    if len(curves) <= limit:
        return np.arange(len(curves), dtype=np.intp)
    lengths = np.array([segment_lengths(c).sum() if c.shape[0] > 1 else 0.0 for c in curves])
    return np.sort(np.argsort(-lengths, kind="stable")[:limit]).astype(np.intp)


_Solution = tuple[list[tuple[int, int]], FloatArray, BoolArray, float, FloatArray, BoolArray]


class _Solver:
    """Unthresholded matchings of ``base_a`` moved by similarities against ``sampler_b``.

    The same similarity always gives the same matching and the same pairs always refit to the
    same similarity, so both are remembered; the matchings of several similarities are
    computed with one batched distance computation.
    """

    def __init__(self, base_a: Curves, sampler_b: Curves) -> None:
        self.base_a, self.sampler_b = base_a, sampler_b
        self._solutions: dict[Similarity, _Solution] = {}
        self._fits: dict[tuple[tuple[tuple[int, int], ...], bytes], Similarity] = {}

    def solve_many(self, transforms: Sequence[Similarity]) -> list[_Solution]:
        """For each similarity: pairs, their distances, orientation and total distance, and
        the whole distance and orientation matrices (the distance module's matrices and
        :func:`match_dense`)."""
        missing = list(dict.fromkeys(t for t in transforms if t not in self._solutions))
        if missing:
            distances, flips = moved_distance_matrices(self.base_a, missing, self.sampler_b)
            for transform, distance, flipped in zip(missing, distances, flips, strict=True):
                assignment = match_dense(distance)
                chosen = distance[assignment.rows, assignment.columns]
                self._solutions[transform] = (
                    assignment.pairs(), chosen, flipped[assignment.rows, assignment.columns],
                    float(chosen.sum()), distance, flipped)
        return [self._solutions[transform] for transform in transforms]

    def solve(self, transform: Similarity) -> _Solution:
        """:meth:`solve_many` of one similarity."""
        return self.solve_many([transform])[0]

    def refit(self, pairs: list[tuple[int, int]], flipped: BoolArray) -> Similarity:
        """A fitted on the Eq. (1) samples of ``pairs``."""
        key = (tuple(pairs), np.asarray(flipped, dtype=bool).tobytes())
        found = self._fits.get(key)
        if found is None:
            source, target = paired_samples(self.base_a, self.sampler_b, pairs,
                                            flipped.tolist())
            found = fit_similarity(source, target)
            self._fits[key] = found
        return found


def _fit_and_solve(solver: _Solver, transform: Similarity, rounds: int,
                   ) -> tuple[Similarity, list[tuple[int, int]], BoolArray, float]:
    """From ``transform``: match, refit A on the pairs, ``rounds`` times; then match again.

    Returns the last fitted similarity, the pairs and orientation found under it, and their
    total distance.
    """
    pairs, _, flipped, total, _, _ = solver.solve(transform)
    for _ in range(rounds):
        refitted = solver.refit(pairs, flipped)
        new_pairs, _, new_flipped, new_total, _, _ = solver.solve(refitted)
        transform = refitted
        unchanged = new_pairs == pairs and bool(np.array_equal(new_flipped, flipped))
        pairs, flipped, total = new_pairs, new_flipped, new_total
        if unchanged:
            break
    return transform, pairs, flipped, total


def longest_first(sampler: Curves, limit: int) -> IntArray:
    """Indices of at most ``limit`` longest curves of a sampler, longest first."""
    return np.argsort(-sampler.lengths(), kind="stable")[:limit].astype(np.intp)


def best_placements(za: npt.NDArray[np.complex128], zb: npt.NDArray[np.complex128],
                     factors: npt.NDArray[np.complex128], shifts: npt.NDArray[np.complex128],
                     keep: int) -> IntArray:
    """The ``keep`` placements ``z ↦ factor·z + shift`` of ``a`` whose unthresholded
    matching with ``b`` (Eq. 1 at a common count) has the smallest total, best first
    (:func:`match_kernels.best_placements`)."""
    if factors.shape[0] == 0 or za.shape[0] == 0 or zb.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    return match_kernels.best_placements(
        np.ascontiguousarray(za), np.ascontiguousarray(zb),
        np.ascontiguousarray(factors, dtype=np.complex128),
        np.ascontiguousarray(shifts, dtype=np.complex128), keep).astype(np.intp)


def _rotation_starts(sampler_a: Curves, sampler_b: Curves,
                     normalise_a: Similarity, normalise_b: Similarity,
                     step_deg: float) -> list[tuple[Similarity, float]]:
    """The paper's search: the :data:`REFINED_TRIALS` best trial rotations ``k·step`` of the
    normalised guides, as similarities in key j's frame with their angle in degrees."""
    trials = _trial_count(step_deg)
    angles = np.radians(step_deg * np.arange(trials))
    starts = [normalise_b.inverse().compose(Similarity(1.0, float(angle)).compose(normalise_a))
              for angle in angles]
    factors = np.array([st.scale * complex(math.cos(st.angle), math.sin(st.angle))
                        for st in starts])
    shifts = np.array([complex(st.tx, st.ty) for st in starts])
    za = sampler_a.complex_samples(HYPOTHESIS_SAMPLES)
    zb = sampler_b.complex_samples(HYPOTHESIS_SAMPLES)
    best = best_placements(za, zb, factors, shifts, REFINED_TRIALS)
    return [(starts[k], float(step_deg * k)) for k in best]


def pair_hypotheses(sampler_a: Curves, sampler_b: Curves) -> list[Similarity]:
    """Similarities that carry one curve of ``a`` exactly onto one of ``b``, best first.

    For the :data:`HYPOTHESIS_CURVES` longest curves of each side, every pair and both
    directions gives the similarity fitted on that pair's samples alone; each is scored by
    the total of an unthresholded matching under it of the :data:`SCORING_CURVES` longest
    curves of each side (Eq. 1 at :data:`HYPOTHESIS_SAMPLES` samples). The
    :data:`REFINED_TRIALS` best are returned. Unlike the normalised rotation search this
    does not depend on the barycentres and bounding boxes, which a guideline present in
    one key only can throw far off.
    """
    za = sampler_a.complex_samples(HYPOTHESIS_SAMPLES)[longest_first(sampler_a,
                                                                      SCORING_CURVES)]
    zb = sampler_b.complex_samples(HYPOTHESIS_SAMPLES)[longest_first(sampler_b,
                                                                      SCORING_CURVES)]
    proposers_a, proposers_b = za[:HYPOTHESIS_CURVES], zb[:HYPOTHESIS_CURVES]
    sources = np.repeat(proposers_a, 2 * proposers_b.shape[0], axis=0)  # (H, n)
    targets = np.tile(np.concatenate((proposers_b, proposers_b[:, ::-1])),
                      (proposers_a.shape[0], 1))
    centred_x = sources - sources.mean(axis=1, keepdims=True)
    centred_y = targets - targets.mean(axis=1, keepdims=True)
    spread = (np.abs(centred_x) ** 2).sum(axis=1)
    usable = spread > DEGENERATE_SPREAD * np.maximum(1.0, np.abs(sources.mean(axis=1)) ** 2)
    if not usable.any():
        return []
    factors = (np.conj(centred_x) * centred_y).sum(axis=1)[usable] / spread[usable]
    factors = np.where(np.abs(factors) < MIN_SCALE, MIN_SCALE, factors)
    shifts = targets.mean(axis=1)[usable] - factors * sources.mean(axis=1)[usable]
    best = best_placements(za, zb, factors, shifts, REFINED_TRIALS)
    return [Similarity(float(abs(factors[k])), math.atan2(factors[k].imag, factors[k].real),
                       float(shifts[k].real), float(shifts[k].imag)) for k in best]


def search_in_python(guides_a: list[FloatArray], guides_b: list[FloatArray],
                      rotation_step_deg: float, search_limit: int,
                      match_all: bool) -> GuideMatching:
    """:func:`match_guides` of non-empty guideline lists step by step (any number of
    curves, either ``match_all``)."""
    centre_a, size_a = _points_bounds(guides_a)
    centre_b, size_b = _points_bounds(guides_b)
    scale = size_b / size_a if size_a > 0.0 and size_b > 0.0 else 1.0
    normalise_a = Similarity(scale, 0.0, -scale * centre_a[0], -scale * centre_a[1])
    normalise_b = Similarity(1.0, 0.0, -centre_b[0], -centre_b[1])
    chosen_a = _longest(guides_a, search_limit)
    chosen_b = _longest(guides_b, search_limit)
    search_a = Curves([guides_a[k] for k in chosen_a])
    search_b = Curves([guides_b[k] for k in chosen_b])
    # the paper's rotation trials and the single-pair hypotheses: the best few of each are
    # refitted once and compared on the exact Eq. (1) total
    candidates = _rotation_starts(search_a, search_b, normalise_a, normalise_b,
                                  rotation_step_deg)
    candidates += [(start, math.nan) for start in pair_hypotheses(search_a, search_b)]
    best_key: tuple[int, float] | None = None
    best_transform = IDENTITY
    best_angle = 0.0
    solver = _Solver(search_a, search_b)
    # every candidate matched, refitted once and matched again (_fit_and_solve with one
    # round), each step for all candidates at once
    first = solver.solve_many([start for start, _ in candidates])
    refitted = [solver.refit(pairs, flipped) for pairs, _, flipped, _, _, _ in first]
    second = solver.solve_many(refitted)
    for (_, angle), transform, (pairs, _, _, total, _, _) in zip(candidates, refitted, second,
                                                                 strict=True):
        key = (-len(pairs), total)
        if best_key is None or key < best_key:
            best_key, best_transform, best_angle = key, transform, angle
    if match_all and (len(chosen_a) < len(guides_a) or len(chosen_b) < len(guides_b)):
        chosen_a = np.arange(len(guides_a), dtype=np.intp)
        chosen_b = np.arange(len(guides_b), dtype=np.intp)
        solver = _Solver(Curves(guides_a), Curves(guides_b))
    # (otherwise the searched curves are all the curves, in order: the search's matchings
    # are the final ones)
    similarity, pairs, _, _ = _fit_and_solve(solver, best_transform, REFINE_ROUNDS)
    distance, orientation = solver.solve(similarity)[4:]
    rows = np.array([r for r, _ in pairs], dtype=np.intp)
    columns = np.array([c for _, c in pairs], dtype=np.intp)
    original = tuple((int(chosen_a[r]), int(chosen_b[c])) for r, c in pairs)
    return GuideMatching(original, distance[rows, columns], orientation[rows, columns],
                         similarity, best_angle, distance, chosen_a, chosen_b)
