"""The final-art matching (section 4.3; ``docs/architecture.md``): key i's art carried by
M∘A∘A_p, its Eq. (1) distances to key j's (dense matrix or sparse candidate edges), and
the maximum-cardinality, minimum-distance matching under a threshold and the user's fixes;
regions after (section 5.2).

Large layers (more than :data:`DENSE_LIMIT` curves on a side) never build the ``Na × Nb``
matrix: a k-d tree on the warped curve centroids gives each curve its :data:`NEIGHBOURS`
nearest on the other side (both ways), plus every pair whose centroids are within the
threshold distance, at most :data:`MAX_CANDIDATES_PER_CURVE` per curve (Eq. 1 is never below
the centroid distance: the mean of distances is at least the distance of the means, so no
pair under the threshold is missed within that cap); Eq. (1) is computed for those pairs
and the matching is sparse. There ``max_distance`` is the largest centroid distance between
the two sides (a lower bound of the largest Eq. 1 distance, from the extreme points along
:data:`EXTREME_DIRECTIONS` directions), and the refinement probes with at most
:data:`MAX_PROBE_CURVES` of key i's strokes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt

from dilight_review.engine import motion, stroke_runs
from dilight_review.engine.alignment import carry
from dilight_review.engine.articulation import MAX_PAIRS, MIN_GROUP_PAIRS, articulated_groups
from dilight_review.engine.confidence import match_confidences
from dilight_review.engine.curves import Curves
from dilight_review.engine.distance import (
    distance_matrix,
    oriented_pair_distances,
    pair_distances,
)
from dilight_review.engine.kernels.compiled import curves as curve_kernels
from dilight_review.engine.matching import Assignment, match_dense, match_sparse
from dilight_review.engine.prepared import (
    BRUTE_FORCE_PAIRS,
    DENSE_LIMIT,
    NEIGHBOURS,
    CandidateEdges,
    PreparedLayer,
)
from dilight_review.engine.stopwatch import STAGE_ART, Timings, timed
from dilight_review.engine.thresholds import (
    MIN_CUT_FLOORS,
    automatic_threshold,
    mutual_rivals,
    nearest_rivals_dense,
    nearest_rivals_sparse,
    rival_cap,
)
from dilight_review.engine.types import (
    ArticulatedGroup,
    LayerCorrespondence,
    Match,
    PointMap,
    RegionMatch,
    Similarity,
    filled,
)
from dilight_review.scene.model import LayerKey, Scene
from dilight_review.scene.project import Fix

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: Sparse path: directions along which extreme centroids are taken for ``max_distance``
#: (32 directions find the farthest pair to within cos(π/32) ≈ 0.5 %).
EXTREME_DIRECTIONS = 32

#: A mutual nearest pair under the automatic cut is sure when every rival of either curve is
#: at least this many times as far (plus the distance floor).
SURE_RIVAL_RATIO = 2.0
#: The chance that a sure pair's ids agree when the files keep ids (the rest: strokes redrawn
#: under a new id, or renumbered).
ID_AGREEMENT = 0.95
#: Ids are used when the sure pairs of a key pair's layers make "ids follow the strokes" this
#: many times likelier than "ids are shuffled within each layer" (keys with shuffled ids
#: get there at most once in this many key pairs). On the real-art corpus a shuffled key
#: pair reaches at most e^3.6 ≈ 37, most that keep their ids e^16 to e^36.
ID_TRUST_ODDS = 400.0
#: A sure pair's orientation is clear by shape when Eq. (1)'s centred distance the other way
#: is at least this many times the chosen way's, plus the distance floor (the pair's shape,
#: not a motion left half a turn off, decides which way it runs).
CLEAR_ORIENTATION_RATIO = 2.0
#: The chance that a clearly oriented sure pair runs forward when the files keep each
#: stroke's drawn direction (the rest: a stroke redrawn the other way, or a layer whose
#: motion is still wrong when the evidence is gathered).
DIRECTION_AGREEMENT = 0.9
#: Drawn directions are used when the clearly oriented sure pairs of a key pair's layers
#: make "strokes keep their direction" this many times likelier than "strokes run either
#: way" (the same bar as ids'). A forward pair adds log 1.8 ≈ 0.59 and a reversed one
#: log 0.2 ≈ −1.61: eleven forward pairs and none reversed get there, each reversed one takes
#: nearly three forward ones more, and a key pair with over 27 % of them reversed never does.
#: On the real-art corpus (186 key pairs two drawings apart) 3,426 of these pairs run forward
#: and 7 reversed; 127 key pairs reach e^6.5 to e^21, the others have under eleven such pairs
#: (most layers changed). With half of key j's strokes reversed at random (1,700 forward,
#: 1,732 reversed) none gets past e^2.9.
DIRECTION_TRUST_ODDS = 400.0
#: Group search: the motions of groups are fitted on strokes whose mutual nearest partner is
#: farther than this share of the automatic cut (or that have none).
LOOSE_SHARE = 0.5
#: How much closer than a same-id pair a rival must be to win: this share of the layer's
#: automatic cut (about the median distance of its pairs).
ID_PREFERENCE_SHARE = 0.25

def mutual_nearest(rows: IntArray, columns: IntArray, distances: FloatArray,
                    shape: tuple[int, int]) -> IntArray:
    """Edges ``(E,)`` whose two curves are each other's nearest (one edge per curve).

    Returns the indices of those edges, by row.
    """
    if rows.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    return curve_kernels.mutual_nearest(rows, columns, distances, shape[0],
                                         shape[1]).astype(np.intp)

def knn_candidates(art_a: Curves, art_b: Curves, both_ways: bool = True,
                    ) -> tuple[IntArray, IntArray, FloatArray, BoolArray]:
    """Sparse edges: each curve's :data:`NEIGHBOURS` nearest by centroid (from ``a`` to
    ``b``, and from ``b`` to ``a`` too when ``both_ways``), with Eq. (1) for each."""
    centroids_a, centroids_b = art_a.centroids(), art_b.centroids()
    count_a, count_b = len(art_a), len(art_b)
    if count_a and count_b and count_a * count_b <= BRUTE_FORCE_PAIRS:
        rows, columns = curve_kernels.nearest_pairs(
            centroids_a, centroids_b, min(NEIGHBOURS, count_b),
            min(NEIGHBOURS, count_a) if both_ways else 0)
        distances, flipped = pair_distances(art_a, art_b, rows, columns)
        return rows.astype(np.intp), columns.astype(np.intp), distances, flipped
    rows_list, columns_list = [], []
    if count_a and count_b:
        k = min(NEIGHBOURS, count_b)
        _, near_b = art_b.tree().query(centroids_a, k=k)
        rows_list.append(np.repeat(np.arange(count_a), k))
        columns_list.append(np.asarray(near_b).reshape(-1))
        if both_ways:
            k = min(NEIGHBOURS, count_a)
            _, near_a = art_a.tree().query(centroids_b, k=k)
            rows_list.append(np.asarray(near_a).reshape(-1))
            columns_list.append(np.repeat(np.arange(count_b), k))
    if not rows_list:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty, np.zeros(0), np.zeros(0, dtype=bool)
    width = max(count_b, 1)
    codes = np.unique(np.concatenate(rows_list) * width + np.concatenate(columns_list))
    rows, columns = codes // width, codes % width
    distances, flipped = pair_distances(art_a, art_b, rows, columns)
    return rows, columns, distances, flipped

def _farthest_centroids(centroids_a: FloatArray, centroids_b: FloatArray) -> float:
    """Largest distance between a point of ``a`` and one of ``b`` (extreme-point search)."""
    if centroids_a.shape[0] == 0 or centroids_b.shape[0] == 0:
        return 0.0
    angles = np.linspace(0.0, 2.0 * math.pi, EXTREME_DIRECTIONS, endpoint=False)
    directions = np.stack((np.cos(angles), np.sin(angles)), axis=-1)
    pick_a = np.unique(np.argmax(centroids_a @ directions.T, axis=0))
    pick_b = np.unique(np.argmax(centroids_b @ directions.T, axis=0))
    gaps = centroids_a[pick_a][:, None, :] - centroids_b[pick_b][None, :, :]
    return float(np.sqrt((gaps**2).sum(axis=2)).max())

def art_stage(scene: Scene, layer: str, key_i: int, key_j: int, content_i: LayerKey,
               content_j: LayerKey, parent_similarity: Similarity, similarity: Similarity,
               warp: PointMap | None, guide_matches: tuple[Match, ...], from_art: bool,
               floor: float, drawn_a: Curves, art_b: Curves,
               carried: Curves | None = None) -> PreparedLayer:
    """Warp key i's art, compute distances (dense or sparse) and the automatic threshold.

    ``drawn_a`` and ``art_b`` are key i's and key j's final art as drawn
    (``KeyCurves.art``); ``carried``, when given, already holds key i's art carried by
    ``warp ∘ similarity ∘ parent_similarity``.
    """
    if carried is None:
        full = similarity.compose(parent_similarity)
        carried = (drawn_a.moved(full) if warp is None
                   else Curves(carry(drawn_a.curves, full, warp)))
    art_a = carried
    prepared = PreparedLayer(
        layer=layer, key_i=key_i, key_j=key_j,
        frame_i=scene.keys[key_i].frame, frame_j=scene.keys[key_j].frame,
        ids_a=tuple(curve.id for curve in content_i.curves),
        ids_b=tuple(curve.id for curve in content_j.curves),
        labels_a=tuple(curve.label for curve in content_i.curves),
        labels_b=tuple(curve.label for curve in content_j.curves),
        regions_a=content_i.regions, regions_b=content_j.regions,
        similarity=similarity, parent_similarity=parent_similarity, warp=warp,
        guides=guide_matches, guides_from_art=from_art,
        art_a=art_a, art_b=art_b, floor=floor, drawn_a=drawn_a)
    count_a, count_b = len(art_a), len(art_b)
    if count_a == 0 or count_b == 0:
        prepared.distance = np.zeros((count_a, count_b))
        prepared.reversed = np.zeros((count_a, count_b), dtype=bool)
        return prepared
    cap: float | None = None  # the big layers' rival cap (``thresholds``)
    if max(count_a, count_b) <= DENSE_LIMIT:
        best, mutual_rows, mutual_columns = _dense_distances(prepared)
        cut = automatic_threshold(best, floor)
        # guidelines give a layer's motion: a part with a motion of its own there is a
        # sub-layer with guidelines of its own (section 5.3)
        grouped = (None if cut is None or not from_art
                   else _grouped(prepared, cut, mutual_rows, mutual_columns))
        if grouped is not None and cut is not None:
            # the groups stand when they leave more strokes paired under the automatic cut
            ungrouped = (art_a, prepared.distance, prepared.reversed,
                         prepared.max_distance, best)
            prepared.art_a = grouped
            regrouped = _dense_distances(prepared)[0]
            new_cut = automatic_threshold(regrouped, floor)
            if new_cut is not None and (regrouped <= new_cut).sum() > (best <= cut).sum():
                best = regrouped
            else:
                (prepared.art_a, prepared.distance, prepared.reversed,
                 prepared.max_distance, best) = ungrouped
    else:
        rows, columns, distances, back = knn_candidates(art_a, art_b)
        centroids_a, centroids_b = art_a.centroids(), art_b.centroids()
        prepared.candidates = CandidateEdges(rows, columns, distances, back, 0.0,
                                          art_b.tree(), centroids_a)
        prepared.max_distance = _farthest_centroids(centroids_a, centroids_b)
        mutual = mutual_nearest(rows, columns, distances, (count_a, count_b))
        best = distances[mutual]
        cap = rival_cap(mutual_rivals(rows, columns, distances, mutual, (count_a, count_b)))
    cut = automatic_threshold(best, floor)
    if cut is not None and cap is not None:
        cut = min(cut, cap)
    prepared.auto_cut = cut
    if cut is None or prepared.max_distance <= 0.0:
        prepared.auto_threshold = 100.0
    else:
        prepared.auto_threshold = float(min(100.0, 100.0 * cut / prepared.max_distance))
    return prepared

def _edges(prepared: PreparedLayer) -> tuple[IntArray, IntArray, FloatArray]:
    """Every known pair of a prepared layer as edges ``(E,)`` each: all pairs (dense path) or
    the candidate edges (sparse path)."""
    if prepared.distance is not None:
        rows, columns = np.nonzero(np.ones(prepared.distance.shape, dtype=bool))
        return rows.astype(np.intp), columns.astype(np.intp), prepared.distance.ravel()
    candidates = prepared.candidates
    if candidates is None:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty, np.zeros(0)
    return candidates.rows, candidates.columns, candidates.distances


def sure_pairs(prepared: PreparedLayer) -> list[tuple[int, int]]:
    """The pairs shape is sure of ``(row, column)``: each curve the other's nearest, within
    the automatic cut (any distance when there is none), and every rival of either at least
    :data:`SURE_RIVAL_RATIO` times as far plus the floor."""
    rows, columns, distances = _edges(prepared)
    count_a, count_b = len(prepared.ids_a), len(prepared.ids_b)
    if rows.shape[0] == 0:
        return []
    mutual = mutual_nearest(rows, columns, distances, (count_a, count_b))
    cut = math.inf if prepared.auto_cut is None else prepared.auto_cut
    rivals = mutual_rivals(rows, columns, distances, mutual, (count_a, count_b))
    sure = ((distances[mutual] <= cut)
            & (rivals >= SURE_RIVAL_RATIO * distances[mutual] + prepared.floor))
    return list(zip(rows[mutual][sure].tolist(), columns[mutual][sure].tolist(), strict=True))


def id_log_odds(prepared: PreparedLayer) -> float:
    """One layer's evidence that its two keys keep curve names (ids, or labels, as
    :meth:`PreparedLayer.name_partners` pairs them): the log-likelihood ratio of "a stroke
    keeps its name" (a sure pair is named alike with chance :data:`ID_AGREEMENT`) against
    "names are shuffled within the layer" (chance ``1/n`` with ``n`` the names both keys
    have), summed over the layer's :func:`sure_pairs`. 0 for a layer whose keys share fewer
    than two names (a lone shared name agrees under either)."""
    count = prepared.shared_names()
    sure = sure_pairs(prepared)
    if count < 2 or not sure:
        return 0.0
    agree = math.log(ID_AGREEMENT * count)
    disagree = math.log((1.0 - ID_AGREEMENT) / (1.0 - 1.0 / count))
    rows, columns = (np.array(side, dtype=np.intp) for side in zip(*sure, strict=True))
    alike, known = prepared.names_alike(rows, columns)
    return float(agree * np.count_nonzero(alike) + disagree * np.count_nonzero(known & ~alike))


def ids_trusted(layers: Iterable[PreparedLayer]) -> bool:
    """Whether curve ids count as evidence for a key pair whose layers are ``layers`` (all
    of them): their :func:`id_log_odds` add up to at least ``log`` :data:`ID_TRUST_ODDS`."""
    return sum(id_log_odds(prepared) for prepared in layers) >= math.log(ID_TRUST_ODDS)


def clear_orientations(prepared: PreparedLayer) -> tuple[int, int]:
    """How many of the layer's :func:`sure_pairs` run forward and how many reversed, among
    those whose orientation is clear by shape: Eq. (1)'s centred distance the other way at
    least :data:`CLEAR_ORIENTATION_RATIO` times the chosen way's plus the floor."""
    pairs = sure_pairs(prepared)
    if not pairs:
        return 0, 0
    rows = np.array([row for row, _ in pairs], dtype=np.intp)
    columns = np.array([column for _, column in pairs], dtype=np.intp)
    ways = oriented_pair_distances(prepared.art_a, prepared.art_b, rows, columns)
    forward = ways.backward_shape >= (CLEAR_ORIENTATION_RATIO * ways.forward_shape
                                      + prepared.floor)
    backward = ways.forward_shape >= (CLEAR_ORIENTATION_RATIO * ways.backward_shape
                                      + prepared.floor)
    return int(forward.sum()), int(backward.sum())


