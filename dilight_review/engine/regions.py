"""Regions (the paper's section 5.2): their outlines in a key, and how a matched pair blends.

A region's contour is read in order (``Region.contour``): a closed curve is a loop of its
own; a run of consecutive open curves is chained into one loop, each curve turned to start at
the end nearer the previous curve's end (the stored direction wins ties), with straight
segments bridging gaps and closing the loop. Ids that name no curve of the layer's key are
skipped (the loader reports them).

A matched pair of regions blends loop by loop:

1. Each loop of key i (carried into key j's space by ``A∘A_p``) is paired with the loop of key
   j holding most partners of its matched curves; loops sharing none pair by nearest centre;
   a loop left over shrinks to (or grows from) its centre.
2. Within a loop pair, the matched curves are the anchors. The key-j loop is turned to run
   the same way as the key-i loop (majority of the anchors); anchors running against it, or
   out of cyclic order (longest run in order kept), stop being anchors.
3. Between two consecutive anchors, the contour curves (and bridges) on each side are joined
   into one curve, and the two joined runs are matched and equalised. An empty run is a
   one-point curve at the junction, which grows into the other side's run or shrinks to it.
4. At each frame the anchors and runs are blended (``interp``) and placed like any matched
   curve; the pieces share their end points exactly, so every loop is closed.

A loop pair without any anchor is matched as two closed curves (start and direction chosen to
fit, see ``equalise``). Fills are always closed paths.

Colours blend in linear-light RGB (sRGB decoded, mixed, encoded again), which keeps the
middle of a red→green change from going muddy; the keys keep their exact colours.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from dilight_review.engine.bezier import line_to_cubic
from dilight_review.engine.equalise import EqualisedPair, equalise_many
from dilight_review.engine.types import PointMap, Similarity
from dilight_review.scene.model import Curve, LayerKey, Region

FloatArray = npt.NDArray[np.float64]

#: End points closer than this (canvas units) count as one point: no bridge between them.
JOIN_TOLERANCE = 1e-9


# Colours ------------------------------------------------------------------------------------


def parse_colour(text: str) -> tuple[int, int, int] | None:
    """``(r, g, b)`` 0–255 from ``#rrggbb`` or ``#rgb``; ``None`` for anything else."""
    value = text.strip().lower() if isinstance(text, str) else ""
    if not value.startswith("#"):
        return None
    digits = value[1:]
    if len(digits) == 3:
        digits = "".join(digit * 2 for digit in digits)
    if len(digits) != 6 or any(digit not in "0123456789abcdef" for digit in digits):
        return None
    return int(digits[0:2], 16), int(digits[2:4], 16), int(digits[4:6], 16)


def _to_linear(channel: float) -> float:
    c = channel / 255.0
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def _to_srgb(linear: float) -> int:
    c = min(max(linear, 0.0), 1.0)
    encoded = 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1.0 / 2.4) - 0.055
    return round(encoded * 255.0)


def blend_colour(first: str, second: str, alpha: float) -> str:
    """``first`` at α ≤ 0, ``second`` at α ≥ 1, mixed in linear-light RGB between.

    Colours that are not ``#rrggbb``/``#rgb`` switch at α = 0.5 instead of mixing.
    """
    if alpha <= 0.0 or first == second:
        return first
    if alpha >= 1.0:
        return second
    rgb_a, rgb_b = parse_colour(first), parse_colour(second)
    if rgb_a is None or rgb_b is None:
        return first if alpha < 0.5 else second
    mixed = [_to_srgb((1.0 - alpha) * _to_linear(ca) + alpha * _to_linear(cb))
             for ca, cb in zip(rgb_a, rgb_b, strict=True)]
    return "#{:02x}{:02x}{:02x}".format(*mixed)


def blend_value(first: float, second: float, alpha: float) -> float:
    """Linear blend of two numbers, exact at α = 0 and α = 1."""
    if alpha == 0.0:
        return first
    if alpha == 1.0:
        return second
    return (1.0 - alpha) * first + alpha * second


