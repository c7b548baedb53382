"""The guideline search of ``similarity.match_guides`` (section 4.1) in one compiled call,
for layers whose curves all take part in the search.

From both keys' flattened curves it normalises them, ranks the trial rotations and the
single-pair hypotheses (:func:`_match_kernels.best_placements`), matches the best few,
refits A on their pairs and matches again, keeps the best candidate and refines it for the
given number of rounds: the similarity, the pairs and the whole distance and orientation
matrices under it, as the Python steps give them.

Each step computes exactly what the Python code computes, to the last bit: similarities
composed and inverted as ``Similarity`` does it, placed as ``CurveSampler.placed_batch``
places them, numpy's sums in numpy's pairwise order and its complex products and quotients
(:mod:`._warp_kernels`), and ``np.abs`` of complex arrays as numpy's loops take it on this
machine (:func:`absolute_rule`). The tests compare this search with the Python one bit for
bit.

Curves are passed as ``flat`` ``(P, 2)`` control points, curve ``k`` being the next
``3·segment_counts[k] + 1`` rows (``_warp_kernels.flatten``).

Cached compiled code is stamped with all kernel modules' sources (``_kernel_cache``): a
change to any of them recompiles this module's kernels too.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from dilight_review.engine import _curve_kernels, _match_kernels, _warp_kernels

#: :func:`search_guides` status: the search ran ...
SEARCHED = 0
#: ... or it does not cover these curves (non-finite coordinates, samples too many for one
#: distance pass, a distance that is not finite): the caller searches in Python.
NOT_COVERED = 1

#: :func:`absolute_rule` values: numpy takes ``|z|`` of complex arrays as
#: ``max · sqrt(1 + (min/max)²)`` with a fused multiply-add (its SIMD loops on CPUs that
#: have one), the same without, as the C library's ``hypot``, or none of those (the search
#: then runs in Python).
FUSED_ABSOLUTE, PLAIN_ABSOLUTE, HYPOT_ABSOLUTE, UNKNOWN_ABSOLUTE = 0, 1, 2, -1


@njit(cache=True, nogil=True)
def _absolute(value: complex, rule: int) -> float:
    """``|value|`` as ``np.abs`` of a complex array computes it under ``rule``."""
    if rule == HYPOT_ABSOLUTE:
        return math.hypot(value.real, value.imag)
    real, imag = abs(value.real), abs(value.imag)
    if real == math.inf or imag == math.inf:
        return math.inf
    if real != real or imag != imag:
        return math.nan
    larger, smaller = max(real, imag), min(real, imag)
    ratio = 0.0 if larger == 0.0 else smaller / larger
    square: float = ratio * ratio + 1.0
    if rule == FUSED_ABSOLUTE:
        square = _warp_kernels._fused_multiply_add(ratio, ratio, 1.0)  # type: ignore[call-arg]
    return math.sqrt(square) * larger


@njit(cache=True, nogil=True)
def absolutes(values: np.ndarray, rule: int) -> np.ndarray:
    """:func:`_absolute` of each of ``values`` ``(N,)`` complex: ``(N,)``."""
    result = np.empty(values.shape[0])
    for k in range(values.shape[0]):
        result[k] = _absolute(values[k], rule)
    return result


@functools.cache
def absolute_rule() -> int:
    """Which rule ``np.abs`` of complex arrays follows on this machine (compared on a fixed
    set of values, once per process)."""
    rng = np.random.default_rng(20240612)
    values = (rng.normal(size=256) + 1j * rng.normal(size=256)) * 10.0 ** rng.integers(
        -6, 6, 256)
    values[:4] = [0.0, 3.0, 4.0j, complex(-0.0, 1e-300)]
    expected = np.abs(values)
    for rule in (FUSED_ABSOLUTE, PLAIN_ABSOLUTE, HYPOT_ABSOLUTE):
        if np.array_equal(absolutes(values, rule), expected):
            return rule
    return UNKNOWN_ABSOLUTE


@njit(cache=True, nogil=True)
def _compose(second: tuple[float, float, float, float],
             first: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """``Similarity.compose``: ``second ∘ first`` as ``(scale, angle, tx, ty)``."""
    scale, angle, shift_x, shift_y = second
    c, s = math.cos(angle), math.sin(angle)
    tx = scale * (c * first[2] - s * first[3]) + shift_x
    ty = scale * (s * first[2] + c * first[3]) + shift_y
    return scale * first[0], angle + first[1], tx, ty


@njit(cache=True, nogil=True)
def _inverse(transform: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """``Similarity.inverse`` of ``(scale, angle, tx, ty)``."""
    scale, angle, shift_x, shift_y = transform
    inverse_scale = 1.0 / scale
    c, s = math.cos(-angle), math.sin(-angle)
    tx = -inverse_scale * (c * shift_x - s * shift_y)
    ty = -inverse_scale * (s * shift_x + c * shift_y)
    return inverse_scale, -angle, tx, ty


@njit(cache=True, nogil=True)
def _centre_and_size(flat: np.ndarray) -> tuple[float, float, float]:
    """``similarity._points_bounds`` of control points ``(P, 2)``, ``P ≥ 1``: the
    barycentre's x and y and ``max(w, h)`` of the bounding box."""
    low_x, low_y, high_x, high_y = _warp_kernels._bounds(flat)
    total_x, total_y = -0.0, -0.0
    for p in range(flat.shape[0]):
        total_x += flat[p, 0]
        total_y += flat[p, 1]
    count = flat.shape[0]
    size = _warp_kernels._nan_max(high_x - low_x, high_y - low_y)
    return total_x / count, total_y / count, size


