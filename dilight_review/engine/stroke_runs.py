"""Strokes that split or merge between keys: one stroke of one key drawn as a run of 2 to
:data:`MAX_RUN` strokes of the other, end to end (the usual case in art redrawn frame by
frame). See ``docs/architecture.md``.

After the one-to-one matching of a layer (section 4.3), each open stroke of either key left
unmatched or poorly matched (its match neither forced nor within :data:`CONFIDENT_SHARE` of
the automatic cut: such a match is confident and never replaced) is compared with runs of
the other key's strokes, themselves unmatched, poorly matched or matched to it, that lie
along it: strokes whose samples are near it, ordered by where they lie along it and turned
to run its way, chained in that order (other strokes may lie between), each one's end
within :data:`JOIN_SHARE` of the single stroke's length (plus the distance floor) of the
next one's start. A run's strokes are joined end to end (a straight segment bridges each
gap) and the join is measured against the single stroke by Eq. (1), key i's side carried
by the layer's fitted motion M∘A∘A_p (the prepared layer's carried art). A run is taken
when it is within the layer's threshold and clearly better than every one-to-one match it
would replace: each of those (the single stroke's own match and every member's) and the
single stroke's best one-to-one distance to any stroke are at least :data:`RUN_ADVANTAGE`
times the run's distance plus :data:`ADVANTAGE_FLOORS` distance floors; a forced match or
a forbidden pair is never part of one. Runs are taken best first, a stroke in one run at
most. Only the dense path (layers of at most ``prepared.DENSE_LIMIT`` curves a side)
searches for runs.

Interpolation cuts the single stroke into one piece per member at arc-length fractions
given by the members' lengths (:func:`split_by_length`); each piece is then a matched pair
with its member (``span_plan``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dilight_review.engine.bezier import evaluate, line_to_cubic, locate, split_segment
from dilight_review.engine.distance import curve_distance
from dilight_review.engine.prepared import PreparedLayer, Side
from dilight_review.engine.types import RunMatch

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: A one-to-one match is confident (never replaced by a run) when forced or within this
#: share of the layer's automatic cut (of :data:`CONFIDENT_FLOORS` distance floors when the
#: layer has none); only strokes left unmatched or matched farther are run candidates.
CONFIDENT_SHARE = 0.5
CONFIDENT_FLOORS = 4.0
#: Most strokes in one run.
MAX_RUN = 4
#: Largest gap between consecutive members of a run, as a share of the single stroke's
#: length (plus the distance floor).
JOIN_SHARE = 0.15
#: A run replaces one-to-one matches only when each is at least this many times as far as
#: the run (plus the distance floor), and the single stroke has no one-to-one partner as
#: near as that.
RUN_ADVANTAGE = 2.0
#: Distance floors added to the run's distance times :data:`RUN_ADVANTAGE`.
ADVANTAGE_FLOORS = 1.0
#: A member's length is at most this share of the single stroke's.
MEMBER_LENGTH_SHARE = 1.05
#: Nearest strokes along a single stroke considered as members.
MEMBER_CANDIDATES = 8
#: Samples of a single stroke along which members are placed.
TRACE_SAMPLES = 128
#: Samples of each candidate member.
MEMBER_SAMPLES = 16
#: A stroke whose ends are closer than this share of its length is a loop (no runs).
LOOP_SHARE = 1e-6


@dataclass(frozen=True)
class Run:
    """A run found in a prepared layer, by curve index.

    Attributes:
        side: the side of the single stroke: ``"a"`` (key i, a split) or ``"b"`` (a merge).
        single: its index on that side.
        members: the run's indices on the other side, in order along the single stroke.
        reversed: per member, whether it runs against the single stroke.
        cuts: arc-length fractions in (0, 1) where the single stroke is cut, ``(k − 1)``.
        distance: Eq. (1) between the single stroke and the joined run, canvas units.
    """

    side: Side
    single: int
    members: tuple[int, ...]
    reversed: tuple[bool, ...]
    cuts: tuple[float, ...]
    distance: float

    def rows(self) -> tuple[int, ...]:
        """Its curves of key i."""
        return (self.single,) if self.side == "a" else self.members

    def columns(self) -> tuple[int, ...]:
        """Its curves of key j."""
        return self.members if self.side == "a" else (self.single,)


def join_run(curves: Sequence[FloatArray], reversed_flags: Sequence[bool]) -> FloatArray:
    """Curves ``(3n+1, 2)`` joined end to end into one, each turned when its flag is set, a
    straight segment bridging each gap: ``(3m+1, 2)``."""
    parts: list[FloatArray] = []
    end: FloatArray | None = None
    for points, back in zip(curves, reversed_flags, strict=True):
        oriented = points[::-1] if back else points
        if end is None:
            parts.append(oriented)
        else:
            if float(np.hypot(*(oriented[0] - end))) > 0.0:
                parts.append(line_to_cubic(end, oriented[0])[1:])
            parts.append(oriented[1:])
        end = oriented[-1]
    return np.concatenate(parts)


def arc_parameters(points: FloatArray, fractions: npt.ArrayLike) -> FloatArray:
    """Global curve parameters (``bezier.parameter_breaks``) at arc-length fractions
    ``(m,)`` of a curve ``(3n+1, 2)``: ``(m,)``."""
    t = np.linspace(0.0, 1.0, TRACE_SAMPLES * max((points.shape[0] - 1) // 3, 1) + 1)
    trace = evaluate(points, t)
    along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(trace, axis=0).T))))
    if along[-1] <= 0.0:
        return np.clip(np.asarray(fractions, dtype=np.float64), 0.0, 1.0)
    return np.interp(np.asarray(fractions, dtype=np.float64) * along[-1], along, t)


def split_at(points: FloatArray, params: npt.ArrayLike) -> list[FloatArray]:
    """A curve ``(3n+1, 2)`` cut at increasing global parameters ``params`` in (0, 1) into
    ``len(params) + 1`` pieces, each ``(3m+1, 2)``, tracing it exactly end to end (De
    Casteljau splits)."""
    if points.shape[0] < 4:
        return [points.copy() for _ in range(np.size(params) + 1)]
    index, local = locate(points, params)
    cuts = sorted(zip(index.tolist(), local.tolist(), strict=True))
    pieces: list[FloatArray] = []
    current: list[FloatArray] = [points[:1]]

    def close_piece() -> None:
        pieces.append(np.concatenate(current))
        current[:] = [current[-1][-1:]]

    position = 0
    for segment in range((points.shape[0] - 1) // 3):
        remaining, start, at_end = points[3 * segment:3 * segment + 4], 0.0, 0
        while position < len(cuts) and cuts[position][0] == segment:
            u = cuts[position][1]
            position += 1
            if u >= 1.0 - 1e-12:
                at_end += 1
            elif u - start <= 1e-12:
                close_piece()
            else:
                left, remaining = split_segment(remaining, (u - start) / (1.0 - start))
                start = u
                current.append(left[1:])
                close_piece()
        current.append(remaining[1:])
        for _ in range(at_end):
            close_piece()
    pieces.append(np.concatenate(current))
    return pieces


def split_by_length(points: FloatArray, cuts: Sequence[float]) -> list[FloatArray]:
    """A curve ``(3n+1, 2)`` cut at arc-length fractions ``cuts`` into its pieces."""
    return split_at(points, arc_parameters(points, cuts))


def run_pieces(single: FloatArray, run: RunMatch) -> list[FloatArray]:
    """The pieces of a run's single stroke ``(3n+1, 2)``, one per member in order."""
    return split_by_length(single, run.cuts)


