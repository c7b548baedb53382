"""Curve correspondence between two key frames, layer by layer (sections 4.1–4.3, 5.2, 5.3).

For one layer and keys i, j::

    guides:  A_p(G_i), G_j ── normalise → rotation search × matching ──▶ A   (Eq. 2 / Eq. 4)
             A∘A_p(G_i) → G_j ── multilevel B-splines ──────────────────▶ M
             M refitted on G and the final-art pairs that are sure ──────▶ M
    art:     key i's final art carried by M∘A∘A_p (refit) ── Eq. (1) ──▶ distances
             threshold + user fixes ── max-cardinality, min-distance matching ──▶ matches
    regions: matching over region pairs that share a matched contour curve

Split in two so that a threshold key press does not redo the geometry:
:func:`prepare_layer` does everything expensive once (A, M, the warped art, the distance
matrix or the sparse candidate edges, the automatic threshold) and returns a
:class:`PreparedLayer`; :func:`solve_layer` turns it into a :class:`LayerCorrespondence` for
a threshold and a set of fixes in about a millisecond for a hundred curves.
:func:`correspond_layer` and :func:`correspond_pair` are both, and remember prepared layers
per scene object (:func:`prepare_layer_cached`), so asking again with another threshold or
other fixes only solves.

Refinement (beyond the paper, which fits M on the guidelines alone): guidelines are few and
the final art lies off them, where M only extrapolates. Once M∘A has brought the art close,
the pairs that are sure (each curve the other's nearest, under the automatic threshold) are
added to the MFFD's data and M is fitted again, until those pairs stop changing
(:data:`ART_REFINE_ROUNDS` at most). A stays the guidelines' similarity. On the benchmark
this adds little for layers of 60 strokes (99.0 → 99.2 % of curves handled right, broad
motion) and a great deal for big ones (80 → 97 % on a 2,000-stroke layer, where the strokes
are close together and the guidelines far apart).

Threshold (section 4.3): a percentage of ``max_distance``, the largest Eq. (1) distance among
the layer's curve pairs; pairs farther apart than that share of it are not edges. Explicit
argument first, then the project's layer setting, else automatic:

* automatic: :data:`AUTO_MEDIAN_FACTOR` times the median distance of the mutual nearest
  pairs (each curve the other's closest, no constraint otherwise), never below
  :data:`MIN_CUT_FLOORS` distance floors ``f`` (:data:`DISTANCE_FLOOR_FRACTION` of the
  layer's size). After M∘A a true pair's distance is the warp's residual, a few times the
  median at most; a stroke that only one key has is left without an edge instead of being
  paired with another leftover. The largest gap in the sorted distances (cut at the
  geometric middle of the largest ratio between neighbours, when at least 2.5) was tried
  first: stray pairs' distances spread without a clear gap, and the benchmark's broad
  motion came out at 90.6 % of curves right against 99.2 % with the median rule.

Confidence of a match ``(a, b)`` at distance ``d``: with ``alt`` the smallest distance of
``a`` to another curve of key j or of ``b`` to another curve of key i (forbidden pairs
left out, whatever the threshold), ``(alt − d) / (alt + f)`` clipped to [0, 1]: near 1 when
the match stands out, 0 when a rival is as close. A curve without rivals gets 1. Forced
matches get 1.0: a person decided them, reviewers need not look at them again.

Layers without guidelines (fewer than :data:`MIN_GUIDES` on either side): the final art
stands in. Its longest strokes find the rotation and A as guidelines would; then matching
and fitting alternate (first the similarity alone, then the similarity and M) on the sure
pairs until they stop changing, :data:`ART_ITERATIONS` rounds at most.
``guides_from_art`` is then true and ``guides`` empty.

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
import threading
import weakref
from collections import OrderedDict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from dilight_review.engine import (
    _curve_kernels,
    _match_kernels,
    _mffd_kernels,
    _warp_kernels,
    motion,
)
from dilight_review.engine.bezier import (
    CurveBatch,
)
from dilight_review.engine.collector import collector_paused
from dilight_review.engine.distance import (
    SAMPLES_PER_SEGMENT,
    CurveSampler,
    distance_matrix,
    pair_distances,
)
from dilight_review.engine.matching import Assignment, match_dense, match_sparse
from dilight_review.engine.mffd import MFFDWarp, fit_mffd
from dilight_review.engine.refit import transform_curves
from dilight_review.engine.similarity import (
    MAX_SEARCH_CURVES,
    GuideMatching,
    fit_similarity,
    match_guides,
    paired_samples,
)
from dilight_review.engine.timings import Timings, timed
from dilight_review.engine.types import (
    IDENTITY,
    LayerCorrespondence,
    Match,
    PairCorrespondence,
    PointMap,
    RegionMatch,
    Similarity,
    filled,
)
from dilight_review.scene.model import Curve, LayerKey, Region, Scene
from dilight_review.scene.project import Fix, Project

if TYPE_CHECKING:  # scipy loads only for layers that need a k-d tree
    from scipy.spatial import cKDTree

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: Fewer guidelines than this on a side: the final art stands in (one guideline gives a
#: similarity but cannot tell a rotation of a symmetric stroke from its mirror).
MIN_GUIDES = 2

#: Above this many curves on either side the sparse path is taken. Both give the same
#: matches under a threshold; measured here the sparse one is as fast at 100 curves per
#: side, twice as fast at 200 (25 against 55 ms) and fifteen times at 800.
DENSE_LIMIT = 200

#: Sparse path: nearest candidates per curve, found both ways.
NEIGHBOURS = 8

#: Sparse path: at most this many candidates per curve from the threshold radius.
MAX_CANDIDATES_PER_CURVE = 16

#: Up to this many curve pairs the nearest curves by centroid are found by comparing every
#: pair (faster than building k-d trees for small layers); above, by k-d trees.
BRUTE_FORCE_PAIRS = 250 * 250

#: Sparse path: directions along which extreme centroids are taken for ``max_distance``
#: (32 directions find the farthest pair to within cos(π/32) ≈ 0.5 %).
EXTREME_DIRECTIONS = 32

#: The distance floor ``f`` of the automatic threshold and the confidence, as a fraction of
#: the layer's size (the diagonal of its drawings' bounding box): 1 unit on a 400-unit
#: drawing, about the hand-drawn noise between two tracings of a stroke.
DISTANCE_FLOOR_FRACTION = 0.0025

#: Automatic threshold: the cut is this many times the median distance of the mutual
#: nearest pairs. After M∘A the true pairs' distances are the warp's residual: their
#: largest is typically 2.5–4 times their median, while a stroke that only one key has is
#: 5 or more times it from anything it could be paired with (4, 4.5 and 5 scored alike on
#: the benchmark; 3.5 cut true pairs).
AUTO_MEDIAN_FACTOR = 4.5

#: The automatic threshold is never below this many distance floors (keys that barely
#: differ have a median near zero; their cut must still allow for tracing noise).
MIN_CUT_FLOORS = 4.0

#: Alternations of matching and fitting when the final art stands in for guidelines.
ART_ITERATIONS = 6

#: With guidelines: how many times M is refitted on the guidelines plus the confident
#: final-art pairs (stops earlier when those pairs stop changing).
ART_REFINE_ROUNDS = 6

#: Levels of the MFFD fitted for correspondence: the finest has 2**4 = 16 cells across the
#: longer side of the drawing (with its margin), and guideline samples are one such cell
#: apart (section 4.2). Finer lattices only fit the noise of hand-drawn guidelines; with 7
#: levels the benchmark lost a few tenths of a percent.
MFFD_LEVELS = 5

#: The refinement probes with at most this many of key i's strokes (evenly spread over the
#: layer's document order): enough pairs for the MFFD's lattice, a bounded cost.
MAX_PROBE_CURVES = 1500

#: At most this many samples per guideline pair for the MFFD.
MAX_MFFD_SAMPLES_PER_CURVE = 400

Side = Literal["a", "b"]

#: Stage names of the optional ``timings`` of :func:`prepare_layer`, :func:`solve_layer` and
#: :func:`correspond_pair`: guideline matching (A; for a layer without guidelines, the
#: search over its longest strokes), the warp (M, with its refinement rounds; for a layer
#: without guidelines, the alternation of matching and fitting) and the final-art stage
#: (carrying the art, its distances and the matching).
STAGE_GUIDES = "guides"
STAGE_WARP = "warp"
STAGE_ART = "art"




@dataclass(frozen=True)
class _Candidates:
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
        scene_ref: a weak reference to the scene it was computed from (a prepared layer, kept
            in the cache, must not keep a scene alive).
        layer: the layer's path.
        key_i: index of key i.
        key_j: index of key j.
        frame_i: key i's frame number.
        frame_j: key j's frame number.
        ids_a: key i's final-art curve ids, document order.
        ids_b: key j's final-art curve ids, document order.
        regions_a: key i's regions.
        regions_b: key j's regions.
        similarity: A.
        parent_similarity: A_p.
        warp: M (an :class:`MFFDWarp` when fitted here), or ``None`` when there was nothing
            to fit it on.
        guides: the guideline matches (distances after A).
        guides_from_art: whether the final art stood in for guidelines.
        warped_a: key i's final art carried by M∘A∘A_p, control points ``(3m+1, 2)``
            (read from ``sampler_a``).
        sampler_a: samples of ``warped_a``.
        sampler_b: samples of key j's final art.
        floor: the distance floor ``f``, canvas units.
        max_distance: the 100 % mark of the threshold, canvas units.
        auto_threshold: the automatic threshold, percent of ``max_distance``.
        distance: dense path: Eq. (1) ``(Na, Nb)``; ``None`` on the sparse path.
        reversed: dense path: orientation ``(Na, Nb)``.
        candidates: sparse path: the candidate edges.
        auto_cut: the automatic threshold in canvas units, ``None`` when there was nothing
            to base it on (everything is kept).
    """

    scene_ref: weakref.ref[Scene]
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
    sampler_a: CurveSampler
    sampler_b: CurveSampler
    floor: float
    max_distance: float = 0.0
    auto_threshold: float = 100.0
    distance: FloatArray | None = None
    reversed: BoolArray | None = None
    candidates: _Candidates | None = None
    auto_cut: float | None = None
    _index_a: dict[str, int] = field(default_factory=dict)
    _index_b: dict[str, int] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self._index_a = {curve_id: k for k, curve_id in enumerate(self.ids_a)}
        self._index_b = {curve_id: k for k, curve_id in enumerate(self.ids_b)}

    @property
    def scene(self) -> Scene | None:
        """The scene it was computed from, ``None`` once that scene is gone."""
        return self.scene_ref()

    @property
    def warped_a(self) -> list[FloatArray]:
        """Key i's final art carried by M∘A∘A_p, control points ``(3m+1, 2)`` per curve."""
        return self.sampler_a.curves

    @property
    def sparse(self) -> bool:
        """Whether the layer took the sparse path."""
        return self.candidates is not None

    def index(self, side: Side, curve_id: str) -> int | None:
        """Position of a curve id on a side, ``None`` when that side has no such curve."""
        return (self._index_a if side == "a" else self._index_b).get(curve_id)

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
                self.sampler_a, self.sampler_b, rows[~found], columns[~found])
        return distances, flipped

    def row(self, side: Side, index: int) -> tuple[FloatArray, BoolArray]:
        """One curve's distances to every curve of the other side: ``(N,)`` and ``(N,)``."""
        if self.distance is not None and self.reversed is not None:
            if side == "a":
                return self.distance[index], self.reversed[index]
            return self.distance[:, index], self.reversed[:, index]
        if side == "a":
            others = np.arange(len(self.ids_b))
            return pair_distances(self.sampler_a, self.sampler_b,
                                  np.full(others.shape, index), others)
        others = np.arange(len(self.ids_a))
        return pair_distances(self.sampler_a, self.sampler_b, others,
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


def _with_edges(prepared: PreparedLayer, candidates: _Candidates, rows: IntArray,
                columns: IntArray) -> _Candidates:
    """``candidates`` with the pairs ``(rows[k], columns[k])`` added (new ones only), with
    their Eq. (1) distances."""
    width = max(len(prepared.ids_b), 1)
    known = candidates.rows * width + candidates.columns
    codes = np.unique(np.asarray(rows, dtype=np.intp) * width + np.asarray(columns, np.intp))
    codes = codes[~np.isin(codes, known)]
    if codes.shape[0] == 0:
        return candidates
    new_rows, new_columns = codes // width, codes % width
    distances, flipped = pair_distances(prepared.sampler_a, prepared.sampler_b,
                                        new_rows, new_columns)
    return replace(candidates,
                   rows=np.concatenate((candidates.rows, new_rows)),
                   columns=np.concatenate((candidates.columns, new_columns)),
                   distances=np.concatenate((candidates.distances, distances)),
                   reversed=np.concatenate((candidates.reversed, flipped)))


# Registry: the prepared layer behind each correspondence, so that candidates() reads one row
# of the distances already computed. Entries go when their correspondence is collected.
_PREPARED: dict[int, tuple[weakref.ref[LayerCorrespondence], PreparedLayer]] = {}


def _remember(result: LayerCorrespondence, prepared: PreparedLayer) -> None:
    key = id(result)
    _PREPARED[key] = (weakref.ref(result), prepared)
    weakref.finalize(result, _PREPARED.pop, key, None)


def _recall(result: LayerCorrespondence) -> PreparedLayer | None:
    entry = _PREPARED.get(id(result))
    if entry is None or entry[0]() is not result:
        return None
    return entry[1]


# Geometry helpers ---------------------------------------------------------------------------


def _bounds(curves: Sequence[FloatArray]) -> tuple[float, float, float, float] | None:
    if not curves:
        return None
    points = np.concatenate([c.reshape(-1, 2) for c in curves])
    low, high = points.min(axis=0), points.max(axis=0)
    return float(low[0]), float(low[1]), float(high[0]), float(high[1])


Box = tuple[float, float, float, float]

Flat = tuple[FloatArray, IntArray]


@dataclass(frozen=True)
class _KeyCurves:
    """A layer's drawing in one key as the correspondence reads it, worked out once per key
    content (each key is the second of one pair and the first of the next).

    Attributes:
        art_box, guides_box: the control points' bounding boxes of the final art and of the
            guidelines (``None`` for no curve).
        art_flat, guides_flat: the curves stacked as the compiled passes take them
            (``_warp_kernels.flatten``; ``None`` when a curve is not a ``(3n+1, 2)`` array).
    """

    art_box: Box | None
    guides_box: Box | None
    art_flat: Flat | None
    guides_flat: Flat | None


_KEY_CURVES: dict[int, tuple[weakref.ref[LayerKey], _KeyCurves]] = {}
_KEY_CURVES_LOCK = threading.Lock()


def _key_curves(content: LayerKey) -> _KeyCurves:
    """:class:`_KeyCurves` of a key's content (remembered while the content lives, until
    :func:`clear_prepared_cache`)."""
    key = id(content)
    entry = _KEY_CURVES.get(key)
    if entry is not None and entry[0]() is content:
        return entry[1]
    art = [curve.points for curve in content.curves]
    guides = [guide.points for guide in content.guides]
    art_flat, guides_flat = _warp_kernels.flatten(art), _warp_kernels.flatten(guides)
    made = _KeyCurves(_flat_bounds(art, art_flat), _flat_bounds(guides, guides_flat), art_flat,
                      guides_flat)

    def forget(_: weakref.ref[LayerKey]) -> None:
        with _KEY_CURVES_LOCK:
            _KEY_CURVES.pop(key, None)

    with _KEY_CURVES_LOCK:
        _KEY_CURVES[key] = (weakref.ref(content, forget), made)
    return made


_NO_POINTS = np.zeros((0, 2))


def _flat_bounds(curves: Sequence[FloatArray], flat: Flat | None) -> Box | None:
    """:func:`_bounds` of curves, read from their stacked points when there are those."""
    if flat is None or not curves:
        return _bounds(curves)
    return _mffd_kernels.bounding_box(flat[0], _NO_POINTS, _NO_POINTS)


def _moved_flat(flat: Flat | None, similarity: Similarity) -> Flat | None:
    """Stacked curves moved by a similarity (the same values as stacking the moved curves)."""
    if flat is None or similarity == IDENTITY:
        return flat
    return similarity.apply(flat[0]), flat[1]


def _key_boxes(content: LayerKey) -> tuple[Box | None, Box | None]:
    """The bounding boxes of a layer's final art and of its guidelines in one key."""
    curves = _key_curves(content)
    return curves.art_box, curves.guides_box


def _distance_floor(content_i: LayerKey, content_j: LayerKey) -> float:
    """The distance floor ``f``: :data:`DISTANCE_FLOOR_FRACTION` of the diagonal of both
    keys' drawings of the layer (guidelines and final art, as drawn), canvas units."""
    box = _union_bounds(*_key_boxes(content_i), *_key_boxes(content_j))
    if box is None:
        extent = 0.0
    else:  # the Euclidean norm as np.linalg.norm takes it: the root of the dot product
        sides = np.array([box[2] - box[0], box[3] - box[1]])
        extent = math.sqrt(float(np.dot(sides, sides)))
    return DISTANCE_FLOOR_FRACTION * max(extent, 1e-12)


def _union_bounds(*boxes: tuple[float, float, float, float] | None,
                  ) -> tuple[float, float, float, float] | None:
    present = [box for box in boxes if box is not None]
    if not present:
        return None
    return (min(b[0] for b in present), min(b[1] for b in present),
            max(b[2] for b in present), max(b[3] for b in present))


#: Sample counts for the MFFD are rounded up to a multiple of this, so that pairs share
#: counts and are sampled together.
_COUNT_STEP = 8


def _dense_pair_samples(curves_a: Sequence[FloatArray], curves_b: Sequence[FloatArray],
                        pairs: Sequence[tuple[int, int]], flipped: Sequence[bool],
                        spacing: float) -> tuple[FloatArray, FloatArray]:
    """Samples of matched pairs, about ``spacing`` apart along the longer curve of each.

    Every pair gets at least its Eq. (1) count ``5·max(n_a, n_b)`` (exactly that when
    ``spacing`` is 0) and at most :data:`MAX_MFFD_SAMPLES_PER_CURVE`.

    Returns ``(P, 2)`` points of ``a`` and their partners ``(P, 2)`` on ``b`` (reversed
    where the pair runs the other way).
    """
    if not pairs:
        return np.zeros((0, 2)), np.zeros((0, 2))
    rows = np.array([r for r, _ in pairs], dtype=np.intp)
    columns = np.array([c for _, c in pairs], dtype=np.intp)
    back = np.asarray(flipped, dtype=bool)
    batch_a, batch_b = CurveBatch(list(curves_a)), CurveBatch(list(curves_b))
    counts = SAMPLES_PER_SEGMENT * np.maximum(np.maximum(batch_a.segment_counts[rows],
                                                         batch_b.segment_counts[columns]), 1)
    if spacing > 0.0:
        lengths = np.maximum(batch_a.lengths[rows], batch_b.lengths[columns])
        wanted = np.ceil(lengths / spacing).astype(np.intp) + 1
        wanted = _COUNT_STEP * np.ceil(wanted / _COUNT_STEP).astype(np.intp)
        counts = np.clip(np.maximum(counts, wanted), 1, MAX_MFFD_SAMPLES_PER_CURVE)
    # grouped by count, pairs in order within a group
    order = np.argsort(counts, kind="stable")
    return _curve_kernels.paired_samples(*batch_a.flattened(), 1.0 + 0.0j, 0.0j,
                                         *batch_b.flattened(), 1.0 + 0.0j, 0.0j, rows[order],
                                         columns[order], counts[order].astype(np.intp),
                                         back[order])


def _fit_warp(source: FloatArray, target: FloatArray,
              bounds: tuple[float, float, float, float] | None) -> MFFDWarp | None:
    """M carrying ``source`` points ``(P, 2)`` (after A) onto ``target`` points ``(P, 2)``.

    The lattice covers the points and ``bounds`` (the drawings) plus the MFFD's margin; its
    finest level has :data:`MFFD_LEVELS` − 1 halvings (see :func:`_mffd_spacing`).
    """
    if source.shape[0] == 0:
        return None
    domain = _union_bounds(bounds, _point_bounds(source), _point_bounds(target))
    return fit_mffd(source, target, bounds=domain, min_spacing=_mffd_spacing(domain),
                    max_levels=MFFD_LEVELS)


def _point_bounds(points: FloatArray) -> tuple[float, float, float, float] | None:
    if points.shape[0] == 0:
        return None
    low, high = points.min(axis=0), points.max(axis=0)
    return float(low[0]), float(low[1]), float(high[0]), float(high[1])


def _mffd_spacing(domain: tuple[float, float, float, float] | None) -> float:
    """Cell size of the MFFD's finest level over ``domain`` (the spacing guideline samples
    are taken at, so that consecutive samples fit in a cell of that level, section 4.2)."""
    if domain is None:
        return 0.0
    side = max(domain[2] - domain[0], domain[3] - domain[1])
    return side / 2 ** (MFFD_LEVELS - 1) if side > 0.0 else 0.0


def move_curves(curves: Sequence[FloatArray], similarity: Similarity) -> list[FloatArray]:
    """Control points of many curves moved by one similarity (one array operation)."""
    if not curves:
        return []
    if similarity == IDENTITY:
        return [np.asarray(points, dtype=np.float64) for points in curves]
    sizes = np.array([points.shape[0] for points in curves])
    moved = similarity.apply(np.concatenate(curves))
    return np.split(moved, np.cumsum(sizes)[:-1])


def _carry(curves: Sequence[FloatArray], similarity: Similarity,
           warp: PointMap | None) -> list[FloatArray]:
    """Curves moved by ``similarity``, then refitted under ``warp`` (section 3)."""
    moved = move_curves(curves, similarity)
    return transform_curves(moved, warp) if warp is not None else moved


# Threshold and confidence -------------------------------------------------------------------


def automatic_threshold(matched: npt.ArrayLike, floor: float) -> float | None:
    """The automatic cut (canvas units) for unthresholded matched distances ``(P,)``.

    ``AUTO_MEDIAN_FACTOR`` times their median, at least ``MIN_CUT_FLOORS`` floors; ``None``
    when there are fewer than two pairs (nothing to tell a typical pair from). See the
    module docstring.
    """
    distances = np.ascontiguousarray(matched, dtype=np.float64).ravel()
    if distances.shape[0] < 2:
        return None
    return float(_warp_kernels.median_cut(distances, float(floor), AUTO_MEDIAN_FACTOR,
                                          MIN_CUT_FLOORS)[1])


def _confidences(distances: FloatArray, alternatives: FloatArray, floor: float) -> FloatArray:
    """Confidence of each pair ``(P,)`` from its distance and its nearest rival's (module
    docstring): the rival's lead over the pair relative to the rival plus the floor, in
    [0, 1]; 1 without a rival."""
    return _match_kernels.confidences(np.ascontiguousarray(distances, dtype=np.float64),
                                      np.ascontiguousarray(alternatives, dtype=np.float64),
                                      float(floor))


def _alternatives_dense(distance: FloatArray, rows: IntArray, columns: IntArray,
                        banned: Sequence[tuple[int, int]]) -> FloatArray:
    """For each pair ``(rows[k], columns[k])``, the nearest rival distance ``(P,)``."""
    matrix = distance
    if banned:
        matrix = distance.copy()
        for row, column in banned:
            matrix[row, column] = np.inf
    return _match_kernels.nearest_rivals(np.ascontiguousarray(matrix, dtype=np.float64),
                                         np.asarray(rows, dtype=np.intp),
                                         np.asarray(columns, dtype=np.intp))


def _alternatives_sparse(candidates: _Candidates, rows: IntArray, columns: IntArray,
                         shape: tuple[int, int], banned: Sequence[tuple[int, int]],
                         ) -> FloatArray:
    """Sparse version of :func:`_alternatives_dense` (rivals among the candidate edges)."""
    width = max(shape[1], 1)
    edge_codes = candidates.rows * width + candidates.columns
    # a matched row or column has one matched edge: leaving out every matched pair's edge
    # leaves exactly the rivals of each
    rival_edge = ~np.isin(edge_codes, rows * width + columns)
    if banned:
        rival_edge &= ~np.isin(edge_codes, [r * width + c for r, c in banned])
    distances = candidates.distances[rival_edge]
    best_in_row = np.full(shape[0], np.inf)
    np.minimum.at(best_in_row, candidates.rows[rival_edge], distances)
    best_in_column = np.full(shape[1], np.inf)
    np.minimum.at(best_in_column, candidates.columns[rival_edge], distances)
    return np.minimum(best_in_row[rows], best_in_column[columns])


# Preparing ----------------------------------------------------------------------------------


@dataclass
class _Alignment:
    """A and M for a layer, and what computing them left that the art stage can reuse.

    Attributes:
        similarity: A.
        warp: M, or ``None``.
        carried: a sampler over all of key i's final art carried by exactly this M∘A∘A_p
            (the last refinement probe, when it covered the whole layer), else ``None``.
        sampler_b: a sampler over key j's final art, when one was made.
    """

    similarity: Similarity
    warp: MFFDWarp | None
    carried: CurveSampler | None = None
    sampler_b: CurveSampler | None = None


def _art_alignment(art_a: Sequence[FloatArray], art_b: Sequence[FloatArray],
                   bounds: tuple[float, float, float, float] | None, floor: float,
                   timings: Timings | None = None) -> _Alignment:
    """A and M from the final art alone (no guidelines): alternate matching and fitting.

    ``art_a`` is key i's art after the parent's similarity; returns A and M for it. The
    longest strokes give the first A (the guideline search); then the sure pairs
    (:func:`_inlier_pairs`) refit A, and once they stop changing A and M, until they stop
    changing again or after :data:`ART_ITERATIONS` rounds (the last two always fit M). On a
    big layer a spread subset of key i's strokes probes key j's.
    """
    dense = max(len(art_a), len(art_b)) <= DENSE_LIMIT
    with timed(timings, STAGE_GUIDES):
        similarity = match_guides(art_a, art_b, search_limit=MAX_SEARCH_CURVES,
                                  match_all=dense).similarity
    with timed(timings, STAGE_WARP):
        return _art_iterations(art_a, art_b, bounds, floor, similarity)


def _art_iterations(art_a: Sequence[FloatArray], art_b: Sequence[FloatArray],
                    bounds: tuple[float, float, float, float] | None, floor: float,
                    similarity: Similarity) -> _Alignment:
    """:func:`_art_alignment` from the first A on: the alternation of matching and fitting."""
    flat = _warp_kernels.flatten_small_layer(DENSE_LIMIT, art_a, art_b)
    settings = _warp_kernels.round_settings(NEIGHBOURS, AUTO_MEDIAN_FACTOR, MIN_CUT_FLOORS,
                                            MIN_GUIDES, ART_ITERATIONS, MFFD_LEVELS)
    if flat is not None and settings.product_rule != _warp_kernels.UNKNOWN_PRODUCTS:
        # a small layer: the whole alternation in one compiled call
        (art_a_flat, counts_a), (art_b_flat, counts_b) = flat
        (scale, angle, tx, ty, has_warp, origin_x, origin_y, spacing, control, levels,
         residual, settled, carried, carried_counts) = _warp_kernels.art_rounds(
            art_a_flat, counts_a, art_b_flat, counts_b, bounds is not None,
            np.asarray(bounds if bounds is not None else (0.0,) * 4, dtype=np.float64),
            similarity.scale, similarity.angle, similarity.tx, similarity.ty, floor,
            settings)
        fitted = Similarity(scale, angle, tx, ty)
        return _Alignment(
            similarity if fitted == similarity else fitted,
            MFFDWarp((origin_x, origin_y), spacing, control, levels, residual)
            if has_warp else None,
            CurveSampler.from_flat(carried, carried_counts) if settled else None,
            CurveSampler.from_flat(art_b_flat, counts_b))
    warp: MFFDWarp | None = None
    probe = _probe_subset(len(art_a))
    whole = len(probe) == len(art_a)
    probe_a = [art_a[k] for k in probe]
    sampler_a, sampler_b = CurveSampler(probe_a), CurveSampler(art_b)
    previous: list[tuple[int, int]] | None = None
    with_warp = False
    for iteration in range(ART_ITERATIONS):
        # under A alone the samples are key i's, moved (sampling commutes with similarities)
        carried = (sampler_a.moved(similarity) if warp is None
                   else CurveSampler(_carry(probe_a, similarity, warp)))
        pairs, flipped = _inlier_pairs(carried, sampler_b, floor, both_ways=whole)
        if not pairs:
            break
        if pairs == previous:
            if with_warp:  # settled under this very A and M
                return _Alignment(similarity, warp, carried if whole else None, sampler_b)
            with_warp = True  # the similarity has settled: add M
        previous = pairs
        with_warp = with_warp or iteration >= ART_ITERATIONS - 2
        source, target = paired_samples(sampler_a, sampler_b, pairs, flipped)
        similarity = fit_similarity(source, target)
        if with_warp:
            warp = _fit_warp(similarity.apply(source), target, bounds)
    return _Alignment(similarity, warp, None, sampler_b)


def _mutual_nearest(rows: IntArray, columns: IntArray, distances: FloatArray,
                    shape: tuple[int, int]) -> IntArray:
    """Edges ``(E,)`` whose two curves are each other's nearest (one edge per curve).

    Returns the indices of those edges, by row.
    """
    if rows.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    return _curve_kernels.mutual_nearest(rows, columns, distances, shape[0],
                                         shape[1]).astype(np.intp)


def _inlier_pairs(sampler_a: CurveSampler, sampler_b: CurveSampler, floor: float,
                  both_ways: bool = True) -> tuple[list[tuple[int, int]], list[bool]]:
    """Pairs a transform can be fitted on: mutual nearest neighbours under the automatic cut.

    Each curve of ``sampler_a`` (key i's, carried into key j's space) is compared (Eq. 1)
    with its :data:`NEIGHBOURS` nearest curves of ``b`` by centroid (and, when ``both_ways``,
    each curve of ``b`` with its nearest of ``a``); a pair whose curves are each other's
    nearest among those and whose distance is under :func:`automatic_threshold` of all such
    pairs is kept. No matching is solved: this
    only has to find pairs that are surely right, not every pair.
    """
    rows, columns, distances, back = _knn_candidates(sampler_a, sampler_b, both_ways)
    chosen = _mutual_nearest(rows, columns, distances, (len(sampler_a), len(sampler_b)))
    cut = automatic_threshold(distances[chosen], floor)
    if cut is not None:
        chosen = chosen[distances[chosen] <= cut]
    pairs = [(int(r), int(c)) for r, c in zip(rows[chosen], columns[chosen], strict=True)]
    return pairs, [bool(b) for b in back[chosen]]


def _knn_candidates(sampler_a: CurveSampler, sampler_b: CurveSampler, both_ways: bool = True,
                    ) -> tuple[IntArray, IntArray, FloatArray, BoolArray]:
    """Sparse edges: each curve's :data:`NEIGHBOURS` nearest by centroid (from ``a`` to
    ``b``, and from ``b`` to ``a`` too when ``both_ways``), with Eq. (1) for each."""
    centroids_a, centroids_b = sampler_a.centroids(), sampler_b.centroids()
    count_a, count_b = len(sampler_a), len(sampler_b)
    if count_a and count_b and count_a * count_b <= BRUTE_FORCE_PAIRS:
        rows, columns = _curve_kernels.nearest_pairs(
            centroids_a, centroids_b, min(NEIGHBOURS, count_b),
            min(NEIGHBOURS, count_a) if both_ways else 0)
        distances, flipped = pair_distances(sampler_a, sampler_b, rows, columns)
        return rows.astype(np.intp), columns.astype(np.intp), distances, flipped
    rows_list, columns_list = [], []
    if count_a and count_b:
        k = min(NEIGHBOURS, count_b)
        _, near_b = sampler_b.tree().query(centroids_a, k=k)
        rows_list.append(np.repeat(np.arange(count_a), k))
        columns_list.append(np.asarray(near_b).reshape(-1))
        if both_ways:
            k = min(NEIGHBOURS, count_a)
            _, near_a = sampler_a.tree().query(centroids_b, k=k)
            rows_list.append(np.asarray(near_a).reshape(-1))
            columns_list.append(np.repeat(np.arange(count_b), k))
    if not rows_list:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty, np.zeros(0), np.zeros(0, dtype=bool)
    width = max(count_b, 1)
    codes = np.unique(np.concatenate(rows_list) * width + np.concatenate(columns_list))
    rows, columns = codes // width, codes % width
    distances, flipped = pair_distances(sampler_a, sampler_b, rows, columns)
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


def _guide_matches(content_i: LayerKey, content_j: LayerKey, matching: GuideMatching,
                   floor: float) -> tuple[Match, ...]:
    if not matching.pairs:
        return ()
    # the matrix's rows and columns are the searched curves, in that order
    position_a = {int(k): p for p, k in enumerate(matching.search_a)}
    position_b = {int(k): p for p, k in enumerate(matching.search_b)}
    rows = np.array([position_a[a] for a, _ in matching.pairs], dtype=np.intp)
    columns = np.array([position_b[b] for _, b in matching.pairs], dtype=np.intp)
    rivals = _alternatives_dense(matching.distance_matrix, rows, columns, ())
    distances = np.asarray(matching.distances, dtype=np.float64)
    confidences = _confidences(distances, rivals, floor)
    return tuple(Match(content_i.guides[a].id, content_j.guides[b].id, distance, confidence,
                       back)
                 for (a, b), distance, confidence, back in zip(
                     matching.pairs, distances.tolist(), confidences.tolist(),
                     np.asarray(matching.reversed, dtype=bool).tolist(), strict=True))


def prepare_layer(scene: Scene, layer: str, key_i: int, key_j: int,
                  parent: LayerCorrespondence | None = None,
                  timings: Timings | None = None) -> PreparedLayer:
    """Everything about a layer's correspondence that does not depend on threshold or fixes.

    Args:
        scene: the scene.
        layer: the layer's path.
        key_i: index of key i in ``scene.keys``.
        key_j: index of key j.
        parent: the parent layer's correspondence for a sub-layer (its full similarity is
            A_p, Eq. 4); ``None`` for a top-level layer.
        timings: optional dict adding up seconds per stage (:data:`STAGE_GUIDES`,
            :data:`STAGE_WARP`, :data:`STAGE_ART`).

    Returns:
        the prepared layer, to pass to :func:`solve_layer`.
    """
    content_i = scene.keys[key_i].layer(layer)
    content_j = scene.keys[key_j].layer(layer)
    parent_similarity = parent.full_similarity if parent is not None else IDENTITY
    art_a = move_curves([curve.points for curve in content_i.curves], parent_similarity)
    art_b = [curve.points for curve in content_j.curves]
    guides_a = move_curves([guide.points for guide in content_i.guides], parent_similarity)
    guides_b = [guide.points for guide in content_j.guides]
    curves_i, curves_j = _key_curves(content_i), _key_curves(content_j)
    drawing_bounds = _union_bounds(curves_j.art_box, curves_j.guides_box)
    floor = _distance_floor(content_i, content_j)
    alignment = _Alignment(IDENTITY, None)
    guide_matches: tuple[Match, ...] = ()
    from_art = False
    if len(guides_a) >= MIN_GUIDES and len(guides_b) >= MIN_GUIDES:
        flat_guides_a = _moved_flat(curves_i.guides_flat, parent_similarity)
        with timed(timings, STAGE_GUIDES):
            matching = match_guides(guides_a, guides_b,
                                    flattened=(flat_guides_a, curves_j.guides_flat))
            guide_matches = _guide_matches(content_i, content_j, matching, floor)
        with timed(timings, STAGE_WARP):
            alignment = _guide_warp(guides_a, guides_b, matching, art_a, art_b,
                                    drawing_bounds, floor, (
                                        _moved_flat(curves_i.art_flat, parent_similarity),
                                        curves_j.art_flat, flat_guides_a,
                                        curves_j.guides_flat))
    elif art_a and art_b:
        from_art = True
        alignment = _art_alignment(art_a, art_b, drawing_bounds, floor, timings)
        with timed(timings, STAGE_WARP):
            judge = motion.MotionJudge(art_a, art_b)
            starts = [] if judge.decisive(alignment.similarity) else judge.hypotheses()
            competing = [alignment, *(_Alignment(start, None) for start in starts),
                         *(_art_iterations(art_a, art_b, drawing_bounds, floor, start)
                           for start in starts)]
            alignment = competing[judge.choose([option.similarity for option in competing])]
    with timed(timings, STAGE_ART):
        return _art_stage(scene, layer, key_i, key_j, content_i, content_j,
                          parent_similarity, alignment.similarity, alignment.warp,
                          guide_matches, from_art, floor, alignment.carried,
                          alignment.sampler_b)


def _guide_warp(guides_a: Sequence[FloatArray], guides_b: Sequence[FloatArray],
                matching: GuideMatching, art_a: Sequence[FloatArray],
                art_b: Sequence[FloatArray], drawing_bounds: tuple[float, float, float, float]
                | None, floor: float,
                flats: tuple[Flat | None, Flat | None, Flat | None, Flat | None] | None = None,
                ) -> _Alignment:
    """M from the matched guidelines, then refined with the sure final-art pairs.

    ``guides_a`` and ``art_a`` are key i's after the parent's similarity. The guideline pairs
    are sampled about one finest-lattice cell apart (section 4.2); each refinement round
    carries key i's art (a spread subset of it on a big layer) by M∘A, takes the sure pairs
    (:func:`_inlier_pairs`) and fits M again on the guidelines plus those pairs' Eq. (1)
    samples, until the pairs stop changing or after :data:`ART_REFINE_ROUNDS` rounds.
    """
    similarity = matching.similarity
    if flats is None:
        flat = _warp_kernels.flatten_small_layer(DENSE_LIMIT, art_a, art_b, guides_a, guides_b)
    else:
        flat = _warp_kernels.small_layer(DENSE_LIMIT, *flats)
    if flat is not None:  # a small layer: the whole refinement in one compiled call
        (art_a_flat, counts_a), (art_b_flat, counts_b), (guides_a_flat, guide_counts_a), (
            guides_b_flat, guide_counts_b) = flat
        guide_rows = np.array([r for r, _ in matching.pairs], dtype=np.int64)
        guide_columns = np.array([c for _, c in matching.pairs], dtype=np.int64)
        (has_warp, origin_x, origin_y, spacing, control, levels, residual, settled, carried,
         carried_counts) = _warp_kernels.guide_rounds(
            guides_a_flat, guide_counts_a, guides_b_flat, guide_counts_b, guide_rows,
            guide_columns, np.asarray(matching.reversed, dtype=np.bool_), art_a_flat,
            counts_a, art_b_flat, counts_b, drawing_bounds is not None,
            np.asarray(drawing_bounds if drawing_bounds is not None else (0.0,) * 4,
                       dtype=np.float64),
            similarity.scale, similarity.angle, similarity.tx, similarity.ty, floor,
            _warp_kernels.round_settings(NEIGHBOURS, AUTO_MEDIAN_FACTOR, MIN_CUT_FLOORS,
                                         MIN_GUIDES, ART_REFINE_ROUNDS, MFFD_LEVELS),
            _COUNT_STEP, MAX_MFFD_SAMPLES_PER_CURVE)
        warp = MFFDWarp((origin_x, origin_y), spacing, control, levels, residual
                        ) if has_warp else None
        return _Alignment(similarity, warp, CurveSampler.from_flat(carried, carried_counts)
                          if settled else None, CurveSampler.from_flat(art_b_flat, counts_b))
    moved_guides = move_curves(guides_a, similarity)
    domain = _union_bounds(drawing_bounds, _bounds(move_curves(art_a, similarity)))
    guide_source, guide_target = _dense_pair_samples(
        moved_guides, guides_b, list(matching.pairs), matching.reversed.tolist(),
        _mffd_spacing(_union_bounds(domain, _bounds(moved_guides))))
    warp = _fit_warp(guide_source, guide_target, domain)
    if not art_a or not art_b:
        return _Alignment(similarity, warp)
    probe = _probe_subset(len(art_a))
    whole = len(probe) == len(art_a)
    probe_a = [art_a[k] for k in probe]
    moved_sampler = CurveSampler(probe_a).moved(similarity)
    sampler_b = CurveSampler(art_b)
    previous: list[tuple[int, int]] | None = None
    for _ in range(ART_REFINE_ROUNDS):
        carried = CurveSampler(_carry(probe_a, similarity, warp))
        pairs, flips = _inlier_pairs(carried, sampler_b, floor, both_ways=whole)
        if len(pairs) < MIN_GUIDES or pairs == previous:
            # settled (or nothing to fit): the last probe was under the final M
            return _Alignment(similarity, warp, carried if whole else None, sampler_b)
        previous = pairs
        art_source, art_target = paired_samples(moved_sampler, sampler_b, pairs, flips)
        warp = _fit_warp(np.concatenate((guide_source, art_source)),
                         np.concatenate((guide_target, art_target)), domain)
    return _Alignment(similarity, warp, None, sampler_b)


def _probe_subset(count: int) -> IntArray:
    """Indices of at most :data:`MAX_PROBE_CURVES` curves spread evenly over ``count``."""
    if count <= MAX_PROBE_CURVES:
        return np.arange(count, dtype=np.intp)
    return np.unique(np.linspace(0, count - 1, MAX_PROBE_CURVES).round().astype(np.intp))


def prepare_with_transform(scene: Scene, layer: str, key_i: int, key_j: int, *,
                           similarity: Similarity = IDENTITY,
                           parent_similarity: Similarity = IDENTITY,
                           warp: PointMap | None = None) -> PreparedLayer:
    """A prepared layer for a given transform, without the guideline stage.

    Key i's final art is carried by ``warp ∘ similarity ∘ parent_similarity`` and compared
    with key j's. With the identity this is the plain final-art matching of section 4.3
    without guidelines (a baseline); the picker also uses it to rebuild the distances of a
    correspondence computed elsewhere.
    """
    content_i = scene.keys[key_i].layer(layer)
    content_j = scene.keys[key_j].layer(layer)
    return _art_stage(scene, layer, key_i, key_j, content_i, content_j, parent_similarity,
                      similarity, warp, (), False, _distance_floor(content_i, content_j))


def _art_stage(scene: Scene, layer: str, key_i: int, key_j: int, content_i: LayerKey,
               content_j: LayerKey, parent_similarity: Similarity, similarity: Similarity,
               warp: PointMap | None, guide_matches: tuple[Match, ...], from_art: bool,
               floor: float, carried: CurveSampler | None = None,
               sampler_b: CurveSampler | None = None) -> PreparedLayer:
    """Warp key i's art, compute distances (dense or sparse) and the automatic threshold.

    ``carried``, when given, already holds key i's art carried by ``warp ∘ similarity ∘
    parent_similarity``; ``sampler_b``, when given, key j's art.
    """
    if carried is None:
        full = similarity.compose(parent_similarity)
        art = [curve.points for curve in content_i.curves]
        carried = (CurveSampler(art).moved(full) if warp is None
                   else CurveSampler(_carry(art, full, warp)))
    sampler_a = carried
    if sampler_b is None:
        sampler_b = CurveSampler([curve.points for curve in content_j.curves])
    prepared = PreparedLayer(
        scene_ref=weakref.ref(scene), layer=layer, key_i=key_i, key_j=key_j,
        frame_i=scene.keys[key_i].frame, frame_j=scene.keys[key_j].frame,
        ids_a=tuple(curve.id for curve in content_i.curves),
        ids_b=tuple(curve.id for curve in content_j.curves),
        regions_a=content_i.regions, regions_b=content_j.regions,
        similarity=similarity, parent_similarity=parent_similarity, warp=warp,
        guides=guide_matches, guides_from_art=from_art,
        sampler_a=sampler_a, sampler_b=sampler_b, floor=floor)
    count_a, count_b = len(sampler_a), len(sampler_b)
    if count_a == 0 or count_b == 0:
        prepared.distance = np.zeros((count_a, count_b))
        prepared.reversed = np.zeros((count_a, count_b), dtype=bool)
        return prepared
    if max(count_a, count_b) <= DENSE_LIMIT:
        distance, flipped = distance_matrix(sampler_a, sampler_b)
        prepared.distance, prepared.reversed = distance, flipped
        prepared.max_distance = float(distance.max())
        nearest_b = np.argmin(distance, axis=1)
        rows = np.arange(count_a)
        mutual = np.argmin(distance, axis=0)[nearest_b] == rows
        best = distance[rows[mutual], nearest_b[mutual]]
    else:
        rows, columns, distances, back = _knn_candidates(sampler_a, sampler_b)
        centroids_a, centroids_b = sampler_a.centroids(), sampler_b.centroids()
        prepared.candidates = _Candidates(rows, columns, distances, back, 0.0,
                                          sampler_b.tree(), centroids_a)
        prepared.max_distance = _farthest_centroids(centroids_a, centroids_b)
        best = distances[_mutual_nearest(rows, columns, distances, (count_a, count_b))]
    cut = automatic_threshold(best, floor)
    prepared.auto_cut = cut
    if cut is None or prepared.max_distance <= 0.0:
        prepared.auto_threshold = 100.0
    else:
        prepared.auto_threshold = float(min(100.0, 100.0 * cut / prepared.max_distance))
    return prepared


# Solving ------------------------------------------------------------------------------------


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
                ) -> LayerCorrespondence:
    """The matching of a prepared layer for a threshold and fixes (cheap).

    Args:
        prepared: from :func:`prepare_layer`.
        threshold: percent of ``prepared.max_distance``, clamped to [0, 100]; ``None`` (or
            NaN) for the automatic one.
        fixes: the layer's fixes for this key pair; ones naming curves that are not there
            are ignored.
        timings: optional dict adding up seconds per stage (the matching is
            :data:`STAGE_ART`).

    Returns:
        the layer's correspondence.
    """
    with timed(timings, STAGE_ART):
        return _solve_prepared(prepared, threshold, fixes)


