"""Segment equalisation of two matched curves (the paper's section 4.4, Fig. 8).

Sederberg & Greenwood's vertex correspondence ("A physically based approach to 2-D shape
blending", SIGGRAPH 1992) on samples of the two curves, then cuts so that both curves have the
same number of cubic segments and segment ``k`` of one becomes segment ``k`` of the other.

1. Each curve is sampled at ``n = 5·max(n_a, n_b)`` parameters ``k/(n−1)`` plus its segment
   end points; an end point closer than ``0.2/(n−1)`` in parameter to a sample replaces it.
2. A monotone path through the ``(m+1)×(n+1)`` grid of sample pairs minimises stretching plus
   bending work. Moves: diagonal (a sample segment of each curve correspond), or one step
   along one curve alone (a sample segment collapses to a point of the other).
   Stretching work of a segment going from length ``L0`` to ``L1``:
   ``k_s·|L1−L0|^e_s / ((1−c_s)·min(L0, L1) + c_s·max(L0, L1))`` with ``e_s = 2`` and
   ``c_s > 0``, so a collapse stays finite. Bending work where vertex ``a_i`` meets ``b_j``:
   ``k_b·Δθ^e_b`` with ``Δθ`` the change of the turning angle (the short way round), plus
   ``FOLD_PENALTY`` when that way passes through a fold (the vertex angle through zero).
   Lengths are divided by the longer curve's length, so the work does not depend on scale.
3. Of the matched sample pairs only those holding a segment end point of either curve are
   kept; each curve is cut at the kept parameters (exact sub-segments by blossoming), so the
   two results trace their inputs exactly and have equal segment counts.

The grid is solved for many pairs at once: pairs of similar size are stacked and the rows are
swept together, the horizontal moves of a row resolved by a running minimum (no inner Python
loop), and the traceback steps every pair of a batch at once.

Closed curves: when both curves of a pair are closed, each is made an explicit loop (a
straight closing segment is appended where the last point is not the first) and the second
loop is re-started, and re-oriented when that fits better, at the sample that best lines the
loops up (least squares over all cyclic shifts, by FFT). The loops are then equalised as open
curves from the common start, with turning angles wrapping round the start.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dilight_review.engine.bezier import (
    bernstein,
    evaluate,
    line_to_cubic,
    parameter_breaks,
    reverse,
    segment_lengths_many,
    split_segment,
)
from dilight_review.engine.types import PointMap

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

#: Samples per segment of the curve with more segments (the paper: 5 describe a cubic).
SAMPLES_PER_SEGMENT = 5
#: An end point replaces a sample closer than this many sample spacings (the paper's 0.2).
ENDPOINT_SNAP = 0.2
#: k_s, the stretching stiffness.
STRETCH_WEIGHT = 1.0
#: e_s, the stretching exponent (Sederberg & Greenwood use 2).
STRETCH_EXPONENT = 2.0
#: c_s in (0, 1]: how much the longer length weighs in the stretching denominator; > 0 keeps
#: the work of collapsing a segment to a point finite (``k_s·L/c_s``).
STRETCH_BLEND = 0.5
#: k_b, the bending stiffness, against lengths normalised to the longer curve. Shifting the
#: correspondence by a fraction Δ of the curve costs about 2Δ/c_s in collapsed segments, and a
#: right-angle corner met by a straight stretch costs k_b·(π/2)² ≈ 2.5, so corners line up
#: unless they sit more than about half the curve apart.
BEND_WEIGHT = 1.0
#: e_b, the bending exponent.
BEND_EXPONENT = 2.0
#: Work added when a vertex would fold (its angle passes through zero): far above the total
#: work of any reasonable correspondence (order 1 in normalised units).
FOLD_PENALTY = 50.0
#: Most grid cells solved in one stacked batch. The solve keeps about 45 bytes per cell
#: (bending, stretching, running and total work in float64, move flags), so a batch stays
#: near 45 MB; one pair larger than this is solved alone.
BATCH_CELLS = 1_000_000
#: Pairs are stacked only when their grids differ by at most this factor per side.
BATCH_SIZE_RATIO = 1.5

_DIAGONAL, _ALONG_A, _ALONG_B = 0, 1, 2
_TINY = 1e-300


@dataclass(frozen=True)
class EqualisedPair:
    """Two curves cut to the same segment count, segment ``k`` matching segment ``k``.

    Attributes:
        a: the first curve, shape ``(3ñ+1, 2)``, tracing the input ``a`` (closed input: the
            explicit loop).
        b: the second curve, shape ``(3ñ+1, 2)``, tracing the input ``b``; for a closed pair,
            re-started and possibly re-oriented.
        b_reversed: true when ``b`` runs against the input ``b`` (closed pairs only).
    """

    a: FloatArray
    b: FloatArray
    b_reversed: bool = False


@dataclass
class _SampleSet:
    """Samples of many curves, stacked curve after curve (see :func:`_sample_many`).

    Attributes:
        control: every segment of every curve, ``(S, 4, 2)``, curve after curve.
        first_segment: index in ``control`` of each curve's first segment, ``(C,)``.
        breaks: every curve's parameter breaks, ``(S + C,)``; curve ``c``'s ``n_c + 1``
            breaks start at ``break_offsets[c]``.
        break_offsets: ``(C,)``.
        params: sample parameters ``(K,)``, curve after curve, increasing within a curve.
        is_end: whether a sample is a segment end of its curve, ``(K,)``.
        xy: sample points ``(K, 2)``.
        starts: index of each curve's first sample, ``(C,)``.
        sizes: samples per curve, ``(C,)``.
    """

    control: FloatArray
    first_segment: IntArray
    breaks: FloatArray
    break_offsets: IntArray
    params: FloatArray
    is_end: npt.NDArray[np.bool_]
    xy: FloatArray
    starts: IntArray
    sizes: IntArray


def _ranges(starts: IntArray, sizes: IntArray) -> IntArray:
    """``starts[k] + 0 … sizes[k] − 1`` for every ``k``, concatenated: ``(Σ sizes,)``."""
    owner = np.repeat(np.arange(sizes.shape[0]), sizes)
    first = np.cumsum(sizes) - sizes
    return starts[owner] + np.arange(owner.shape[0]) - first[owner]


def segment_count(points: FloatArray) -> int:
    """Number of cubic segments of a ``(3n+1, 2)`` array."""
    return (int(points.shape[0]) - 1) // 3


def close_loop(points: FloatArray) -> FloatArray:
    """The curve with a straight closing segment appended when it does not end where it starts.

    Returns ``points`` itself (a copy) when it already ends at its first point.
    """
    if points.shape[0] < 2 or np.array_equal(points[0], points[-1]):
        return np.array(points, dtype=np.float64)
    closing = line_to_cubic(points[-1], points[0])
    return np.concatenate((points, closing[1:]), axis=0)


def point_curve(point: npt.ArrayLike, count: int) -> FloatArray:
    """A curve of ``count`` segments all at one point, shape ``(3·count+1, 2)``."""
    return np.repeat(np.asarray(point, dtype=np.float64).reshape(1, 2), 3 * count + 1, axis=0)


def restart_loop(points: FloatArray, t: float) -> FloatArray:
    """An explicit loop (first point = last) re-started at global parameter ``t``.

    The shape is unchanged; the segment holding ``t`` is split there (de Casteljau) unless
    ``t`` falls on a segment end.
    """
    count = segment_count(points)
    if count == 0:
        return points.copy()
    breaks = parameter_breaks(points)
    k = int(np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, count - 1))
    u = (t - breaks[k]) / (breaks[k + 1] - breaks[k])
    if u <= 1e-9:
        joint, loop = 3 * k, points
    elif u >= 1.0 - 1e-9:
        joint, loop = 3 * (k + 1), points
    else:
        left, right = split_segment(points[3 * k:3 * k + 4], float(u))
        loop = np.concatenate((points[:3 * k], left, right[1:], points[3 * k + 4:]), axis=0)
        joint = 3 * k + 3
    if joint in (0, loop.shape[0] - 1):
        return np.array(loop, dtype=np.float64)
    return np.concatenate((loop[joint:], loop[1:joint + 1]), axis=0)


def _sample_many(curves: Sequence[FloatArray], counts: Sequence[int]) -> _SampleSet:
    """Samples of many curves at once: ``k/(count−1)`` plus the segment ends, snapped.

    Each curve (at least one segment) is sampled at ``counts[c]`` uniform parameters; each
    interior segment end replaces the sample nearest to it when closer than
    ``ENDPOINT_SNAP/(count−1)`` (the first end to claim a sample wins), else it is added. All
    curves are handled in one pass: their segments stacked, their parameters made globally
    increasing as ``2c + t`` for curve ``c``. The breaks equal ``parameter_breaks``.
    """
    size = len(curves)
    segment_counts = np.array([segment_count(points) for points in curves], dtype=np.intp)
    flat = np.concatenate(curves, axis=0)
    point_offsets = np.concatenate(([0], np.cumsum(3 * segment_counts + 1)[:-1]))
    owner = np.repeat(np.arange(size), segment_counts)                      # (S,)
    first_segment = np.concatenate(([0], np.cumsum(segment_counts)[:-1]))
    local = np.arange(owner.size) - first_segment[owner]
    control = flat[(point_offsets[owner] + 3 * local)[:, None] + np.arange(4)[None, :]]
    lengths = segment_lengths_many(control)
    totals = np.bincount(owner, weights=lengths, minlength=size)
    usable = (totals > 0.0) & np.isfinite(totals)
    safe = np.where(usable, totals, 1.0)
    shares = np.where(usable[owner], 0.999 * lengths / safe[owner]
                      + 0.001 / segment_counts[owner], 1.0 / segment_counts[owner])
    padded = np.zeros((size, int(segment_counts.max())))
    padded[owner, local] = shares
    ends = np.cumsum(padded, axis=1)[owner, local]
    ends[first_segment + segment_counts - 1] = 1.0
    break_offsets = first_segment + np.arange(size)                          # (C,)
    breaks = np.zeros(owner.size + size)
    breaks[break_offsets[owner] + local + 1] = ends

    sample_counts = np.asarray(counts, dtype=np.intp)
    base_offsets = np.concatenate(([0], np.cumsum(sample_counts)[:-1]))
    base_owner = np.repeat(np.arange(size), sample_counts)
    k = np.arange(base_owner.size) - base_offsets[base_owner]
    spacing = (sample_counts - 1).astype(np.float64)
    params = k / spacing[base_owner]
    is_end = (k == 0) | (k == sample_counts[base_owner] - 1)
    interior = local < segment_counts[owner] - 1                             # (S,) not last
    inner = ends[interior]
    inner_owner = owner[interior]
    nearest = np.rint(inner * spacing[inner_owner]).astype(np.intp)
    claims = ((nearest > 0) & (nearest < sample_counts[inner_owner] - 1)
              & (np.abs(nearest / spacing[inner_owner] - inner)
                 < ENDPOINT_SNAP / spacing[inner_owner]))
    claimed = np.flatnonzero(claims)
    if claimed.size > 1:  # two ends near one sample: the first replaces it, the next is added
        repeated = np.concatenate(([False], (nearest[claimed][1:] == nearest[claimed][:-1])
                                   & (inner_owner[claimed][1:] == inner_owner[claimed][:-1])))
        claims[claimed[repeated]] = False
    position = base_offsets[inner_owner[claims]] + nearest[claims]
    params[position] = inner[claims]
    is_end[position] = True
    all_params = np.concatenate((params, inner[~claims]))
    all_owner = np.concatenate((base_owner, inner_owner[~claims]))
    all_ends = np.concatenate((is_end, np.ones(int((~claims).sum()), dtype=bool)))
    order = np.lexsort((all_params, all_owner))
    all_params, all_owner, all_ends = all_params[order], all_owner[order], all_ends[order]

    interior_keys = 2.0 * inner_owner + inner
    interior_before = np.concatenate(([0], np.cumsum(segment_counts - 1)[:-1]))
    segment = np.searchsorted(interior_keys, 2.0 * all_owner + all_params, side="right") \
        - interior_before[all_owner]
    segment = np.minimum(np.maximum(segment, 0), segment_counts[all_owner] - 1)
    low = breaks[break_offsets[all_owner] + segment]
    high = breaks[break_offsets[all_owner] + segment + 1]
    u = np.clip((all_params - low) / (high - low), 0.0, 1.0)
    u[all_params <= low] = 0.0
    u[all_params >= high] = 1.0
    xy = np.einsum("mk,mkd->md", bernstein(u), control[first_segment[all_owner] + segment])

    sizes = np.bincount(all_owner, minlength=size)
    return _SampleSet(control, first_segment, breaks, break_offsets, all_params, all_ends, xy,
                      np.cumsum(sizes) - sizes, sizes)


def _turning_angles(samples: _SampleSet, xy: FloatArray, steps: FloatArray,
                    closed_curves: IntArray) -> FloatArray:
    """Signed turning angle at every sample of every curve, ``(K,)``: 0 at the ends of an
    open curve; at both ends of the curves ``closed_curves`` the angle round the start.

    ``xy`` are the samples (``(K, 2)``, possibly warped) and ``steps`` their differences
    ``(K − 1, 2)``; steps between the last sample of a curve and the first of the next are
    never used.
    """
    angles = np.zeros(xy.shape[0])
    if steps.shape[0] < 2:
        return angles
    incoming, outgoing = steps[:-1], steps[1:]
    cross = incoming[:, 0] * outgoing[:, 1] - incoming[:, 1] * outgoing[:, 0]
    dot = np.einsum("kd,kd->k", incoming, outgoing)
    interior = np.ones(xy.shape[0], dtype=bool)
    interior[samples.starts] = False
    interior[samples.starts + samples.sizes - 1] = False
    rows = np.flatnonzero(interior)
    angles[rows] = np.arctan2(cross[rows - 1], dot[rows - 1])
    for curve in closed_curves.tolist():
        start = int(samples.starts[curve])
        stop = start + int(samples.sizes[curve])
        last, first = steps[stop - 2], steps[start]
        wrap = math.atan2(float(last[0] * first[1] - last[1] * first[0]),
                          float(last @ first))
        angles[start] = angles[stop - 1] = wrap
    return angles


def _bend_work(turn_a: FloatArray, turn_b: FloatArray) -> FloatArray:
    """Bending work where vertex ``i`` of ``a`` meets vertex ``j`` of ``b``: turning angles
    ``(P, m+1)`` and ``(P, n+1)`` give ``(P, m+1, n+1)`` (the change taken the short way
    round, plus :data:`FOLD_PENALTY` where that way passes through a fold)."""
    change = turn_b[:, None, :] - turn_a[:, :, None]
    np.abs(change, out=change)
    folds = change > math.pi
    np.subtract(2.0 * math.pi, change, out=change, where=folds)
    bend = np.square(change, out=change) if BEND_EXPONENT == 2.0 else change ** BEND_EXPONENT
    if BEND_WEIGHT != 1.0:
        bend *= BEND_WEIGHT
    np.add(bend, FOLD_PENALTY, out=bend, where=folds)
    return bend


def _diagonal_stretch_work(length_a: FloatArray, length_b: FloatArray) -> FloatArray:
    """:func:`_stretch_work` of every sample segment of ``a`` ``(P, m)`` going to every one
    of ``b`` ``(P, n)``: ``(P, m, n)``, in fewer passes for the default constants."""
    a, b = length_a[:, :, None], length_b[:, None, :]
    if STRETCH_BLEND != 0.5 or STRETCH_EXPONENT != 2.0:
        return _stretch_work(a, b)
    # with c_s = 1/2 the denominator is (a + b)/2; scaling by 2 is exact, so
    # |a − b|² / ((a + b)/2) is computed as 2·|a − b|² / (a + b). Where the denominator is
    # under _TINY, |a − b|² underflows to 0 as _stretch_work's result does.
    total = a + b
    work = a - b
    np.square(work, out=work)
    if STRETCH_WEIGHT != 1.0:
        work *= STRETCH_WEIGHT
    np.maximum(total, 2.0 * _TINY, out=total)
    np.divide(work, total, out=work)
    work *= 2.0
    return work


def _stretch_work(before: FloatArray, after: FloatArray) -> FloatArray:
    """Stretching work of segments going from length ``before`` to ``after`` (broadcast)."""
    shorter, longer = np.minimum(before, after), np.maximum(before, after)
    denominator = (1.0 - STRETCH_BLEND) * shorter + STRETCH_BLEND * longer
    work = STRETCH_WEIGHT * np.abs(after - before) ** STRETCH_EXPONENT
    return np.where(denominator > _TINY, work / np.maximum(denominator, _TINY), 0.0)


@dataclass
class _Grids:
    """Every pair's grid, flat: sample-segment lengths normalised by the longer curve and
    turning angles, of curve ``2p`` (``a``, warped) and ``2p + 1`` (``b``) for pair ``p``.

    Attributes:
        lengths: ``(K − 1,)``: entry ``r`` is the normalised length from sample ``r`` to
            ``r + 1`` (meaningful within a curve).
        turns: ``(K,)`` turning angles.
        starts: first sample of each curve, ``(C,)``.
        sizes_a: ``m``: sample segments of each pair's ``a``, ``(P,)``.
        sizes_b: ``n``: the same for ``b``, ``(P,)``.
    """

    lengths: FloatArray
    turns: FloatArray
    starts: IntArray
    sizes_a: IntArray
    sizes_b: IntArray


def _solve_batch(grids: _Grids, batch: IntArray) -> tuple[IntArray, IntArray, IntArray]:
    """Least-work monotone paths for the stacked grids of pairs ``batch`` ``(B,)``.

    Returns the paths flat: pair index, ``i`` and ``j`` of every node, ``(L,)`` each, pair
    after pair (in ``batch`` order), each path from ``(0, 0)`` to ``(m, n)``.
    """
    count = batch.shape[0]
    sizes_a, sizes_b = grids.sizes_a[batch], grids.sizes_b[batch]
    rows, cols = int(sizes_a.max()), int(sizes_b.max())
    starts_a, starts_b = grids.starts[2 * batch], grids.starts[2 * batch + 1]
    length_a = np.zeros((count, rows))
    length_b = np.zeros((count, cols))
    turn_a = np.zeros((count, rows + 1))
    turn_b = np.zeros((count, cols + 1))
    length_a[np.arange(rows)[None, :] < sizes_a[:, None]] = grids.lengths[
        _ranges(starts_a, sizes_a)]
    length_b[np.arange(cols)[None, :] < sizes_b[:, None]] = grids.lengths[
        _ranges(starts_b, sizes_b)]
    turn_a[np.arange(rows + 1)[None, :] <= sizes_a[:, None]] = grids.turns[
        _ranges(starts_a, sizes_a + 1)]
    turn_b[np.arange(cols + 1)[None, :] <= sizes_b[:, None]] = grids.turns[
        _ranges(starts_b, sizes_b + 1)]
    # Padding past a pair's own (m, n) is harmless: cells only feed cells of higher index.
    bend = _bend_work(turn_a, turn_b)                                     # (P, m+1, n+1)
    diagonal = _diagonal_stretch_work(length_a, length_b)                 # (P, m, n)
    along_a = _stretch_work(length_a, np.zeros_like(length_a))           # (P, m)
    along_b = _stretch_work(np.zeros_like(length_b), length_b)           # (P, n)

    work = np.empty((count, rows + 1, cols + 1))
    work[:, 0, 0] = bend[:, 0, 0]
    work[:, 0, 1:] = bend[:, 0, :1] + np.cumsum(along_b + bend[:, 0, 1:], axis=1)
    # running work of horizontal moves along each row (they do not depend on the row above)
    steps_b = np.zeros((count, rows + 1, cols + 1))
    np.add(along_b[:, None, :], bend[:, :, 1:], out=steps_b[:, :, 1:])
    chain = np.cumsum(steps_b, axis=2)
    # the move into each cell: along b when `horizontal`, else diagonal when `diagonal_move`,
    # else along a
    horizontal = np.ones((count, rows + 1, cols + 1), dtype=bool)
    diagonal_move = np.zeros((count, rows + 1, cols + 1), dtype=bool)
    diag = np.full((count, cols + 1), np.inf)
    for i in range(1, rows + 1):
        previous = work[:, i - 1, :]
        vertical = previous + along_a[:, i - 1, None]
        np.add(previous[:, :-1], diagonal[:, i - 1, :], out=diag[:, 1:])
        take_diagonal = np.less_equal(diag, vertical, out=diagonal_move[:, i, :])
        offset = np.where(take_diagonal, diag, vertical)
        offset += bend[:, i, :]
        offset -= chain[:, i, :]
        best = np.minimum.accumulate(offset, axis=1)
        np.add(chain[:, i, :], best, out=work[:, i, :])
        np.greater(offset, best, out=horizontal[:, i, :])

    at_i, at_j = sizes_a.copy(), sizes_b.copy()
    pair_index = np.arange(count)
    trail_i, trail_j = [at_i], [at_j]
    while True:
        active = (at_i > 0) | (at_j > 0)
        if not bool(active.any()):
            break
        along_b_here = horizontal[pair_index, at_i, at_j]
        diagonal_here = diagonal_move[pair_index, at_i, at_j]
        at_i = at_i - (active & ~along_b_here)
        at_j = at_j - (active & (along_b_here | diagonal_here))
        trail_i.append(at_i)
        trail_j.append(at_j)
    stacked_i, stacked_j = np.stack(trail_i), np.stack(trail_j)   # (steps, B)
    # each path ends (in the trail) at its first (0, 0); read the trail back from there
    lengths = np.argmax((stacked_i == 0) & (stacked_j == 0), axis=0) + 1
    owner = np.repeat(pair_index, lengths)
    local = np.arange(owner.shape[0]) - (np.cumsum(lengths) - lengths)[owner]
    steps_back = lengths[owner] - 1 - local
    return batch[owner], stacked_i[steps_back, owner], stacked_j[steps_back, owner]


def _solve(grids: _Grids) -> tuple[IntArray, IntArray, IntArray]:
    """Solve every pair's grid, stacking those of similar size into batches.

    Returns the paths flat (pair index, ``i``, ``j`` of every node, ``(L,)`` each), pair
    after pair in pair order.
    """
    sizes_a, sizes_b = grids.sizes_a.tolist(), grids.sizes_b.tolist()
    order = sorted(range(len(sizes_a)), key=lambda k: (sizes_a[k], sizes_b[k]))
    found: list[tuple[IntArray, IntArray, IntArray]] = []
    start = 0
    while start < len(order):
        first_a, first_b = sizes_a[order[start]], sizes_b[order[start]]
        end = start + 1
        rows, cols = first_a + 1, first_b + 1
        while end < len(order):
            new_rows = max(rows, sizes_a[order[end]] + 1)
            new_cols = max(cols, sizes_b[order[end]] + 1)
            if (new_rows > BATCH_SIZE_RATIO * (first_a + 1) + 8
                    or new_cols > BATCH_SIZE_RATIO * (first_b + 1) + 8
                    or (end - start + 1) * new_rows * new_cols > BATCH_CELLS):
                break
            rows, cols, end = new_rows, new_cols, end + 1
        found.append(_solve_batch(grids, np.array(order[start:end], dtype=np.intp)))
        start = end
    owner = np.concatenate([part[0] for part in found])
    by_pair = np.argsort(owner, kind="stable")
    return (owner[by_pair], np.concatenate([part[1] for part in found])[by_pair],
            np.concatenate([part[2] for part in found])[by_pair])


def _kept_nodes(samples: _SampleSet, owner: IntArray, path_i: IntArray,
                path_j: IntArray) -> IntArray:
    """Indices into the flat paths of the pairs kept for cutting, in path order.

    Pairs of two end points are kept. An end point matched only to ordinary samples of the
    other curve keeps one pair: the middle one of its run (its run is contiguous because the
    path is monotone).
    """
    starts = samples.starts
    on_a = samples.is_end[starts[2 * owner] + path_i]
    on_b = samples.is_end[starts[2 * owner + 1] + path_j]
    both = on_a & on_b
    keep = both.copy()
    both_count = np.concatenate(([0], np.cumsum(both)))
    span = int(samples.sizes.max()) + 1
    curve_of_sample = np.repeat(np.arange(samples.sizes.shape[0]), samples.sizes)
    for side, column in ((0, path_i), (1, path_j)):
        # every end sample of the side's curves, as (pair, index along its curve) keys
        vertices = np.flatnonzero(samples.is_end & (curve_of_sample % 2 == side))
        curves = curve_of_sample[vertices]
        wanted = (curves // 2) * span + (vertices - starts[curves])
        keys = owner * span + column  # increasing: pair by pair, monotone within a pair
        first = np.searchsorted(keys, wanted, side="left")
        last = np.searchsorted(keys, wanted, side="right")
        lonely = (both_count[last] - both_count[first]) == 0
        keep[(first[lonely] + last[lonely] - 1) // 2] = True
    return np.flatnonzero(keep)


def _lerp(points: FloatArray, u: FloatArray) -> FloatArray:
    """One de Casteljau level of ``(K, m, 2)`` points at ``(K,)`` parameters: ``(K, m−1, 2)``.

    Written as ``(1−u)·p + u·q`` so that parameters 0 and 1 return points exactly.
    """
    uu = u[:, None, None]
    return (1.0 - uu) * points[:, :-1] + uu * points[:, 1:]


def _local_parameter(t: FloatArray, low: FloatArray, high: FloatArray) -> FloatArray:
    """Local parameter in ``[low, high]``, exactly 0 and 1 at the ends."""
    u = (t - low) / (high - low)
    u[t <= low] = 0.0
    u[t >= high] = 1.0
    return u


def cut_many(items: Sequence[tuple[FloatArray, FloatArray, FloatArray]]) -> list[FloatArray]:
    """:func:`cut_between` of many curves at once: ``(points, breaks, params)`` each."""
    if not items:
        return []
    counts = np.array([breaks.size - 1 for _, breaks, _ in items], dtype=np.intp)
    pieces = np.array([params.size - 1 for _, _, params in items], dtype=np.intp)
    owner = np.repeat(np.arange(len(items)), pieces)
    start = np.concatenate([params[:-1] for _, _, params in items])
    stop = np.concatenate([params[1:] for _, _, params in items])
    breaks = np.concatenate([breaks for _, breaks, _ in items])
    break_offsets = np.concatenate(([0], np.cumsum(counts + 1)[:-1]))
    keys = 2.0 * np.repeat(np.arange(len(items)), counts + 1) + breaks
    k = np.searchsorted(keys, 2.0 * owner + 0.5 * (start + stop), side="right") - 1 \
        - break_offsets[owner]
    k = np.minimum(np.maximum(k, 0), counts[owner] - 1)
    low = breaks[break_offsets[owner] + k]
    high = breaks[break_offsets[owner] + k + 1]
    u0, u1 = _local_parameter(start, low, high), _local_parameter(stop, low, high)
    points = np.concatenate([points for points, _, _ in items])
    point_offsets = np.concatenate(([0], np.cumsum(3 * counts + 1)[:-1]))
    control = points[(point_offsets[owner] + 3 * k)[:, None] + np.arange(4)[None, :]]
    first_u0, first_u1 = _lerp(control, u0), _lerp(control, u1)
    second_00, second_01 = _lerp(first_u0, u0), _lerp(first_u0, u1)
    second_11 = _lerp(first_u1, u1)
    q0 = _lerp(second_00, u0)[:, 0]
    inner = np.stack((_lerp(second_00, u1)[:, 0], _lerp(second_01, u1)[:, 0],
                      _lerp(second_11, u1)[:, 0]), axis=1).reshape(-1, 2)   # (3P, 2)
    results = []
    piece_offsets = np.concatenate(([0], np.cumsum(pieces)))
    for c in range(len(items)):
        first, last = int(piece_offsets[c]), int(piece_offsets[c + 1])
        results.append(np.concatenate((q0[first:first + 1], inner[3 * first:3 * last]), axis=0))
    return results


def cut_between(points: FloatArray, breaks: FloatArray, params: FloatArray) -> FloatArray:
    """The curve re-cut so that its segment ``k`` runs from ``params[k]`` to ``params[k+1]``.

    Args:
        points: the curve, ``(3n+1, 2)``.
        breaks: its parameter breaks (``parameter_breaks(points)``), ``(n+1,)``.
        params: non-decreasing global parameters ``(K+1,)`` from 0 to 1 holding every value of
            ``breaks`` (so no piece crosses a segment end); equal neighbours give a
            one-point segment.

    Returns:
        ``(3K+1, 2)``, each piece the exact sub-segment (by blossoming: the pieces' control
        points are the polar values ``f(t0, t0, t1)`` and so on).
    """
    return cut_many([(points, breaks, params)])[0]


def _loop_samples(points: FloatArray, count: int) -> FloatArray:
    """``count`` samples of a loop at ``k/count``, ``k < count``; shape ``(count, 2)``."""
    return evaluate(points, np.arange(count, dtype=np.float64) / count)


def _best_shift(first: FloatArray, second: FloatArray) -> tuple[int, float]:
    """Cyclic shift ``s`` minimising ``Σ_k |first_k − second_{k+s}|²``, and that sum."""
    centred = first - first.mean(axis=0)
    other = second - first.mean(axis=0)
    spectrum = np.conj(np.fft.rfft(centred, axis=0)) * np.fft.rfft(other, axis=0)
    correlation = np.fft.irfft(spectrum, n=first.shape[0], axis=0).sum(axis=1)
    costs = (centred ** 2).sum() + (other ** 2).sum() - 2.0 * correlation
    shift = int(np.argmin(costs))
    return shift, float(costs[shift])


def align_loops(a: FloatArray, b: FloatArray,
                warp: PointMap | None = None) -> tuple[FloatArray, FloatArray, bool]:
    """Make both curves explicit loops and re-start (and maybe reverse) ``b`` to line up.

    Args:
        a: the first loop, ``(3n_a+1, 2)``.
        b: the second loop, ``(3n_b+1, 2)``, in the same space.
        warp: optional point map applied to ``a``'s samples before comparing (matching only).

    Returns:
        ``(loop_a, loop_b, reversed)``: explicit loops, ``loop_b`` starting at the sample
        that best matches ``loop_a``'s start, and whether ``loop_b`` runs against ``b``.
    """
    loop_a, loop_b = close_loop(a), close_loop(b)
    count = SAMPLES_PER_SEGMENT * max(segment_count(loop_a), segment_count(loop_b), 1)
    samples_a = _loop_samples(loop_a, count)
    if warp is not None:
        warped = np.asarray(warp(samples_a), dtype=np.float64)
        if warped.shape == samples_a.shape and bool(np.all(np.isfinite(warped))):
            samples_a = warped
    forward = _loop_samples(loop_b, count)
    backward_loop = reverse(loop_b)
    backward = _loop_samples(backward_loop, count)
    shift_f, cost_f = _best_shift(samples_a, forward)
    shift_b, cost_b = _best_shift(samples_a, backward)
    if cost_b < cost_f:
        return loop_a, restart_loop(backward_loop, shift_b / count), True
    return loop_a, restart_loop(loop_b, shift_f / count), False


def _warped_samples(samples: _SampleSet, maps: Sequence[PointMap | None]) -> FloatArray:
    """All samples ``(K, 2)`` with each pair's ``a`` (curve ``2p``) moved by its map ``maps[p]``
    (one call per distinct map); an unusable result (wrong shape, not finite) leaves that
    map's samples as they were."""
    out = samples.xy
    groups: dict[int, tuple[PointMap, list[int]]] = {}
    for index, point_map in enumerate(maps):
        if point_map is not None:
            groups.setdefault(id(point_map), (point_map, []))[1].append(index)
    if groups:
        out = samples.xy.copy()
    for point_map, members in groups.values():
        curves = 2 * np.asarray(members, dtype=np.intp)
        rows = _ranges(samples.starts[curves], samples.sizes[curves])
        stacked = samples.xy[rows]
        moved = np.asarray(point_map(stacked), dtype=np.float64)
        if moved.shape != stacked.shape or not bool(np.all(np.isfinite(moved))):
            continue
        out[rows] = moved
    return out