@njit(cache=True, nogil=True)
def _longest_first(lengths: np.ndarray, limit: int) -> np.ndarray:
    """Indices of at most ``limit`` longest curves ``(N,)`` arc lengths, longest first,
    ties in index order: ``(min(N, limit),)``."""
    order = _match_kernels._stable_order(-lengths)
    return order[:min(limit, order.shape[0])]


@njit(cache=True, nogil=True)
def _rows(samples: np.ndarray, members: np.ndarray) -> np.ndarray:
    """``samples[members]``: rows ``(M,)`` of ``(N, n)`` complex samples, ``(M, n)``."""
    chosen = np.empty((members.shape[0], samples.shape[1]), dtype=np.complex128)
    for row in range(members.shape[0]):
        for m in range(samples.shape[1]):
            chosen[row, m] = samples[members[row], m]
    return chosen


@njit(cache=True, nogil=True)
def _mean(values: np.ndarray) -> complex:
    """``values.mean()`` of complex ``(n,)`` as numpy takes it."""
    count = values.shape[0]
    return _warp_kernels._over_real(_warp_kernels.pairwise_sum_complex(values, 0, count),
                                    float(count))


@njit(cache=True, nogil=True)
def pair_hypotheses(za: np.ndarray, zb: np.ndarray, proposers: int, degenerate_spread: float,
                    min_scale: float, product_rule: int, absolute_rule: int,
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The placements ``z ↦ factor·z + shift`` of ``similarity._pair_hypotheses`` before they
    are ranked: for the first ``proposers`` curves of ``za`` ``(Na, n)`` and of ``zb``
    ``(Nb, n)`` (longest first), every pair and both directions of ``zb``'s, the fit on that
    pair's samples, those whose source samples do not all coincide.

    Returns factors and shifts ``(H,)`` complex, pair by pair as numpy stacks them.
    """
    count = za.shape[1]
    from_a, from_b = min(proposers, za.shape[0]), min(proposers, zb.shape[0])
    factors = np.empty(from_a * 2 * from_b, dtype=np.complex128)
    shifts = np.empty(from_a * 2 * from_b, dtype=np.complex128)
    target = np.empty(count, dtype=np.complex128)
    centred_x = np.empty(count, dtype=np.complex128)
    squares = np.empty(count)
    products = np.empty(count, dtype=np.complex128)
    found = 0
    for i in range(from_a):
        source = za[i]
        source_mean = _mean(source)
        for m in range(count):
            centred_x[m] = source[m] - source_mean
            modulus = _absolute(centred_x[m], absolute_rule)
            squares[m] = modulus * modulus
        spread = _warp_kernels.pairwise_sum(squares, 0, count)
        mean_modulus = _absolute(source_mean, absolute_rule)
        usable = spread > degenerate_spread * _warp_kernels._nan_max(
            1.0, mean_modulus * mean_modulus)
        for j in range(2 * from_b):
            if not usable:
                continue
            for m in range(count):
                target[m] = zb[j, m] if j < from_b else zb[j - from_b, count - 1 - m]
            target_mean = _mean(target)
            for m in range(count):
                products[m] = _warp_kernels._product(centred_x[m].conjugate(),
                                                     target[m] - target_mean, product_rule)
            factor = _warp_kernels._over_real(
                _warp_kernels.pairwise_sum_complex(products, 0, count), spread)
            if _absolute(factor, absolute_rule) < min_scale:
                factor = complex(min_scale, 0.0)
            factors[found] = factor
            shifts[found] = target_mean - _warp_kernels._product(factor, source_mean,
                                                                 product_rule)
            found += 1
    return factors[:found], shifts[:found]


@njit(cache=True, nogil=True)
def _level_tables(batch_a: _warp_kernels.Batch, batch_b: _warp_kernels.Batch,
                  samples_per_segment: int,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The samples ``_curve_kernels.distance_matrix_mixed`` takes of both sides, once for
    every placement: the segment counts that occur (at least 1) ``(L,)``, the level of each
    count ``(max + 1,)``, both sides' curves at every level at or above their own
    (``(Na, L, n)``, ``(Nb, L, n)``, ``n`` the largest level's count) and ``b``'s sample
    means at those levels ``(Nb, L)``."""
    return _curve_kernels.level_tables(batch_a[0], batch_a[1], batch_a[2], batch_a[3],
                                       batch_a[4], batch_b[0], batch_b[1], batch_b[2],
                                       batch_b[3], batch_b[4], samples_per_segment)


@njit(cache=True, nogil=True)
def _solve(segment_counts_a: np.ndarray, segment_counts_b: np.ndarray, levels: np.ndarray,
           level_of: np.ndarray, table_a: np.ndarray, table_b: np.ndarray,
           means_b: np.ndarray, transform: np.ndarray, samples_per_segment: int,
           ) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """``_Solver.solve`` of the similarity ``transform`` ``(4,)`` (scale, angle, tx, ty) as
    ``_match_kernels.solve_placements`` computes it, from :func:`_level_tables`: whether
    every distance is finite, the distances and reversed flags ``(Na, Nb)``, the assigned
    rows and columns ``(min(Na, Nb),)`` by row and their total."""
    factor, shift = _warp_kernels._placement(transform[0], transform[1], transform[2],
                                             transform[3])
    count_a, count_b = segment_counts_a.shape[0], segment_counts_b.shape[0]
    distance = np.empty((count_a, count_b))
    flipped = np.empty((count_a, count_b), dtype=np.bool_)
    _curve_kernels.placed_table_distances(segment_counts_a, segment_counts_b, levels,
                                          level_of, table_a, table_b, means_b, factor, shift,
                                          samples_per_segment, distance, flipped)
    finite = True
    for r in range(count_a):
        for c in range(count_b):
            finite = finite and math.isfinite(distance[r, c])
    if not finite:
        nothing = np.zeros(0, dtype=np.int64)
        return False, distance, flipped, nothing, nothing, math.nan
    rows, columns = _match_kernels.assignment(distance)
    total = 0.0
    for k in range(rows.shape[0]):
        total += distance[rows[k], columns[k]]
    return math.isfinite(total), distance, flipped, rows, columns, total


@njit(cache=True, nogil=True)
def _refit(segment_counts_a: np.ndarray, segment_counts_b: np.ndarray, level_of: np.ndarray,
           table_a: np.ndarray, table_b: np.ndarray, rows: np.ndarray, columns: np.ndarray,
           flipped: np.ndarray, samples_per_segment: int, degenerate_spread: float,
           min_scale: float) -> np.ndarray:
    """``_Solver.refit`` as ``_match_kernels.fit_pairs`` computes it, from the samples of
    :func:`_level_tables`: A fitted on the Eq. (1) samples of the pairs ``(rows[p],
    columns[p])`` ``(P,)``, ``flipped`` ``(Na, Nb)`` saying which run the other way:
    ``(scale, angle, tx, ty)``."""
    factor_a, shift_a = 1.0 + 0.0j, 0.0j
    total = 0
    for p in range(rows.shape[0]):
        total += samples_per_segment * max(segment_counts_a[rows[p]],
                                           segment_counts_b[columns[p]], 1)
    result = np.array([1.0, 0.0, 0.0, 0.0])
    if total == 0:
        return result
    source = np.empty(total, dtype=np.complex128)
    target = np.empty(total, dtype=np.complex128)
    at = 0
    for p in range(rows.shape[0]):
        r, c = rows[p], columns[p]
        count = samples_per_segment * max(segment_counts_a[r], segment_counts_b[c], 1)
        level = level_of[max(segment_counts_a[r], segment_counts_b[c], 1)]
        back = flipped[r, c]
        for m in range(count):
            source[at + m] = factor_a * table_a[r, level, m] + shift_a
            target[at + m] = table_b[c, level, count - 1 - m] if back else table_b[c, level, m]
        at += count
    return _match_kernels.similarity_of_samples(source, target, degenerate_spread, min_scale)


@njit(cache=True, nogil=True)
def _small(segment_counts_a: np.ndarray, segment_counts_b: np.ndarray,
           samples_per_segment: int, table_limit: int) -> bool:
    """``_Solver._small``: whether both sides' samples at every count they take part in
    (``samples_per_segment`` per segment) fit ``table_limit`` complex numbers."""
    largest = 1
    for k in range(segment_counts_a.shape[0]):
        largest = max(largest, segment_counts_a[k])
    for k in range(segment_counts_b.shape[0]):
        largest = max(largest, segment_counts_b[k])
    present = np.zeros(largest + 1, dtype=np.bool_)
    for k in range(segment_counts_a.shape[0]):
        present[max(segment_counts_a[k], 1)] = True
    for k in range(segment_counts_b.shape[0]):
        present[max(segment_counts_b[k], 1)] = True
    levels = 0
    for level in range(present.shape[0]):
        if present[level]:
            levels += 1
    curves = segment_counts_a.shape[0] + segment_counts_b.shape[0]
    return samples_per_segment * curves * levels * largest <= table_limit


class _Solutions(NamedTuple):
    """Matchings found so far (the first ``kept[0]`` of each array).

    Attributes:
        transforms: each similarity ``(K, 4)`` (scale, angle, tx, ty).
        distances: Eq. (1) under it ``(K, Na, Nb)``, canvas units.
        flipped: the reversed flags ``(K, Na, Nb)``.
        rows: the assigned rows ``(K, P)``, increasing.
        columns: their columns ``(K, P)``.
        totals: the assignment's total ``(K,)``.
        kept: how many are kept ``(1,)``.
    """

    transforms: np.ndarray
    distances: np.ndarray
    flipped: np.ndarray
    rows: np.ndarray
    columns: np.ndarray
    totals: np.ndarray
    kept: np.ndarray


class _Fits(NamedTuple):
    """Similarities fitted so far on pairs (the first ``kept[0]``): the pairs' rows and
    columns ``(K, P)``, their reversed flags ``(K, P)``, the fit ``(K, 4)`` and how many are kept
    ``(1,)``."""

    rows: np.ndarray
    columns: np.ndarray
    flipped: np.ndarray
    transforms: np.ndarray
    kept: np.ndarray


@njit(cache=True, nogil=True)
def _solved(solutions: _Solutions, tables: tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray],
            transform: np.ndarray, samples_per_segment: int) -> int:
    """The index in ``solutions`` of the matching under ``transform`` ``(4,)`` (equal
    similarities as ``Similarity`` compares them), solved and added when new; −1 when a
    distance or the total is not finite."""
    for k in range(solutions.kept[0]):
        same = True
        for j in range(4):
            same = same and solutions.transforms[k, j] == transform[j]
        if same:
            return k
    finite, distance, flipped, rows, columns, total = _solve(
        tables[0], tables[1], tables[2], tables[3], tables[4], tables[5], tables[6],
        transform, samples_per_segment)
    if not finite:
        return -1
    k = solutions.kept[0]
    solutions.transforms[k] = transform
    solutions.distances[k] = distance
    solutions.flipped[k] = flipped
    solutions.rows[k] = rows
    solutions.columns[k] = columns
    solutions.totals[k] = total
    solutions.kept[0] = k + 1
    return k