def _solve_prepared(prepared: PreparedLayer, threshold: float | None,
                    fixes: Iterable[Fix]) -> LayerCorrespondence:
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
        assignment = match_dense(distance, allowed, forced, forbidden)
        rivals = _alternatives_dense(distance, assignment.rows, assignment.columns, forbidden)
    else:
        if percent < 100.0:
            prepared.ensure_radius(limit)
        candidates = prepared.candidates  # one snapshot for the whole solve
        assert candidates is not None
        keep = (np.ones(candidates.distances.shape, dtype=bool) if percent >= 100.0
                else candidates.distances <= limit)
        assignment = match_sparse(candidates.rows[keep], candidates.columns[keep],
                                  candidates.distances[keep], shape, forced, forbidden)
        rivals = _alternatives_sparse(candidates, assignment.rows, assignment.columns, shape,
                                      forbidden)
    values, orientation = prepared.pairs(assignment.rows, assignment.columns)
    confidences = np.where(assignment.forced, 1.0,
                           _confidences(values, np.asarray(rivals), prepared.floor))
    ids_a, ids_b = prepared.ids_a, prepared.ids_b
    rows, columns = assignment.rows.tolist(), assignment.columns.tolist()
    matches = [filled(Match, {"a": ids_a[row], "b": ids_b[column], "distance": value,
                              "confidence": confidence, "reversed": back,
                              "source": "forced" if is_forced else "auto"})
               for row, column, value, confidence, back, is_forced in zip(
                   rows, columns, values.tolist(), confidences.tolist(),
                   orientation.tolist(), assignment.forced.tolist(), strict=True)]
    matched_a, matched_b = set(rows), set(columns)
    result = LayerCorrespondence(
        layer=prepared.layer, key_i=prepared.key_i, key_j=prepared.key_j,
        similarity=prepared.similarity, parent_similarity=prepared.parent_similarity,
        warp=prepared.warp, guides=prepared.guides, matches=tuple(matches),
        unmatched_a=tuple(i for k, i in enumerate(prepared.ids_a) if k not in matched_a),
        unmatched_b=tuple(i for k, i in enumerate(prepared.ids_b) if k not in matched_b),
        regions=_region_matches(prepared, matches), threshold=percent,
        threshold_auto=automatic, max_distance=prepared.max_distance,
        guides_from_art=prepared.guides_from_art)
    _remember(result, prepared)
    return result


