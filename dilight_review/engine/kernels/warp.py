"""The alignment of a layer's keys (sections 4.2 and 5.3): the warp M and its refinement
rounds, and, for a layer without guidelines, the alternation of similarity and warp fits.

A round carries key i's final art by M∘A (refitted under M), finds the sure pairs (each
curve's nearest by centroid, Eq. (1) for those, mutual nearest under the automatic cut) and
fits M (and, without guidelines, A) again on their samples; a whole loop is one call, the
layer's curves kept flattened between rounds, calling :mod:`.curves` and :mod:`.mffd` for
sampling, distances, refitting and the multilevel fit (``docs/architecture.md``).

Curves are passed as ``flat`` ``(P, 2)`` control points, curve ``k`` being the next
``3·segment_counts[k] + 1`` rows (:func:`flatten`); a batch (``batch_*``) is the tuple
``curves.flatten_curves`` returns without the lengths. A warp is its lattice's
``origin_x, origin_y, spacing, control`` (``control`` ``(my + 3, mx + 3, 2)``), with
``has_warp`` false for none. Settings come from the engine as arguments
(:class:`RoundSettings`; compiled code would otherwise freeze their values in its cache).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from dilight_review.engine.kernels import cache
from dilight_review.engine.kernels import curves as curve_kernels
from dilight_review.engine.kernels import matching as match_kernels
from dilight_review.engine.kernels import mffd as mffd_kernels
from dilight_review.engine.kernels.interface import RoundSettings

cache.install()

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
#: Flattened curves as the sampling kernels take them: segments ``(S, 4, 2)``, the global
#: parameter at each segment's end ``(S,)``, each curve's first segment ``(N,)``, segment
#: count ``(N,)`` and first point ``(N, 2)``.
Batch = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@njit(cache=True, nogil=True)
def _nan_max(first: float, second: float) -> float:
    """``np.maximum``: NaN when either is."""
    if first != first or second != second:
        return math.nan
    return first if first >= second else second


@njit(cache=True, nogil=True)
def _first_max(first: float, second: float) -> float:
    """Python's ``max(first, second)``: ``second`` only when greater."""
    return second if second > first else first


@njit(cache=True, nogil=True)
def _first_min(first: float, second: float) -> float:
    """Python's ``min(first, second)``: ``second`` only when smaller."""
    return second if second < first else first


