"""The prepared layer: the expensive, threshold-independent part of a layer's correspondence,
its candidate edges, and the cache of prepared layers a caller keeps (``docs/architecture.md``).

A :class:`PreparedLayer` holds A, M, key i's art carried by M∘A∘A_p, the Eq. (1) distance
matrix (dense path) or the sparse candidate edges, and the automatic threshold; solving it
for a threshold and fixes is cheap (``art_matching.solve_layer``). :class:`PreparedLayers`
remembers the prepared layers of one scene, and what was worked out per key, for whoever
holds it (a review session, one call of the API): the engine keeps no state of its own.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from dilight_review.engine.curves import Box, Curves
from dilight_review.engine.distance import pair_distances
from dilight_review.engine.motion import MotionJudge
from dilight_review.engine.types import ArticulatedGroup, Match, PointMap, Similarity
from dilight_review.scene.model import LayerKey, Region, Scene

if TYPE_CHECKING:  # scipy loads only for layers that need a k-d tree
    from scipy.spatial import cKDTree

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: Above this many curves on either side the sparse path is taken. Both give the same
#: matches under a threshold; measured here the sparse one is as fast at 100 curves per
#: side, twice as fast at 200 (25 against 55 ms) and fifteen times at 800.
DENSE_LIMIT = 200

#: Matchings of a prepared layer whose articulated groups are remembered (the latest).
GROUPS_REMEMBERED = 8

#: Sparse path: nearest candidates per curve, found both ways.
NEIGHBOURS = 8

#: Sparse path: at most this many candidates per curve from the threshold radius.
MAX_CANDIDATES_PER_CURVE = 16

#: Up to this many curve pairs the nearest curves by centroid are found by comparing every
#: pair (faster than building k-d trees for small layers); above, by k-d trees.
BRUTE_FORCE_PAIRS = 250 * 250

Side = Literal["a", "b"]


@dataclass(frozen=True)
class CandidateEdges:
    """Sparse candidate edges: Eq. (1) for chosen pairs only (a value: adding edges makes a
    new one, so that a reader on another thread always sees matching arrays).

    ``radius``: every pair whose centroids are within it is present (so is every pair
    under a threshold not above it), up to :data:`MAX_CANDIDATES_PER_CURVE` per curve.
    """

    rows: IntArray
    columns: IntArray
    distances: FloatArray
    reversed: BoolArray
    radius: float
    tree_b: cKDTree
    centroids_a: FloatArray


@dataclass
class PreparedLayer:
    """The expensive part of a layer's correspondence, ready to be solved many times.

    Attributes:
        layer: the layer's path.
        key_i: index of key i.
        key_j: index of key j.
        frame_i: key i's frame number.
        frame_j: key j's frame number.
        ids_a: key i's final-art curve ids, document order.
        ids_b: key j's final-art curve ids, document order.
        labels_a: key i's final-art curve labels (``Curve.label``), document order; empty
            when not given.
        labels_b: key j's, likewise.
        regions_a: key i's regions.
        regions_b: key j's regions.
        similarity: A.
        parent_similarity: A_p.
        warp: M (an :class:`MFFDWarp` when fitted here), or ``None`` when there was nothing
            to fit it on.
        guides: the guideline matches (distances after A).
        guides_from_art: whether the final art stood in for guidelines.
        warped_a: key i's final art carried by M∘A∘A_p, control points ``(3m+1, 2)``
            (read from ``art_a``).
        art_a: key i's final art carried by M∘A∘A_p.
        art_b: key j's final art.
        floor: the distance floor ``f``, canvas units.
        max_distance: the 100 % mark of the threshold, canvas units.
        auto_threshold: the automatic threshold, percent of ``max_distance``.
        distance: dense path: Eq. (1) ``(Na, Nb)``; ``None`` on the sparse path.
        reversed: dense path: orientation ``(Na, Nb)``.
        candidates: sparse path: the candidate edges.
        auto_cut: the automatic threshold in canvas units, ``None`` when there was nothing
            to base it on (everything is kept).
        drawn_a: key i's final art as drawn (before any similarity; the articulated groups
            are fitted on it), ``None`` when not given.
        motions: a layer without guidelines: the motions ``(A, M)`` its motion was chosen
            from, the searched one first (only it when it won outright); empty otherwise.
        judge: a layer without guidelines: the ``motion.MotionJudge`` that chose its
            motion (both drawings sampled), ``None`` otherwise.
        directed: whether the layer has no guidelines and its key pair's files keep each
            stroke's drawn direction (``correspond.direction_evidence``): its motion was
            judged with the directions, and its matches keep a stroke's direction unless
            reversing it is clearly closer (``art_matching.solve_layer``).
    """

    layer: str
    key_i: int
    key_j: int
    frame_i: int
    frame_j: int
    ids_a: tuple[str, ...]
    ids_b: tuple[str, ...]
    regions_a: tuple[Region, ...]
    regions_b: tuple[Region, ...]
    similarity: Similarity
    parent_similarity: Similarity
    warp: PointMap | None
    guides: tuple[Match, ...]
    guides_from_art: bool
    art_a: Curves
    art_b: Curves
    floor: float
    max_distance: float = 0.0
    auto_threshold: float = 100.0
    distance: FloatArray | None = None
    reversed: BoolArray | None = None
    candidates: CandidateEdges | None = None
    auto_cut: float | None = None
    drawn_a: Curves | None = None
    motions: tuple[tuple[Similarity, PointMap | None], ...] = ()
    judge: MotionJudge | None = None
    directed: bool = False
    labels_a: tuple[str, ...] = ()
    labels_b: tuple[str, ...] = ()
    _partners: tuple[IntArray, IntArray] | None = None
    _index_a: dict[str, int] = field(default_factory=dict)
    _index_b: dict[str, int] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _groups: OrderedDict[bytes, tuple[ArticulatedGroup, ...]] = field(
        default_factory=OrderedDict)

    def __post_init__(self) -> None:
        self._index_a = {curve_id: k for k, curve_id in enumerate(self.ids_a)}
        self._index_b = {curve_id: k for k, curve_id in enumerate(self.ids_b)}

    @property
    def warped_a(self) -> list[FloatArray]:
        """Key i's final art carried by M∘A∘A_p, control points ``(3m+1, 2)`` per curve."""
        return self.art_a.curves

    def groups_for(self, matching: bytes,
                   search: Callable[[], tuple[ArticulatedGroup, ...]],
                   ) -> tuple[ArticulatedGroup, ...]:
        """The articulated groups of a matching (its rows, columns and orientations as
        bytes): ``search()``'s, remembered for the :data:`GROUPS_REMEMBERED` latest
        matchings, so that a solve that pairs the same strokes does not search again."""
        with self._lock:
            found = self._groups.get(matching)
        if found is None:
            found = search()
            with self._lock:
                self._groups[matching] = found
                while len(self._groups) > GROUPS_REMEMBERED:
                    self._groups.popitem(last=False)
        return found

    @property
    def sparse(self) -> bool:
        """Whether the layer took the sparse path."""
        return self.candidates is not None

    def index(self, side: Side, curve_id: str) -> int | None:
        """Position of a curve id on a side, ``None`` when that side has no such curve."""
        return (self._index_a if side == "a" else self._index_b).get(curve_id)

    def name_partners(self) -> tuple[IntArray, IntArray]:
        """The curves the files name alike: for each curve of key i the position of key j's
        curve of the same name, ``(Na,)``, and for each of key j's the position of key i's,
        ``(Nb,)`` (−1: none). Two curves share a name when they have the same id or, failing
        that, the same label where each key gives that label to one curve of the layer only
        (a stroke duplicated and redrawn keeps its label while the program gives it a new
        id)."""
        if self._partners is None:
            self._partners = (_named(self.ids_a, self.ids_b, self.labels_a, self.labels_b),
                              _named(self.ids_b, self.ids_a, self.labels_b, self.labels_a))
        return self._partners

    def names_alike(self, rows: IntArray, columns: IntArray) -> tuple[BoolArray, BoolArray]:
        """For pairs ``(rows[k], columns[k])``, ``(P,)`` each: whether the files name the two
        curves alike (:meth:`name_partners`), and whether either has a namesake on the other
        side at all."""
        rows = np.asarray(rows, dtype=np.intp)
        columns = np.asarray(columns, dtype=np.intp)
        named_b, named_a = self.name_partners()
        alike = (named_b[rows] == columns) | (named_a[columns] == rows)
        return alike, (named_b[rows] >= 0) | (named_a[columns] >= 0)

    def shared_names(self) -> int:
        """How many of key i's curves have a namesake in key j (:meth:`name_partners`)."""
        return int(np.count_nonzero(self.name_partners()[0] >= 0))

    def pairs(self, rows: IntArray, columns: IntArray) -> tuple[FloatArray, BoolArray]:
        """Eq. (1) distances and orientations of pairs ``(rows[k], columns[k])``, ``(P,)``
        each (read from the matrix or the candidates, computed for the others)."""
        rows = np.asarray(rows, dtype=np.intp)
        columns = np.asarray(columns, dtype=np.intp)
        if self.distance is not None and self.reversed is not None:
            return self.distance[rows, columns], self.reversed[rows, columns]
        candidates = self.candidates
        assert candidates is not None
        distances = np.zeros(rows.shape[0])
        flipped = np.zeros(rows.shape[0], dtype=bool)
        found = np.zeros(rows.shape[0], dtype=bool)
        if candidates.rows.shape[0]:
            width = max(len(self.ids_b), 1)
            edge_codes = candidates.rows * width + candidates.columns
            order = np.argsort(edge_codes)
            wanted = rows * width + columns
            place = np.minimum(np.searchsorted(edge_codes[order], wanted), order.shape[0] - 1)
            found = edge_codes[order][place] == wanted
            edges = order[place[found]]
            distances[found] = candidates.distances[edges]
            flipped[found] = candidates.reversed[edges]
        if (~found).any():  # forced pairs that are not candidates
            distances[~found], flipped[~found] = pair_distances(
                self.art_a, self.art_b, rows[~found], columns[~found])
        return distances, flipped

    def row(self, side: Side, index: int) -> tuple[FloatArray, BoolArray]:
        """One curve's distances to every curve of the other side: ``(N,)`` and ``(N,)``."""
        if self.distance is not None and self.reversed is not None:
            if side == "a":
                return self.distance[index], self.reversed[index]
            return self.distance[:, index], self.reversed[:, index]
        if side == "a":
            others = np.arange(len(self.ids_b))
            return pair_distances(self.art_a, self.art_b,
                                  np.full(others.shape, index), others)
        others = np.arange(len(self.ids_a))
        return pair_distances(self.art_a, self.art_b, others,
                              np.full(others.shape, index))

    def ensure_radius(self, radius: float) -> None:
        """Sparse path: add every pair whose centroids are within ``radius`` canvas units,
        at most :data:`MAX_CANDIDATES_PER_CURVE` per curve of key i."""
        candidates = self.candidates
        if candidates is None or not len(self.ids_a) or not len(self.ids_b):
            return
        with self._lock:
            candidates = self.candidates
            assert candidates is not None
            if radius <= candidates.radius:
                return
            count = min(MAX_CANDIDATES_PER_CURVE, len(self.ids_b))
            found, neighbours = candidates.tree_b.query(
                candidates.centroids_a, k=count,
                distance_upper_bound=radius * _CENTROID_SLACK + self.floor)
            found = np.asarray(found).reshape(len(self.ids_a), -1)
            neighbours = np.asarray(neighbours).reshape(len(self.ids_a), -1)
            hit = np.isfinite(found)
            rows = np.repeat(np.arange(len(self.ids_a)), hit.sum(axis=1))
            self.candidates = replace(_with_edges(self, candidates, rows, neighbours[hit]),
                                      radius=radius)


