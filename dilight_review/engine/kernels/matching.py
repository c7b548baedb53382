"""Compiled loops behind matching: the assignment problem, the scoring of trial placements
(section 4.1) and the least-squares similarity of paired samples (Eq. 2).

The assignment is the shortest augmenting path method for rectangular problems (D. F.
Crouse, "On implementing 2D rectangular assignment algorithms", IEEE TAES 52(4), 2016),
with the tie rules that make it return the same assignment as
``scipy.optimize.linear_sum_assignment``: columns are scanned from the last, and among
equally short paths one that ends at a free column is taken. Here it runs inside the
compiled loops that call it many times on matrices of a few dozen entries, where a call
out to scipy would cost more than the solve.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from dilight_review.engine.kernels import cache
from dilight_review.engine.kernels.curves import (
    _means,
    _pair_distance_rows,
    placement_distances,
)

cache.install()


@njit(cache=True, nogil=True)
def stable_order(values: np.ndarray) -> np.ndarray:
    """Indices that sort ``values`` ``(N,)`` (a few dozen at most), equal values in index
    order."""
    order = np.empty(values.shape[0], dtype=np.int64)
    for k in range(values.shape[0]):
        slot = k
        while slot > 0 and values[order[slot - 1]] > values[k]:
            order[slot] = order[slot - 1]
            slot -= 1
        order[slot] = k
    return order


@njit(cache=True, nogil=True)
def _assign_wide(cost: np.ndarray) -> np.ndarray:
    """The column of each row for ``cost`` ``(R, C)`` with ``R ≤ C``: ``(R,)``; all −1 when
    infinite costs leave no complete assignment."""
    rows, columns = cost.shape
    shifted = cost - cost.min()
    row_potential = np.zeros(rows)
    column_potential = np.zeros(columns)
    path_costs = np.empty(columns)
    path = np.full(columns, -1, dtype=np.int64)
    column_of_row = np.full(rows, -1, dtype=np.int64)
    row_of_column = np.full(columns, -1, dtype=np.int64)
    row_seen = np.zeros(rows, dtype=np.bool_)
    column_seen = np.zeros(columns, dtype=np.bool_)
    remaining = np.empty(columns, dtype=np.int64)
    for current in range(rows):
        for k in range(columns):
            remaining[k] = columns - k - 1
        left = columns
        row_seen[:] = False
        column_seen[:] = False
        path_costs[:] = np.inf
        shortest = 0.0
        row = current
        sink = -1
        while sink == -1:
            best_slot = -1
            lowest = np.inf
            row_seen[row] = True
            for slot in range(left):
                column = remaining[slot]
                reduced = (shortest + shifted[row, column] - row_potential[row]
                           - column_potential[column])
                if reduced < path_costs[column]:
                    path[column] = row
                    path_costs[column] = reduced
                if path_costs[column] < lowest or (path_costs[column] == lowest
                                                   and row_of_column[column] == -1):
                    lowest = path_costs[column]
                    best_slot = slot
            shortest = lowest
            if shortest == np.inf:  # no edge left to reach a free column: infeasible
                column_of_row[:] = -1
                return column_of_row
            column = remaining[best_slot]
            if row_of_column[column] == -1:
                sink = column
            else:
                row = row_of_column[column]
            column_seen[column] = True
            left -= 1
            remaining[best_slot] = remaining[left]
        row_potential[current] += shortest
        for other in range(rows):
            if row_seen[other] and other != current:
                row_potential[other] += shortest - path_costs[column_of_row[other]]
        for column in range(columns):
            if column_seen[column]:
                column_potential[column] -= shortest - path_costs[column]
        column = sink
        while True:
            row = path[column]
            row_of_column[column] = row
            column, column_of_row[row] = column_of_row[row], column
            if row == current:
                break
    return column_of_row


@njit(cache=True, nogil=True)
def assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-cost assignment of the smaller side of a finite ``cost`` ``(R, C)``: rows
    (increasing) and their columns, ``min(R, C)`` each, as ``linear_sum_assignment``."""
    rows, columns = cost.shape
    if rows == 0 or columns == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if rows <= columns:
        return np.arange(rows), _assign_wide(cost)
    row_of_column = _assign_wide(cost.T.copy())
    column_of_row = np.full(rows, -1, dtype=np.int64)
    for column in range(columns):
        column_of_row[row_of_column[column]] = column
    assigned_rows = np.empty(columns, dtype=np.int64)
    assigned_columns = np.empty(columns, dtype=np.int64)
    at = 0
    for row in range(rows):
        if column_of_row[row] >= 0:
            assigned_rows[at], assigned_columns[at] = row, column_of_row[row]
            at += 1
    return assigned_rows, assigned_columns