@njit(cache=True, nogil=True)
def _order_statistic(values: np.ndarray, rank: int) -> float:
    """The ``rank``-th smallest of ``values`` ``(N,)`` (no NaN), reordering ``values`` in
    place (quickselect, middle pivot)."""
    low, high = 0, values.shape[0] - 1
    while low < high:
        pivot = values[(low + high) // 2]
        left, right = low, high
        while left <= right:
            while values[left] < pivot:
                left += 1
            while values[right] > pivot:
                right -= 1
            if left <= right:
                values[left], values[right] = values[right], values[left]
                left += 1
                right -= 1
        if rank <= right:
            high = right
        elif rank >= left:
            low = left
        else:
            break
    return values[rank]


@njit(cache=True, nogil=True)
def median_cut(distances: np.ndarray, floor: float, median_factor: float,
               min_cut_floors: float) -> tuple[bool, float]:
    """The automatic cut of the final-art matching (section 4.3): ``(False, 0)`` for fewer
    than two distances ``(P,)``, else ``(True, max(median_factor · median, min_cut_floors ·
    floor))`` (NaN when a distance is)."""
    count = distances.shape[0]
    if count < 2:
        return False, 0.0
    for k in range(count):
        if distances[k] != distances[k]:
            return True, _first_max(median_factor * math.nan, min_cut_floors * floor)
    scratch = distances.copy()
    upper = _order_statistic(scratch, count // 2)
    if count % 2:
        median = -0.0 + upper
    else:
        lower = _order_statistic(scratch[:count // 2], count // 2 - 1)
        median = (-0.0 + lower + upper) / 2.0
    return True, _first_max(median_factor * median, min_cut_floors * floor)


@njit(cache=True, nogil=True)
def _placement(scale: float, angle: float, tx: float, ty: float) -> tuple[complex, complex]:
    """The sampler placement ``z ↦ factor·z + shift`` of a similarity (as
    ``Curves.placed_batch``: ``scale · complex(cos, sin)`` multiplied out as Python
    multiplies a float by a complex number)."""
    cosine, sine = math.cos(angle), math.sin(angle)
    return (complex(scale * cosine - 0.0 * sine, scale * sine + 0.0 * cosine),
            complex(tx, ty))


@njit(cache=True, nogil=True)
def _move(points: np.ndarray, scale: float, angle: float, tx: float, ty: float) -> np.ndarray:
    """``Similarity(scale, angle, tx, ty).apply`` of points ``(P, 2)``: ``(P, 2)``."""
    c, s = scale * math.cos(angle), scale * math.sin(angle)
    moved = np.empty_like(points)
    for p in range(points.shape[0]):
        x, y = points[p, 0], points[p, 1]
        moved[p, 0] = c * x - s * y + tx
        moved[p, 1] = s * x + c * y + ty
    return moved


@njit(cache=True, nogil=True)
def point_bounds(points: np.ndarray) -> tuple[float, float, float, float]:
    """``min``/``max`` over the rows of ``points`` ``(P, 2)``, ``P ≥ 1``, NaN-propagating
    as numpy's: ``(min_x, min_y, max_x, max_y)``."""
    low_x, low_y = points[0, 0], points[0, 1]
    high_x, high_y = low_x, low_y
    for p in range(1, points.shape[0]):
        low_x = -_nan_max(-low_x, -points[p, 0])
        low_y = -_nan_max(-low_y, -points[p, 1])
        high_x = _nan_max(high_x, points[p, 0])
        high_y = _nan_max(high_y, points[p, 1])
    return low_x, low_y, high_x, high_y


@njit(cache=True, nogil=True)
def _union(box: np.ndarray, low_x: float, low_y: float, high_x: float, high_y: float) -> None:
    """The union of ``box`` ``(4,)`` (updated in place) and another box."""
    box[0] = _first_min(box[0], low_x)
    box[1] = _first_min(box[1], low_y)
    box[2] = _first_max(box[2], high_x)
    box[3] = _first_max(box[3], high_y)


@njit(cache=True, nogil=True)
def _batch(flat: np.ndarray, segment_counts: np.ndarray) -> tuple[Batch, np.ndarray]:
    """``Curves.batch`` of flattened curves: (segments, ends, first segment, segment counts,
    first points) and the arc lengths ``(N,)``."""
    segments, ends, first_segment, first_points, lengths = curve_kernels.flatten_curves(
        flat, segment_counts)
    return (segments, ends, first_segment, segment_counts, first_points), lengths


@njit(cache=True, nogil=True)
def centroids(segments: np.ndarray, ends: np.ndarray, first_segment: np.ndarray,
              segment_counts: np.ndarray, first_points: np.ndarray,
              samples_per_segment: int, max_samples: int) -> np.ndarray:
    """The centroids of a batch's curves: each curve's mean of ``m`` uniform samples,
    ``m = min(samples_per_segment · max(largest segment count, 1), max_samples)``:
    ``(N, 2)``."""
    curves = segment_counts.shape[0]
    result = np.zeros((curves, 2))
    if curves == 0:
        return result
    largest = 1
    for k in range(curves):
        largest = max(largest, segment_counts[k])
    count = min(samples_per_segment * largest, max_samples)
    samples = np.empty(count, dtype=np.complex128)
    for k in range(curves):
        curve_kernels._sample_curve(segments, ends, first_segment, segment_counts,
                                     first_points, k, count, samples)
        mean = samples.sum() / count
        result[k, 0], result[k, 1] = mean.real, mean.imag
    return result


@njit(cache=True, nogil=True)
def fit_similarity(source: np.ndarray, target: np.ndarray, degenerate_spread: float,
                   min_scale: float) -> tuple[float, float, float, float]:
    """The least-squares similarity (Eq. 2, unit weights) of points ``(P, 2)`` onto
    ``(P, 2)``: ``(scale, angle, tx, ty)``; the identity for no points, a translation when
    the source points all coincide (spread under ``degenerate_spread``), a scale never
    below ``min_scale``."""
    count = source.shape[0]
    if count == 0:
        return 1.0, 0.0, 0.0, 0.0
    zx = np.empty(count, dtype=np.complex128)
    zy = np.empty(count, dtype=np.complex128)
    for p in range(count):
        zx[p] = complex(source[p, 0], source[p, 1])
        zy[p] = complex(target[p, 0], target[p, 1])
    fitted = match_kernels.similarity_of_samples(zx, zy, degenerate_spread, min_scale)
    return fitted[0], fitted[1], fitted[2], fitted[3]


@njit(cache=True, nogil=True)
def _fit_warp(source: np.ndarray, target: np.ndarray, has_bounds: bool, bounds: np.ndarray,
              settings: RoundSettings):
    """M carrying points ``(P, 2)``, ``P ≥ 1``, onto ``(P, 2)``: the MFFD
    over ``bounds`` ``(4,)`` (when ``has_bounds``) and the points; ``(origin_x, origin_y,
    spacing, control, levels, residual)``."""
    low_x, low_y, high_x, high_y = point_bounds(source)
    domain = np.array([low_x, low_y, high_x, high_y])
    if has_bounds:
        domain[:] = bounds
        _union(domain, low_x, low_y, high_x, high_y)
    low_x, low_y, high_x, high_y = point_bounds(target)
    _union(domain, low_x, low_y, high_x, high_y)
    domain_side = _first_max(domain[2] - domain[0], domain[3] - domain[1])
    min_spacing = domain_side / 2 ** (settings.levels - 1) if domain_side > 0.0 else 0.0
    corners = np.empty((2, 2))
    corners[0, 0], corners[0, 1], corners[1, 0], corners[1, 1] = (domain[0], domain[1],
                                                                  domain[2], domain[3])
    low_x, low_y, high_x, high_y = mffd_kernels.bounding_box(source, target, corners)
    extent = high_x - low_x if (high_x - low_x != high_x - low_x
                                or high_x - low_x >= high_y - low_y) else high_y - low_y
    if not extent > 0.0:
        extent = 1.0
    low_x, low_y = low_x - settings.margin * extent, low_y - settings.margin * extent
    high_x, high_y = high_x + settings.margin * extent, high_y + settings.margin * extent
    side = high_x - low_x if (high_x - low_x != high_x - low_x
                              or high_x - low_x >= high_y - low_y) else high_y - low_y
    cells_x = max(1, math.ceil((high_x - low_x) / side - 1e-9))
    cells_y = max(1, math.ceil((high_y - low_y) / side - 1e-9))
    values = np.empty_like(source)
    for p in range(source.shape[0]):
        values[p, 0] = target[p, 0] - source[p, 0]
        values[p, 1] = target[p, 1] - source[p, 1]
    control, spacing, levels, residual, _ = mffd_kernels.fit_levels(
        source, values, low_x, low_y, side, cells_x, cells_y, settings.levels,
        settings.relative_tolerance * side, min_spacing, settings.check_local,
        settings.min_jacobian, settings.damping_steps)
    return low_x, low_y, spacing, control, levels, residual


@njit(cache=True, nogil=True)
def _carry(moved: np.ndarray, segment_counts: np.ndarray, has_warp: bool, origin_x: float,
           origin_y: float, spacing: float, control: np.ndarray,
           settings: RoundSettings) -> tuple[np.ndarray, np.ndarray]:
    """Flattened curves (already moved by A) under a warp
    (unchanged without one): the carried curves flattened and their segment counts."""
    curves = segment_counts.shape[0]
    if not has_warp:
        return moved, segment_counts
    with_segments = 0
    rows = 0
    for k in range(curves):
        if segment_counts[k] > 0:
            with_segments += 1
            rows += 3 * segment_counts[k] + 1
    chosen = np.empty((rows, 2))
    sizes = np.empty(with_segments, dtype=np.int64)
    at, row, member = 0, 0, 0
    for k in range(curves):
        size = 3 * segment_counts[k] + 1
        if segment_counts[k] > 0:
            chosen[row:row + size] = moved[at:at + size]
            sizes[member] = size
            row += size
            member += 1
        at += size
    refitted, offsets = mffd_kernels.refit_through_warp(
        chosen, sizes, settings.fit_basis, settings.fit_solve, settings.refit_limit,
        settings.refit_depth, origin_x, origin_y, spacing, control)
    carried = np.empty((refitted.shape[0] + curves - with_segments, 2))
    carried_counts = np.empty(curves, dtype=np.int64)
    at, row, member = 0, 0, 0
    for k in range(curves):
        if segment_counts[k] > 0:
            size = offsets[member + 1] - offsets[member]
            carried[row:row + size] = refitted[offsets[member]:offsets[member + 1]]
            carried_counts[k] = (size - 1) // 3
            member += 1
            at += 3 * segment_counts[k] + 1
        else:
            mffd_kernels._displace_into(moved[at:at + 1], origin_x, origin_y, spacing,
                                         control, True, carried[row:row + 1])
            carried_counts[k] = 0
            size = 1
            at += 1
        row += size
    return carried, carried_counts


@njit(cache=True, nogil=True)
def _sample_table(segments: np.ndarray, ends: np.ndarray, first_segment: np.ndarray,
                  segment_counts: np.ndarray, first_points: np.ndarray, factor: complex,
                  shift: complex, used: np.ndarray, level_counts: np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples of the curves at the counts they are used at: curve ``k`` at
    ``level_counts[l]`` points where ``used[k, l]``, placed by ``z ↦ factor·z + shift``.

    Returns the samples of all, one after the other ``(Σ,)``, where each starts
    ``(N, L)`` (−1 where unused), and their means ``(N, L)``.
    """
    curves, levels = used.shape
    starts = np.full((curves, levels), -1, dtype=np.int64)
    total = 0
    for k in range(curves):
        for level in range(levels):
            if used[k, level]:
                starts[k, level] = total
                total += level_counts[level]
    samples = np.empty(total, dtype=np.complex128)
    means = np.zeros((curves, levels), dtype=np.complex128)
    for k in range(curves):
        for level in range(levels):
            start = starts[k, level]
            if start < 0:
                continue
            count = level_counts[level]
            row = samples[start:start + count]
            curve_kernels._sample_curve(segments, ends, first_segment, segment_counts,
                                         first_points, k, count, row)
            mean = 0.0 + 0.0j
            for m in range(count):
                row[m] = factor * row[m] + shift
                mean += row[m]
            means[k, level] = mean / count
    return samples, starts, means


#: A pair whose sample means are farther apart than a row's best distance found so far by
#: more than this fraction cannot be that row's nearest (Eq. (1) is at least the gap of the
#: means); the margin keeps rounding from deciding it.
GAP_MARGIN = 1e-9


@njit(cache=True, nogil=True)
def mutual_nearest_pairs(batch_a: Batch, factor_a: complex, shift_a: complex,
                         batch_b: Batch, rows: np.ndarray, columns: np.ndarray,
                         samples_per_segment: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``curve_kernels.mutual_nearest`` of the pairs ``(a[rows[p]], b[columns[p]])``
    ``(P,)`` (sorted by row) under Eq. (1), ``a`` placed by ``z ↦ factor_a·z + shift_a``,
    without the distances that cannot matter.

    Eq. (1) is at least the gap between the two curves' sample means, so a row's pairs are
    tried nearest means first and one whose gap exceeds the row's best distance so far is
    left out: it is not the row's nearest. A column holding a row's nearest then gets every
    pair left out whose gap could undercut that distance, so each column's minimum is exact
    wherever the mutual test reads it. The chosen pairs are exactly those of the full
    computation (ties included).

    Returns the chosen pairs' indices ``(K,)`` by row, and the distances and reversed flags
    ``(P,)`` (∞ and false where left out).
    """
    pairs = rows.shape[0]
    distance = np.full(pairs, np.inf)
    flipped = np.zeros(pairs, dtype=np.bool_)
    segment_counts_a, segment_counts_b = batch_a[3], batch_b[3]
    count_a, count_b = segment_counts_a.shape[0], segment_counts_b.shape[0]
    if pairs == 0:
        return np.zeros(0, dtype=np.int64), distance, flipped
    largest = 1
    for p in range(pairs):
        largest = max(largest, segment_counts_a[rows[p]], segment_counts_b[columns[p]])
    level_of = np.full(largest + 1, -1, dtype=np.int64)
    pair_level = np.empty(pairs, dtype=np.int64)
    levels = 0
    for p in range(pairs):
        size = max(segment_counts_a[rows[p]], segment_counts_b[columns[p]], 1)
        if level_of[size] < 0:
            level_of[size] = levels
            levels += 1
        pair_level[p] = level_of[size]
    level_counts = np.empty(levels, dtype=np.int64)
    for size in range(largest + 1):
        if level_of[size] >= 0:
            level_counts[level_of[size]] = samples_per_segment * size
    used_a = np.zeros((count_a, levels), dtype=np.bool_)
    used_b = np.zeros((count_b, levels), dtype=np.bool_)
    for p in range(pairs):
        used_a[rows[p], pair_level[p]] = True
        used_b[columns[p], pair_level[p]] = True
    samples_a, starts_a, means_a = _sample_table(*batch_a, factor_a, shift_a, used_a,
                                                 level_counts)
    samples_b, starts_b, means_b = _sample_table(*batch_b, 1.0 + 0.0j, 0.0j, used_b,
                                                 level_counts)
    gap = np.empty(pairs)
    for p in range(pairs):
        between = means_a[rows[p], pair_level[p]] - means_b[columns[p], pair_level[p]]
        gap[p] = math.sqrt(between.real * between.real + between.imag * between.imag)
    known = np.zeros(pairs, dtype=np.bool_)
    best_row = np.full(count_a, np.inf)
    first = 0
    while first < pairs:
        last = first + 1
        while last < pairs and rows[last] == rows[first]:
            last += 1
        best = np.inf
        for p in first + match_kernels.stable_order(gap[first:last]):
            if gap[p] * (1.0 - GAP_MARGIN) > best:
                continue
            _known_pair(samples_a, starts_a, means_a, samples_b, starts_b, means_b, rows,
                        columns, pair_level, level_counts, p, distance, flipped, known)
            best = min(best, distance[p])
        best_row[rows[first]] = best
        first = last
    # the largest row-nearest distance in each column, then whatever could undercut it
    column_needs = np.full(count_b, -np.inf)
    for p in range(pairs):
        if known[p] and distance[p] <= best_row[rows[p]]:
            column_needs[columns[p]] = max(column_needs[columns[p]], distance[p])
    for p in range(pairs):
        if not known[p] and not gap[p] * (1.0 - GAP_MARGIN) > column_needs[columns[p]]:
            _known_pair(samples_a, starts_a, means_a, samples_b, starts_b, means_b, rows,
                        columns, pair_level, level_counts, p, distance, flipped, known)
    return (curve_kernels.mutual_nearest(rows, columns, distance, count_a, count_b),
            distance, flipped)


@njit(cache=True, nogil=True)
def _known_pair(samples_a: np.ndarray, starts_a: np.ndarray, means_a: np.ndarray,
                samples_b: np.ndarray, starts_b: np.ndarray, means_b: np.ndarray,
                rows: np.ndarray, columns: np.ndarray, pair_level: np.ndarray,
                level_counts: np.ndarray, p: int, distance: np.ndarray, flipped: np.ndarray,
                known: np.ndarray) -> None:
    """Eq. (1) of pair ``p`` from the sample tables, into ``distance``, ``flipped`` and
    ``known``."""
    r, c, level = rows[p], columns[p], pair_level[p]
    count = level_counts[level]
    start_a, start_b = starts_a[r, level], starts_b[c, level]
    distance[p], flipped[p] = curve_kernels._pair_distance_rows(
        samples_a[start_a:start_a + count], samples_b[start_b:start_b + count], count,
        means_a[r, level], means_b[c, level])
    known[p] = True


@njit(cache=True, nogil=True)
def _sure_pairs(batch_a: Batch, factor_a: complex, shift_a: complex,
                centroids_a: np.ndarray, batch_b: Batch, centroids_b: np.ndarray, floor: float,
                both_ways: bool, settings: RoundSettings,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs a transform can be fitted on, of ``a`` placed by ``z ↦ factor_a·z +
    shift_a`` against ``b`` (both non-empty): each curve of ``a`` compared (Eq. 1) with its
    ``settings.neighbours`` nearest of ``b`` by centroid (and, when ``both_ways``, each of
    ``b`` with its nearest of ``a``); the pairs whose curves are each other's nearest among
    those, under the automatic cut of their distances. Rows, columns and reversed flags
    ``(P,)``."""
    count_a, count_b = centroids_a.shape[0], centroids_b.shape[0]
    rows, columns = curve_kernels.nearest_pairs(
        centroids_a, centroids_b, min(settings.neighbours, count_b),
        min(settings.neighbours, count_a) if both_ways else 0)
    chosen, distances, flipped = mutual_nearest_pairs(batch_a, factor_a, shift_a, batch_b,
                                                      rows, columns,
                                                      settings.samples_per_segment)
    has_cut, cut = median_cut(distances[chosen], floor, settings.median_factor,
                              settings.min_cut_floors)
    if has_cut:
        chosen = chosen[distances[chosen] <= cut]
    return rows[chosen], columns[chosen], flipped[chosen]


@njit(cache=True, nogil=True)
def _same_pairs(rows: np.ndarray, columns: np.ndarray, previous_rows: np.ndarray,
                previous_columns: np.ndarray) -> bool:
    """Whether two pair lists ``(P,)`` and ``(Q,)`` are the same, in the same order."""
    if rows.shape[0] != previous_rows.shape[0]:
        return False
    for p in range(rows.shape[0]):
        if rows[p] != previous_rows[p] or columns[p] != previous_columns[p]:
            return False
    return True


@njit(cache=True, nogil=True)
def _grouped_by_count(counts: np.ndarray) -> np.ndarray:
    """Indices that sort non-negative integers ``counts`` ``(P,)``, equal counts in index
    order (a counting sort)."""
    if counts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.zeros(counts.max() + 2, dtype=np.int64)
    for count in counts:
        starts[count + 1] += 1
    for value in range(1, starts.shape[0]):
        starts[value] += starts[value - 1]
    order = np.empty(counts.shape[0], dtype=np.int64)
    for k in range(counts.shape[0]):
        order[starts[counts[k]]] = k
        starts[counts[k]] += 1
    return order


@njit(cache=True, nogil=True)
def _pair_samples(batch_a: Batch, factor_a: complex, shift_a: complex,
                  batch_b: Batch, rows: np.ndarray, columns: np.ndarray, flipped: np.ndarray,
                  counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``counts[p]`` samples of each pair ``(a[rows[p]], b[columns[p]])`` ``(P,)``, pairs
    grouped by count (stable), ``a`` placed by ``z ↦ factor_a·z + shift_a``: ``(Σ, 2)``
    points of ``a`` and their partners on ``b``."""
    order = _grouped_by_count(counts)
    return curve_kernels.paired_samples(*batch_a, factor_a, shift_a, *batch_b, 1.0 + 0.0j,
                                         0.0j, rows[order], columns[order], counts[order],
                                         flipped[order])


@njit(cache=True, nogil=True)
def _eq1_counts(segment_counts_a: np.ndarray, segment_counts_b: np.ndarray, rows: np.ndarray,
                columns: np.ndarray, samples_per_segment: int) -> np.ndarray:
    """Eq. (1)'s sample count ``samples_per_segment · max(n_a, n_b, 1)`` of each pair."""
    counts = np.empty(rows.shape[0], dtype=np.int64)
    for p in range(rows.shape[0]):
        counts[p] = samples_per_segment * max(segment_counts_a[rows[p]],
                                              segment_counts_b[columns[p]], 1)
    return counts


@njit(cache=True, nogil=True)
def guide_pair_samples(flat_a: np.ndarray, segment_counts_a: np.ndarray, flat_b: np.ndarray,
                       segment_counts_b: np.ndarray, rows: np.ndarray, columns: np.ndarray,
                       flipped: np.ndarray, spacing: float, samples_per_segment: int,
                       count_step: int, max_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples of flattened curve pairs: the pairs ``(a[rows[p]],
    b[columns[p]])`` ``(P,)`` sampled about ``spacing`` apart along the longer curve (at
    least Eq. (1)'s count, in multiples of ``count_step``, at most ``max_samples``; Eq.
    (1)'s count when ``spacing`` is 0): ``(Σ, 2)`` points of ``a`` and of ``b``."""
    batch_a, lengths_a = _batch(flat_a, segment_counts_a)
    batch_b, lengths_b = _batch(flat_b, segment_counts_b)
    counts = _eq1_counts(segment_counts_a, segment_counts_b, rows, columns, samples_per_segment)
    if spacing > 0.0:
        for p in range(rows.shape[0]):
            length = _nan_max(lengths_a[rows[p]], lengths_b[columns[p]])
            wanted = math.ceil(length / spacing) + 1
            wanted = count_step * math.ceil(wanted / count_step)
            counts[p] = min(max(max(counts[p], wanted), 1), max_samples)
    return _pair_samples(batch_a, 1.0 + 0.0j, 0.0j, batch_b, rows, columns, flipped, counts)


@njit(cache=True, nogil=True)
def guide_fit(guides_a: np.ndarray, guide_counts_a: np.ndarray, guides_b: np.ndarray,
              guide_counts_b: np.ndarray, guide_rows: np.ndarray, guide_columns: np.ndarray,
              guide_flipped: np.ndarray, domain: np.ndarray, scale: float, angle: float,
              tx: float, ty: float, settings: RoundSettings, count_step: int,
              max_guide_samples: int):
    """M fitted on the matched guidelines alone (section 4.2).

    Args:
        guides_a: key i's guidelines (after the parent's similarity), flattened, at least
            one; guides_b: key j's.
        guide_rows, guide_columns, guide_flipped: the guideline pairs ``(G,)``.
        domain: the drawings' ``(min_x, min_y, max_x, max_y)`` ``(4,)`` (key j's drawing and
            key i's art after A): the lattice covers it.
        scale, angle, tx, ty: A.
        count_step, max_guide_samples: guideline pairs are sampled about one finest lattice
            cell apart, at least Eq. (1)'s count, in multiples of ``count_step``, at most
            ``max_guide_samples``.

    Returns:
        ``(has_warp, origin_x, origin_y, spacing, control, levels, residual, guide_source,
        guide_target)``: M (``has_warp`` false for none) and the guideline samples
        ``(S, 2)`` it was fitted on (after A) and their partners.
    """
    moved_guides = _move(guides_a, scale, angle, tx, ty)
    covered = domain.copy()
    low_x, low_y, high_x, high_y = point_bounds(moved_guides)
    _union(covered, low_x, low_y, high_x, high_y)
    side = _first_max(covered[2] - covered[0], covered[3] - covered[1])
    guide_source, guide_target = guide_pair_samples(
        moved_guides, guide_counts_a, guides_b, guide_counts_b, guide_rows, guide_columns,
        guide_flipped, side / 2 ** (settings.levels - 1) if side > 0.0 else 0.0,
        settings.samples_per_segment, count_step, max_guide_samples)
    has_warp = guide_source.shape[0] > 0
    origin_x, origin_y, spacing, residual, levels = 0.0, 0.0, 1.0, 0.0, 0
    control = np.zeros((4, 4, 2))
    if has_warp:
        origin_x, origin_y, spacing, control, levels, residual = _fit_warp(
            guide_source, guide_target, True, domain, settings)
    return (has_warp, origin_x, origin_y, spacing, control, levels, residual, guide_source,
            guide_target)


@njit(cache=True, nogil=True)
def guide_rounds(guides_a: np.ndarray, guide_counts_a: np.ndarray,
                 guides_b: np.ndarray, guide_counts_b: np.ndarray, guide_rows: np.ndarray,
                 guide_columns: np.ndarray, guide_flipped: np.ndarray, art_a: np.ndarray,
                 segment_counts_a: np.ndarray, art_b: np.ndarray, segment_counts_b: np.ndarray,
                 both_ways: bool, domain: np.ndarray, scale: float, angle: float,
                 tx: float, ty: float, floor: float, settings: RoundSettings,
                 count_step: int, max_guide_samples: int, start_source: np.ndarray,
                 start_target: np.ndarray):
    """M from the matched guidelines (:func:`guide_fit`), then refitted with the sure
    final-art pairs until they settle (``settings.rounds`` at most).

    Args:
        guides_a, guide_counts_a, guides_b, guide_counts_b, guide_rows, guide_columns,
        guide_flipped, domain, scale, angle, tx, ty, count_step, max_guide_samples: as
            :func:`guide_fit`.
        art_a: the probed final art of key i (after the parent's similarity), flattened, at
            least one curve; art_b: key j's, at least one.
        both_ways: whether key j's curves look for their nearest of key i's too (true when
            every curve of key i is probed).
        floor: the distance floor, canvas units.
        start_source, start_target: point pairs ``(S, 2)`` (after A, and where M should
            carry them) that the first M is fitted on besides the guidelines, not the
            rounds' (``S`` may be 0).

    Returns:
        ``(has_warp, origin_x, origin_y, spacing, control, levels, residual, settled,
        carried, carried_counts)``: M (``has_warp`` false for none) and, when the pairs
        settled (``settled``), the probed art carried by M∘A, flattened.
    """
    (has_warp, origin_x, origin_y, spacing, control, levels, residual, guide_source,
     guide_target) = guide_fit(guides_a, guide_counts_a, guides_b, guide_counts_b,
                               guide_rows, guide_columns, guide_flipped, domain, scale, angle,
                               tx, ty, settings, count_step, max_guide_samples)
    if start_source.shape[0] > 0:
        origin_x, origin_y, spacing, control, levels, residual = _fit_warp(
            np.concatenate((guide_source, start_source)),
            np.concatenate((guide_target, start_target)), True, domain, settings)
        has_warp = True
    moved = _move(art_a, scale, angle, tx, ty)
    factor, shift = _placement(scale, angle, tx, ty)
    batch_a, _ = _batch(art_a, segment_counts_a)
    batch_b, _ = _batch(art_b, segment_counts_b)
    centroids_b = centroids(*batch_b, settings.samples_per_segment,
                            settings.max_centroid_samples)
    previous_rows = np.zeros(0, dtype=np.int64)
    previous_columns = np.zeros(0, dtype=np.int64)
    for round_index in range(settings.rounds):
        carried, carried_counts = _carry(moved, segment_counts_a, has_warp, origin_x,
                                         origin_y, spacing, control, settings)
        batch_c, _ = _batch(carried, carried_counts)
        centroids_c = centroids(*batch_c, settings.samples_per_segment,
                                settings.max_centroid_samples)
        rows, columns, flipped = _sure_pairs(batch_c, 1.0 + 0.0j, 0.0j, centroids_c, batch_b,
                                             centroids_b, floor, both_ways, settings)
        if rows.shape[0] < settings.min_pairs or (round_index > 0 and _same_pairs(
                rows, columns, previous_rows, previous_columns)):
            return (has_warp, origin_x, origin_y, spacing, control, levels, residual, True,
                    carried, carried_counts)
        previous_rows, previous_columns = rows, columns
        counts = _eq1_counts(segment_counts_a, segment_counts_b, rows, columns,
                             settings.samples_per_segment)
        art_source, art_target = _pair_samples(batch_a, factor, shift, batch_b, rows, columns,
                                               flipped, counts)
        source = np.concatenate((guide_source, art_source))
        target = np.concatenate((guide_target, art_target))
        origin_x, origin_y, spacing, control, levels, residual = _fit_warp(
            source, target, True, domain, settings)
        has_warp = True
    return (has_warp, origin_x, origin_y, spacing, control, levels, residual, False,
            np.zeros((0, 2)), np.zeros(0, dtype=np.int64))


@njit(cache=True, nogil=True)
def art_rounds(art_a: np.ndarray, segment_counts_a: np.ndarray,
               art_b: np.ndarray, segment_counts_b: np.ndarray, both_ways: bool,
               has_bounds: bool, bounds: np.ndarray, scale: float, angle: float, tx: float,
               ty: float, floor: float, settings: RoundSettings):
    """A and M of a layer without guidelines (its final art stands in): alternate the sure
    pairs and the fit of A (then A and M) on them.

    Args:
        art_a: the probed final art of key i (after the parent's similarity), flattened, at
            least one curve; art_b: key j's, at least one.
        both_ways: whether key j's curves look for their nearest of key i's too (true when
            every curve of key i is probed).
        has_bounds, bounds: the drawings' ``(min_x, min_y, max_x, max_y)`` ``(4,)``, when
            there is one.
        scale, angle, tx, ty: the first A.
        floor: the distance floor, canvas units.

    Returns:
        ``(scale, angle, tx, ty, has_warp, origin_x, origin_y, spacing, control, levels,
        residual, settled, carried, carried_counts)``: A, M and, when the pairs settled,
        key i's art carried by M∘A, flattened.
    """
    has_warp = False
    origin_x, origin_y, spacing, residual, levels = 0.0, 0.0, 1.0, 0.0, 0
    control = np.zeros((4, 4, 2))
    batch_a, _ = _batch(art_a, segment_counts_a)
    batch_b, _ = _batch(art_b, segment_counts_b)
    base_centroids = centroids(*batch_a, settings.samples_per_segment,
                               settings.max_centroid_samples)
    centroids_b = centroids(*batch_b, settings.samples_per_segment,
                            settings.max_centroid_samples)
    previous_rows = np.zeros(0, dtype=np.int64)
    previous_columns = np.zeros(0, dtype=np.int64)
    with_warp = False
    for iteration in range(settings.rounds):
        if has_warp:
            carried, carried_counts = _carry(_move(art_a, scale, angle, tx, ty),
                                             segment_counts_a, True, origin_x, origin_y,
                                             spacing, control, settings)
            batch_c, _ = _batch(carried, carried_counts)
            centroids_c = centroids(*batch_c, settings.samples_per_segment,
                                    settings.max_centroid_samples)
            rows, columns, flipped = _sure_pairs(batch_c, 1.0 + 0.0j, 0.0j, centroids_c,
                                                 batch_b, centroids_b, floor, both_ways,
                                                 settings)
        else:
            # under A alone: key i's samples and centroids, moved
            carried, carried_counts = art_a, segment_counts_a
            factor, shift = _placement(scale, angle, tx, ty)
            rows, columns, flipped = _sure_pairs(batch_a, factor, shift,
                                                 _move(base_centroids, scale, angle, tx, ty),
                                                 batch_b, centroids_b, floor, both_ways,
                                                 settings)
        if rows.shape[0] == 0:
            break
        if iteration > 0 and _same_pairs(rows, columns, previous_rows, previous_columns):
            if with_warp:
                return (scale, angle, tx, ty, has_warp, origin_x, origin_y, spacing, control,
                        levels, residual, True, carried, carried_counts)
            with_warp = True
        previous_rows, previous_columns = rows, columns
        with_warp = with_warp or iteration >= settings.rounds - 2
        counts = _eq1_counts(segment_counts_a, segment_counts_b, rows, columns,
                             settings.samples_per_segment)
        source, target = _pair_samples(batch_a, 1.0 + 0.0j, 0.0j, batch_b, rows, columns,
                                       flipped, counts)
        scale, angle, tx, ty = fit_similarity(source, target, settings.degenerate_spread,
                                              settings.min_scale)
        if with_warp:
            origin_x, origin_y, spacing, control, levels, residual = _fit_warp(
                _move(source, scale, angle, tx, ty), target, has_bounds, bounds, settings)
            has_warp = True
    return (scale, angle, tx, ty, has_warp, origin_x, origin_y, spacing, control, levels,
            residual, False, np.zeros((0, 2)), np.zeros(0, dtype=np.int64))