def direction_log_odds(layers: Iterable[PreparedLayer]) -> float:
    """The evidence that a key pair's files keep each stroke's drawn direction: the
    log-likelihood ratio of "a stroke runs the way it ran" (a clearly oriented sure pair runs
    forward with chance :data:`DIRECTION_AGREEMENT`) against "strokes are drawn either way"
    (chance 1/2), over the :func:`clear_orientations` of all ``layers``."""
    forward = backward = 0
    for prepared in layers:
        ahead, back = clear_orientations(prepared)
        forward, backward = forward + ahead, backward + back
    return (forward * math.log(2.0 * DIRECTION_AGREEMENT)
            + backward * math.log(2.0 * (1.0 - DIRECTION_AGREEMENT)))


def directions_trusted(layers: Iterable[PreparedLayer]) -> bool:
    """Whether drawn directions count as evidence for a key pair whose layers are
    ``layers`` (all of them): :func:`direction_log_odds` at least ``log``
    :data:`DIRECTION_TRUST_ODDS`."""
    return direction_log_odds(layers) >= math.log(DIRECTION_TRUST_ODDS)


def _id_preference(prepared: PreparedLayer) -> float:
    """What a pair of curves with different ids costs more when ids are trusted, canvas
    units (:data:`ID_PREFERENCE_SHARE` of the automatic cut, or of its least value)."""
    cut = (prepared.auto_cut if prepared.auto_cut is not None
           else MIN_CUT_FLOORS * prepared.floor)
    return ID_PREFERENCE_SHARE * cut


