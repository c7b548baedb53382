"""Piecewise cubic Bézier curves as ``(3n+1, 2)`` float64 arrays (the paper's section 3).

Segment ``k`` is ``points[3k : 3k+4]``. The whole curve is parametrised on [0, 1] with the
break ``t_k`` of segment ``k`` proportional to arc length, so uniform samples in ``t`` are
spread evenly along the drawing rather than bunched in short segments.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

#: Samples per segment used to estimate its arc length (a cubic is smooth enough that 16
#: chords are within a fraction of a percent for drawn strokes).
LENGTH_SAMPLES_PER_SEGMENT = 16

#: Bernstein basis at the arc-length sample parameters, shape ``(LENGTH_SAMPLES + 1, 4)``.
_LENGTH_T = np.linspace(0.0, 1.0, LENGTH_SAMPLES_PER_SEGMENT + 1)


def bernstein(t: npt.ArrayLike) -> FloatArray:
    """Cubic Bernstein basis at parameters ``t`` of shape ``(m,)``; returns ``(m, 4)``."""
    u = np.asarray(t, dtype=np.float64)
    v = 1.0 - u
    return np.stack((v * v * v, 3.0 * v * v * u, 3.0 * v * u * u, u * u * u), axis=-1)


_LENGTH_BASIS = bernstein(_LENGTH_T)


def segments(points: FloatArray) -> FloatArray:
    """The segments of a curve as an array of shape ``(n, 4, 2)`` (a view where possible)."""
    count = (points.shape[0] - 1) // 3
    if count == 0:
        return np.repeat(points[:1][None, :, :], 1, axis=0).repeat(4, axis=1)
    index = 3 * np.arange(count)[:, None] + np.arange(4)[None, :]
    return points[index]


def segment_lengths(points: FloatArray) -> FloatArray:
    """Approximate arc length of each segment, shape ``(n,)``, canvas units."""
    return segment_lengths_many(segments(points))


def parameter_breaks(points: FloatArray) -> FloatArray:
    """Global parameters ``0 = t_0 < … < t_n = 1`` of the segment ends, shape ``(n+1,)``.

    Proportional to arc length; a curve of zero length (or with zero-length segments among
    others) falls back to equal shares so that the breaks stay strictly increasing.
    """
    count = max((points.shape[0] - 1) // 3, 1)
    lengths = segment_lengths(points) if points.shape[0] > 1 else np.zeros(1)
    total = float(lengths.sum())
    if total <= 0.0 or not np.isfinite(total):
        shares = np.full(count, 1.0 / count)
    else:
        # a small equal share keeps zero-length segments from collapsing their interval
        shares = 0.999 * lengths / total + 0.001 / count
    breaks = np.concatenate(([0.0], np.cumsum(shares)))
    breaks[-1] = 1.0
    return breaks


def locate(points: FloatArray, t: npt.ArrayLike,
           breaks: FloatArray | None = None) -> tuple[npt.NDArray[np.intp], FloatArray]:
    """Segment index and local parameter of global parameters ``t`` of shape ``(m,)``."""
    if breaks is None:
        breaks = parameter_breaks(points)
    count = breaks.shape[0] - 1
    tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, 1.0)
    index = np.clip(np.searchsorted(breaks, tt, side="right") - 1, 0, count - 1)
    width = breaks[index + 1] - breaks[index]
    local = np.where(width > 0, (tt - breaks[index]) / np.where(width > 0, width, 1.0), 0.0)
    return index, np.clip(local, 0.0, 1.0)


def evaluate(points: FloatArray, t: npt.ArrayLike,
             breaks: FloatArray | None = None) -> FloatArray:
    """Points of the curve at global parameters ``t`` of shape ``(m,)``; returns ``(m, 2)``."""
    if points.shape[0] == 1:
        return np.repeat(points, np.size(t), axis=0)
    index, local = locate(points, t, breaks)
    control = segments(points)[index]
    return np.einsum("mk,mkd->md", bernstein(local), control)


def split_segment(segment: FloatArray, u: float) -> tuple[FloatArray, FloatArray]:
    """De Casteljau split of one cubic ``(4, 2)`` at local parameter ``u``: two ``(4, 2)``."""
    p0, p1, p2, p3 = segment
    p01, p12, p23 = p0 + u * (p1 - p0), p1 + u * (p2 - p1), p2 + u * (p3 - p2)
    p012, p123 = p01 + u * (p12 - p01), p12 + u * (p23 - p12)
    mid = p012 + u * (p123 - p012)
    return np.array([p0, p01, p012, mid]), np.array([mid, p123, p23, p3])


def reverse(points: FloatArray) -> FloatArray:
    """The same curve traversed the other way, shape unchanged."""
    return points[::-1].copy()


def line_to_cubic(start: npt.ArrayLike, end: npt.ArrayLike) -> FloatArray:
    """Exact cubic ``(4, 2)`` of the straight segment (control points at thirds)."""
    p0, p3 = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
    return np.array([p0, p0 + (p3 - p0) / 3.0, p0 + 2.0 * (p3 - p0) / 3.0, p3])


def segment_lengths_many(segment_array: FloatArray) -> FloatArray:
    """Approximate arc length of segments ``(S, 4, 2)``; returns ``(S,)`` canvas units.

    Each segment is the length of its polyline through ``LENGTH_SAMPLES_PER_SEGMENT + 1``
    points; all segments' points come from one matrix product.
    """
    count = segment_array.shape[0]
    if count == 0:
        return np.zeros(0)
    controls = np.ascontiguousarray(np.swapaxes(segment_array, 0, 1)).reshape(4, -1)
    points = (_LENGTH_BASIS @ controls).reshape(_LENGTH_BASIS.shape[0], count, 2)
    steps = points[1:] - points[:-1]
    steps *= steps
    return np.sqrt(steps[..., 0] + steps[..., 1]).sum(axis=0)