@njit(cache=True, nogil=True)
def _smallest_row_distances(za: np.ndarray, zb: np.ndarray) -> np.ndarray:
    """For each row of ``za`` ``(R, n)``, its smallest Eq. (1) distance to a row of ``zb``
    ``(C, n)``: ``(R,)``. A distance is at least the gap between the two sample means
    (the mean of the gaps is at least the gap of the means), so rows of ``zb`` are tried
    nearest mean first and the search stops at the first whose mean is farther than the
    best distance found."""
    count = za.shape[1]
    means_a = _means(za)
    means_b = _means(zb)
    smallest = np.empty(za.shape[0])
    gaps = np.empty(zb.shape[0])
    for r in range(za.shape[0]):
        for c in range(zb.shape[0]):
            gaps[c] = abs(means_a[r] - means_b[c])
        best = np.inf
        for c in stable_order(gaps):
            if gaps[c] >= best:
                break
            distance = _pair_distance_rows(za[r], zb[c], count, means_a[r], means_b[c])[0]
            best = min(best, distance)
        smallest[r] = best
    return smallest


@njit(cache=True, nogil=True)
def _nearest_gap(point: complex, others: np.ndarray) -> float:
    """The smallest ``|point − others[k]|`` over ``others`` ``(N,)`` (∞ for none; NaN gaps
    left out). Squares are compared and one root taken: within an ulp of the gaps taken one by
    one, far inside the slack of :func:`best_placements`' bounds; where a square overflows,
    the gaps are taken one by one."""
    smallest = np.inf
    for k in range(others.shape[0]):
        gap = point - others[k]
        smallest = min(smallest, gap.real * gap.real + gap.imag * gap.imag)
    if smallest < np.inf:
        return math.sqrt(smallest)
    for k in range(others.shape[0]):
        smallest = min(smallest, abs(point - others[k]))
    return smallest


@njit(cache=True, nogil=True)
def best_placements(za: np.ndarray, zb: np.ndarray, factors: np.ndarray, shifts: np.ndarray,
                    keep: int) -> np.ndarray:
    """The ``keep`` placements ``z ↦ factors[h]·z + shifts[h]`` of ``za`` ``(Na, n)`` whose
    minimum-cost assignment against ``zb`` ``(Nb, n)`` (Eq. 1 at a common count) costs
    least, best first: indices ``(≤ keep,)``.

    A full assignment pairs every curve of the smaller side, so it costs at least the sum
    of that side's smallest distances, and a distance is at least the gap between the two
    curves' sample means. Each placement starts with the bound from the gaps; the one with
    the lowest bound is taken in turn, its bound tightened to the distances, and then to
    its assignment's exact total, until ``keep`` totals are known and every other bound
    exceeds the ``keep``-th best: those placements cannot rank among the best.
    """
    count, rows_a, rows_b = factors.shape[0], za.shape[0], zb.shape[0]
    means_a, means_b = _means(za), _means(zb)
    slack = 1.0 - 1e-9
    bounds = np.empty(count)
    stage = np.zeros(count, dtype=np.int64)  # 0: gap bound, 1: distance bound, 2: exact
    for h in range(count):
        total = 0.0
        if rows_a <= rows_b:
            for r in range(rows_a):
                total += _nearest_gap(factors[h] * means_a[r] + shifts[h], means_b)
        else:
            placed_a = factors[h] * means_a + shifts[h]
            for c in range(rows_b):
                total += _nearest_gap(means_b[c], placed_a)
        bounds[h] = total * slack * slack
    scores = np.full(count, np.inf)
    best_totals = np.full(keep, np.inf)
    moved = np.empty_like(za)
    while True:
        index = -1
        for h in range(count):
            if stage[h] < 2 and (index < 0 or bounds[h] < bounds[index]):
                index = h
        if index < 0 or bounds[index] > best_totals[keep - 1]:
            break
        for r in range(rows_a):
            for m in range(za.shape[1]):
                moved[r, m] = factors[index] * za[r, m] + shifts[index]
        if stage[index] == 0:
            minima = (_smallest_row_distances(moved, zb) if rows_a <= rows_b
                      else _smallest_row_distances(zb, moved))
            bounds[index] = max(bounds[index], minima.sum() * slack)
            stage[index] = 1
            continue
        costs = placement_distances(za, zb, factors[index:index + 1],
                                    shifts[index:index + 1])[0]
        rows, columns = assignment(costs)
        total = 0.0
        for k in range(rows.shape[0]):
            total += costs[rows[k], columns[k]]
        scores[index] = total
        stage[index] = 2
        slot = keep - 1
        if total < best_totals[slot]:
            while slot > 0 and best_totals[slot - 1] > total:
                best_totals[slot] = best_totals[slot - 1]
                slot -= 1
            best_totals[slot] = total
    return stable_order(scores)[:keep]