def kept_directions(prepared: PreparedLayer, rows: IntArray, columns: IntArray,
                     distances: FloatArray, orientation: BoolArray,
                     ) -> tuple[FloatArray, BoolArray]:
    """Matched pairs' Eq. (1) distances and orientations ``(P,)`` each when the files keep
    each stroke's drawn direction: a pair that shape reverses (``orientation``) runs forward,
    at its forward distance, unless its reversal is clear by shape (Eq. 1's centred distance
    forward at least :data:`CLEAR_ORIENTATION_RATIO` times the reversed one plus the floor,
    the test :func:`clear_orientations` counts with): the evidence never overrides a clear
    shape, as a shared id never wins over a clearly closer rival."""
    back = np.flatnonzero(orientation)
    if back.shape[0] == 0:
        return distances, orientation
    ways = oriented_pair_distances(prepared.art_a, prepared.art_b, rows[back], columns[back])
    kept = ways.forward_shape < (CLEAR_ORIENTATION_RATIO * ways.backward_shape
                                 + prepared.floor)
    distances, orientation = distances.copy(), orientation.copy()
    distances[back[kept]] = ways.forward[kept]
    orientation[back[kept]] = False
    return distances, orientation


def _same_ids(prepared: PreparedLayer, rows: IntArray, columns: IntArray) -> BoolArray:
    """Whether each pair ``(rows[k], columns[k])`` joins two curves the files name alike
    (the same id, or label: :meth:`PreparedLayer.name_partners`)."""
    return prepared.names_alike(rows, columns)[0]