# Contours -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Piece:
    """One contour curve as a loop traverses it.

    Attributes:
        curve_id: the curve's id.
        points: its control points in the loop's direction (and space), ``(3n+1, 2)``.
        flipped: true when the loop runs against the curve's stored direction.
    """

    curve_id: str
    points: FloatArray
    flipped: bool = False

    def turned(self) -> Piece:
        """The same piece traversed the other way."""
        return Piece(self.curve_id, self.points[::-1].copy(), not self.flipped)

    def moved(self, similarity: Similarity) -> Piece:
        """The same piece with its points mapped by ``similarity``."""
        return Piece(self.curve_id, similarity.apply(self.points), self.flipped)


Loop = list[Piece]


def _gap(p: FloatArray, q: FloatArray) -> float:
    return float(np.hypot(*(p - q)))


def _orient_chain(curves: Sequence[Curve]) -> Loop:
    """Turn each open curve of a chain to start at the end nearer the previous one's end."""
    if len(curves) == 1:
        return [Piece(curves[0].id, curves[0].points, False)]
    first, second = curves[0].points, curves[1].points
    keep = min(_gap(first[-1], second[0]), _gap(first[-1], second[-1]))
    flip = min(_gap(first[0], second[0]), _gap(first[0], second[-1]))
    pieces = [Piece(curves[0].id, first, False)]
    if flip < keep:
        pieces[0] = pieces[0].turned()
    for curve in curves[1:]:
        end = pieces[-1].points[-1]
        piece = Piece(curve.id, curve.points, False)
        if _gap(end, curve.points[-1]) < _gap(end, curve.points[0]):
            piece = piece.turned()
        pieces.append(piece)
    return pieces


def contour_loops(layer_key: LayerKey, region: Region) -> list[Loop]:
    """The loops of a region in one key, as traversed pieces in key space."""
    by_id = {curve.id: curve for curve in layer_key.curves}
    loops: list[Loop] = []
    chain: list[Curve] = []
    for curve_id in region.contour:
        curve = by_id.get(curve_id)
        if curve is None:
            continue
        if curve.closed:
            if chain:
                loops.append(_orient_chain(chain))
                chain = []
            loops.append([Piece(curve.id, curve.points, False)])
        else:
            chain.append(curve)
    if chain:
        loops.append(_orient_chain(chain))
    return loops


def join_pieces(start: FloatArray, pieces: Sequence[FloatArray], end: FloatArray) -> FloatArray:
    """One curve from ``start`` through the pieces to ``end``, bridging gaps with lines.

    The result starts at ``start`` and ends at ``end`` exactly; with no pieces and
    ``start = end`` it is the one-point curve ``[start]``. Shape ``(3n+1, 2)``.
    """
    parts: list[FloatArray] = [np.asarray(start, dtype=np.float64).reshape(1, 2)]
    current = parts[0][0]
    for points in pieces:
        if _gap(current, points[0]) > JOIN_TOLERANCE:
            parts.append(line_to_cubic(current, points[0])[1:])
        parts.append(points[1:])
        current = points[-1]
    end_point = np.asarray(end, dtype=np.float64)
    if _gap(current, end_point) > JOIN_TOLERANCE:
        parts.append(line_to_cubic(current, end_point)[1:])
    joined = np.concatenate(parts, axis=0)
    if joined.shape[0] > 1:
        joined[-1] = end_point
    return joined


def loop_geometry(loop: Loop) -> FloatArray:
    """A loop as one closed path ``(3n+1, 2)`` whose last point is its first."""
    if not loop:
        return np.zeros((1, 2))
    start = loop[0].points[0]
    return join_pieces(start, [piece.points for piece in loop], start)


def region_loops(layer_key: LayerKey, region: Region) -> list[FloatArray]:
    """The closed paths of a region in one key, each ``(3n+1, 2)`` in canvas units."""
    return [loop_geometry(loop) for loop in contour_loops(layer_key, region)]


