"""Compiled loops behind curve sampling and the distance of Eq. (1).

Every kernel here is a plain loop over small arrays, compiled once per machine by numba
(the compiled code is cached beside this file, or in numba's user cache when that is not
writable). They exist because the engine works on many small curve sets, where a numpy
expression per step costs more in call overhead than the arithmetic itself. Each kernel
computes exactly what the numpy code it replaced computed; sums may round differently in
the last bit.

Curves are passed flattened: ``segments`` ``(S, 4, 2)`` holds every cubic segment of every
curve, curve ``k`` owning rows ``first_segment[k] : first_segment[k] + segment_counts[k]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from dilight_review.engine.kernels import cache

cache.install()

#: Chords per segment when estimating arc length (as ``bezier.LENGTH_SAMPLES_PER_SEGMENT``).
LENGTH_CHORDS = 16


@njit(cache=True, nogil=True)
def flatten_curves(flat: np.ndarray, segment_counts: np.ndarray,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Curves stacked as ``flat`` ``(P, 2)`` (curve ``k`` is the next
    ``3·segment_counts[k] + 1`` rows) as the sampling kernels take them.

    Returns every segment ``(S, 4, 2)``, the global parameter at each segment's end
    (:func:`parameter_ends`, ``(S,)``), each curve's first segment ``(N,)``, first point
    ``(N, 2)`` and arc length ``(N,)``.
    """
    curves = segment_counts.shape[0]
    first_segment = np.zeros(curves, dtype=np.intp)
    first_points = np.empty((curves, 2))
    total = 0
    for k in range(curves):
        first_segment[k] = total
        total += segment_counts[k]
    segments = np.empty((total, 4, 2))
    row = 0
    for k in range(curves):
        first_points[k, 0], first_points[k, 1] = flat[row, 0], flat[row, 1]
        for j in range(segment_counts[k]):
            for p in range(4):
                segments[first_segment[k] + j, p, 0] = flat[row + 3 * j + p, 0]
                segments[first_segment[k] + j, p, 1] = flat[row + 3 * j + p, 1]
        row += 3 * segment_counts[k] + 1
    lengths = segment_lengths(segments)
    totals = np.zeros(curves)
    for k in range(curves):
        for s in range(first_segment[k], first_segment[k] + segment_counts[k]):
            totals[k] += lengths[s]
    return (segments, parameter_ends(lengths, first_segment, segment_counts), first_segment,
            first_points, totals)


@njit(cache=True, nogil=True)
def segment_lengths(segments: np.ndarray) -> np.ndarray:
    """Polyline length through ``LENGTH_CHORDS + 1`` points of each segment ``(S, 4, 2)``;
    returns ``(S,)`` canvas units."""
    count = segments.shape[0]
    lengths = np.zeros(count)
    for s in range(count):
        x0, y0 = segments[s, 0, 0], segments[s, 0, 1]
        x1, y1 = segments[s, 1, 0], segments[s, 1, 1]
        x2, y2 = segments[s, 2, 0], segments[s, 2, 1]
        x3, y3 = segments[s, 3, 0], segments[s, 3, 1]
        total = 0.0
        previous_x, previous_y = x0, y0
        for k in range(1, LENGTH_CHORDS + 1):
            u = k / LENGTH_CHORDS
            v = 1.0 - u
            b0, b1, b2, b3 = v * v * v, 3.0 * v * v * u, 3.0 * v * u * u, u * u * u
            x = b0 * x0 + b1 * x1 + b2 * x2 + b3 * x3
            y = b0 * y0 + b1 * y1 + b2 * y2 + b3 * y3
            total += math.sqrt((x - previous_x) ** 2 + (y - previous_y) ** 2)
            previous_x, previous_y = x, y
        lengths[s] = total
    return lengths


@njit(cache=True, nogil=True)
def parameter_ends(lengths: np.ndarray, first_segment: np.ndarray,
                   segment_counts: np.ndarray) -> np.ndarray:
    """Global parameter at the end of every segment, ``(S,)``, each curve's running sum of
    its shares (``0.999·length/total + 0.001/n``, equal shares for a curve of zero or
    non-finite length), its last segment ending at exactly 1."""
    ends = np.zeros(lengths.shape[0])
    for k in range(first_segment.shape[0]):
        used = segment_counts[k]
        if used == 0:
            continue
        first = first_segment[k]
        total = 0.0
        for s in range(first, first + used):
            total += lengths[s]
        usable = total > 0.0 and math.isfinite(total)
        running = 0.0
        for s in range(first, first + used):
            if usable:
                running += 0.999 * lengths[s] / total + 0.001 / used
            else:
                running += 1.0 / used
            ends[s] = running
        ends[first + used - 1] = 1.0
    return ends