def _dense_distances(prepared: PreparedLayer) -> tuple[FloatArray, IntArray, IntArray]:
    """Dense path: set the prepared layer's Eq. (1) matrix, orientations and largest
    distance from its samplers; returns the distances ``(P,)`` of the mutual nearest pairs
    and their rows and columns ``(P,)`` each."""
    distance, flipped = distance_matrix(prepared.art_a, prepared.art_b)
    prepared.distance, prepared.reversed = distance, flipped
    prepared.max_distance = float(distance.max())
    nearest_b = np.argmin(distance, axis=1)
    rows = np.arange(distance.shape[0])
    mutual = np.argmin(distance, axis=0)[nearest_b] == rows
    return distance[rows[mutual], nearest_b[mutual]], rows[mutual], nearest_b[mutual]


def _grouped(prepared: PreparedLayer, cut: float, mutual_rows: IntArray,
             mutual_columns: IntArray) -> Curves | None:
    """Key i's carried art with each group of strokes that moves as a whole on its own
    (``motion.group_motions``) carried on by the group's own map, so that a shape that
    grows, shrinks or turns inside a layer is measured after its own motion; ``None`` when
    no group is found (the caller keeps the groups only when they leave more strokes paired
    under the automatic cut). A search is made when a stroke of each key is left without a mutual
    nearest partner within the automatic ``cut``; the groups' motions are fitted on the
    strokes without one or with one farther than :data:`LOOSE_SHARE` of the cut, and a group
    takes in every stroke its motion brings nearer to a partner."""
    assert prepared.distance is not None
    mutual = prepared.distance[mutual_rows, mutual_columns]
    count_a, count_b = len(prepared.ids_a), len(prepared.ids_b)
    if (np.setdiff1d(np.arange(count_a), mutual_rows[mutual <= cut]).shape[0] == 0
            or np.setdiff1d(np.arange(count_b), mutual_columns[mutual <= cut]).shape[0] == 0):
        return None
    tight = mutual <= LOOSE_SHARE * cut
    loose_a = np.setdiff1d(np.arange(count_a), mutual_rows[tight])
    loose_b = np.setdiff1d(np.arange(count_b), mutual_columns[tight])
    curves_a, curves_b = prepared.art_a.curves, prepared.art_b.curves
    groups = motion.group_motions(curves_a, curves_b, cut, loose_a, loose_b,
                                  prepared.distance.min(axis=1))
    if not groups:
        return None
    moved = list(curves_a)
    for group in groups:
        for member in group.members:
            moved[member] = group.apply(curves_a[member])
    return Curves(moved)


