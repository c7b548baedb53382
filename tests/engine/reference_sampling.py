"""Bézier sampling written with numpy, one curve or one batch of equal segment counts at a
time: a reference the compiled sampling (``kernels.curves``, read through
``engine.curves.Curves``) is compared with, within a tolerance (tests only)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dilight_review.engine.bezier import bernstein, evaluate, segment_lengths_many

FloatArray = npt.NDArray[np.float64]


def sample_uniform(points: FloatArray, count: int) -> FloatArray:
    """``count`` points at ``t = k/(count−1)``, shape ``(count, 2)`` (the samples of Eq. 1)."""
    return evaluate(points, np.linspace(0.0, 1.0, count))


def parameter_breaks_batch(points: FloatArray) -> FloatArray:
    """:func:`parameter_breaks` of ``K`` curves with the same segment count at once.

    Args:
        points: control points of shape ``(K, 3n+1, 2)``, ``n >= 1``.

    Returns:
        the breaks, shape ``(K, n+1)``, equal to ``parameter_breaks`` of each curve.
    """
    count = (points.shape[1] - 1) // 3
    index = 3 * np.arange(count)[:, None] + np.arange(4)[None, :]
    control = points[:, index]  # (K, n, 4, 2)
    lengths = segment_lengths_many(control.reshape(-1, 4, 2)).reshape(points.shape[0], count)
    totals = lengths.sum(axis=1, keepdims=True)
    usable = (totals > 0.0) & np.isfinite(totals)
    safe_totals = np.where(usable, totals, 1.0)
    shares = np.where(usable, 0.999 * lengths / safe_totals + 0.001 / count, 1.0 / count)
    breaks = np.concatenate((np.zeros((points.shape[0], 1)), np.cumsum(shares, axis=1)), axis=1)
    breaks[:, -1] = 1.0
    return breaks


def sample_uniform_batch(points: FloatArray, count: int) -> FloatArray:
    """:func:`sample_uniform` of ``K`` curves with the same segment count at once.

    Args:
        points: control points of shape ``(K, 3n+1, 2)``, ``n >= 0``.
        count: samples per curve, at ``t = k/(count−1)``.

    Returns:
        the samples, shape ``(K, count, 2)``, equal (to rounding) to ``sample_uniform`` of
        each curve.
    """
    curves = points.shape[0]
    if points.shape[1] == 1:
        return np.repeat(points, count, axis=1)
    t = np.linspace(0.0, 1.0, count)
    breaks = parameter_breaks_batch(points)  # (K, n+1)
    # segment of each sample: how many interior breaks lie at or before it
    index = (breaks[:, None, 1:-1] <= t[None, :, None]).sum(axis=2)  # (K, count)
    low = np.take_along_axis(breaks, index, axis=1)
    high = np.take_along_axis(breaks, index + 1, axis=1)
    width = high - low
    local = np.where(width > 0, (t[None, :] - low) / np.where(width > 0, width, 1.0), 0.0)
    local = np.clip(local, 0.0, 1.0)
    point_index = 3 * index[:, :, None] + np.arange(4)[None, None, :]  # (K, count, 4)
    control = points[np.arange(curves)[:, None, None], point_index]  # (K, count, 4, 2)
    basis = bernstein(local)  # (K, count, 4)
    return np.einsum("bmk,bmkd->bmd", basis, control)