def prepared_for(correspondence: LayerCorrespondence) -> PreparedLayer | None:
    """The prepared layer a correspondence was solved from, while it is alive."""
    return _recall(correspondence)


# Cache of prepared layers ---------------------------------------------------------------------

#: Budget of the prepared-layer cache, bytes (distance matrices, candidates and samples).
PREPARED_CACHE_BYTES = 256 * 1024 * 1024

_CacheKey = tuple[int, str, int, int, tuple[float, float, float, float]]
_CACHE: OrderedDict[_CacheKey, tuple[weakref.ref[Scene], PreparedLayer, int]] = OrderedDict()
_CACHE_LOCK = threading.Lock()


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
    for sampler in (prepared.sampler_a, prepared.sampler_b):
        total += sampler.nbytes()
    total += prepared.sampler_a.points_nbytes()
    return total


def prepare_layer_cached(scene: Scene, layer: str, key_i: int, key_j: int,
                         parent: LayerCorrespondence | None = None,
                         timings: Timings | None = None) -> PreparedLayer:
    """:func:`prepare_layer`, remembered for the same scene object, layer, keys and parent
    similarity, so that asking again with another threshold or other fixes only solves
    (``timings``, as :func:`prepare_layer`'s, only add up when it is computed).

    Scenes are immutable: the same object always gives the same result. Entries are dropped
    least recently used first beyond :data:`PREPARED_CACHE_BYTES`, and never outlive their
    scene.
    """
    parent_similarity = parent.full_similarity if parent is not None else IDENTITY
    key: _CacheKey = (id(scene), layer, key_i, key_j,
                      (parent_similarity.scale, parent_similarity.angle, parent_similarity.tx,
                       parent_similarity.ty))
    with _CACHE_LOCK:
        entry = _CACHE.get(key)
        if entry is not None and entry[0]() is scene:
            _CACHE.move_to_end(key)
            return entry[1]
    prepared = prepare_layer(scene, layer, key_i, key_j, parent, timings)
    size = _prepared_size(prepared)
    with _CACHE_LOCK:
        _CACHE[key] = (weakref.ref(scene), prepared, size)
        total = sum(item[2] for item in _CACHE.values())
        while total > PREPARED_CACHE_BYTES and len(_CACHE) > 1:
            _, (_, _, dropped) = _CACHE.popitem(last=False)
            total -= dropped
        stale = [k for k, item in _CACHE.items() if item[0]() is None]
        for k in stale:
            del _CACHE[k]
    return prepared


