"""``interp(c¹, c², α)`` (the paper's section 4.4, Fig. 9): blend two equalised curves.

The control points are blended linearly; then, at each joint ``q`` between two segments where
*both* inputs are G1 (the two handles at ``q`` point in opposite directions, within
``G1_ANGLE_TOLERANCE``), G1 is restored: with ``p`` and ``r`` the handles beside ``q``,
``u = p − q``, ``v = r − q``, ``d = r − p``, ``p`` moves to ``q − (|u|/|d|)·d`` and ``r`` to
``q + (|v|/|d|)·d``. The joints themselves never move, so pieces that share an end point still
share it after blending.

At ``α = 0`` and ``α = 1`` the result is the input itself, bit for bit: the blend is written
``(1−α)·c¹ + α·c²`` and the G1 step is skipped there (the inputs already are what they are).

:class:`BlendBatch` does the same for many curve pairs at once (one concatenated array, the
G1 joints found once), which is what the inbetweening engine uses per layer and span.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

#: Largest angle (radians) between the two handles' directions at a joint for the joint to
#: count as G1. Tight on purpose: the correction at a joint that is only nearly G1 moves its
#: handles by about |handle|·angle, and that should stay far below a pixel near the keys.
G1_ANGLE_TOLERANCE = 2e-3

#: Handles shorter than this (canvas units) have no direction: such a joint is not G1.
MIN_HANDLE_LENGTH = 1e-9


def g1_joints(points: FloatArray, closed: bool = False) -> IntArray:
    """Indices ``q`` of the joints of a curve that are G1, shape ``(J,)``.

    A joint ``q = 3k`` (``0 < k < n``) is G1 when its handles ``points[q−1] − points[q]`` and
    ``points[q+1] − points[q]`` both have length and point in opposite directions within
    ``G1_ANGLE_TOLERANCE``. With ``closed`` and a curve that ends where it starts, the start
    point counts as a joint too (index 0, handles ``points[−2]`` and ``points[1]``).
    """
    count = (points.shape[0] - 1) // 3
    joints = 3 * np.arange(1, count, dtype=np.intp)
    before, after = joints - 1, joints + 1
    if closed and count >= 1 and np.array_equal(points[0], points[-1]):
        joints = np.concatenate(([0], joints))
        before = np.concatenate(([points.shape[0] - 2], before))
        after = np.concatenate(([1], after))
    if joints.size == 0:
        return joints
    u = points[before] - points[joints]
    v = points[after] - points[joints]
    length_u, length_v = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
    has_length = (length_u > MIN_HANDLE_LENGTH) & (length_v > MIN_HANDLE_LENGTH)
    safe = np.where(has_length, length_u * length_v, 1.0)
    cosine = -np.einsum("kd,kd->k", u, v) / safe
    g1 = has_length & (cosine >= math.cos(G1_ANGLE_TOLERANCE))
    return joints[g1]


def _handles(points: FloatArray, joints: IntArray, loop_lengths: IntArray | None = None,
             loop_starts: IntArray | None = None) -> tuple[IntArray, IntArray]:
    """Indices of the handles before and after each joint."""
    before, after = joints - 1, joints + 1
    if loop_starts is not None and loop_lengths is not None:
        at_start = np.isin(joints, loop_starts)
        if at_start.any():
            which = np.searchsorted(loop_starts, joints[at_start])
            before[at_start] = loop_starts[which] + loop_lengths[which] - 2
    return before, after


def restore_g1(points: FloatArray, joints: IntArray, before: IntArray, after: IntArray) -> None:
    """Make ``points`` G1 at ``joints`` in place (the paper's formula; Fig. 9).

    Each handle keeps its length; both turn onto the line through the joint parallel to
    ``d = r − p``. A joint whose handles coincide (``|d| = 0``) is left alone.
    """
    if joints.size == 0:
        return
    q, p, r = points[joints], points[before], points[after]
    d = r - p
    length_d = np.linalg.norm(d, axis=1)
    ok = length_d > MIN_HANDLE_LENGTH
    if not ok.any():
        return
    q, p, r, d, length_d = q[ok], p[ok], r[ok], d[ok], length_d[ok]
    unit = d / length_d[:, None]
    length_u = np.linalg.norm(p - q, axis=1)
    length_v = np.linalg.norm(r - q, axis=1)
    points[before[ok]] = q - length_u[:, None] * unit
    points[after[ok]] = q + length_v[:, None] * unit


def interp(c1: npt.ArrayLike, c2: npt.ArrayLike, alpha: float, closed: bool = False) -> FloatArray:
    """Blend two curves with the same number of control points, keeping shared G1 joints.

    Args:
        c1: the curve at ``α = 0``, shape ``(3n+1, 2)``.
        c2: the curve at ``α = 1``, shape ``(3n+1, 2)``.
        alpha: the blend parameter (0 gives ``c1``, 1 gives ``c2``, exactly).
        closed: both curves are loops; their start point is a joint too when both end there.

    Returns:
        a new ``(3n+1, 2)`` array.

    Raises:
        ValueError: when the shapes differ.
    """
    first = np.asarray(c1, dtype=np.float64)
    second = np.asarray(c2, dtype=np.float64)
    if first.shape != second.shape:
        raise ValueError(f"interp needs curves of one shape, got {first.shape} and {second.shape}")
    if alpha == 0.0:
        return first.copy()
    if alpha == 1.0:
        return second.copy()
    blended = (1.0 - alpha) * first + alpha * second
    joints = np.intersect1d(g1_joints(first, closed), g1_joints(second, closed))
    before, after = joints - 1, joints + 1
    if joints.size and joints[0] == 0:
        before[0] = first.shape[0] - 2
    pass
    return blended


class BlendBatch:
    """Many curve pairs blended together, each frame in a few array operations.

    Args:
        pairs: ``(c1, c2, closed)`` per curve: equal-shape ``(3n+1, 2)`` arrays and whether
            the pair is a loop.

    ``at(α)`` returns one ``(3n+1, 2)`` array per pair (views into one fresh array).
    """

    def __init__(self, pairs: Sequence[tuple[FloatArray, FloatArray, bool]]) -> None:
        firsts, seconds, joints, loop_starts, loop_lengths = [], [], [], [], []
        self._sizes: list[int] = []
        offset = 0
        for c1, c2, closed in pairs:
            first = np.asarray(c1, dtype=np.float64)
            second = np.asarray(c2, dtype=np.float64)
            if first.shape != second.shape:
                raise ValueError(
                    f"a blend needs curves of one shape, got {first.shape} and {second.shape}")
            shared = np.intersect1d(g1_joints(first, closed), g1_joints(second, closed))
            joints.append(shared + offset)
            if shared.size and shared[0] == 0:
                loop_starts.append(offset)
                loop_lengths.append(first.shape[0])
            firsts.append(first)
            seconds.append(second)
            self._sizes.append(first.shape[0])
            offset += first.shape[0]
        self._first = np.concatenate(firsts) if firsts else np.zeros((0, 2))
        self._second = np.concatenate(seconds) if seconds else np.zeros((0, 2))
        self._joints = np.concatenate(joints) if joints else np.zeros(0, dtype=np.intp)
        self._before, self._after = _handles(
            self._first, self._joints, np.asarray(loop_lengths, dtype=np.intp),
            np.asarray(loop_starts, dtype=np.intp))
        self._splits = np.cumsum(self._sizes)[:-1] if self._sizes else np.zeros(0, np.intp)

    def __len__(self) -> int:
        return len(self._sizes)

    @property
    def point_count(self) -> int:
        """Control points over all pairs."""
        return int(self._first.shape[0])

    def blended(self, alpha: float) -> FloatArray:
        """All pairs blended at ``alpha``, concatenated: ``(Σ(3n+1), 2)``."""
        if alpha == 0.0:
            return self._first.copy()
        if alpha == 1.0:
            return self._second.copy()
        out = (1.0 - alpha) * self._first + alpha * self._second
        restore_g1(out, self._joints, self._before, self._after)
        return out

    def split(self, concatenated: FloatArray) -> list[FloatArray]:
        """Cut a concatenated ``(Σ(3n+1), 2)`` array back into one array per pair."""
        if not self._sizes:
            return []
        return list(np.split(concatenated, self._splits))

    def at(self, alpha: float) -> list[FloatArray]:
        """One blended ``(3n+1, 2)`` array per pair at ``alpha``."""
        return self.split(self.blended(alpha))
