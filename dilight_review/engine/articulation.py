"""Articulated motion inside one layer: groups of matched strokes with a motion of their own.

One similarity ``A`` per layer (section 4.2) cannot explain a layer that holds parts moving
differently: two legs drawn in one layer, an arm drawn with the body. Interpolating such a
layer with ``A`` alone leaves the parts' motions to the per-stroke blend, which moves every
point on a straight line, so a swinging leg shrinks through the middle of the span.

After the layer's matching, the matched pairs that ``A`` does not explain are clustered into
groups that move rigidly together (:func:`articulated_groups`):

1. every pair's residual under ``A``: the mean distance of corresponding samples of
   ``A(c_i)`` and ``c_j`` (equal steps of the curve parameter, the better way along as the
   match says, as Eq. 1), canvas units;
2. a pair disagrees with ``A`` when its residual exceeds the layer's tolerance
   (:func:`_tolerance`: the distance floor plus :data:`TOLERANCE_SHARE` of the drawing's size);
3. each disagreeing pair's own least-squares similarity is a hypothesis (RANSAC over pairs);
   its members are the disagreeing pairs it carries to within the tolerance and to under
   :data:`BETTER_SHARE` of their residual under ``A``; it is refitted on all its members
   (:data:`REFIT_ROUNDS` times) and its members are cut to the largest set of strokes of
   key i that touch one another (:func:`_touching`), so a group is one contiguous part;
4. the hypothesis that lowers the members' summed residual the most is a group when it has
   at least :data:`MIN_GROUP_PAIRS` members; its pairs leave the search and the next group is
   sought, up to :data:`MAX_GROUPS`.

The groups stand only when the evidence is clear: the layer's matching cost (the summed
residual of all its pairs) with each group's pairs measured after the group's similarity is
under :data:`LAYER_MARGIN` of the cost under ``A`` alone, and the layer shows at least two
motions (two groups, or a group and pairs that ``A`` explains). Otherwise there are none and
the layer is interpolated exactly as without this module.

Each group's centre of rotation (:func:`_centre`): when some of the layer's pairs agree with
``A`` (the rest of the drawing), the group hangs from the layer's motion and its centre is
the joint, the fixed point of its motion relative to the layer's, ``G∘A⁻¹``: the one point
where the part and the rest of the drawing agree. Otherwise (every stroke belongs to some
part) the group moves on its own about the fixed point of ``G``. A motion that is nearly a
translation has its fixed point far away; then the centre is the group's centroid.
Inbetweens place the group's strokes with the group's interpolated similarity about that
centre (``span_plan``, ``placement``), so they swing on arcs.

All samples and similarities are in key j's canvas units; key i's strokes are taken after the
parent's similarity ``A_p`` (as ``A`` is).
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from dilight_review.engine.bezier import CurveBatch
from dilight_review.engine.types import ArticulatedGroup, Similarity

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: Samples per stroke (equal steps of the curve parameter, as Eq. 1).
SAMPLES = 16
#: A group holds at least this many matched pairs.
MIN_GROUP_PAIRS = 2
#: At most this many groups per layer and key pair.
MAX_GROUPS = 4
#: Layers with more matched pairs than this are not searched (a drawing of that many
#: strokes is not one articulated figure in one layer).
MAX_PAIRS = 256
#: At most this many disagreeing pairs seed hypotheses (the longest of key j's strokes).
MAX_SEEDS = 64
#: The tolerance of a pair's residual: the distance floor plus this share of the drawing's
#: size (the RMS distance of key j's matched samples to their mean).
TOLERANCE_SHARE = 0.03
#: A member's residual under its group's similarity is under this share of its residual
#: under the layer's.
BETTER_SHARE = 0.5
#: A hypothesis is refitted on its members this many times.
REFIT_ROUNDS = 2
#: The groups stand when the layer's cost with them is under this share of the cost
#: without.
LAYER_MARGIN = 0.5
#: Two strokes touch when some samples of theirs are within the tolerance plus this share of
#: the drawing's size.
TOUCH_SHARE = 0.05
#: A fixed point farther from the group's centroid than this many times the group's size
#: (RMS distance of its samples to their mean) is not a centre: the centroid is taken.
FAR_CENTRE = 3.0


def _fit(source: ComplexArray, target: ComplexArray) -> tuple[complex, complex]:
    """The least-squares similarity ``z ↦ λ·z + t`` carrying ``source`` onto ``target``
    (complex points, the same shape): ``(λ, t)``; ``λ = 1`` for a source of no extent."""
    mean_s, mean_t = complex(source.mean()), complex(target.mean())
    centred_s, centred_t = source - mean_s, target - mean_t
    spread = float(np.sum(np.abs(centred_s) ** 2))
    factor = complex(np.sum(np.conj(centred_s) * centred_t)) / spread if spread > 1e-18 \
        else 1.0 + 0.0j
    return factor, mean_t - factor * mean_s


def _pair_fits(source: ComplexArray, target: ComplexArray) -> tuple[ComplexArray, ComplexArray]:
    """:func:`_fit` of each row of ``source`` onto the same row of ``target`` ``(P, n)``:
    ``λ`` and ``t``, ``(P,)`` each."""
    mean_s, mean_t = source.mean(axis=1), target.mean(axis=1)
    centred_s, centred_t = source - mean_s[:, None], target - mean_t[:, None]
    spread = np.sum(np.abs(centred_s) ** 2, axis=1)
    cross = np.sum(np.conj(centred_s) * centred_t, axis=1)
    factor = np.divide(cross, spread, out=np.ones_like(cross), where=spread > 1e-18)
    return factor, mean_t - factor * mean_s


def _residuals(factors: ComplexArray, shifts: ComplexArray, source: ComplexArray,
               target: ComplexArray) -> FloatArray:
    """Mean sample distance of every pair ``(P, n)`` under every similarity ``(H,)``:
    ``(H, P)``."""
    carried = factors[:, None, None] * source[None] + shifts[:, None, None]
    return np.asarray(np.abs(carried - target[None]).mean(axis=2), dtype=np.float64)


def _similarity(factor: complex, shift: complex) -> Similarity:
    return Similarity(abs(factor), cmath.phase(factor), shift.real, shift.imag)


def _touching(source: ComplexArray, reach: float) -> BoolArray:
    """Whether each two strokes ``(P, n)`` come within ``reach`` of each other: ``(P, P)``."""
    result = np.zeros((source.shape[0], source.shape[0]), dtype=bool)
    for k in range(source.shape[0]):
        gaps = np.abs(source[k][None, :, None] - source[:, None, :]).min(axis=(1, 2))
        result[k] = gaps <= reach
    return result


def _largest_connected(members: IntArray, touching: BoolArray) -> IntArray:
    """The largest set of ``members`` joined through ``touching`` (ties: the one holding the
    earliest member), increasing."""
    left = set(members.tolist())
    best: list[int] = []
    for start in members.tolist():
        if start not in left:
            continue
        part, frontier = {start}, [start]
        left.discard(start)
        while frontier:
            current = frontier.pop()
            for other in [k for k in left if touching[current, k]]:
                left.discard(other)
                part.add(other)
                frontier.append(other)
        if len(part) > len(best):
            best = sorted(part)
    return np.asarray(best, dtype=np.intp)


def _tolerance(target: ComplexArray, floor: float) -> tuple[float, float]:
    """The drawing's size (RMS distance of key j's matched samples to their mean) and the
    tolerance of a pair's residual, canvas units."""
    size = float(np.sqrt(np.mean(np.abs(target - target.mean()) ** 2)))
    return size, float(floor) + TOLERANCE_SHARE * size