def clear_prepared_cache() -> None:
    """Forget every prepared layer and what was worked out per key (the next call computes
    everything again)."""
    with _CACHE_LOCK:
        _CACHE.clear()
    with _KEY_CURVES_LOCK:
        _KEY_CURVES.clear()


# Public API ---------------------------------------------------------------------------------


def _parent_path(scene: Scene, layer: str) -> str | None:
    try:
        return scene.layer(layer).parent
    except KeyError:
        return None


def correspond_layer(scene: Scene, layer: str, key_i: int, key_j: int, project: Project,
                     parent: LayerCorrespondence | None = None,
                     threshold: float | None = None) -> LayerCorrespondence:
    """One layer's correspondence between keys ``key_i`` and ``key_j``.

    Args:
        scene: the scene.
        layer: the layer's path.
        key_i: index of key i in ``scene.keys``.
        key_j: index of key j.
        project: settings (the layer's threshold) and fixes (for this layer and span).
        parent: the parent layer's correspondence; when ``None`` for a sub-layer it is
            computed here.
        threshold: percent of the layer's largest curve distance; overrides the project's.

    Returns:
        the correspondence (see :class:`LayerCorrespondence`).
    """
    parent_path = _parent_path(scene, layer)
    if parent is None and parent_path is not None:
        parent = correspond_layer(scene, parent_path, key_i, key_j, project)
    prepared = prepare_layer_cached(scene, layer, key_i, key_j, parent)
    if threshold is None:
        threshold = project.layer_settings(layer).threshold
    fixes = project.fixes_for(layer, prepared.frame_i, prepared.frame_j)
    return solve_layer(prepared, threshold, fixes)


