"""Thresholds and confidences of the final-art matching (section 4.3; ``docs/architecture.md``).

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
  On a big layer (the sparse path) the floors, a share of the layer's size, can exceed the
  gap between neighbouring strokes, whose density does not grow with the drawing; there the
  cut is at most the median distance from a mutual nearest pair's curves to their nearest
  rival (:func:`rival_cap`): a pair farther apart than that is as near to a neighbour's
  partner, and the maximum-cardinality matching would chain such pairs through the layer
  (at 10,000 strokes per key the floors alone put the cut at 2.6 times that median).

Confidence of a guideline match ``(a, b)`` at distance ``d`` (the final art's is
:mod:`.confidence`'s, built on the same nearest rivals): with ``alt`` the smallest distance of
``a`` to another curve of key j or of ``b`` to another curve of key i (forbidden pairs
left out, whatever the threshold), ``(alt − d) / (alt + f)`` clipped to [0, 1]: near 1 when
the match stands out, 0 when a rival is as close. A curve without rivals gets 1. Forced
matches get 1.0: a person decided them, reviewers need not look at them again.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from dilight_review.engine.kernels.compiled import matching as match_kernels
from dilight_review.engine.kernels.compiled import warp as warp_kernels
from dilight_review.engine.prepared import CandidateEdges, KeyCurves, union_bounds

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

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


def distance_floor(curves_i: KeyCurves, curves_j: KeyCurves) -> float:
    """The distance floor ``f``: :data:`DISTANCE_FLOOR_FRACTION` of the diagonal of both
    keys' drawings of the layer (guidelines and final art, as drawn), canvas units."""
    box = union_bounds(curves_i.art_box, curves_i.guides_box, curves_j.art_box,
                       curves_j.guides_box)
    if box is None:
        extent = 0.0
    else:  # the Euclidean norm as np.linalg.norm takes it: the root of the dot product
        sides = np.array([box[2] - box[0], box[3] - box[1]])
        extent = math.sqrt(float(np.dot(sides, sides)))
    return DISTANCE_FLOOR_FRACTION * max(extent, 1e-12)


def automatic_threshold(matched: npt.ArrayLike, floor: float) -> float | None:
    """The automatic cut (canvas units) for unthresholded matched distances ``(P,)``.

    ``AUTO_MEDIAN_FACTOR`` times their median, at least ``MIN_CUT_FLOORS`` floors; ``None``
    when there are fewer than two pairs (nothing to tell a typical pair from). See the
    module docstring.
    """
    distances = np.ascontiguousarray(matched, dtype=np.float64).ravel()
    if distances.shape[0] < 2:
        return None
    return float(warp_kernels.median_cut(distances, float(floor), AUTO_MEDIAN_FACTOR,
                                          MIN_CUT_FLOORS)[1])

def mutual_rivals(rows: IntArray, columns: IntArray, distances: FloatArray, mutual: IntArray,
                  shape: tuple[int, int]) -> FloatArray:
    """For each mutual nearest pair (edges ``mutual`` of the edges ``(rows, columns,
    distances)`` ``(E,)``, each its row's and its column's nearest), the distance of the
    nearest other edge of its row or its column ``(M,)`` (∞ when there is none)."""
    others = np.ones(rows.shape[0], dtype=bool)
    others[mutual] = False
    rival_row = np.full(shape[0], np.inf)
    np.minimum.at(rival_row, rows[others], distances[others])
    rival_column = np.full(shape[1], np.inf)
    np.minimum.at(rival_column, columns[others], distances[others])
    return np.minimum(rival_row[rows[mutual]], rival_column[columns[mutual]])


def rival_cap(rivals: FloatArray) -> float | None:
    """The largest automatic cut of a big layer (module docstring): the median of the mutual
    nearest pairs' nearest rival distances ``(M,)`` (those with a rival), ``None`` when
    none has one."""
    finite = rivals[np.isfinite(rivals)]
    return float(np.median(finite)) if finite.shape[0] else None


def confidences(distances: FloatArray, alternatives: FloatArray, floor: float) -> FloatArray:
    """Confidence of each pair ``(P,)`` from its distance and its nearest rival's (module
    docstring): the rival's lead over the pair relative to the rival plus the floor, in
    [0, 1]; 1 without a rival."""
    return match_kernels.confidences(np.ascontiguousarray(distances, dtype=np.float64),
                                      np.ascontiguousarray(alternatives, dtype=np.float64),
                                      float(floor))

def nearest_rivals_dense(distance: FloatArray, rows: IntArray, columns: IntArray,
                        banned: Sequence[tuple[int, int]]) -> FloatArray:
    """For each pair ``(rows[k], columns[k])``, the nearest rival distance ``(P,)``."""
    matrix = distance
    if banned:
        matrix = distance.copy()
        for row, column in banned:
            matrix[row, column] = np.inf
    return match_kernels.nearest_rivals(np.ascontiguousarray(matrix, dtype=np.float64),
                                         np.asarray(rows, dtype=np.intp),
                                         np.asarray(columns, dtype=np.intp))

def nearest_rivals_sparse(candidates: CandidateEdges, rows: IntArray, columns: IntArray,
                         shape: tuple[int, int], banned: Sequence[tuple[int, int]],
                         ) -> FloatArray:
    """Sparse version of :func:`nearest_rivals_dense` (rivals among the candidate edges)."""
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