def _signed_area(path: FloatArray) -> float:
    """Shoelace area of the control polygon (sign gives the direction)."""
    x, y = path[:, 0], path[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


# Matched regions ------------------------------------------------------------------------------


@dataclass(frozen=True)
class AnchorPair:
    """A matched curve pair as the stroke plan equalised it.

    Attributes:
        a: key i's curve equalised, in key j's space, ``(3n+1, 2)``.
        b: key j's curve equalised, oriented like ``a``, ``(3n+1, 2)``.
        b_reversed: true when ``b`` runs against the stored key-j curve.
    """

    a: FloatArray
    b: FloatArray
    b_reversed: bool


@dataclass
class RegionBlend:
    """A matched region pair ready to blend: equal-shape loop pairs (key j's space).

    Attributes:
        region_a: the region in key i.
        region_b: the region in key j.
        loops: ``(loop_a, loop_b)`` closed paths of equal shape, ``loop_a`` carried by
            ``A∘A_p``.
    """

    region_a: Region
    region_b: Region
    loops: list[tuple[FloatArray, FloatArray]] = field(default_factory=list)


def _longest_in_order(values: Sequence[int]) -> list[int]:
    """Indices of a longest strictly increasing subsequence of ``values``."""
    if not values:
        return []
    best = [1] * len(values)
    previous = [-1] * len(values)
    for k in range(len(values)):
        for m in range(k):
            if values[m] < values[k] and best[m] + 1 > best[k]:
                best[k], previous[k] = best[m] + 1, m
    k = int(np.argmax(best))
    chosen = []
    while k >= 0:
        chosen.append(k)
        k = previous[k]
    return chosen[::-1]


def _centre(loop: Loop) -> FloatArray:
    return np.concatenate([piece.points for piece in loop], axis=0).mean(axis=0)


def _pair_loops(loops_a: list[Loop], loops_b: list[Loop],
                partner: Mapping[str, str]) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Loop pairs by shared anchors, then by nearest centre; and the loops left over."""
    ids_b = [{piece.curve_id for piece in loop} for loop in loops_b]
    scores = []
    for index_a, loop in enumerate(loops_a):
        for index_b, members in enumerate(ids_b):
            shared = sum(1 for piece in loop if partner.get(piece.curve_id) in members)
            if shared:
                scores.append((shared, index_a, index_b))
    pairs: list[tuple[int, int]] = []
    used_a: set[int] = set()
    used_b: set[int] = set()
    for _, index_a, index_b in sorted(scores, key=lambda item: (-item[0], item[1], item[2])):
        if index_a not in used_a and index_b not in used_b:
            pairs.append((index_a, index_b))
            used_a.add(index_a)
            used_b.add(index_b)
    free_a = [k for k in range(len(loops_a)) if k not in used_a]
    free_b = [k for k in range(len(loops_b)) if k not in used_b]
    if free_a and free_b:
        centres_a = [_centre(loops_a[k]) for k in free_a]
        centres_b = [_centre(loops_b[k]) for k in free_b]
        options = sorted((float(np.hypot(*(centres_a[x] - centres_b[y]))), x, y)
                         for x in range(len(free_a)) for y in range(len(free_b)))
        taken_a: set[int] = set()
        taken_b: set[int] = set()
        for _, x, y in options:
            if x not in taken_a and y not in taken_b:
                pairs.append((free_a[x], free_b[y]))
                taken_a.add(x)
                taken_b.add(y)
        free_a = [free_a[x] for x in range(len(free_a)) if x not in taken_a]
        free_b = [free_b[y] for y in range(len(free_b)) if y not in taken_b]
    return pairs, free_a, free_b


@dataclass
class _LoopPlan:
    """A loop pair waiting for its runs to be equalised."""

    pieces: list[tuple[str, int]]  # ("anchor", k) or ("run", request index) in loop order
    anchors: list[tuple[FloatArray, FloatArray]]


class PendingRegions:
    """Matched region pairs of one layer and span, waiting for their runs to be equalised.

    Args:
        region_pairs: ``(region in key i, region in key j)`` per region match.
        layer_key_i: the layer in key i.
        layer_key_j: the layer in key j.
        carry: the layer's ``A∘A_p`` (key i's space to key j's).
        anchors: the equalised matched curves by ``(id in key i, id in key j)``.
        carries: per region pair, the similarity carrying its key-i loops into key j's
            space (the one its anchors were carried by: an articulated group's); ``carry``
            for every pair when ``None``.

    ``requests`` and ``closed`` list the curve pairs to equalise (joined runs, anchorless
    loops, vanishing loops), ``owners`` the region pair each is for; :meth:`finish` takes
    their equalised results, in order. Several layers' requests can go to one
    ``equalise_many`` call.
    """

    def __init__(self, region_pairs: Sequence[tuple[Region, Region]], layer_key_i: LayerKey,
                 layer_key_j: LayerKey, carry: Similarity,
                 anchors: Mapping[tuple[str, str], AnchorPair],
                 carries: Sequence[Similarity] | None = None) -> None:
        self.requests: list[tuple[FloatArray, FloatArray]] = []
        self.closed: list[bool] = []
        self.owners: list[int] = []
        self._owner = 0
        self._plans: list[tuple[RegionBlend, list[_LoopPlan | int]]] = []
        partner = {a_id: b_id for a_id, b_id in anchors}
        if carries is not None and len(carries) != len(region_pairs):
            raise ValueError(f"{len(region_pairs)} region pairs but {len(carries)} carries")
        for owner, (region_a, region_b) in enumerate(region_pairs):
            self._owner = owner
            moving = carry if carries is None else carries[owner]
            loops_a = [[piece.moved(moving) for piece in loop]
                       for loop in contour_loops(layer_key_i, region_a)]
            loops_b = contour_loops(layer_key_j, region_b)
            pairs, free_a, free_b = _pair_loops(loops_a, loops_b, partner)
            loop_plans: list[_LoopPlan | int] = [
                _plan_loop_pair(loops_a[index_a], loops_b[index_b], anchors, self._request)
                for index_a, index_b in pairs]
            for index_a in free_a:
                path = loop_geometry(loops_a[index_a])
                loop_plans.append(self._request(path, path.mean(axis=0).reshape(1, 2), False))
            for index_b in free_b:
                path = loop_geometry(loops_b[index_b])
                loop_plans.append(self._request(path.mean(axis=0).reshape(1, 2), path, False))
            self._plans.append((RegionBlend(region_a, region_b), loop_plans))

    def _request(self, first: FloatArray, second: FloatArray, closed: bool) -> int:
        self.requests.append((first, second))
        self.closed.append(closed)
        self.owners.append(self._owner)
        return len(self.requests) - 1

    def finish(self, equalised: Sequence[EqualisedPair]) -> list[RegionBlend]:
        """The region blends, given the equalised ``requests`` in order."""
        if len(equalised) != len(self.requests):
            raise ValueError(f"{len(self.requests)} requests but {len(equalised)} results")
        blends = []
        for blend, loop_plans in self._plans:
            loops = []
            for loop_plan in loop_plans:
                if isinstance(loop_plan, int):
                    pair = equalised[loop_plan]
                    loops.append((pair.a, pair.b))
                    continue
                parts_a, parts_b = [], []
                for kind, index in loop_plan.pieces:
                    if kind == "anchor":
                        first, second = loop_plan.anchors[index]
                    else:
                        first, second = equalised[index].a, equalised[index].b
                    parts_a.append(first)
                    parts_b.append(second)
                loops.append((_concatenate(parts_a), _concatenate(parts_b)))
            blends.append(RegionBlend(blend.region_a, blend.region_b, loops))
        return blends


def plan_regions(
    region_pairs: Sequence[tuple[Region, Region]],
    layer_key_i: LayerKey,
    layer_key_j: LayerKey,
    carry: Similarity,
    anchors: Mapping[tuple[str, str], AnchorPair],
    warp: PointMap | None = None,
) -> list[RegionBlend]:
    """Prepare matched region pairs of one layer and span for blending.

    Args:
        region_pairs: ``(region in key i, region in key j)`` per region match.
        layer_key_i: the layer in key i.
        layer_key_j: the layer in key j.
        carry: the layer's ``A∘A_p`` (key i's space to key j's).
        anchors: the equalised matched curves by ``(id in key i, id in key j)``.
        warp: the layer's warp, used only to steer the equalisation of the joined runs.

    Returns:
        one :class:`RegionBlend` per pair, its loops of equal shape on both sides.
    """
    pending = PendingRegions(region_pairs, layer_key_i, layer_key_j, carry, anchors)
    equalised = equalise_many(pending.requests, pending.closed, warp) if pending.requests \
        else []
    return pending.finish(equalised)


def _concatenate(parts: Sequence[FloatArray]) -> FloatArray:
    """Pieces that share end points, as one path (each later piece's first point dropped)."""
    return np.concatenate([parts[0]] + [part[1:] for part in parts[1:]], axis=0)


RunRequest = Callable[[FloatArray, FloatArray, bool], int]


def _plan_loop_pair(loop_a: Loop, loop_b: Loop, anchors: Mapping[tuple[str, str], AnchorPair],
                    request: RunRequest) -> _LoopPlan | int:
    """Anchors and runs of one loop pair; the runs are queued through ``request``."""
    position_b = {piece.curve_id: k for k, piece in enumerate(loop_b)}
    partner = {a_id: (b_id, pair) for (a_id, b_id), pair in anchors.items()}

    def shared() -> list[tuple[int, int, bool]]:
        found = []
        for k, piece in enumerate(loop_a):
            entry = partner.get(piece.curve_id)
            if entry is None or entry[0] not in position_b:
                continue
            b_id, pair = entry
            m = position_b[b_id]
            agrees = piece.flipped == (loop_b[m].flipped != pair.b_reversed)
            found.append((k, m, agrees))
        return found

    found = shared()
    if sum(1 for *_, agrees in found if not agrees) > sum(1 for *_, agrees in found if agrees):
        loop_b = [piece.turned() for piece in reversed(loop_b)]
        position_b = {piece.curve_id: k for k, piece in enumerate(loop_b)}
        found = shared()
    kept = [(k, m) for k, m, agrees in found if agrees]
    if kept:
        origin = kept[0][1]
        order = [(m - origin) % len(loop_b) for _, m in kept]
        kept = [kept[k] for k in _longest_in_order(order)]
    if not kept:
        path_a, path_b = loop_geometry(loop_a), loop_geometry(loop_b)
        if _signed_area(path_a) * _signed_area(path_b) < 0.0:
            path_b = path_b[::-1].copy()
        return request(path_a, path_b, True)

    anchor_arrays: list[tuple[FloatArray, FloatArray]] = []
    for k, _ in kept:
        piece = loop_a[k]
        pair = anchors[(piece.curve_id, partner[piece.curve_id][0])]
        if piece.flipped:
            anchor_arrays.append((pair.a[::-1].copy(), pair.b[::-1].copy()))
        else:
            anchor_arrays.append((pair.a, pair.b))
    sequence: list[tuple[str, int]] = []
    count = len(kept)
    for n in range(count):
        (k_a, k_b), (next_a, next_b) = kept[n], kept[(n + 1) % count]
        start_a, start_b = anchor_arrays[n][0][-1], anchor_arrays[n][1][-1]
        end_a = anchor_arrays[(n + 1) % count][0][0]
        end_b = anchor_arrays[(n + 1) % count][1][0]
        run_a = [loop_a[x % len(loop_a)].points for x in _between(k_a, next_a, len(loop_a))]
        run_b = [loop_b[x % len(loop_b)].points for x in _between(k_b, next_b, len(loop_b))]
        sequence.append(("anchor", n))
        sequence.append(("run", request(join_pieces(start_a, run_a, end_a),
                                        join_pieces(start_b, run_b, end_b), False)))
    return _LoopPlan(sequence, anchor_arrays)


def _between(start: int, stop: int, size: int) -> range:
    """Positions strictly after ``start`` and before ``stop`` going round a loop of ``size``
    (all the others when ``start == stop``)."""
    gap = (stop - start) % size
    if gap == 0:
        gap = size
    return range(start + 1, start + gap)