@njit(cache=True, nogil=True)
def _sample_curve(segments: np.ndarray, ends: np.ndarray, first_segment: np.ndarray,
                  segment_counts: np.ndarray, first_points: np.ndarray, k: int, count: int,
                  out: np.ndarray) -> None:
    """Curve ``k`` at ``t = m/(count−1)`` as ``x + iy`` into ``out[:count]``."""
    used = segment_counts[k]
    if used == 0:
        point = complex(first_points[k, 0], first_points[k, 1])
        for m in range(count):
            out[m] = point
        return
    step = 1.0 / (count - 1) if count > 1 else 0.0
    first = first_segment[k]
    last = first + used - 1
    s = first
    for m in range(count):
        t = m * step if m < count - 1 or count == 1 else 1.0
        while s < last and ends[s] <= t:
            s += 1
        low = ends[s - 1] if s > first else 0.0
        width = ends[s] - low
        local = (t - low) / width if width > 0.0 else 0.0
        local = min(max(local, 0.0), 1.0)
        v = 1.0 - local
        b0, b1, b2, b3 = v * v * v, 3.0 * v * v * local, 3.0 * v * local * local, (
            local * local * local)
        x = (b0 * segments[s, 0, 0] + b1 * segments[s, 1, 0] + b2 * segments[s, 2, 0]
             + b3 * segments[s, 3, 0])
        y = (b0 * segments[s, 0, 1] + b1 * segments[s, 1, 1] + b2 * segments[s, 2, 1]
             + b3 * segments[s, 3, 1])
        out[m] = complex(x, y)


@njit(cache=True, nogil=True)
def sample_curves(segments: np.ndarray, ends: np.ndarray, first_segment: np.ndarray,
                  segment_counts: np.ndarray, first_points: np.ndarray, members: np.ndarray,
                  count: int) -> np.ndarray:
    """Curves ``members`` ``(M,)`` at ``t = k/(count−1)`` as ``x + iy``, ``(M, count)``.

    A one-point curve (no segment) is ``count`` copies of its point ``first_points[k]``.
    """
    out = np.empty((members.shape[0], count), dtype=np.complex128)
    for row in range(members.shape[0]):
        _sample_curve(segments, ends, first_segment, segment_counts, first_points,
                      members[row], count, out[row])
    return out


@njit(cache=True, nogil=True)
def _modulus(z: complex) -> float:
    return math.sqrt(z.real * z.real + z.imag * z.imag)


@njit(cache=True, nogil=True)
def _pair_distance(za: np.ndarray, a: int, zb: np.ndarray, b: int, mean_a: complex,
                   mean_b: complex) -> tuple[float, bool]:
    """Eq. (1) between row ``a`` of ``za`` and row ``b`` of ``zb`` (``n`` samples each)."""
    return _pair_distance_rows(za[a], zb[b], za.shape[1], mean_a, mean_b)


@njit(cache=True, nogil=True)
def _means(z: np.ndarray) -> np.ndarray:
    means = np.empty(z.shape[0], dtype=np.complex128)
    for r in range(z.shape[0]):
        total = 0.0 + 0.0j
        for m in range(z.shape[1]):
            total += z[r, m]
        means[r] = total / z.shape[1]
    return means