#: Centroid-distance bound slack: the pair's own samples have slightly different means than
#: each curve's own sampling, so the radius is widened by 5 %.
_CENTROID_SLACK = 1.05

def _with_edges(prepared: PreparedLayer, candidates: CandidateEdges, rows: IntArray,
                columns: IntArray) -> CandidateEdges:
    """``candidates`` with the pairs ``(rows[k], columns[k])`` added (new ones only), with
    their Eq. (1) distances."""
    width = max(len(prepared.ids_b), 1)
    known = candidates.rows * width + candidates.columns
    codes = np.unique(np.asarray(rows, dtype=np.intp) * width + np.asarray(columns, np.intp))
    codes = codes[~np.isin(codes, known)]
    if codes.shape[0] == 0:
        return candidates
    new_rows, new_columns = codes // width, codes % width
    distances, flipped = pair_distances(prepared.art_a, prepared.art_b,
                                        new_rows, new_columns)
    return replace(candidates,
                   rows=np.concatenate((candidates.rows, new_rows)),
                   columns=np.concatenate((candidates.columns, new_columns)),
                   distances=np.concatenate((candidates.distances, distances)),
                   reversed=np.concatenate((candidates.reversed, flipped)))



def curve_bounds(curves: Sequence[FloatArray]) -> Box | None:
    """The bounding box ``(min_x, min_y, max_x, max_y)`` of curves' control points, ``None``
    for no curve."""
    if not curves:
        return None
    points = np.concatenate([c.reshape(-1, 2) for c in curves])
    low, high = points.min(axis=0), points.max(axis=0)
    return float(low[0]), float(low[1]), float(high[0]), float(high[1])


