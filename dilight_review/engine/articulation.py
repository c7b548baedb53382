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
   its members are the pairs it carries to within the tolerance and to under
   :data:`BETTER_SHARE` of their residual under ``A``; it is refitted on all its members
   (:data:`REFIT_ROUNDS` times) and its members are cut to the largest set of strokes of
   key i that touch one another (:func:`touching_strokes`), so a group is one contiguous part;
4. the hypothesis that lowers the members' summed residual the most is a group when it has
   at least :data:`MIN_GROUP_PAIRS` members; its pairs leave the search and the next group is
   sought, up to :data:`MAX_GROUPS`;
5. the groups stay only when some group turns enough against what it hangs from (below;
   a group that hangs from nothing, against the layer's similarity) for its arc to differ
   from the straight path of the per-stroke blend by more than the distance floor
   (:func:`_bends`): otherwise the blend already moves the layer so (a drawing warped
   smoothly is explained piecewise by similarities that barely turn).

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

from dilight_review.engine.curves import Curves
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
MAX_PAIRS = 128
#: At most this many disagreeing pairs seed hypotheses (the longest of key j's strokes).
MAX_SEEDS = 24
#: The tolerance of a pair's residual: the distance floor plus this share of the drawing's
#: size (the RMS distance of key j's matched samples to their mean).
TOLERANCE_SHARE = 0.03
#: A member's residual under its group's similarity is under this share of its residual
#: under the layer's.
BETTER_SHARE = 0.5
#: The hypotheses that lower the residual most before refitting are refitted ...
REFINED_HYPOTHESES = 4
#: ... on their members this many times.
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


def touching_strokes(source: ComplexArray, reach: float) -> BoolArray:
    """Whether each two strokes ``(P, n)`` come within ``reach`` of each other (some
    samples of theirs do): ``(P, P)``, true on the diagonal."""
    result = np.zeros((source.shape[0], source.shape[0]), dtype=bool)
    for k in range(source.shape[0]):
        gaps = np.abs(source[k][None, :, None] - source[:, None, :]).min(axis=(1, 2))
        result[k] = gaps <= reach
    return result


def largest_connected(members: IntArray, touching: BoolArray) -> IntArray:
    """The largest set of ``members`` joined through ``touching`` (ties: the one holding the
    earliest member), increasing."""
    graph = touching[np.ix_(members, members)]
    unseen = np.ones(members.shape[0], dtype=bool)
    best = np.zeros(members.shape[0], dtype=bool)
    while unseen.any():
        part = np.zeros(members.shape[0], dtype=bool)
        frontier = part.copy()
        frontier[int(np.argmax(unseen))] = True
        while frontier.any():
            part |= frontier
            frontier = graph[frontier].any(axis=0) & ~part
        unseen &= ~part
        if part.sum() > best.sum():
            best = part
    return members[best]


def _bends(factor: complex, shift: complex, points: ComplexArray, floor: float) -> bool:
    """Whether a group whose motion relative to the layer's is ``z ↦ λ·z + t`` moves its
    ``points`` (where they end, key j's space) off the straight path by more than the
    layer's distance ``floor`` halfway: turning by ``φ`` about the motion's fixed point
    ``c``, a point at ``r`` from ``c`` strays ``r·(1 − cos(φ/2))`` from the chord of its
    arc. A group that bends less is moved as the per-stroke blend already moves it
    (translation and scale blend linearly)."""
    if abs(1.0 - factor) <= 1e-12 or points.size == 0:
        return False
    centre = shift / (1.0 - factor)
    reach = float(np.abs(points - centre).max())
    return reach * (1.0 - math.cos(0.5 * abs(cmath.phase(factor)))) > floor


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


def articulated_groups(curves_a: Curves, curves_b: Curves,
                       ids_b: Sequence[str], ids_a: Sequence[str], rows: IntArray,
                       columns: IntArray, reversed_pairs: BoolArray, layer: Similarity,
                       floor: float) -> tuple[ArticulatedGroup, ...]:
    """The articulated groups of a layer's matched pairs (the module's steps), or none.

    Args:
        curves_a: key i's strokes after the parent's similarity (document order).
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
    source = curves_a.complex_samples(SAMPLES)[rows]
    target = curves_b.complex_samples(SAMPLES)[columns]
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
    touching = touching_strokes(source, tolerance + TOUCH_SHARE * size)
    free = np.ones(count, dtype=bool)
    found: list[tuple[IntArray, complex, complex, FloatArray]] = []
    while len(found) < MAX_GROUPS:
        live = seeds[free[seeds]]
        if live.shape[0] < MIN_GROUP_PAIRS:
            break
        factors, shifts = _pair_fits(source[live], target[live])
        residuals = _residuals(factors, shifts, source, target)
        inside_all = free & (residuals <= tolerance) & (residuals < BETTER_SHARE
                                                         * layer_residual)
        first_gains = np.where(inside_all, layer_residual - residuals, 0.0).sum(axis=1)
        picked = [h for h in np.argsort(-first_gains, kind="stable")[:REFINED_HYPOTHESES]
                  if first_gains[h] > 0.0]
        best: tuple[float, IntArray, complex, complex, FloatArray] | None = None
        def explained(factor: complex, shift: complex) -> tuple[FloatArray, IntArray]:
            """Each pair's residual under ``z ↦ factor·z + shift``, and the largest touching
            set of free pairs it explains better than the layer's similarity."""
            residual = _residuals(np.array([factor]), np.array([shift]), source, target)[0]
            inside = np.flatnonzero(free & (residual <= tolerance)
                                    & (residual < BETTER_SHARE * layer_residual))
            return residual, largest_connected(inside, touching)

        for h in picked:
            factor, shift = complex(factors[h]), complex(shifts[h])
            for _ in range(REFIT_ROUNDS + 1):
                residual, members = explained(factor, shift)
                if members.shape[0] < MIN_GROUP_PAIRS:
                    break
                factor, shift = _fit(source[members].ravel(), target[members].ravel())
            else:
                residual, members = explained(factor, shift)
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
    single_cost = float(layer_residual.sum())
    cost = float(layer_residual[free].sum()) + sum(
        float(residual[members].sum()) for members, _, _, residual in found)
    base = np.flatnonzero(free & (layer_residual <= tolerance))
    if not cost < LAYER_MARGIN * single_cost or (len(found) < 2 and base.shape[0] == 0):
        return ()
    reach = tolerance + TOUCH_SHARE * size
    # with no base, the root is the group the layer's similarity explains best (a body)
    root = min(range(len(found)), key=lambda k: (float(layer_residual[found[k][0]].mean()), k))
    order, parents = _hierarchy([members for members, _, _, _ in found], base, source, reach,
                                root)
    motions = [(own, shift_a)] + [(factor, shift) for _, factor, shift, _ in found]
    groups: list[ArticulatedGroup] = []
    position = {index: k for k, index in enumerate(order)}
    bending = False
    for index in order:
        members, factor, shift, residual = found[index]
        above = parents[index]
        if above is None:  # the root of a layer whose every stroke belongs to a group
            centre = _centre(factor, shift, target[members].ravel())
            bending = bending or _bends(factor / own, shift - factor / own * shift_a,
                                        target[members].ravel(), floor)
        else:  # the part's motion relative to what it hangs from, in key j's space
            parent_factor, parent_shift = motions[0 if above < 0 else above + 1]
            relative = factor / parent_factor
            relative_shift = shift - relative * parent_shift
            centre = _centre(relative, relative_shift, target[members].ravel())
            bending = bending or _bends(relative, relative_shift, target[members].ravel(),
                                        floor)
        groups.append(ArticulatedGroup(
            members=tuple(ids_a[int(rows[k])] for k in members),
            partners=tuple(ids_b[int(columns[k])] for k in members),
            similarity=_similarity(factor, shift), centre=(centre.real, centre.imag),
            attached=above is not None, cost=float(residual[members].sum()),
            layer_cost=float(layer_residual[members].sum()),
            parent=None if above is None or above < 0 else position[above]))
    return tuple(groups) if bending else ()


def _hierarchy(groups: Sequence[IntArray], base: IntArray, source: ComplexArray,
               reach: float, root: int) -> tuple[list[int], list[int | None]]:
    """Which group hangs from what: a tree grown from the pairs that follow the layer's
    similarity (the base) when there are any, else from group ``root``, along strokes of
    key i that touch (``reach``): a group hangs from
    the first group or base it touches, reached in breadth-first order; one that touches
    none hangs from the base (or is a root of its own when there is no base).

    Returns:
        the groups' indices in the order parents first, and each group's parent: ``-1`` the
        base, an index into ``groups``, or ``None`` for a root.
    """
    def touches(first: IntArray, second: IntArray) -> bool:
        if first.shape[0] == 0 or second.shape[0] == 0:
            return False
        gaps = np.abs(source[first].ravel()[:, None] - source[second].ravel()[None, :])
        return bool(gaps.min() <= reach)

    parents: list[int | None] = [None] * len(groups)
    order: list[int] = []
    waiting = list(range(len(groups)))
    frontier: list[int] = []
    if base.shape[0] == 0:
        waiting.remove(root)
        order.append(root)
        frontier.append(root)
    else:
        for index in [k for k in waiting if touches(groups[k], base)]:
            parents[index] = -1
            order.append(index)
            frontier.append(index)
            waiting.remove(index)
    while frontier and waiting:
        current = frontier.pop(0)
        for index in [k for k in waiting if touches(groups[k], groups[current])]:
            parents[index] = current
            order.append(index)
            frontier.append(index)
            waiting.remove(index)
    for index in waiting:  # touching nothing that moves: from the base, else on its own
        parents[index] = -1 if base.shape[0] else None
        order.append(index)
    return order, parents