def _ordered_layers(scene: Scene, key_i: int, key_j: int,
                    layers: Iterable[str] | None) -> tuple[list[str], list[str]]:
    """(layers to compute, parents first; layers to return)."""
    present = set(scene.keys[key_i].layers) | set(scene.keys[key_j].layers)
    order = [layer.path for layer in scene.layers]
    order += sorted(present - set(order), key=lambda path: (path.count("/"), path))
    wanted = [path for path in order if path in present] if layers is None else list(
        dict.fromkeys(layers))
    needed: set[str] = set()
    for path in wanted:
        current: str | None = path
        while current is not None and current not in needed:
            needed.add(current)
            current = _parent_path(scene, current)
    rank = {path: k for k, path in enumerate(order)}
    compute = sorted(needed, key=lambda path: (rank.get(path, len(rank)), path.count("/"),
                                               path))
    return compute, wanted


def correspond_pair(scene: Scene, key_i: int, key_j: int, project: Project,
                    layers: Iterable[str] | None = None,
                    thresholds: Mapping[str, float] | None = None, *,
                    timings: Timings | None = None) -> PairCorrespondence:
    """Every layer's correspondence for one key pair, parents before children.

    Args:
        scene: the scene.
        key_i: index of key i.
        key_j: index of key j.
        project: settings and fixes.
        layers: only these layer paths (their parents are computed too, but not returned);
            every layer present in either key when ``None``.
        thresholds: per-layer thresholds in percent, overriding the project's.
        timings: optional dict adding up seconds per stage (:data:`STAGE_GUIDES`,
            :data:`STAGE_WARP`, :data:`STAGE_ART`); layers already prepared (cached) cost
            only their matching.

    Returns:
        the correspondences of the asked layers, by path.
    """
    compute, wanted = _ordered_layers(scene, key_i, key_j, layers)
    done: dict[str, LayerCorrespondence] = {}
    with collector_paused():
        for path in compute:
            parent_path = _parent_path(scene, path)
            parent = done.get(parent_path) if parent_path is not None else None
            explicit = thresholds.get(path) if thresholds is not None else None
            prepared = prepare_layer_cached(scene, path, key_i, key_j, parent, timings)
            threshold = (explicit if explicit is not None
                         else project.layer_settings(path).threshold)
            done[path] = solve_layer(prepared, threshold, project.fixes_for(
                path, prepared.frame_i, prepared.frame_j), timings)
    return PairCorrespondence(key_i, key_j, {path: done[path] for path in wanted})