def _named(ids: Sequence[str], other_ids: Sequence[str], labels: Sequence[str],
           other_labels: Sequence[str]) -> IntArray:
    """For each curve (``ids``, ``labels``), the position of the other side's curve of the
    same id, else of the same label when both sides give it to one curve only; −1: none
    (:meth:`PreparedLayer.name_partners`)."""
    by_id = {curve_id: k for k, curve_id in enumerate(other_ids)}
    result = np.array([by_id.get(curve_id, -1) for curve_id in ids], dtype=np.intp)
    if labels and other_labels:
        def unique(values: Sequence[str]) -> dict[str, int]:
            seen: dict[str, int] = {}
            for k, value in enumerate(values):
                if value:
                    seen[value] = -1 if value in seen else k
            return {value: k for value, k in seen.items() if k >= 0}
        own, other = unique(labels), unique(other_labels)
        for label, k in own.items():
            if result[k] < 0 and label in other:
                result[k] = other[label]
    return result


def union_bounds(*boxes: tuple[float, float, float, float] | None,
                  ) -> tuple[float, float, float, float] | None:
    present = [box for box in boxes if box is not None]
    if not present:
        return None
    return (min(b[0] for b in present), min(b[1] for b in present),
            max(b[2] for b in present), max(b[3] for b in present))