@njit(cache=True, nogil=True)
def _fitted(fits: _Fits, solutions: _Solutions, solution: int,
            tables: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                          np.ndarray, np.ndarray],
            samples_per_segment: int, degenerate_spread: float, min_scale: float,
            ) -> np.ndarray:
    """A fitted on the pairs of matching ``solution`` of ``solutions`` (:func:`_refit`),
    from ``fits`` when the same pairs with the same orientation were fitted before (added
    there otherwise): ``(4,)``."""
    rows, columns = solutions.rows[solution], solutions.columns[solution]
    flipped = solutions.flipped[solution]
    for k in range(fits.kept[0]):
        same = True
        for p in range(rows.shape[0]):
            same = same and (fits.rows[k, p] == rows[p] and fits.columns[k, p] == columns[p]
                             and fits.flipped[k, p] == flipped[rows[p], columns[p]])
        if same:
            return fits.transforms[k].copy()
    transform = _refit(tables[0], tables[1], tables[3], tables[4], tables[5], rows, columns,
                       flipped, samples_per_segment, degenerate_spread, min_scale)
    k = fits.kept[0]
    for p in range(rows.shape[0]):
        fits.rows[k, p], fits.columns[k, p] = rows[p], columns[p]
        fits.flipped[k, p] = flipped[rows[p], columns[p]]
    fits.transforms[k] = transform
    fits.kept[0] = k + 1
    return transform