@njit(cache=True, nogil=True)
def similarity_of_samples(source: np.ndarray, target: np.ndarray, degenerate_spread: float,
                          min_scale: float) -> np.ndarray:
    """The least-squares similarity of Eq. (2) (Umeyama, in complex form) carrying the points
    ``source`` onto ``target`` (``(K,)`` complex each, paired by index): ``(scale, angle,
    tx, ty)``, ``(4,)``; the identity for no points. A spread under ``degenerate_spread``
    (all source points at one place) gives the translation between the means; the scale is
    at least ``min_scale``."""
    total = source.shape[0]
    result = np.array([1.0, 0.0, 0.0, 0.0])
    if total == 0:
        return result
    mean_x = source.sum() / total
    mean_y = target.sum() / total
    spread = 0.0
    product = 0.0 + 0.0j
    for k in range(total):
        centred_x = source[k] - mean_x
        spread += centred_x.real * centred_x.real + centred_x.imag * centred_x.imag
        product += np.conj(centred_x) * (target[k] - mean_y)
    if spread <= degenerate_spread * max(1.0, abs(mean_x) ** 2) * total:
        factor = 1.0 + 0.0j
    else:
        factor = product / spread
        if abs(factor) < min_scale:
            factor = min_scale + 0.0j
    shift = mean_y - factor * mean_x
    result[0], result[1] = abs(factor), math.atan2(factor.imag, factor.real)
    result[2], result[3] = shift.real, shift.imag
    return result


@njit(cache=True, nogil=True)
def match_allowed(costs: np.ndarray, allowed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maximum-cardinality, minimum-cost matching over the edges ``allowed`` ``(R, C)`` of
    finite ``costs`` ``(R, C)``: rows (increasing) and their columns.

    Rows and columns without an edge are set aside. Each remaining row of the smaller side
    gets a dummy partner of its own costing more than any matching of real edges could
    (``(2·rows + 1)`` times the largest edge), so that the assignment leaves a row to its
    dummy only when no larger matching exists (the module ``matching`` explains the
    bound).
    """
    rows, columns = costs.shape
    live_row = np.zeros(rows, dtype=np.bool_)
    live_column = np.zeros(columns, dtype=np.bool_)
    largest = 0.0
    for r in range(rows):
        for c in range(columns):
            if allowed[r, c]:
                live_row[r] = True
                live_column[c] = True
                largest = max(largest, costs[r, c])
    live_rows = np.flatnonzero(live_row)
    live_columns = np.flatnonzero(live_column)
    if live_rows.shape[0] == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    transposed = live_rows.shape[0] > live_columns.shape[0]
    small = live_columns if transposed else live_rows
    large = live_rows if transposed else live_columns
    count, width = small.shape[0], large.shape[0]
    dummy = (2.0 * count + 1.0) * (largest if largest > 0.0 else 1.0)
    extended = np.full((count, width + count), np.inf)
    for k in range(count):
        for j in range(width):
            r, c = (large[j], small[k]) if transposed else (small[k], large[j])
            if allowed[r, c]:
                extended[k, j] = costs[r, c]
        extended[k, width + k] = dummy
    partner = _assign_wide(extended)
    found_rows = np.empty(count, dtype=np.int64)
    found_columns = np.empty(count, dtype=np.int64)
    found = 0
    for k in range(count):
        if partner[k] < width:
            found_rows[found], found_columns[found] = (
                (large[partner[k]], small[k]) if transposed else (small[k], large[partner[k]]))
            found += 1
    found_rows, found_columns = found_rows[:found], found_columns[:found]
    order = stable_order(found_rows.astype(np.float64))
    return found_rows[order], found_columns[order]


@njit(cache=True, nogil=True)
def confidences(distances: np.ndarray, rivals: np.ndarray, floor: float) -> np.ndarray:
    """Confidence of each pair from its distance and its nearest rival's ``(P,)`` each:
    ``(rival − distance) / (rival + floor)`` clipped to [0, 1] (0 when ``rival + floor`` is
    not positive; a NaN stays NaN, −0 stays −0, as ``np.clip`` leaves them), and 1 when the
    rival is not finite: ``(P,)``."""
    result = np.empty(distances.shape[0])
    for k in range(distances.shape[0]):
        rival = rivals[k]
        if not math.isfinite(rival):
            result[k] = 1.0
            continue
        spread = rival + floor
        value = (rival - distances[k]) / spread if spread > 0.0 else 0.0
        result[k] = 0.0 if value < 0.0 else (1.0 if value > 1.0 else value)
    return result


@njit(cache=True, nogil=True)
def nearest_rivals(distance: np.ndarray, rows: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """For each pair ``(rows[k], columns[k])`` of ``distance`` ``(Na, Nb)``, the smallest
    distance either of its curves has to another curve of the other side: ``(P,)``
    (infinite when neither has another)."""
    rivals = np.empty(rows.shape[0])
    for k in range(rows.shape[0]):
        r, c = rows[k], columns[k]
        nearest = np.inf
        for other in range(distance.shape[1]):
            if other != c:
                nearest = min(nearest, distance[r, other])
        for other in range(distance.shape[0]):
            if other != r:
                nearest = min(nearest, distance[other, c])
        rivals[k] = nearest
    return rivals