@dataclass(frozen=True)
class KeyCurves:
    """A layer's drawing in one key as the correspondence reads it, worked out once per key
    content (each key is the second of one pair and the first of the next).

    Attributes:
        art, guides: the final art and the guidelines.
        art_box, guides_box: their control points' bounding boxes (``None`` for no curve).
    """

    art: Curves
    guides: Curves
    art_box: Box | None
    guides_box: Box | None


def key_curves(content: LayerKey) -> KeyCurves:
    """:class:`KeyCurves` of a layer's content in one key."""
    art = Curves([curve.points for curve in content.curves])
    guides = Curves([guide.points for guide in content.guides])
    return KeyCurves(art, guides, art.bounds(), guides.bounds())


#: Budget of the prepared-layer cache, bytes (distance matrices, candidates and samples).
PREPARED_CACHE_BYTES = 256 * 1024 * 1024


def _prepared_size(prepared: PreparedLayer) -> int:
    """Bytes held by a prepared layer's arrays (an estimate: the big arrays only)."""
    total = 0
    for array in (prepared.distance, prepared.reversed):
        if array is not None:
            total += array.nbytes
    if prepared.candidates is not None:
        candidates = prepared.candidates
        total += sum(a.nbytes for a in (candidates.rows, candidates.columns,
                                        candidates.distances, candidates.reversed,
                                        candidates.centroids_a))
    for curves in (prepared.art_a, prepared.art_b):
        total += curves.nbytes()
    total += prepared.art_a.points_nbytes()
    return total