@njit(cache=True, nogil=True)
def distance_block(za: np.ndarray, zb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (1) for every pair of ``za`` ``(R, n)`` and ``zb`` ``(C, n)``: distances and
    reversed flags, ``(R, C)`` each."""
    rows, columns = za.shape[0], zb.shape[0]
    distance = np.empty((rows, columns))
    flipped = np.empty((rows, columns), dtype=np.bool_)
    mean_a, mean_b = _means(za), _means(zb)
    for r in range(rows):
        for c in range(columns):
            distance[r, c], flipped[r, c] = _pair_distance(za, r, zb, c, mean_a[r], mean_b[c])
    return distance, flipped


@njit(cache=True, nogil=True)
def distance_pairs(za: np.ndarray, zb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (1) for aligned rows, ``za[k]`` against ``zb[k]`` (both ``(P, n)``): ``(P,)``
    distances and reversed flags."""
    pairs = za.shape[0]
    distance = np.empty(pairs)
    flipped = np.empty(pairs, dtype=np.bool_)
    mean_a, mean_b = _means(za), _means(zb)
    for p in range(pairs):
        distance[p], flipped[p] = _pair_distance(za, p, zb, p, mean_a[p], mean_b[p])
    return distance, flipped


@njit(cache=True, nogil=True)
def placement_distances(za: np.ndarray, zb: np.ndarray, factors: np.ndarray,
                        shifts: np.ndarray) -> np.ndarray:
    """Eq. (1) of ``za`` ``(Na, n)`` under each placement ``z ↦ factors[h]·z + shifts[h]``
    against ``zb`` ``(Nb, n)``: distances ``(H, Na, Nb)``."""
    placements, rows, columns = factors.shape[0], za.shape[0], zb.shape[0]
    distance = np.empty((placements, rows, columns))
    moved = np.empty_like(za)
    mean_b = _means(zb)
    for h in range(placements):
        for r in range(rows):
            for m in range(za.shape[1]):
                moved[r, m] = factors[h] * za[r, m] + shifts[h]
        mean_a = _means(moved)
        for r in range(rows):
            for c in range(columns):
                distance[h, r, c] = _pair_distance(moved, r, zb, c, mean_a[r], mean_b[c])[0]
    return distance


@njit(cache=True, nogil=True)
def _level_table(segments: np.ndarray, ends: np.ndarray, first_segment: np.ndarray,
                 segment_counts: np.ndarray, first_points: np.ndarray, levels: np.ndarray,
                 samples_per_segment: int) -> np.ndarray:
    """Every curve sampled at ``samples_per_segment · level`` points for each of the sorted
    ``levels`` ``(L,)`` at or above its own segment count: ``(N, L, samples_per_segment ·
    levels[-1])``, the unused tail of each row left unset."""
    curves = segment_counts.shape[0]
    width = samples_per_segment * levels[-1]
    table = np.empty((curves, levels.shape[0], width), dtype=np.complex128)
    for k in range(curves):
        own = max(segment_counts[k], 1)
        for level in range(levels.shape[0]):
            if levels[level] >= own:
                _sample_curve(segments, ends, first_segment, segment_counts, first_points, k,
                              samples_per_segment * levels[level], table[k, level])
    return table


@njit(cache=True, nogil=True)
def count_levels(segment_counts_a: np.ndarray, segment_counts_b: np.ndarray,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The segment counts (at least 1) that occur on either side, increasing ``(L,)``, and
    the level of each count ``(max + 1,)`` (0 where a count does not occur); at least one
    curve in all."""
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
    levels = np.flatnonzero(present).astype(np.int64)
    level_of = np.zeros(present.shape[0], dtype=np.int64)
    for level in range(levels.shape[0]):
        level_of[levels[level]] = level
    return levels, level_of


@njit(cache=True, nogil=True)
def level_tables(segments_a: np.ndarray, ends_a: np.ndarray, first_segment_a: np.ndarray,
                 segment_counts_a: np.ndarray, first_points_a: np.ndarray,
                 segments_b: np.ndarray, ends_b: np.ndarray, first_segment_b: np.ndarray,
                 segment_counts_b: np.ndarray, first_points_b: np.ndarray,
                 samples_per_segment: int,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every sample Eq. (1) takes of two curve sets, each curve at the count of every pair it
    can be in: the segment counts that occur (at least 1) ``(L,)``, the level of each count
    ``(max + 1,)``, both sides' curves at every level at or above their own (``(Na, L, n)``
    and ``(Nb, L, n)``, ``n`` the largest level's count) and ``b``'s sample means at those
    levels ``(Nb, L)``."""
    own_b = np.maximum(segment_counts_b, 1)
    levels, level_of = count_levels(segment_counts_a, segment_counts_b)
    table_a = _level_table(segments_a, ends_a, first_segment_a, segment_counts_a,
                           first_points_a, levels, samples_per_segment)
    table_b = _level_table(segments_b, ends_b, first_segment_b, segment_counts_b,
                           first_points_b, levels, samples_per_segment)
    means_b = np.zeros((own_b.shape[0], levels.shape[0]), dtype=np.complex128)
    for k in range(own_b.shape[0]):
        for level in range(levels.shape[0]):
            if levels[level] >= own_b[k]:
                count = samples_per_segment * levels[level]
                total = 0.0 + 0.0j
                for m in range(count):
                    total += table_b[k, level, m]
                means_b[k, level] = total / count
    return levels, level_of, table_a, table_b, means_b


@njit(cache=True, nogil=True)
def fits_tables(segment_counts_a: np.ndarray, segment_counts_b: np.ndarray,
                samples_per_segment: int, table_limit: int) -> bool:
    """Whether both sides' samples at every count they take part in (``samples_per_segment``
    per segment; :func:`level_tables`) fit ``table_limit`` complex numbers."""
    levels, _ = count_levels(segment_counts_a, segment_counts_b)
    curves = segment_counts_a.shape[0] + segment_counts_b.shape[0]
    return samples_per_segment * curves * levels.shape[0] * levels[-1] <= table_limit


@njit(cache=True, nogil=True)
def distance_matrix_mixed(segments_a: np.ndarray, ends_a: np.ndarray,
                          first_segment_a: np.ndarray, segment_counts_a: np.ndarray,
                          first_points_a: np.ndarray, factors: np.ndarray, shifts: np.ndarray,
                          segments_b: np.ndarray, ends_b: np.ndarray,
                          first_segment_b: np.ndarray, segment_counts_b: np.ndarray,
                          first_points_b: np.ndarray, samples_per_segment: int,
                          table_limit: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (1) between every curve of ``a`` placed by ``z ↦ factors[h]·z + shifts[h]`` and
    every curve of ``b`` (at least one curve on each side), each pair at its own count
    ``samples_per_segment·max(n_a, n_b)``: from :func:`level_tables` when they fit
    ``table_limit`` complex numbers, level by level otherwise (the same values).

    Returns distances and reversed flags, ``(H, Na, Nb)`` each.
    """
    count_a, count_b = segment_counts_a.shape[0], segment_counts_b.shape[0]
    placements = factors.shape[0]
    distance = np.empty((placements, count_a, count_b))
    flipped = np.empty((placements, count_a, count_b), dtype=np.bool_)
    if not fits_tables(segment_counts_a, segment_counts_b, samples_per_segment, table_limit):
        levels, _ = count_levels(segment_counts_a, segment_counts_b)
        for h in range(placements):
            placed_level_distances(segments_a, ends_a, first_segment_a, segment_counts_a,
                                   first_points_a, segments_b, ends_b, first_segment_b,
                                   segment_counts_b, first_points_b, levels, factors[h],
                                   shifts[h], samples_per_segment, distance[h], flipped[h])
        return distance, flipped
    levels, level_of, table_a, table_b, means_b = level_tables(
        segments_a, ends_a, first_segment_a, segment_counts_a, first_points_a, segments_b,
        ends_b, first_segment_b, segment_counts_b, first_points_b, samples_per_segment)
    for h in range(placements):
        placed_table_distances(segment_counts_a, segment_counts_b, levels, level_of, table_a,
                               table_b, means_b, factors[h], shifts[h], samples_per_segment,
                               distance[h], flipped[h])
    return distance, flipped


@njit(cache=True, nogil=True)
def placed_table_distances(segment_counts_a: np.ndarray, segment_counts_b: np.ndarray,
                           levels: np.ndarray, level_of: np.ndarray, table_a: np.ndarray,
                           table_b: np.ndarray, means_b: np.ndarray, factor: complex,
                           shift: complex, samples_per_segment: int, distance: np.ndarray,
                           flipped: np.ndarray) -> None:
    """Eq. (1) of every curve of ``a`` placed by ``z ↦ factor·z + shift`` against every
    curve of ``b``, from :func:`level_tables`' samples, into ``distance`` and ``flipped``
    ``(Na, Nb)``."""
    own_a = np.maximum(segment_counts_a, 1)
    own_b = np.maximum(segment_counts_b, 1)
    moved = np.empty((levels.shape[0], table_a.shape[2]), dtype=np.complex128)
    means_a = np.zeros(levels.shape[0], dtype=np.complex128)
    for r in range(own_a.shape[0]):
        for level in range(levels.shape[0]):
            if levels[level] >= own_a[r]:
                count = samples_per_segment * levels[level]
                total = 0.0 + 0.0j
                for m in range(count):
                    moved[level, m] = factor * table_a[r, level, m] + shift
                    total += moved[level, m]
                means_a[level] = total / count
        for c in range(own_b.shape[0]):
            level = level_of[max(own_a[r], own_b[c])]
            distance[r, c], flipped[r, c] = _pair_distance_rows(
                moved[level], table_b[c, level], samples_per_segment * levels[level],
                means_a[level], means_b[c, level])


@njit(cache=True, nogil=True)
def _placed_samples(segments: np.ndarray, ends: np.ndarray, first_segment: np.ndarray,
                    segment_counts: np.ndarray, first_points: np.ndarray, wanted: np.ndarray,
                    count: int, factor: complex, shift: complex,
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The curves ``wanted`` ``(N,)`` (bool) at ``count`` points, placed by ``z ↦ factor·z +
    shift``, and their means: ``(N, count)`` and ``(N,)`` complex (other rows unset)."""
    samples = np.empty((segment_counts.shape[0], count), dtype=np.complex128)
    means = np.zeros(segment_counts.shape[0], dtype=np.complex128)
    for k in range(segment_counts.shape[0]):
        if wanted[k]:
            _sample_curve(segments, ends, first_segment, segment_counts, first_points, k,
                          count, samples[k])
            total = 0.0 + 0.0j
            for m in range(count):
                samples[k, m] = factor * samples[k, m] + shift
                total += samples[k, m]
            means[k] = total / count
    return samples, means


@njit(cache=True, nogil=True)
def placed_level_distances(segments_a: np.ndarray, ends_a: np.ndarray,
                           first_segment_a: np.ndarray, segment_counts_a: np.ndarray,
                           first_points_a: np.ndarray, segments_b: np.ndarray,
                           ends_b: np.ndarray, first_segment_b: np.ndarray,
                           segment_counts_b: np.ndarray, first_points_b: np.ndarray,
                           levels: np.ndarray, factor: complex, shift: complex,
                           samples_per_segment: int, distance: np.ndarray,
                           flipped: np.ndarray) -> None:
    """:func:`placed_table_distances` without the tables: level by level (``levels``
    ``(L,)``, the segment counts that occur, at least 1), both sides' curves that take part
    in a pair at that level sampled at ``samples_per_segment · level`` points, so that at
    most one level's samples ``(Na + Nb, samples_per_segment · level)`` are held at a time.
    The same samples, sums and values as the tables give, into ``distance`` and ``flipped``
    ``(Na, Nb)``."""
    own_a = np.maximum(segment_counts_a, 1)
    own_b = np.maximum(segment_counts_b, 1)
    count_a, count_b = own_a.shape[0], own_b.shape[0]
    for level in range(levels.shape[0]):
        value = levels[level]
        count = samples_per_segment * value
        # a's curves at this level and below against b's exactly at it, and a's exactly at
        # it against b's below it
        rows_here = np.zeros(count_a, dtype=np.bool_)
        columns_here = np.zeros(count_b, dtype=np.bool_)
        any_top_a, any_top_b = False, False
        for r in range(count_a):
            any_top_a = any_top_a or own_a[r] == value
        for c in range(count_b):
            any_top_b = any_top_b or own_b[c] == value
        for r in range(count_a):
            rows_here[r] = own_a[r] == value or (own_a[r] < value and any_top_b)
        for c in range(count_b):
            columns_here[c] = own_b[c] == value or (own_b[c] < value and any_top_a)
        moved, means_a = _placed_samples(segments_a, ends_a, first_segment_a,
                                         segment_counts_a, first_points_a, rows_here, count,
                                         factor, shift)
        partner, means_b = _placed_samples(segments_b, ends_b, first_segment_b,
                                           segment_counts_b, first_points_b, columns_here,
                                           count, 1.0 + 0.0j, 0.0j)
        for r in range(count_a):
            if not rows_here[r]:
                continue
            for c in range(count_b):
                if columns_here[c] and max(own_a[r], own_b[c]) == value:
                    distance[r, c], flipped[r, c] = _pair_distance_rows(
                        moved[r], partner[c], count, means_a[r], means_b[c])


@njit(cache=True, nogil=True)
def _pair_distance_rows(za: np.ndarray, zb: np.ndarray, count: int, mean_a: complex,
                        mean_b: complex) -> tuple[float, bool]:
    """Eq. (1) between samples ``za[:count]`` and ``zb[:count]``."""
    shift = mean_a - mean_b
    forward_shape = 0.0
    backward_shape = 0.0
    for m in range(count):
        forward_shape += _modulus(za[m] - zb[m] - shift)
        backward_shape += _modulus(za[m] - zb[count - 1 - m] - shift)
    back = forward_shape > backward_shape
    total = 0.0
    if back:
        for m in range(count):
            total += _modulus(za[m] - zb[count - 1 - m])
    else:
        for m in range(count):
            total += _modulus(za[m] - zb[m])
    return total / count, back


@njit(cache=True, nogil=True)
def distance_pairs_mixed(segments_a: np.ndarray, ends_a: np.ndarray,
                         first_segment_a: np.ndarray, segment_counts_a: np.ndarray,
                         first_points_a: np.ndarray, factor_a: complex, shift_a: complex,
                         segments_b: np.ndarray, ends_b: np.ndarray,
                         first_segment_b: np.ndarray, segment_counts_b: np.ndarray,
                         first_points_b: np.ndarray, rows: np.ndarray, columns: np.ndarray,
                         samples_per_segment: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (1) for the pairs ``(a[rows[p]], b[columns[p]])`` ``(P,)``, ``a`` placed by
    ``z ↦ factor_a·z + shift_a``, each pair at its own count: distances and reversed flags,
    ``(P,)`` each."""
    pairs = rows.shape[0]
    distance = np.empty(pairs)
    flipped = np.empty(pairs, dtype=np.bool_)
    if pairs == 0:
        return distance, flipped
    largest = 1
    for p in range(pairs):
        largest = max(largest, segment_counts_a[rows[p]], segment_counts_b[columns[p]])
    width = samples_per_segment * largest
    za = np.empty(width, dtype=np.complex128)
    zb = np.empty(width, dtype=np.complex128)
    for p in range(pairs):
        r, c = rows[p], columns[p]
        count = samples_per_segment * max(segment_counts_a[r], segment_counts_b[c], 1)
        _sample_curve(segments_a, ends_a, first_segment_a, segment_counts_a, first_points_a,
                      r, count, za)
        _sample_curve(segments_b, ends_b, first_segment_b, segment_counts_b, first_points_b,
                      c, count, zb)
        mean_a = 0.0 + 0.0j
        mean_b = 0.0 + 0.0j
        for m in range(count):
            za[m] = factor_a * za[m] + shift_a
            mean_a += za[m]
            mean_b += zb[m]
        distance[p], flipped[p] = _pair_distance_rows(za, zb, count, mean_a / count,
                                                      mean_b / count)
    return distance, flipped


@njit(cache=True, nogil=True)
def paired_samples(segments_a: np.ndarray, ends_a: np.ndarray, first_segment_a: np.ndarray,
                   segment_counts_a: np.ndarray, first_points_a: np.ndarray, factor_a: complex,
                   shift_a: complex, segments_b: np.ndarray, ends_b: np.ndarray,
                   first_segment_b: np.ndarray, segment_counts_b: np.ndarray,
                   first_points_b: np.ndarray, factor_b: complex, shift_b: complex,
                   rows: np.ndarray, columns: np.ndarray, counts: np.ndarray,
                   flipped: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples of pairs ``(a[rows[p]], b[columns[p]])``, ``counts[p]`` per side, each
    side placed by its ``z ↦ factor·z + shift`` and ``b``'s reversed where ``flipped[p]``,
    stacked in pair order: ``(Σ counts, 2)`` points of ``a`` and the same of ``b``."""
    total = 0
    largest = 1
    for p in range(rows.shape[0]):
        total += counts[p]
        largest = max(largest, counts[p])
    from_a = np.empty((total, 2))
    from_b = np.empty((total, 2))
    za = np.empty(largest, dtype=np.complex128)
    zb = np.empty(largest, dtype=np.complex128)
    at = 0
    for p in range(rows.shape[0]):
        count = counts[p]
        _sample_curve(segments_a, ends_a, first_segment_a, segment_counts_a, first_points_a,
                      rows[p], count, za)
        _sample_curve(segments_b, ends_b, first_segment_b, segment_counts_b, first_points_b,
                      columns[p], count, zb)
        for m in range(count):
            moved = factor_a * za[m] + shift_a
            partner = factor_b * (zb[count - 1 - m] if flipped[p] else zb[m]) + shift_b
            from_a[at + m, 0], from_a[at + m, 1] = moved.real, moved.imag
            from_b[at + m, 0], from_b[at + m, 1] = partner.real, partner.imag
        at += count
    return from_a, from_b


@njit(cache=True, nogil=True)
def _nearest(points: np.ndarray, others: np.ndarray, k: int) -> np.ndarray:
    """For each of ``points`` ``(N, 2)``, the indices of its ``k`` nearest ``others``
    ``(M, 2)``, nearest first, ties to the lower index: ``(N, k)``."""
    nearest = np.empty((points.shape[0], k), dtype=np.int64)
    best = np.empty(k)
    for row in range(points.shape[0]):
        found = 0
        for other in range(others.shape[0]):
            dx = points[row, 0] - others[other, 0]
            dy = points[row, 1] - others[other, 1]
            gap = dx * dx + dy * dy
            if found == k and gap >= best[k - 1]:
                continue
            slot = found if found < k else k - 1
            while slot > 0 and best[slot - 1] > gap:
                best[slot] = best[slot - 1]
                nearest[row, slot] = nearest[row, slot - 1]
                slot -= 1
            best[slot] = gap
            nearest[row, slot] = other
            found = min(found + 1, k)
    return nearest


@njit(cache=True, nogil=True)
def nearest_pairs(centroids_a: np.ndarray, centroids_b: np.ndarray, k_ab: int,
                  k_ba: int) -> tuple[np.ndarray, np.ndarray]:
    """Each curve's nearest by centroid: the ``k_ab`` nearest of ``b`` for each centroid of
    ``a`` ``(Na, 2)`` and, when ``k_ba > 0``, the ``k_ba`` nearest of ``a`` for each of ``b``
    ``(Nb, 2)``; the union, sorted by row then column: rows and columns ``(E,)``."""
    count_a, count_b = centroids_a.shape[0], centroids_b.shape[0]
    chosen = np.zeros((count_a, count_b), dtype=np.bool_)
    if k_ab > 0:
        near_b = _nearest(centroids_a, centroids_b, k_ab)
        for r in range(count_a):
            for j in range(k_ab):
                chosen[r, near_b[r, j]] = True
    if k_ba > 0:
        near_a = _nearest(centroids_b, centroids_a, k_ba)
        for c in range(count_b):
            for j in range(k_ba):
                chosen[near_a[c, j], c] = True
    rows, columns = np.nonzero(chosen)
    return rows.astype(np.int64), columns.astype(np.int64)


@njit(cache=True, nogil=True)
def mutual_nearest(rows: np.ndarray, columns: np.ndarray, distances: np.ndarray,
                   count_a: int, count_b: int) -> np.ndarray:
    """Edges ``(rows[e], columns[e])`` ``(E,)`` whose two curves are each other's nearest,
    one per curve: on a tie the earliest such edge of a row, then of those the one of the
    lowest row in a column, is kept. Returns the kept edges' indices, by row."""
    best_row = np.full(count_a, np.inf)
    best_column = np.full(count_b, np.inf)
    for e in range(rows.shape[0]):
        best_row[rows[e]] = min(best_row[rows[e]], distances[e])
        best_column[columns[e]] = min(best_column[columns[e]], distances[e])
    first_of_row = np.full(count_a, -1, dtype=np.int64)
    for e in range(rows.shape[0]):
        r, c = rows[e], columns[e]
        if first_of_row[r] < 0 and distances[e] <= best_row[r] and (
                distances[e] <= best_column[c]):
            first_of_row[r] = e
    column_taken = np.zeros(count_b, dtype=np.bool_)
    kept = np.empty(count_a, dtype=np.int64)
    found = 0
    for r in range(count_a):
        e = first_of_row[r]
        if e >= 0 and not column_taken[columns[e]]:
            column_taken[columns[e]] = True
            kept[found] = e
            found += 1
    return kept[:found]