def _fix_pairs(prepared: PreparedLayer, fixes: Iterable[Fix],
               ) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """Forced and forbidden pairs as indices; fixes naming a missing curve are ignored."""
    forced: list[tuple[int, int]] = []
    forbidden: list[tuple[int, int]] = []
    for fix in fixes:
        row, column = prepared.index("a", fix.a), prepared.index("b", fix.b)
        if row is None or column is None:
            continue
        (forced if fix.kind == "force" else forbidden).append((row, column))
    banned = set(forbidden)
    return [pair for pair in forced if pair not in banned], forbidden

def _region_matches(prepared: PreparedLayer, matches: Sequence[Match]) -> tuple[RegionMatch,
                                                                                 ...]:
    """Section 5.2: regions sharing matched contour curves, matched by their worst pair."""
    if not prepared.regions_a or not prepared.regions_b or not matches:
        return ()
    regions_of_a: dict[str, list[int]] = {}
    regions_of_b: dict[str, list[int]] = {}
    for k, region in enumerate(prepared.regions_a):
        for curve_id in dict.fromkeys(region.contour):
            regions_of_a.setdefault(curve_id, []).append(k)
    for k, region in enumerate(prepared.regions_b):
        for curve_id in dict.fromkeys(region.contour):
            regions_of_b.setdefault(curve_id, []).append(k)
    worst = np.full((len(prepared.regions_a), len(prepared.regions_b)), -np.inf)
    for match in matches:
        for ra in regions_of_a.get(match.a, ()):
            for rb in regions_of_b.get(match.b, ()):
                worst[ra, rb] = max(worst[ra, rb], match.distance)
    shared = np.isfinite(worst)
    if not shared.any():
        return ()
    assignment = match_dense(np.where(shared, worst, np.inf), shared)
    return tuple(RegionMatch(prepared.regions_a[r].id, prepared.regions_b[c].id,
                             float(worst[r, c])) for r, c in assignment.pairs())