def _centre(factor: complex, shift: complex, carried: ComplexArray) -> complex:
    """The centre of rotation of the motion ``z ↦ λ·z + t`` for a part whose points end at
    ``carried``: its fixed point ``t / (1 − λ)``, or the part's centroid when that lies
    farther than :data:`FAR_CENTRE` sizes from it (a motion that is nearly a translation)."""
    centroid = complex(carried.mean())
    size = float(np.sqrt(np.mean(np.abs(carried - centroid) ** 2)))
    if abs(1.0 - factor) > 1e-12:
        fixed = shift / (1.0 - factor)
        if abs(fixed - centroid) <= FAR_CENTRE * max(size, 1e-9):
            return fixed
    return centroid


def articulated_groups(curves_a: Sequence[FloatArray], curves_b: Sequence[FloatArray],
                       ids_b: Sequence[str], ids_a: Sequence[str], rows: IntArray,
                       columns: IntArray, reversed_pairs: BoolArray, layer: Similarity,
                       floor: float) -> tuple[ArticulatedGroup, ...]:
    """The articulated groups of a layer's matched pairs (the module's steps), or none.

    Args:
        curves_a: key i's strokes after the parent's similarity, control points
            ``(3n+1, 2)`` each (document order).
        curves_b: key j's strokes.
        ids_b: key j's curve ids (document order).
        ids_a: key i's curve ids.
        rows: the matched pairs' strokes of key i, ``(P,)``.
        columns: their partners in key j, ``(P,)``.
        reversed_pairs: whether each partner runs the other way, ``(P,)``.
        layer: the layer's own similarity ``A`` (after the parent's).
        floor: the layer's distance floor, canvas units.

    Returns:
        the groups, largest gain first (members in the order of the matches); empty unless
        the evidence is clear.
    """
    count = int(rows.shape[0])
    if count < MIN_GROUP_PAIRS or count > MAX_PAIRS:
        return ()
    source = CurveBatch([np.asarray(curves_a[int(k)], dtype=np.float64)
                         for k in rows]).sample_complex(SAMPLES)
    target = CurveBatch([np.asarray(curves_b[int(k)], dtype=np.float64)
                         for k in columns]).sample_complex(SAMPLES)
    target = np.where(np.asarray(reversed_pairs, dtype=bool)[:, None], target[:, ::-1], target)
    size, tolerance = _tolerance(target, floor)
    if not size > 0.0:
        return ()
    own = complex(layer.scale * math.cos(layer.angle), layer.scale * math.sin(layer.angle))
    shift_a = complex(layer.tx, layer.ty)
    layer_residual = _residuals(np.array([own]), np.array([shift_a]), source, target)[0]
    disagreeing = np.flatnonzero(layer_residual > tolerance)
    if disagreeing.shape[0] < MIN_GROUP_PAIRS:
        return ()
    lengths = np.abs(np.diff(target, axis=1)).sum(axis=1)
    seeds = disagreeing[np.argsort(-lengths[disagreeing], kind="stable")[:MAX_SEEDS]]
    touching = np.zeros((count, count), dtype=bool)
    touching[np.ix_(disagreeing, disagreeing)] = _touching(source[disagreeing],
                                                           tolerance + TOUCH_SHARE * size)
    candidate = np.zeros(count, dtype=bool)
    candidate[disagreeing] = True
    free = np.ones(count, dtype=bool)
    found: list[tuple[IntArray, complex, complex, FloatArray]] = []
    while len(found) < MAX_GROUPS:
        live = seeds[free[seeds]]
        if live.shape[0] < MIN_GROUP_PAIRS:
            break
        factors, shifts = _pair_fits(source[live], target[live])
        best: tuple[float, IntArray, complex, complex, FloatArray] | None = None
        for factor, shift in zip(factors.tolist(), shifts.tolist(), strict=True):
            for _ in range(REFIT_ROUNDS + 1):
                residual = _residuals(np.array([factor]), np.array([shift]), source,
                                      target)[0]
                inside = np.flatnonzero(free & candidate & (residual <= tolerance)
                                        & (residual < BETTER_SHARE * layer_residual))
                members = _largest_connected(inside, touching)
                if members.shape[0] < MIN_GROUP_PAIRS:
                    break
                factor, shift = _fit(source[members].ravel(), target[members].ravel())
            else:
                residual = _residuals(np.array([factor]), np.array([shift]), source,
                                      target)[0]
                inside = np.flatnonzero(free & candidate & (residual <= tolerance)
                                        & (residual < BETTER_SHARE * layer_residual))
                members = _largest_connected(inside, touching)
                if members.shape[0] < MIN_GROUP_PAIRS:
                    continue
                gain = float(np.sum(layer_residual[members] - residual[members]))
                if best is None or gain > best[0]:
                    best = (gain, members, factor, shift, residual)
        if best is None:
            break
        _, members, factor, shift, residual = best
        found.append((members, factor, shift, residual))
        free[members] = False
    if not found:
        return ()
    grouped = ~free
    single_cost = float(layer_residual.sum())
    cost = float(layer_residual[free].sum()) + sum(
        float(residual[members].sum()) for members, _, _, residual in found)
    base = np.flatnonzero(free & (layer_residual <= tolerance))
    attached = base.shape[0] > 0
    if not cost < LAYER_MARGIN * single_cost or (len(found) < 2 and not attached) \
            or not grouped.any():
        return ()
    groups = []
    for members, factor, shift, residual in found:
        if attached:  # the part's motion relative to the layer's, in key j's space
            relative_factor = factor / own
            centre = _centre(relative_factor, shift - relative_factor * shift_a,
                             target[members].ravel())
        else:
            centre = _centre(factor, shift, target[members].ravel())
        groups.append(ArticulatedGroup(
            members=tuple(ids_a[int(rows[k])] for k in members),
            partners=tuple(ids_b[int(columns[k])] for k in members),
            similarity=_similarity(factor, shift), centre=(centre.real, centre.imag),
            attached=attached, cost=float(residual[members].sum()),
            layer_cost=float(layer_residual[members].sum())))
    return tuple(groups)
