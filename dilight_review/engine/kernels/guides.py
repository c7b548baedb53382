"""The guideline search of ``similarity.match_guides`` (section 4.1) in one compiled call.

From both keys' flattened curves it normalises them, ranks the trial rotations and the
single-pair hypotheses (:func:`match_kernels.best_placements`), matches the best few,
refits A on their pairs and matches again, keeps the best candidate and refines it for the
given number of rounds (on every curve when only the longest were searched): the
similarity, the pairs and the whole distance and orientation matrices under it.

Similarities are composed and inverted as ``Similarity`` does it and placed as
``Curves.placed_batch`` places them; sums are added in order. The tests compare the
search with a numpy reference of the same steps (``tests/engine/reference_guides.py``)
within a stated tolerance.

Curves are passed as ``flat`` ``(P, 2)`` control points, curve ``k`` being the next
``3·segment_counts[k] + 1`` rows (``warp.flatten``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from dilight_review.engine.kernels import cache
from dilight_review.engine.kernels import curves as curve_kernels
from dilight_review.engine.kernels import matching as match_kernels
from dilight_review.engine.kernels import warp as warp_kernels
from dilight_review.engine.kernels.interface import NOT_COVERED, SEARCHED

cache.install()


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
    low_x, low_y, high_x, high_y = warp_kernels.point_bounds(flat)
    total_x, total_y = -0.0, -0.0
    for p in range(flat.shape[0]):
        total_x += flat[p, 0]
        total_y += flat[p, 1]
    count = flat.shape[0]
    size = warp_kernels._nan_max(high_x - low_x, high_y - low_y)
    return total_x / count, total_y / count, size


@njit(cache=True, nogil=True)
def _longest_first(lengths: np.ndarray, limit: int) -> np.ndarray:
    """Indices of at most ``limit`` longest curves ``(N,)`` arc lengths, longest first,
    ties in index order: ``(min(N, limit),)``."""
    order = match_kernels.stable_order(-lengths)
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
    """The mean of complex ``values`` ``(n,)``."""
    return values.sum() / values.shape[0]


@njit(cache=True, nogil=True)
def pair_hypotheses(za: np.ndarray, zb: np.ndarray, proposers: int, degenerate_spread: float,
                    min_scale: float) -> tuple[np.ndarray, np.ndarray]:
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
            modulus = abs(centred_x[m])
            squares[m] = modulus * modulus
        spread = squares.sum()
        mean_modulus = abs(source_mean)
        usable = spread > degenerate_spread * warp_kernels._nan_max(
            1.0, mean_modulus * mean_modulus)
        for j in range(2 * from_b):
            if not usable:
                continue
            for m in range(count):
                target[m] = zb[j, m] if j < from_b else zb[j - from_b, count - 1 - m]
            target_mean = _mean(target)
            for m in range(count):
                products[m] = centred_x[m].conjugate() * (target[m] - target_mean)
            factor = products.sum() / spread
            if abs(factor) < min_scale:
                factor = complex(min_scale, 0.0)
            factors[found] = factor
            shifts[found] = target_mean - factor * source_mean
            found += 1
    return factors[:found], shifts[:found]


class _Sides(NamedTuple):
    """Two curve sets as the distance passes of the search take them.

    The batches (segments, parameter ends, first segments, segment counts and first points,
    as ``Curves.batch``) of ``a`` and ``b``; the segment counts that occur (at least
    1) ``(L,)`` and the level of each count; and, when ``tabled``, every sample of both sides
    at every level they take part in (:func:`curve_kernels.level_tables`: ``(Na, L, n)``,
    ``(Nb, L, n)`` and ``b``'s means ``(Nb, L)``), empty otherwise (the samples are then
    taken level by level at each use, for sets whose tables would exceed the limit).
    """

    segments_a: np.ndarray
    ends_a: np.ndarray
    first_segment_a: np.ndarray
    segment_counts_a: np.ndarray
    first_points_a: np.ndarray
    segments_b: np.ndarray
    ends_b: np.ndarray
    first_segment_b: np.ndarray
    segment_counts_b: np.ndarray
    first_points_b: np.ndarray
    levels: np.ndarray
    level_of: np.ndarray
    table_a: np.ndarray
    table_b: np.ndarray
    means_b: np.ndarray
    tabled: bool


@njit(cache=True, nogil=True)
def _sides(batch_a: warp_kernels.Batch, batch_b: warp_kernels.Batch, samples_per_segment: int,
           table_limit: int) -> _Sides:
    """:class:`_Sides` of two batches, tabled when both sides' samples at every count they
    take part in fit ``table_limit`` complex numbers."""
    if curve_kernels.fits_tables(batch_a[3], batch_b[3], samples_per_segment, table_limit):
        levels, level_of, table_a, table_b, means_b = curve_kernels.level_tables(
            batch_a[0], batch_a[1], batch_a[2], batch_a[3], batch_a[4], batch_b[0],
            batch_b[1], batch_b[2], batch_b[3], batch_b[4], samples_per_segment)
        tabled = True
    else:
        levels, level_of = curve_kernels.count_levels(batch_a[3], batch_b[3])
        table_a = np.empty((0, 0, 0), dtype=np.complex128)
        table_b = np.empty((0, 0, 0), dtype=np.complex128)
        means_b = np.empty((0, 0), dtype=np.complex128)
        tabled = False
    return _Sides(batch_a[0], batch_a[1], batch_a[2], batch_a[3], batch_a[4], batch_b[0],
                  batch_b[1], batch_b[2], batch_b[3], batch_b[4], levels, level_of, table_a,
                  table_b, means_b, tabled)


@njit(cache=True, nogil=True)
def _solve(sides: _Sides, transform: np.ndarray, samples_per_segment: int,
           ) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """The unthresholded matching of ``a`` moved by the similarity ``transform`` ``(4,)``
    (scale, angle, tx, ty) against ``b``, each pair's Eq. (1) at its own count: whether every
    distance is finite, the distances and reversed flags ``(Na, Nb)``, the assigned rows and
    columns ``(min(Na, Nb),)`` by row and their total."""
    factor, shift = warp_kernels._placement(transform[0], transform[1], transform[2],
                                             transform[3])
    count_a, count_b = sides.segment_counts_a.shape[0], sides.segment_counts_b.shape[0]
    distance = np.empty((count_a, count_b))
    flipped = np.empty((count_a, count_b), dtype=np.bool_)
    if sides.tabled:
        curve_kernels.placed_table_distances(
            sides.segment_counts_a, sides.segment_counts_b, sides.levels, sides.level_of,
            sides.table_a, sides.table_b, sides.means_b, factor, shift, samples_per_segment,
            distance, flipped)
    else:
        curve_kernels.placed_level_distances(
            sides.segments_a, sides.ends_a, sides.first_segment_a, sides.segment_counts_a,
            sides.first_points_a, sides.segments_b, sides.ends_b, sides.first_segment_b,
            sides.segment_counts_b, sides.first_points_b, sides.levels, factor, shift,
            samples_per_segment, distance, flipped)
    finite = True
    for r in range(count_a):
        for c in range(count_b):
            finite = finite and math.isfinite(distance[r, c])
    if not finite:
        nothing = np.zeros(0, dtype=np.int64)
        return False, distance, flipped, nothing, nothing, math.nan
    rows, columns = match_kernels.assignment(distance)
    total = 0.0
    for k in range(rows.shape[0]):
        total += distance[rows[k], columns[k]]
    return math.isfinite(total), distance, flipped, rows, columns, total


@njit(cache=True, nogil=True)
def _refit(sides: _Sides, rows: np.ndarray, columns: np.ndarray, flipped: np.ndarray,
           samples_per_segment: int, degenerate_spread: float, min_scale: float,
           ) -> np.ndarray:
    """A fitted (Eq. 2) on the Eq. (1) samples of the pairs ``(rows[p], columns[p])``
    ``(P,)``, ``flipped`` ``(Na, Nb)`` saying which run the other way: ``(scale, angle, tx,
    ty)``."""
    counts_a, counts_b = sides.segment_counts_a, sides.segment_counts_b
    total = 0
    largest = 1
    for p in range(rows.shape[0]):
        count = samples_per_segment * max(counts_a[rows[p]], counts_b[columns[p]], 1)
        total += count
        largest = max(largest, count)
    result = np.array([1.0, 0.0, 0.0, 0.0])
    if total == 0:
        return result
    source = np.empty(total, dtype=np.complex128)
    target = np.empty(total, dtype=np.complex128)
    sampled_a = np.empty(largest, dtype=np.complex128)
    sampled_b = np.empty(largest, dtype=np.complex128)
    at = 0
    for p in range(rows.shape[0]):
        r, c = rows[p], columns[p]
        count = samples_per_segment * max(counts_a[r], counts_b[c], 1)
        if sides.tabled:
            level = sides.level_of[max(counts_a[r], counts_b[c], 1)]
            for m in range(count):
                sampled_a[m] = sides.table_a[r, level, m]
                sampled_b[m] = sides.table_b[c, level, m]
        else:
            curve_kernels._sample_curve(sides.segments_a, sides.ends_a, sides.first_segment_a,
                                         counts_a, sides.first_points_a, r, count, sampled_a)
            curve_kernels._sample_curve(sides.segments_b, sides.ends_b, sides.first_segment_b,
                                         counts_b, sides.first_points_b, c, count, sampled_b)
        back = flipped[r, c]
        for m in range(count):
            source[at + m] = sampled_a[m]
            target[at + m] = sampled_b[count - 1 - m] if back else sampled_b[m]
        at += count
    return match_kernels.similarity_of_samples(source, target, degenerate_spread, min_scale)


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
def _stores(sides: _Sides, capacity: int) -> tuple[_Solutions, _Fits]:
    """Empty :class:`_Solutions` and :class:`_Fits` for ``capacity`` matchings of ``sides``."""
    count_a, count_b = sides.segment_counts_a.shape[0], sides.segment_counts_b.shape[0]
    size = min(count_a, count_b)
    solved = _Solutions(np.empty((capacity, 4)), np.empty((capacity, count_a, count_b)),
                        np.empty((capacity, count_a, count_b), dtype=np.bool_),
                        np.empty((capacity, size), dtype=np.int64),
                        np.empty((capacity, size), dtype=np.int64), np.empty(capacity),
                        np.zeros(1, dtype=np.int64))
    fits = _Fits(np.empty((capacity, size), dtype=np.int64),
                 np.empty((capacity, size), dtype=np.int64),
                 np.empty((capacity, size), dtype=np.bool_), np.empty((capacity, 4)),
                 np.zeros(1, dtype=np.int64))
    return solved, fits


@njit(cache=True, nogil=True)
def _solved(solutions: _Solutions, sides: _Sides, transform: np.ndarray,
            samples_per_segment: int) -> int:
    """The index in ``solutions`` of the matching under ``transform`` ``(4,)`` (equal
    similarities as ``Similarity`` compares them), solved and added when new; −1 when a
    distance or the total is not finite."""
    for k in range(solutions.kept[0]):
        same = True
        for j in range(4):
            same = same and solutions.transforms[k, j] == transform[j]
        if same:
            return k
    finite, distance, flipped, rows, columns, total = _solve(sides, transform,
                                                             samples_per_segment)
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
def _fitted(fits: _Fits, solutions: _Solutions, solution: int, sides: _Sides,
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
    transform = _refit(sides, rows, columns, flipped, samples_per_segment, degenerate_spread,
                       min_scale)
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
def _refined(solved: _Solutions, fits: _Fits, sides: _Sides, transform: np.ndarray,
             rounds: int, samples_per_segment: int, degenerate_spread: float,
             min_scale: float) -> tuple[int, np.ndarray]:
    """From ``transform``: match, refit A on the pairs, at most ``rounds`` times, until the
    matching stops changing. Returns the index in ``solved`` of the last matching (−1 when a
    distance was not finite) and the similarity it is under ``(4,)``."""
    current = _solved(solved, sides, transform, samples_per_segment)
    if current < 0:
        return -1, transform
    for _ in range(rounds):
        transform = _fitted(fits, solved, current, sides, samples_per_segment,
                            degenerate_spread, min_scale)
        found = _solved(solved, sides, transform, samples_per_segment)
        if found < 0:
            return -1, transform
        unchanged = _same_matching(solved, found, current)
        current = found
        if unchanged:
            break
    return current, transform


@njit(cache=True, nogil=True)
def _longest_in_order(lengths: np.ndarray, limit: int) -> np.ndarray:
    """Indices of at most ``limit`` longest curves (arc lengths ``(N,)``), in index order."""
    return np.sort(_longest_first(lengths, limit))


@njit(cache=True, nogil=True)
def _subset(flat: np.ndarray, segment_counts: np.ndarray, members: np.ndarray,
            ) -> tuple[np.ndarray, np.ndarray]:
    """The flattened curves ``members`` ``(M,)`` of flattened curves (``(P, 2)``,
    ``(N,)``): their control points ``(P', 2)`` and segment counts ``(M,)``."""
    starts = np.empty(segment_counts.shape[0] + 1, dtype=np.int64)
    starts[0] = 0
    for k in range(segment_counts.shape[0]):
        starts[k + 1] = starts[k] + 3 * segment_counts[k] + 1
    rows = 0
    for k in range(members.shape[0]):
        rows += 3 * segment_counts[members[k]] + 1
    points = np.empty((rows, 2))
    counts = np.empty(members.shape[0], dtype=np.int64)
    at = 0
    for k in range(members.shape[0]):
        member = members[k]
        counts[k] = segment_counts[member]
        for p in range(starts[member], starts[member + 1]):
            points[at, 0], points[at, 1] = flat[p, 0], flat[p, 1]
            at += 1
    return points, counts


@njit(cache=True, nogil=True)
def search_guides(flat_a: np.ndarray, segment_counts_a: np.ndarray, flat_b: np.ndarray,
                  segment_counts_b: np.ndarray, search_limit: int, match_all: bool,
                  trials: int, step_deg: float, hypothesis_curves: int,
                  hypothesis_samples: int, scoring_curves: int, refined: int, rounds: int,
                  samples_per_segment: int, table_limit: int, degenerate_spread: float,
                  min_scale: float,
                  ) -> tuple[int, np.ndarray, float, np.ndarray, np.ndarray, np.ndarray,
                             np.ndarray, np.ndarray, np.ndarray]:
    """``similarity.match_guides``: which guideline of ``a`` goes with which of ``b`` (at least
    one each) and the similarity A between them, from the normalisation to the refined
    winner.

    Args:
        flat_a, segment_counts_a: key i's guidelines, flattened (``(P, 2)``, ``(Na,)``).
        flat_b, segment_counts_b: key j's, the same.
        search_limit: at most this many longest curves per side are searched.
        match_all: whether the winner is refined and matched on every curve (otherwise on
            the searched curves only).
        trials: trial rotations ``k·step_deg`` (degrees), ``k < trials``.
        hypothesis_curves: longest curves per side proposing single-pair hypotheses.
        hypothesis_samples: samples per curve scoring trials and hypotheses.
        scoring_curves: longest curves per side scoring the hypotheses.
        refined: best trials, and best hypotheses, refined and compared.
        rounds: most match → fit rounds of the winner.
        samples_per_segment: Eq. (1)'s samples per cubic segment.
        table_limit: most complex samples held in tables for the distance passes; beyond
            it the curves are sampled level by level at each pass (the same values).
        degenerate_spread, min_scale: the similarity fit's constants.

    Returns:
        the status (:data:`SEARCHED`, or :data:`NOT_COVERED` when a control point or a
        distance is not finite; the rest is then meaningless), A as ``(scale, angle, tx,
        ty)`` ``(4,)``, the winning trial angle in degrees (NaN for a single-pair
        hypothesis), the indices of the curves of ``a`` and of ``b`` the final matching is
        over (``(Ma,)``, ``(Mb,)``, increasing), the pairs' rows and columns into those
        ``(min(Ma, Mb),)`` by row, and Eq. (1) distances (canvas units) and reversed flags
        ``(Ma, Mb)`` under A.
    """
    nothing = np.zeros(0, dtype=np.int64)
    failed = (NOT_COVERED, np.zeros(4), 0.0, nothing, nothing, nothing, nothing,
              np.zeros((0, 0)), np.zeros((0, 0), dtype=np.bool_))
    for p in range(flat_a.shape[0]):
        if not (math.isfinite(flat_a[p, 0]) and math.isfinite(flat_a[p, 1])):
            return failed
    for p in range(flat_b.shape[0]):
        if not (math.isfinite(flat_b[p, 0]) and math.isfinite(flat_b[p, 1])):
            return failed
    batch_a, lengths_a = warp_kernels._batch(flat_a, segment_counts_a)
    batch_b, lengths_b = warp_kernels._batch(flat_b, segment_counts_b)
    chosen_a = _longest_in_order(lengths_a, search_limit)
    chosen_b = _longest_in_order(lengths_b, search_limit)
    whole_a = chosen_a.shape[0] == segment_counts_a.shape[0]
    whole_b = chosen_b.shape[0] == segment_counts_b.shape[0]
    if whole_a:
        search_a, search_lengths_a = batch_a, lengths_a
    else:
        subset_flat_a, subset_counts_a = _subset(flat_a, segment_counts_a, chosen_a)
        search_a, search_lengths_a = warp_kernels._batch(subset_flat_a, subset_counts_a)
    if whole_b:
        search_b, search_lengths_b = batch_b, lengths_b
    else:
        subset_flat_b, subset_counts_b = _subset(flat_b, segment_counts_b, chosen_b)
        search_b, search_lengths_b = warp_kernels._batch(subset_flat_b, subset_counts_b)
    # the normalisation reads every curve's control points
    centre_ax, centre_ay, size_a = _centre_and_size(flat_a)
    centre_bx, centre_by, size_b = _centre_and_size(flat_b)
    scale = size_b / size_a if size_a > 0.0 and size_b > 0.0 else 1.0
    normalise_a = (scale, 0.0, -scale * centre_ax, -scale * centre_ay)
    back_from_b = _inverse((1.0, 0.0, -centre_bx, -centre_by))
    za = curve_kernels.sample_curves(search_a[0], search_a[1], search_a[2], search_a[3],
                                      search_a[4], np.arange(search_a[3].shape[0]),
                                      hypothesis_samples)
    zb = curve_kernels.sample_curves(search_b[0], search_b[1], search_b[2], search_b[3],
                                      search_b[4], np.arange(search_b[3].shape[0]),
                                      hypothesis_samples)
    # the trial rotations
    starts = np.empty((trials, 4))
    factors = np.empty(trials, dtype=np.complex128)
    shifts = np.empty(trials, dtype=np.complex128)
    for k in range(trials):
        angle = (step_deg * k) * (math.pi / 180.0)
        start = _compose(back_from_b, _compose((1.0, angle, 0.0, 0.0), normalise_a))
        starts[k, 0], starts[k, 1], starts[k, 2], starts[k, 3] = start
        factors[k], shifts[k] = warp_kernels._placement(start[0], start[1], start[2],
                                                         start[3])
    best_trials = match_kernels.best_placements(za, zb, factors, shifts, refined)
    # the single-pair hypotheses
    scored_a = _rows(za, _longest_first(search_lengths_a, scoring_curves))
    scored_b = _rows(zb, _longest_first(search_lengths_b, scoring_curves))
    pair_factors, pair_shifts = pair_hypotheses(scored_a, scored_b, hypothesis_curves,
                                                degenerate_spread, min_scale)
    if pair_factors.shape[0] > 0:
        best_pairs = match_kernels.best_placements(scored_a, scored_b, pair_factors,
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
    searched = _sides(search_a, search_b, samples_per_segment, table_limit)
    solved, fits = _stores(searched, 2 * candidates + rounds + 1)
    first = np.empty(candidates, dtype=np.int64)
    for c in range(candidates):
        first[c] = _solved(solved, searched, transforms[c], samples_per_segment)
        if first[c] < 0:
            return failed
    second = np.empty(candidates, dtype=np.int64)
    for c in range(candidates):
        refitted = _fitted(fits, solved, first[c], searched, samples_per_segment,
                           degenerate_spread, min_scale)
        second[c] = _solved(solved, searched, refitted, samples_per_segment)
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
    # the winner refined, on every curve when asked and some were left out of the search
    if match_all and not (whole_a and whole_b):
        final = _sides(batch_a, batch_b, samples_per_segment, table_limit)
        solved, fits = _stores(final, rounds + 2)
        chosen_a = np.arange(segment_counts_a.shape[0])
        chosen_b = np.arange(segment_counts_b.shape[0])
    else:
        final = searched
    current, transform = _refined(solved, fits, final, transform, rounds,
                                  samples_per_segment, degenerate_spread, min_scale)
    if current < 0:
        return failed
    return (SEARCHED, transform, best_angle, chosen_a, chosen_b, solved.rows[current].copy(),
            solved.columns[current].copy(), solved.distances[current].copy(),
            solved.flipped[current].copy())