def _grids(samples: _SampleSet, maps: Sequence[PointMap | None],
           closed: Sequence[bool]) -> _Grids:
    """Every pair's grid input: ``a``'s samples warped, lengths normalised by the longer
    curve of the pair, turning angles (wrapping round the start for closed pairs)."""
    xy = _warped_samples(samples, maps)
    steps = np.diff(xy, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    # each curve's length, summed exactly as a slice of its own would be: curves with the
    # same sample count at once, as the rows of one array
    totals = np.zeros(samples.sizes.shape[0])
    for size in np.unique(samples.sizes).tolist():
        curves = np.flatnonzero(samples.sizes == size)
        rows = samples.starts[curves][:, None] + np.arange(size - 1)[None, :]
        totals[curves] = lengths[rows].sum(axis=1)
    scales = np.maximum(totals[0::2], totals[1::2])
    scales[~(np.isfinite(scales) & (scales > 0.0))] = 1.0
    # a step's pair: the pair of the curve of the sample it starts from
    curve_of_step = np.repeat(np.arange(samples.sizes.shape[0]), samples.sizes)[:-1]
    normalised = lengths / scales[curve_of_step // 2]
    closed_pairs = np.flatnonzero(np.asarray(closed, dtype=bool))
    closed_curves = np.sort(np.concatenate((2 * closed_pairs, 2 * closed_pairs + 1)))
    return _Grids(normalised, _turning_angles(samples, xy, steps, closed_curves),
                  samples.starts, samples.sizes[0::2] - 1, samples.sizes[1::2] - 1)


def _cut_kept(samples: _SampleSet, owner: IntArray, path_i: IntArray, path_j: IntArray,
              kept: IntArray) -> list[FloatArray]:
    """Each curve cut at the parameters of its pair's kept path nodes (as :func:`cut_many`):
    curve ``2p`` at ``a``'s parameters of pair ``p``'s nodes, curve ``2p + 1`` at ``b``'s.

    Returns one ``(3K+1, 2)`` array per curve, in curve order (views into one array).
    """
    starts = samples.starts
    pair_of = owner[kept]
    pairs = samples.sizes.shape[0] // 2
    counts = np.bincount(pair_of, minlength=pairs)  # kept nodes per pair (>= 2)
    before = np.cumsum(counts) - counts
    local = np.arange(kept.shape[0]) - before[pair_of]
    # parameters curve after curve: pair p's a-nodes, then its b-nodes
    params = np.empty(2 * kept.shape[0])
    params[2 * before[pair_of] + local] = samples.params[starts[2 * pair_of] + path_i[kept]]
    params[2 * before[pair_of] + counts[pair_of] + local] = samples.params[
        starts[2 * pair_of + 1] + path_j[kept]]
    nodes = np.repeat(counts, 2)  # per curve
    curve_count = nodes.shape[0]
    last_node = np.cumsum(nodes) - 1
    is_start = np.ones(params.shape[0], dtype=bool)
    is_start[last_node] = False
    first_node = np.flatnonzero(is_start)
    pieces = nodes - 1
    owner_piece = np.repeat(np.arange(curve_count), pieces)
    start, stop = params[first_node], params[first_node + 1]
    counts_seg = np.diff(samples.break_offsets, append=samples.breaks.shape[0]) - 1
    keys = 2.0 * np.repeat(np.arange(curve_count), counts_seg + 1) + samples.breaks
    k = np.searchsorted(keys, 2.0 * owner_piece + 0.5 * (start + stop), side="right") - 1 \
        - samples.break_offsets[owner_piece]
    k = np.minimum(np.maximum(k, 0), counts_seg[owner_piece] - 1)
    low = samples.breaks[samples.break_offsets[owner_piece] + k]
    high = samples.breaks[samples.break_offsets[owner_piece] + k + 1]
    u0, u1 = _local_parameter(start, low, high), _local_parameter(stop, low, high)
    control = samples.control[samples.first_segment[owner_piece] + k]
    first_u0, first_u1 = _lerp(control, u0), _lerp(control, u1)
    second_00, second_01 = _lerp(first_u0, u0), _lerp(first_u0, u1)
    second_11 = _lerp(first_u1, u1)
    q0 = _lerp(second_00, u0)[:, 0]
    inner = np.stack((_lerp(second_00, u1)[:, 0], _lerp(second_01, u1)[:, 0],
                      _lerp(second_11, u1)[:, 0]), axis=1).reshape(-1, 2)   # (3P, 2)
    # curve c's result: its first piece's start, then the three inner points of each piece
    first_piece = np.cumsum(pieces) - pieces
    offsets = 3 * first_piece + np.arange(curve_count)
    result = np.empty((3 * owner_piece.shape[0] + curve_count, 2))
    result[offsets] = q0[first_piece]
    result[np.arange(inner.shape[0]) + np.repeat(owner_piece, 3) + 1] = inner
    ends = (offsets + 3 * pieces + 1).tolist()
    return [result[first:last] for first, last in zip(offsets.tolist(), ends, strict=True)]


def equalise_many(pairs: Sequence[tuple[FloatArray, FloatArray]],
                  closed: Sequence[bool] | None = None,
                  warp: PointMap | None = None,
                  warps: Sequence[PointMap | None] | None = None) -> list[EqualisedPair]:
    """Equalise many matched pairs at once (one stacked solve for pairs of similar size).

    Args:
        pairs: ``(a, b)`` curves, each ``(3n+1, 2)``, in one space (key j's), ``b`` already
            oriented like ``a``.
        closed: per pair, true when both curves are closed loops (see the module notes).
        warp: optional point map ``(N, 2) → (N, 2)`` applied to ``a``'s samples before the
            work is measured. It only steers which samples correspond; the curves returned
            are cuts of the inputs, never warped.
        warps: per pair, a point map as ``warp`` (or ``None``); replaces ``warp``.

    Returns:
        one :class:`EqualisedPair` per input pair, in order.
    """
    flags = list(closed) if closed is not None else [False] * len(pairs)
    maps = list(warps) if warps is not None else [warp] * len(pairs)
    if len(flags) != len(pairs) or len(maps) != len(pairs):
        raise ValueError(f"{len(pairs)} pairs but {len(flags)} closed flags and "
                         f"{len(maps)} warps")
    results: list[EqualisedPair | None] = [None] * len(pairs)
    staged: list[tuple[int, FloatArray, FloatArray, int, bool, bool]] = []
    for index, ((a_in, b_in), is_closed) in enumerate(zip(pairs, flags, strict=True)):
        a, b = np.asarray(a_in, dtype=np.float64), np.asarray(b_in, dtype=np.float64)
        if a.ndim != 2 or b.ndim != 2 or a.shape[1] != 2 or b.shape[1] != 2:
            raise ValueError(f"curves must be (3n+1, 2) arrays, got {a.shape} and {b.shape}")
        b_reversed = False
        if is_closed and segment_count(a) > 0 and segment_count(b) > 0:
            a, b, b_reversed = align_loops(a, b, maps[index])
        count_a, count_b = segment_count(a), segment_count(b)
        if count_a == 0 or count_b == 0:
            longest = max(count_a, count_b)
            results[index] = EqualisedPair(
                a.copy() if count_a == longest else point_curve(a[0], longest),
                b.copy() if count_b == longest else point_curve(b[0], longest), b_reversed)
            continue
        staged.append((index, a, b, SAMPLES_PER_SEGMENT * max(count_a, count_b), is_closed,
                       b_reversed))
    if not staged:
        return [result for result in results if result is not None]
    samples = _sample_many([curve for entry in staged for curve in (entry[1], entry[2])],
                           [entry[3] for entry in staged for _ in range(2)])
    grids = _grids(samples, [maps[entry[0]] for entry in staged],
                   [entry[4] for entry in staged])
    owner, path_i, path_j = _solve(grids)
    kept = _kept_nodes(samples, owner, path_i, path_j)
    pieces = _cut_kept(samples, owner, path_i, path_j, kept)
    for n, (index, _, _, _, _, b_reversed) in enumerate(staged):
        results[index] = EqualisedPair(pieces[2 * n], pieces[2 * n + 1], b_reversed)
    return [result for result in results if result is not None]


def equalise(a: FloatArray, b: FloatArray, *, closed: bool = False,
             warp: PointMap | None = None) -> tuple[FloatArray, FloatArray]:
    """Cut two matched curves to the same number of segments, segment ``k`` matching ``k``.

    Args:
        a: the first curve, ``(3n_a+1, 2)``, canvas units.
        b: the second curve, ``(3n_b+1, 2)``, in the same space, already oriented like ``a``.
        closed: true when both are closed loops: ``b`` is then re-started, and re-oriented
            when that fits better, to line up with ``a`` (see the module notes).
        warp: optional point map used on ``a``'s samples when measuring the work.

    Returns:
        ``(ã, b̃)``, both ``(3ñ+1, 2)``, tracing ``a`` and ``b`` exactly. A one-point curve
        (no segments) becomes ``ñ`` one-point segments at that point.
    """
    result = equalise_many([(a, b)], [closed], warp)[0]
    return result.a, result.b