@dataclass
class _Side:
    """One side's curves as the search reads them: their current matches, and for the
    strokes that may take part in a run their samples (``trace`` ``(N, TRACE_SAMPLES, 2)``,
    ``members`` ``(N, MEMBER_SAMPLES, 2)``)."""

    curves: list[FloatArray]
    lengths: FloatArray
    centroids: FloatArray
    trace: FloatArray
    members: FloatArray
    partner: IntArray
    match_distance: FloatArray
    confident: BoolArray
    usable: BoolArray


def _side(prepared: PreparedLayer, side: Side, rows: IntArray, columns: IntArray,
          distances: FloatArray, confident: BoolArray) -> _Side:
    sampler = prepared.art_a if side == "a" else prepared.art_b
    count = len(sampler)
    mine, theirs = (rows, columns) if side == "a" else (columns, rows)
    partner = np.full(count, -1, dtype=np.intp)
    partner[mine] = theirs
    match_distance = np.full(count, np.inf)
    match_distance[mine] = distances
    lengths = np.asarray(sampler.lengths(), dtype=np.float64)
    members = sampler.samples(MEMBER_SAMPLES)
    ends = np.hypot(*(members[:, -1] - members[:, 0]).T)
    usable = (lengths > 0.0) & (ends > LOOP_SHARE * lengths)
    return _Side(sampler.curves, lengths, sampler.centroids(), sampler.samples(TRACE_SAMPLES),
                 members, partner, match_distance, confident, usable)