#: A prepared layer's key in :class:`PreparedLayers`: layer path, key indices, the parent's
#: full similarity ``(scale, angle, tx, ty)`` and whether drawn directions are evidence.
PreparedKey = tuple[str, int, int, tuple[float, float, float, float], bool]


class PreparedLayers:
    """The prepared layers of one scene, and each key's :class:`KeyCurves`, kept for a caller.

    Scenes are immutable: the same layer, keys and parent similarity always prepare to the
    same result, so asking again with another threshold or other fixes only solves. Prepared
    layers are dropped least recently used first beyond ``budget`` bytes (distance matrices,
    candidates and samples); key curves are small and kept. Safe to share between threads.

    Attributes:
        scene: the scene the layers are prepared from.
        budget: most bytes of prepared layers kept.
    """

    def __init__(self, scene: Scene, budget: int = PREPARED_CACHE_BYTES) -> None:
        self.scene = scene
        self.budget = budget
        self._prepared: OrderedDict[PreparedKey, tuple[PreparedLayer, int]] = OrderedDict()
        self._keys: dict[tuple[int, str], KeyCurves] = {}
        #: per key pair ``(i, j)``: whether curve ids are evidence (``correspond.ids_evidence``)
        self.ids: dict[tuple[int, int], bool] = {}
        #: per key pair ``(i, j)``: whether drawn directions are evidence
        #: (``correspond.direction_evidence``)
        self.directions: dict[tuple[int, int], bool] = {}
        self._lock = threading.Lock()

    def key_curves(self, key_index: int, layer: str) -> KeyCurves:
        """:func:`key_curves` of a layer in key ``key_index`` (worked out once: each key is
        the second of one pair and the first of the next)."""
        with self._lock:
            found = self._keys.get((key_index, layer))
        if found is None:
            found = key_curves(self.scene.keys[key_index].layer(layer))
            with self._lock:
                self._keys[(key_index, layer)] = found
        return found

    def get(self, key: PreparedKey) -> PreparedLayer | None:
        """The prepared layer kept under ``key``, if any (now the most recently used)."""
        with self._lock:
            entry = self._prepared.get(key)
            if entry is None:
                return None
            self._prepared.move_to_end(key)
            return entry[0]

    def put(self, key: PreparedKey, prepared: PreparedLayer) -> None:
        """Keep ``prepared`` under ``key``, dropping the least recently used beyond the
        budget (never the one just kept)."""
        size = _prepared_size(prepared)
        with self._lock:
            self._prepared[key] = (prepared, size)
            self._prepared.move_to_end(key)
            total = sum(item[1] for item in self._prepared.values())
            while total > self.budget and len(self._prepared) > 1:
                _, (_, dropped) = self._prepared.popitem(last=False)
                total -= dropped

    def clear(self) -> None:
        """Forget every prepared layer and key curves (the next call computes everything)."""
        with self._lock:
            self._prepared.clear()
            self._keys.clear()
            self.ids.clear()
            self.directions.clear()

    def __len__(self) -> int:
        with self._lock:
            return len(self._prepared)