def solve_layer(prepared: PreparedLayer, threshold: float | None = None,
                fixes: Iterable[Fix] = (), timings: Timings | None = None,
                ids: bool = False) -> LayerCorrespondence:
    """The matching of a prepared layer for a threshold and fixes (cheap).

    Args:
        prepared: from :func:`prepare_layer`.
        threshold: percent of ``prepared.max_distance``, clamped to [0, 100]; ``None`` (or
            NaN) for the automatic one.
        fixes: the layer's fixes for this key pair; ones naming curves that are not there
            are ignored.
        timings: optional dict adding up seconds per stage (the matching is
            :data:`STAGE_ART`).
        ids: whether curve ids are evidence for this key pair (:func:`ids_trusted` of all
            its layers): a pair of different ids then costs :func:`_id_preference`
            more. Drawn directions are the prepared layer's own (``prepared.directed``):
            its matches then keep a stroke's direction unless its reversal is clear by
            shape (:func:`kept_directions`).

    Returns:
        the layer's correspondence.
    """
    with timed(timings, STAGE_ART):
        return _solve_prepared(prepared, threshold, fixes, ids)

def _solve_prepared(prepared: PreparedLayer, threshold: float | None,
                    fixes: Iterable[Fix], ids: bool) -> LayerCorrespondence:
    """:func:`solve_layer` without the timing."""
    if threshold is not None and math.isnan(threshold):
        threshold = None  # not a threshold: the automatic one
    automatic = threshold is None
    percent = prepared.auto_threshold if threshold is None else min(max(float(threshold), 0.0),
                                                                    100.0)
    limit = percent / 100.0 * prepared.max_distance
    forced, forbidden = _fix_pairs(prepared, fixes)
    shape = (len(prepared.ids_a), len(prepared.ids_b))
    assignment: Assignment
    if prepared.distance is not None and prepared.reversed is not None:
        distance = prepared.distance
        allowed = np.ones(shape, dtype=bool) if percent >= 100.0 else distance <= limit
        cost = distance
        if ids:
            rows_all, columns_all = np.nonzero(np.ones(shape, dtype=bool))
            different = ~_same_ids(prepared, rows_all, columns_all).reshape(shape)
            cost = distance + _id_preference(prepared) * different
        assignment = match_dense(cost, allowed, forced, forbidden)
        rivals = nearest_rivals_dense(distance, assignment.rows, assignment.columns, forbidden)
    else:
        if percent < 100.0:
            prepared.ensure_radius(limit)
        candidates = prepared.candidates  # one snapshot for the whole solve
        assert candidates is not None
        keep = (np.ones(candidates.distances.shape, dtype=bool) if percent >= 100.0
                else candidates.distances <= limit)
        rows_kept, columns_kept = candidates.rows[keep], candidates.columns[keep]
        costs = candidates.distances[keep]
        if ids:
            costs = costs + _id_preference(prepared) * ~_same_ids(prepared, rows_kept,
                                                                 columns_kept)
        assignment = match_sparse(rows_kept, columns_kept, costs, shape, forced, forbidden)
        rivals = nearest_rivals_sparse(candidates, assignment.rows, assignment.columns, shape,
                                      forbidden)
    shape_values, shape_orientation = prepared.pairs(assignment.rows, assignment.columns)
    values, orientation = (kept_directions(prepared, assignment.rows, assignment.columns,
                                            shape_values, shape_orientation)
                           if prepared.directed else (shape_values, shape_orientation))
    confidence = match_confidences(prepared, assignment.rows, assignment.columns, values,
                                   np.asarray(rivals), assignment.forced,
                                   ID_AGREEMENT if ids else None)
    ids_a, ids_b = prepared.ids_a, prepared.ids_b
    runs = stroke_runs.find_runs(prepared, assignment.rows, assignment.columns, shape_values,
                                 assignment.forced, limit, forbidden)
    in_runs_a = {row for run in runs for row in run.rows()}
    in_runs_b = {column for run in runs for column in run.columns()}
    rows, columns = assignment.rows.tolist(), assignment.columns.tolist()
    matches = [filled(Match, {"a": ids_a[row], "b": ids_b[column], "distance": value,
                              "confidence": confidence, "reversed": back,
                              "source": "forced" if is_forced else "auto"})
               for row, column, value, confidence, back, is_forced in zip(
                   rows, columns, values.tolist(), confidence.tolist(),
                   orientation.tolist(), assignment.forced.tolist(), strict=True)
               if row not in in_runs_a and column not in in_runs_b]
    kept = [(row, column) for row, column in zip(rows, columns, strict=True)
            if row not in in_runs_a and column not in in_runs_b]
    matched_a = {row for row, _ in kept} | in_runs_a
    matched_b = {column for _, column in kept} | in_runs_b
    result = LayerCorrespondence(
        layer=prepared.layer, key_i=prepared.key_i, key_j=prepared.key_j,
        similarity=prepared.similarity, parent_similarity=prepared.parent_similarity,
        warp=prepared.warp, guides=prepared.guides, matches=tuple(matches),
        unmatched_a=tuple(i for k, i in enumerate(prepared.ids_a) if k not in matched_a),
        unmatched_b=tuple(i for k, i in enumerate(prepared.ids_b) if k not in matched_b),
        regions=_region_matches(prepared, matches), threshold=percent,
        threshold_auto=automatic, max_distance=prepared.max_distance,
        guides_from_art=prepared.guides_from_art,
        groups=_articulated_groups(prepared, assignment.rows, assignment.columns, orientation),
        runs=stroke_runs.run_matches(prepared, runs))
    return result



def _articulated_groups(prepared: PreparedLayer, rows: IntArray, columns: IntArray,
                        orientation: BoolArray) -> tuple[ArticulatedGroup, ...]:
    """The layer's articulated groups (``articulation.articulated_groups``) for its matched
    pairs; none on the sparse path, and none on a layer with guidelines (they give its
    motion; a part that moves on its own there is a sub-layer with guidelines of its own,
    section 5.3)."""
    drawn_a = prepared.drawn_a
    if (prepared.sparse or not prepared.guides_from_art or drawn_a is None
            or len(drawn_a) != len(prepared.ids_a)
            or not MIN_GROUP_PAIRS <= len(rows) <= MAX_PAIRS):
        return ()
    rows = np.asarray(rows, dtype=np.intp)
    columns = np.asarray(columns, dtype=np.intp)
    orientation = np.asarray(orientation, dtype=bool)
    return prepared.groups_for(
        rows.tobytes() + columns.tobytes() + orientation.tobytes(),
        lambda: articulated_groups(drawn_a.moved(prepared.parent_similarity), prepared.art_b,
                                   prepared.ids_b, prepared.ids_a, rows, columns, orientation,
                                   prepared.similarity, prepared.floor))