def _candidates_along(single: int, mine: _Side, theirs: _Side, bound: float,
                      ) -> list[tuple[float, int, bool]]:
    """The other side's strokes that may join a run along stroke ``single``: ``(position
    along it, index, reversed)``, by position."""
    length = float(mine.lengths[single])
    gaps = np.hypot(*(theirs.centroids - mine.centroids[single]).T)
    # a confident match is never taken from its stroke, except a match with the single one
    free = theirs.usable & (~theirs.confident | (theirs.partner == single))
    near = np.flatnonzero((gaps <= 0.5 * length + bound)
                          & (theirs.lengths <= MEMBER_LENGTH_SHARE * length) & free)
    if near.shape[0] < 2:
        return []
    trace = mine.trace[single]  # (T, 2)
    samples = theirs.members[near]  # (K, S, 2)
    offsets = np.hypot(*(samples[:, :, None, :] - trace[None, None, :, :]).transpose(3, 0, 1, 2))
    nearest = offsets.argmin(axis=2)  # (K, S)
    spread = offsets.min(axis=2).mean(axis=1)  # (K,)
    keep = np.flatnonzero(spread <= 2.0 * bound)
    keep = keep[np.argsort(spread[keep], kind="stable")][:MEMBER_CANDIDATES]
    found = []
    for k in keep.tolist():
        start, end = int(nearest[k, 0]), int(nearest[k, -1])
        found.append((float(min(start, end)), int(near[k]), start > end))
    found.sort()
    return found


def _runs_of(single: int, side: Side, mine: _Side, theirs: _Side, prepared: PreparedLayer,
             limit: float, banned: set[tuple[int, int]]) -> list[Run]:
    """The acceptable runs of one single stroke, each chain of its candidates."""
    floor = prepared.floor
    assert prepared.distance is not None
    row = prepared.distance[single] if side == "a" else prepared.distance[:, single]
    best_one = float(row.min()) if row.shape[0] else np.inf
    bound = min(limit, (best_one - ADVANTAGE_FLOORS * floor) / RUN_ADVANTAGE)
    if bound <= 0.0:
        return []
    candidates = _candidates_along(single, mine, theirs, bound)
    if len(candidates) < 2:
        return []
    single_points = mine.curves[single]
    tolerance = JOIN_SHARE * float(mine.lengths[single]) + floor
    allowed = [not ((single, m) in banned if side == "a" else (m, single) in banned)
               for _, m, _ in candidates]
    oriented = [theirs.curves[m][::-1] if back else theirs.curves[m]
                for _, m, back in candidates]
    found: list[Run] = []
    for chain in _chains(oriented, allowed, tolerance):
        members = tuple(candidates[k][1] for k in chain)
        flags = tuple(candidates[k][2] for k in chain)
        distance, turned = curve_distance(single_points, join_run(
            [theirs.curves[m] for m in members], flags))
        if turned or distance > limit:
            continue
        needed = RUN_ADVANTAGE * distance + ADVANTAGE_FLOORS * floor
        replaced = [float(mine.match_distance[single])] if mine.partner[single] >= 0 else []
        replaced += [float(theirs.match_distance[m]) for m in members if theirs.partner[m] >= 0]
        if best_one < needed or any(value < needed for value in replaced):
            continue
        lengths = theirs.lengths[list(members)]
        cuts = np.cumsum(lengths)[:-1] / lengths.sum()
        found.append(Run(side, single, members, flags, tuple(float(c) for c in cuts),
                         float(distance)))
    return found