def warp_curve(correspondence: LayerCorrespondence, curve: Curve) -> Curve:
    """A key-i curve carried into key j's space by M∘A∘A_p (refitted under M)."""
    full = correspondence.full_similarity
    points = full.apply(curve.points)
    if correspondence.warp is not None:
        points = transform_curves([points], correspondence.warp)[0]
    return curve.with_points(points)


def candidates(scene: Scene, correspondence: LayerCorrespondence, side: Side, curve_id: str,
               limit: int = 20) -> list[tuple[str, float, bool]]:
    """The other side's curves nearest to one curve, nearest first.

    Args:
        scene: the scene the correspondence was computed on.
        correspondence: the layer's correspondence.
        side: ``"a"`` for a curve of key i, ``"b"`` for one of key j.
        curve_id: the curve's id on that side.
        limit: at most this many.

    Returns:
        ``(id on the other side, Eq. (1) distance after M∘A∘A_p, reversed)`` tuples.

    Raises:
        KeyError: when that side of the layer has no such curve.
    """
    prepared = _recall(correspondence)
    if prepared is None or prepared.scene is not scene:
        prepared = prepare_with_transform(
            scene, correspondence.layer, correspondence.key_i, correspondence.key_j,
            similarity=correspondence.similarity,
            parent_similarity=correspondence.parent_similarity, warp=correspondence.warp)
        _remember(correspondence, prepared)
    index = prepared.index(side, curve_id)
    if index is None:
        raise KeyError(f"key {'i' if side == 'a' else 'j'} of layer {correspondence.layer} has "
                       f"no curve {curve_id}")
    distances, flipped = prepared.row(side, index)
    others = prepared.ids_b if side == "a" else prepared.ids_a
    order = np.argsort(distances, kind="stable")[:max(0, limit)]
    return [(others[k], float(distances[k]), bool(flipped[k])) for k in order]