@njit(cache=True, nogil=True)
def _same_matching(solutions: _Solutions, first: int, second: int) -> bool:
    """Whether matchings ``first`` and ``second`` of ``solutions`` pair the same curves with
    the same orientation."""
    rows, columns = solutions.rows[first], solutions.columns[first]
    other_rows, other_columns = solutions.rows[second], solutions.columns[second]
    for p in range(rows.shape[0]):
        if rows[p] != other_rows[p] or columns[p] != other_columns[p]:
            return False
        if (solutions.flipped[first, rows[p], columns[p]]
                != solutions.flipped[second, other_rows[p], other_columns[p]]):
            return False
    return True


@njit(cache=True, nogil=True)
def search_guides(flat_a: np.ndarray, segment_counts_a: np.ndarray, flat_b: np.ndarray,
                  segment_counts_b: np.ndarray, trials: int, step_deg: float,
                  hypothesis_curves: int, hypothesis_samples: int, scoring_curves: int,
                  refined: int, rounds: int, samples_per_segment: int, table_limit: int,
                  degenerate_spread: float, min_scale: float, product_rule: int,
                  absolute_rule: int,
                  ) -> tuple[int, np.ndarray, float, np.ndarray, np.ndarray, np.ndarray,
                             np.ndarray]:
    """``similarity.match_guides`` of every curve of ``a`` against every curve of ``b`` (at
    least one each), from the normalisation to the refined winner.

    Args:
        flat_a, segment_counts_a: key i's guidelines, flattened (``(P, 2)``, ``(Na,)``).
        flat_b, segment_counts_b: key j's, the same.
        trials: trial rotations ``k·step_deg`` (degrees), ``k < trials``.
        hypothesis_curves: longest curves per side proposing single-pair hypotheses.
        hypothesis_samples: samples per curve scoring trials and hypotheses.
        scoring_curves: longest curves per side scoring the hypotheses.
        refined: best trials, and best hypotheses, refined and compared.
        rounds: most match → fit rounds of the winner.
        samples_per_segment: Eq. (1)'s samples per cubic segment.
        table_limit: most complex samples one distance pass may take.
        degenerate_spread, min_scale: the similarity fit's constants.
        product_rule, absolute_rule: how numpy multiplies complex arrays and takes their
            moduli here.

    Returns:
        the status (:data:`SEARCHED` or :data:`NOT_COVERED`; the rest is meaningless for
        the latter), A as ``(scale, angle, tx, ty)`` ``(4,)``, the winning trial angle in
        degrees (NaN for a single-pair hypothesis), the pairs' rows and columns
        ``(min(Na, Nb),)`` by row, and Eq. (1) distances (canvas units) and reversed flags
        ``(Na, Nb)`` under A.
    """
    nothing = np.zeros(0, dtype=np.int64)
    failed = (NOT_COVERED, np.zeros(4), 0.0, nothing, nothing, np.zeros((0, 0)),
              np.zeros((0, 0), dtype=np.bool_))
    for p in range(flat_a.shape[0]):
        if not (math.isfinite(flat_a[p, 0]) and math.isfinite(flat_a[p, 1])):
            return failed
    for p in range(flat_b.shape[0]):
        if not (math.isfinite(flat_b[p, 0]) and math.isfinite(flat_b[p, 1])):
            return failed
    if not _small(segment_counts_a, segment_counts_b, samples_per_segment, table_limit):
        return failed
    batch_a, lengths_a = _warp_kernels._batch(flat_a, segment_counts_a)
    batch_b, lengths_b = _warp_kernels._batch(flat_b, segment_counts_b)
    centre_ax, centre_ay, size_a = _centre_and_size(flat_a)
    centre_bx, centre_by, size_b = _centre_and_size(flat_b)
    scale = size_b / size_a if size_a > 0.0 and size_b > 0.0 else 1.0
    normalise_a = (scale, 0.0, -scale * centre_ax, -scale * centre_ay)
    back_from_b = _inverse((1.0, 0.0, -centre_bx, -centre_by))
    everything_a = np.arange(segment_counts_a.shape[0])
    everything_b = np.arange(segment_counts_b.shape[0])
    za = _curve_kernels.sample_curves(batch_a[0], batch_a[1], batch_a[2], batch_a[3],
                                      batch_a[4], everything_a, hypothesis_samples)
    zb = _curve_kernels.sample_curves(batch_b[0], batch_b[1], batch_b[2], batch_b[3],
                                      batch_b[4], everything_b, hypothesis_samples)
    # the trial rotations
    starts = np.empty((trials, 4))
    factors = np.empty(trials, dtype=np.complex128)
    shifts = np.empty(trials, dtype=np.complex128)
    for k in range(trials):
        angle = (step_deg * k) * (math.pi / 180.0)
        start = _compose(back_from_b, _compose((1.0, angle, 0.0, 0.0), normalise_a))
        starts[k, 0], starts[k, 1], starts[k, 2], starts[k, 3] = start
        factors[k], shifts[k] = _warp_kernels._placement(start[0], start[1], start[2],
                                                         start[3])
    best_trials = _match_kernels.best_placements(za, zb, factors, shifts, refined)
    # the single-pair hypotheses
    scored_a = _rows(za, _longest_first(lengths_a, scoring_curves))
    scored_b = _rows(zb, _longest_first(lengths_b, scoring_curves))
    pair_factors, pair_shifts = pair_hypotheses(scored_a, scored_b, hypothesis_curves,
                                                degenerate_spread, min_scale, product_rule,
                                                absolute_rule)
    if pair_factors.shape[0] > 0:
        best_pairs = _match_kernels.best_placements(scored_a, scored_b, pair_factors,
                                                    pair_shifts, refined)
    else:
        best_pairs = nothing
    candidates = best_trials.shape[0] + best_pairs.shape[0]
    transforms = np.empty((candidates, 4))
    angles = np.empty(candidates)
    for c in range(best_trials.shape[0]):
        for j in range(4):
            transforms[c, j] = starts[best_trials[c], j]
        angles[c] = step_deg * best_trials[c]
    for c in range(best_pairs.shape[0]):
        factor, shift = pair_factors[best_pairs[c]], pair_shifts[best_pairs[c]]
        at = best_trials.shape[0] + c
        transforms[at, 0] = math.hypot(factor.real, factor.imag)
        transforms[at, 1] = math.atan2(factor.imag, factor.real)
        transforms[at, 2], transforms[at, 3] = shift.real, shift.imag
        angles[at] = math.nan
    # every candidate matched, refitted once and matched again; the same similarity
    # always gives the same matching and the same pairs the same fit, so both are kept
    levels, level_of, table_a, table_b, means_b = _level_tables(batch_a, batch_b,
                                                                samples_per_segment)
    size = min(segment_counts_a.shape[0], segment_counts_b.shape[0])
    capacity = 2 * candidates + rounds + 1
    solved = _Solutions(np.empty((capacity, 4)),
                        np.empty((capacity, segment_counts_a.shape[0],
                                  segment_counts_b.shape[0])),
                        np.empty((capacity, segment_counts_a.shape[0],
                                  segment_counts_b.shape[0]), dtype=np.bool_),
                        np.empty((capacity, size), dtype=np.int64),
                        np.empty((capacity, size), dtype=np.int64), np.empty(capacity),
                        np.zeros(1, dtype=np.int64))
    fits = _Fits(np.empty((capacity, size), dtype=np.int64),
                 np.empty((capacity, size), dtype=np.int64),
                 np.empty((capacity, size), dtype=np.bool_), np.empty((capacity, 4)),
                 np.zeros(1, dtype=np.int64))
    tables = (segment_counts_a, segment_counts_b, levels, level_of, table_a, table_b,
              means_b)
    first = np.empty(candidates, dtype=np.int64)
    for c in range(candidates):
        first[c] = _solved(solved, tables, transforms[c], samples_per_segment)
        if first[c] < 0:
            return failed
    second = np.empty(candidates, dtype=np.int64)
    for c in range(candidates):
        refitted = _fitted(fits, solved, first[c], tables, samples_per_segment,
                           degenerate_spread, min_scale)
        second[c] = _solved(solved, tables, refitted, samples_per_segment)
        if second[c] < 0:
            return failed
    winner = -1
    for c in range(candidates):
        if winner < 0 or solved.totals[second[c]] < solved.totals[second[winner]]:
            winner = c
    if winner < 0:
        transform = np.array([1.0, 0.0, 0.0, 0.0])
        best_angle = 0.0
    else:
        transform = solved.transforms[second[winner]].copy()
        best_angle = angles[winner]
    # the winner refined
    current = _solved(solved, tables, transform, samples_per_segment)
    if current < 0:
        return failed
    for _ in range(rounds):
        transform = _fitted(fits, solved, current, tables, samples_per_segment,
                            degenerate_spread, min_scale)
        found = _solved(solved, tables, transform, samples_per_segment)
        if found < 0:
            return failed
        unchanged = _same_matching(solved, found, current)
        current = found
        if unchanged:
            break
    return (SEARCHED, transform, best_angle, solved.rows[current].copy(),
            solved.columns[current].copy(), solved.distances[current].copy(),
            solved.flipped[current].copy())