def _chains(oriented: Sequence[FloatArray], allowed: Sequence[bool], tolerance: float,
            ) -> list[tuple[int, ...]]:
    """Every chain of 2 to :data:`MAX_RUN` of the curves ``oriented`` (``(3n+1, 2)`` each,
    turned to run along the single stroke, by position along it), in their order, each
    one's start within ``tolerance`` of the previous one's end; ``allowed`` false leaves a
    curve out (a forbidden pair)."""
    count = len(oriented)
    follows = [[later for later in range(first + 1, count) if allowed[later]
                and float(np.hypot(*(oriented[later][0] - oriented[first][-1]))) <= tolerance]
               for first in range(count)]
    chains: list[tuple[int, ...]] = []
    pending: list[tuple[int, ...]] = [(first,) for first in range(count) if allowed[first]]
    while pending:
        chain = pending.pop()
        if len(chain) >= 2:
            chains.append(chain)
        if len(chain) < MAX_RUN:
            pending += [(*chain, after) for after in follows[chain[-1]]]
    return sorted(chains)


def find_runs(prepared: PreparedLayer, rows: IntArray, columns: IntArray,
              distances: FloatArray, forced: BoolArray, limit: float,
              forbidden: Iterable[tuple[int, int]] = ()) -> list[Run]:
    """The runs of a solved layer (see the module notes).

    Args:
        prepared: the prepared layer (dense path; no runs on the sparse one).
        rows, columns: the one-to-one matches, ``(P,)`` each.
        distances: their Eq. (1) distances ``(P,)``.
        forced: whether each was forced ``(P,)``.
        limit: the layer's threshold in canvas units.
        forbidden: pairs ``(row, column)`` the user forbade.

    Returns:
        the runs taken, best first; no curve is in two.
    """
    if prepared.distance is None or prepared.distance.size == 0:
        return []
    count_a, count_b = prepared.distance.shape
    confident_distance = CONFIDENT_SHARE * (prepared.auto_cut if prepared.auto_cut is not None
                                            else CONFIDENT_FLOORS * prepared.floor)
    sure = forced | (distances <= confident_distance)
    confident_a = np.zeros(count_a, dtype=bool)
    confident_a[rows] = sure
    confident_b = np.zeros(count_b, dtype=bool)
    confident_b[columns] = sure
    if confident_a.all() and confident_b.all():
        return []  # no stroke is left unmatched or poorly matched
    side_a = _side(prepared, "a", rows, columns, distances, confident_a)
    side_b = _side(prepared, "b", rows, columns, distances, confident_b)
    banned = set(forbidden)
    offers: list[Run] = []
    directions: tuple[tuple[Side, _Side, _Side], ...] = (("a", side_a, side_b),
                                                         ("b", side_b, side_a))
    for side, mine, theirs in directions:
        for single in np.flatnonzero(~mine.confident & mine.usable).tolist():
            offers.extend(_runs_of(single, side, mine, theirs, prepared, limit, banned))
    offers.sort(key=lambda run: (run.distance, run.side, run.single, run.members))
    used_a: set[int] = set()
    used_b: set[int] = set()
    taken = []
    for run in offers:
        if used_a.intersection(run.rows()) or used_b.intersection(run.columns()):
            continue
        used_a.update(run.rows())
        used_b.update(run.columns())
        taken.append(run)
    return taken


def run_matches(prepared: PreparedLayer, runs: Sequence[Run]) -> tuple[RunMatch, ...]:
    """The runs as the correspondence reports them (curve ids)."""
    found = []
    for run in runs:
        ids_a = tuple(prepared.ids_a[k] for k in run.rows())
        ids_b = tuple(prepared.ids_b[k] for k in run.columns())
        found.append(RunMatch("split" if run.side == "a" else "merge", ids_a, ids_b,
                              run.distance, run.cuts, run.reversed))
    return tuple(found)
