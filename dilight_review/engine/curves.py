"""The engine's one collection of curves: a layer's strokes or guidelines in one key.

:class:`Curves` holds piecewise cubic Bézier curves (section 3) stacked as the compiled
loops take them, ``points`` ``(P, 2)`` float64 control points with curve ``k`` the next
``3·segment_counts[k] + 1`` rows, and works out from them, once each and when first asked:

- the per-curve ``(3n+1, 2)`` views (:attr:`Curves.curves`);
- the batch of segments and arc-length breaks the sampling loops read (:meth:`Curves.batch`);
- uniform samples at any count (Eq. 1 samples ``5·max(n_a, n_b)`` points per pair), arc
  lengths, centroids and a k-d tree on them;
- the bounding box of the control points.

:meth:`Curves.moved` carries the collection by a similarity (Eq. 4's A_p, the fitted A):
sampling commutes with similarities (they scale every arc length alike), so the moved
collection's samples are its base's samples, moved, and its control points are made only
when a loop needs them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dilight_review.engine.kernels.compiled import curves as curve_kernels
from dilight_review.engine.kernels.compiled import mffd as mffd_kernels
from dilight_review.engine.kernels.interface import flatten
from dilight_review.engine.types import IDENTITY, Similarity

if TYPE_CHECKING:  # scipy loads only for layers that need a k-d tree
    from scipy.spatial import cKDTree

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
ComplexArray = npt.NDArray[np.complex128]

#: The batch the sampling loops read: segments ``(S, 4, 2)``, the global parameter at each
#: segment's end ``(S,)``, each curve's first segment ``(N,)`` and segment count ``(N,)``,
#: and each curve's first point ``(N, 2)``.
Batch = tuple[FloatArray, FloatArray, IntArray, IntArray, FloatArray]

#: A bounding box ``(min_x, min_y, max_x, max_y)``, canvas units.
Box = tuple[float, float, float, float]

#: Samples per cubic segment in Eq. (1): "5 points usually describe the shape of a cubic
#: segment fairly well" (section 3).
SAMPLES_PER_SEGMENT = 5

#: Centroids are sample means over at most this many samples per curve (enough for a
#: k-d tree's candidates; Eq. (1) itself always uses its own count).
MAX_CENTROID_SAMPLES = 64

_NO_POINTS = np.zeros((0, 2))


def segment_count(points: FloatArray) -> int:
    """Number of cubic segments of a ``(3n+1, 2)`` control-point array."""
    return (points.shape[0] - 1) // 3


def as_curves(curves: Sequence[FloatArray] | Curves) -> Curves:
    """``curves`` as a :class:`Curves` (itself when it is one)."""
    return curves if isinstance(curves, Curves) else Curves(curves)


class Curves:
    """Cubic Bézier curves, stacked (see the module docstring).

    Args:
        curves: control points of each curve, arrays of shape ``(3n+1, 2)`` in canvas units.

    Attributes:
        segment_counts: segment count of each curve, ``(N,)``.

    Raises:
        ValueError: a curve is not a ``(3n+1, 2)`` array.
    """

    def __init__(self, curves: Sequence[FloatArray]) -> None:
        listed = [np.asarray(points, dtype=np.float64) for points in curves]
        points, counts = flatten(listed)
        self._set(points, counts.astype(np.intp), None, None, listed)

    @classmethod
    def stacked(cls, points: FloatArray, segment_counts: npt.ArrayLike) -> Curves:
        """The curves already stacked: ``points`` ``(P, 2)`` float64 control points, curve
        ``k`` the next ``3·segment_counts[k] + 1`` rows (``segment_counts`` ``(N,)``). The
        per-curve arrays are views of ``points``."""
        made = cls.__new__(cls)
        made._set(np.ascontiguousarray(points, dtype=np.float64),
                  np.asarray(segment_counts, dtype=np.intp), None, None, None)
        return made

    def _set(self, points: FloatArray | None, segment_counts: IntArray, base: Curves | None,
             transform: Similarity | None, listed: list[FloatArray] | None) -> None:
        self._points = points
        self.segment_counts = segment_counts
        self._base, self._transform = base, transform
        self._curves = listed
        self._complex_cache: dict[int, ComplexArray] = {}
        self._batch: Batch | None = None
        self._lengths: FloatArray | None = None
        self._centroids: FloatArray | None = None
        self._tree: cKDTree | None = None

    def __len__(self) -> int:
        return int(self.segment_counts.shape[0])

    @property
    def points(self) -> FloatArray:
        """Every control point, stacked curve after curve, ``(P, 2)`` (a moved collection's
        made on demand: the base's points moved)."""
        if self._points is None:
            assert self._base is not None and self._transform is not None
            self._points = np.ascontiguousarray(self._transform.apply(self._base.points))
        return self._points

    @property
    def flat(self) -> tuple[FloatArray, npt.NDArray[np.int64]]:
        """``(points, segment_counts)`` as the compiled loops take curves."""
        return self.points, self.segment_counts.astype(np.int64, copy=False)

    @property
    def curves(self) -> list[FloatArray]:
        """Control points of each curve, ``(3n+1, 2)`` arrays (views of :attr:`points`)."""
        if self._curves is None:
            ends = np.cumsum(3 * self.segment_counts + 1).tolist()
            points = self.points
            self._curves = [points[start:end]
                            for start, end in zip([0, *ends][:-1], ends, strict=True)]
        return self._curves

    def moved(self, transform: Similarity) -> Curves:
        """These curves carried by a similarity; shares the base's samples (itself for the
        identity)."""
        if transform == IDENTITY:
            return self
        base = self._base if self._base is not None else self
        combined = transform if self._transform is None else transform.compose(self._transform)
        moved = Curves.__new__(Curves)
        moved._set(None, base.segment_counts, base, combined, None)
        return moved

    def batch(self) -> Batch:
        """The batch of these curves' own control points (built once)."""
        if self._batch is None:
            if len(self):
                (segments, ends, first_segment, first_points,
                 lengths) = curve_kernels.flatten_curves(*self.flat)
            else:
                segments, ends = np.zeros((0, 4, 2)), np.zeros(0)
                first_segment = np.zeros(0, dtype=np.intp)
                first_points, lengths = np.zeros((0, 2)), np.zeros(0)
            self._batch = (segments, ends, first_segment,
                           self.segment_counts.astype(np.int64, copy=False), first_points)
            if self._lengths is None:
                self._lengths = lengths
        return self._batch

    def placed_batch(self) -> tuple[Batch, complex, complex]:
        """The batch these samples come from and the placement ``z ↦ factor·z + shift`` that
        carries its samples onto these (the identity for curves that are not moved)."""
        if self._base is not None and self._transform is not None:
            move = self._transform
            factor = move.scale * complex(math.cos(move.angle), math.sin(move.angle))
            return self._base.batch(), factor, complex(move.tx, move.ty)
        return self.batch(), 1.0 + 0.0j, 0.0j

    def lengths(self) -> FloatArray:
        """Arc length of each curve, ``(N,)`` canvas units (0 for a one-point curve)."""
        if self._lengths is None:
            if self._base is not None and self._transform is not None:
                self._lengths = self._transform.scale * self._base.lengths()
            else:
                self.batch()
        assert self._lengths is not None
        return self._lengths

    def complex_samples(self, count: int) -> ComplexArray:
        """Every curve at ``t = k/(count−1)`` as ``x + iy``, ``(N, count)`` (cached)."""
        cached = self._complex_cache.get(count)
        if cached is None:
            if self._base is not None and self._transform is not None:
                move = self._transform
                factor = move.scale * complex(math.cos(move.angle), math.sin(move.angle))
                cached = factor * self._base.complex_samples(count) + complex(move.tx, move.ty)
            else:
                cached = curve_kernels.sample_curves(
                    *self.batch(), np.arange(len(self), dtype=np.intp), count)
            self._complex_cache[count] = cached
        return cached

    def samples(self, count: int) -> FloatArray:
        """Every curve at ``t = k/(count−1)``, ``(N, count, 2)``."""
        values = self.complex_samples(count)
        return np.stack((values.real, values.imag), axis=-1)

    def centroids(self) -> FloatArray:
        """Each curve's sample mean, ``(N, 2)`` (cached): the mean of ``m`` uniform samples,
        ``m`` the largest Eq. (1) count among the curves (at most
        :data:`MAX_CENTROID_SAMPLES`), one pass for all of them."""
        if self._centroids is None:
            if self._base is not None and self._transform is not None:
                self._centroids = self._transform.apply(self._base.centroids())
            elif len(self) == 0:
                self._centroids = np.zeros((0, 2))
            else:
                largest = max(int(self.segment_counts.max()), 1)
                count = min(SAMPLES_PER_SEGMENT * largest, MAX_CENTROID_SAMPLES)
                values = self.complex_samples(count).sum(axis=1) / count
                self._centroids = np.stack((values.real, values.imag), axis=-1)
        return self._centroids

    def tree(self) -> cKDTree:
        """A k-d tree on :meth:`centroids` (cached)."""
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self.centroids())
        return self._tree

    def bounds(self) -> Box | None:
        """The bounding box of the control points, ``None`` for no curve."""
        if not len(self):
            return None
        low_x, low_y, high_x, high_y = mffd_kernels.bounding_box(self.points, _NO_POINTS,
                                                                 _NO_POINTS)
        return float(low_x), float(low_y), float(high_x), float(high_y)

    def nbytes(self) -> int:
        """Bytes of the cached samples."""
        return sum(values.nbytes for values in self._complex_cache.values())

    def points_nbytes(self) -> int:
        """Bytes of the control points (those of a moved collection counted as if made)."""
        if self._points is not None:
            return int(self._points.nbytes)
        assert self._base is not None
        return self._base.points_nbytes()
