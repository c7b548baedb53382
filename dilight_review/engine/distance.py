"""The curve distance of Eq. (1), vectorised over many curve pairs at once.

For curves ``a`` and ``b`` with ``n_a`` and ``n_b`` cubic segments, both are sampled uniformly
in their arc-length parameter at ``n = 5·max(n_a, n_b)`` points ``p_a[k]``, ``p_b[k]``. With the
sample means ``p̄_a``, ``p̄_b``::

    dfw = Σ_k |(p_a[k] − p̄_a) − (p_b[k]         − p̄_b)|
    dbw = Σ_k |(p_a[k] − p̄_a) − (p_b[n − 1 − k] − p̄_b)|
    d   = (1/n) Σ_k |p_a[k] − p_b[k]|          when dfw ≤ dbw (b runs the same way)
          (1/n) Σ_k |p_a[k] − p_b[n − 1 − k]|  otherwise (b is reversed)

Distances are in canvas units (the mean distance between corresponding samples). The
orientation is returned with the distance: interpolation needs it.

A whole matrix is one compiled pass (``curve_kernels.distance_matrix_mixed``): each curve is
sampled once per distinct ``n`` it takes part in, all counts in one table when it fits
:data:`MIXED_TABLE_ELEMENTS`, one count at a time otherwise; chosen pairs are sampled pair by
pair (``curve_kernels.distance_pairs_mixed``).

Degenerate curves are fine: a one-point curve (no segment) is sampled as ``n`` copies of its
point, a zero-length curve likewise; nothing divides by a length, so no NaN can appear.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dilight_review.engine.bezier import CurveBatch
from dilight_review.engine.kernels.compiled import curves as curve_kernels
from dilight_review.engine.types import IDENTITY, Similarity

if TYPE_CHECKING:  # scipy loads only for layers that need a k-d tree
    from scipy.spatial import cKDTree

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]
ComplexArray = npt.NDArray[np.complex128]

#: Samples per cubic segment in Eq. (1): "5 points usually describe the shape of a cubic
#: segment fairly well" (section 3).
SAMPLES_PER_SEGMENT = 5

#: Largest number of samples (complex numbers) that one compiled distance-matrix pass holds
#: of both sides at every count they need (32 MiB); larger problems are sampled one count at
#: a time.
MIXED_TABLE_ELEMENTS = 1 << 21

#: Centroids are sample means over at most this many samples per curve (enough for a
#: k-d tree's candidates; Eq. (1) itself always uses its own count).
MAX_CENTROID_SAMPLES = 64



def segment_count(points: FloatArray) -> int:
    """Number of cubic segments of a ``(3n+1, 2)`` control-point array."""
    return (points.shape[0] - 1) // 3


def sample_count(segments_a: int, segments_b: int) -> int:
    """Eq. (1)'s ``n = 5·max(n_a, n_b)``; a pair of one-point curves still gets 5 samples."""
    return SAMPLES_PER_SEGMENT * max(segments_a, segments_b, 1)


class CurveSampler:
    """Uniform samples of a fixed list of curves, computed once per sample count.

    Sampling commutes with similarities (they scale every arc length alike), so
    :meth:`moved` gives the sampler of the moved curves from the same samples, moved.

    Args:
        curves: control points of each curve, arrays of shape ``(3n+1, 2)`` in canvas units.
    """

    def __init__(self, curves: Sequence[FloatArray]) -> None:
        self._curves: list[FloatArray] | None = [np.asarray(points, dtype=np.float64)
                                                 for points in curves]
        #: segment count of each curve, shape ``(N,)``.
        self.segment_counts: IntArray = np.array(
            [segment_count(points) for points in self._curves], dtype=np.intp)
        self._flat: FloatArray | None = None
        self._base: CurveSampler | None = None
        self._transform: Similarity | None = None
        self._complex_cache: dict[int, ComplexArray] = {}
        self._batch: CurveBatch | None = None
        self._centroids: FloatArray | None = None
        self._tree: cKDTree | None = None

    @classmethod
    def from_flat(cls, flat: FloatArray, segment_counts: IntArray) -> CurveSampler:
        """The sampler of curves already stacked: ``flat`` ``(P, 2)`` float64 control
        points, curve ``k`` the next ``3·segment_counts[k] + 1`` rows (``segment_counts``
        ``(N,)``). Its batch is built from ``flat`` as it is; the per-curve arrays are views
        of it, made when first asked for."""
        sampler = cls.__new__(cls)
        sampler._curves = None
        sampler._flat = flat
        sampler.segment_counts = np.asarray(segment_counts, dtype=np.intp)
        sampler._base = None
        sampler._transform = None
        sampler._complex_cache = {}
        sampler._batch = None
        sampler._centroids = None
        sampler._tree = None
        return sampler

    @property
    def curves(self) -> list[FloatArray]:
        """Control points of each curve, ``(3n+1, 2)`` arrays (moved ones made on demand)."""
        if self._curves is None:
            if self._flat is not None:
                ends = np.cumsum(3 * self.segment_counts + 1).tolist()
                self._curves = [self._flat[start:end]
                                for start, end in zip([0, *ends][:-1], ends, strict=True)]
            else:
                assert self._base is not None and self._transform is not None
                self._curves = [self._transform.apply(points) for points in self._base.curves]
        return self._curves

    def tree(self) -> cKDTree:
        """A k-d tree on :meth:`centroids` (cached)."""
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self.centroids())
        return self._tree

    def moved(self, transform: Similarity) -> CurveSampler:
        """The sampler of these curves carried by a similarity (shares the base samples)."""
        base = self._base if self._base is not None else self
        combined = transform if self._transform is None else transform.compose(self._transform)
        moved = CurveSampler.__new__(CurveSampler)
        moved._curves = None
        moved._flat = None
        moved.segment_counts = base.segment_counts
        moved._base, moved._transform = base, combined
        moved._complex_cache = {}
        moved._batch = None
        moved._centroids = None
        moved._tree = None
        return moved

    def __len__(self) -> int:
        return int(self.segment_counts.shape[0])

    def nbytes(self) -> int:
        """Bytes of the cached samples."""
        return sum(values.nbytes for values in self._complex_cache.values())

    def points_nbytes(self) -> int:
        """Bytes of the curves' control points (those of a moved sampler counted as if
        made)."""
        if self._flat is not None:
            return int(self._flat.nbytes)
        if self._curves is not None:
            return sum(points.nbytes for points in self._curves)
        assert self._base is not None
        return self._base.points_nbytes()

    def samples(self, count: int) -> FloatArray:
        """Every curve sampled at ``count`` points, shape ``(N, count, 2)``."""
        values = self.complex_samples(count)
        return np.stack((values.real, values.imag), axis=-1)

    def complex_samples(self, count: int) -> ComplexArray:
        """The samples as complex numbers ``x + iy``, shape ``(N, count)`` (cached)."""
        cached = self._complex_cache.get(count)
        if cached is None:
            if self._base is not None and self._transform is not None:
                move = self._transform
                factor = move.scale * complex(math.cos(move.angle), math.sin(move.angle))
                cached = factor * self._base.complex_samples(count) + complex(move.tx, move.ty)
            else:
                cached = self._own_batch().sample_complex(count)
            self._complex_cache[count] = cached
        return cached

    def placed_batch(self) -> tuple[CurveBatch, complex, complex]:
        """The batch these samples come from and the placement ``z ↦ factor·z + shift`` that
        carries its samples onto these (the identity for a sampler of its own curves)."""
        if self._base is not None and self._transform is not None:
            batch, _, _ = self._base.placed_batch()
            move = self._transform
            factor = move.scale * complex(math.cos(move.angle), math.sin(move.angle))
            return batch, factor, complex(move.tx, move.ty)
        return self._own_batch(), 1.0 + 0.0j, 0.0j

    def _own_batch(self) -> CurveBatch:
        """The batch of this sampler's own curves (built once)."""
        if self._batch is None:
            self._batch = (CurveBatch.from_flat(self._flat, self.segment_counts)
                           if self._flat is not None else CurveBatch(self.curves))
        return self._batch

    def lengths(self) -> FloatArray:
        """Arc length of each curve, shape ``(N,)``, canvas units (0 for a one-point curve)."""
        if self._base is not None and self._transform is not None:
            return self._transform.scale * self._base.lengths()
        return self._own_batch().lengths

    def centroids(self) -> FloatArray:
        """Each curve's sample mean, shape ``(N, 2)`` (cached): the mean of ``m`` uniform
        samples, ``m`` the largest Eq. (1) count among the curves (at most
        :data:`MAX_CENTROID_SAMPLES`), one pass for all of them."""
        if self._centroids is None:
            if self._base is not None and self._transform is not None:
                self._centroids = self._transform.apply(self._base.centroids())
            elif len(self) == 0:
                self._centroids = np.zeros((0, 2))
            else:
                count = min(sample_count(int(self.segment_counts.max()), 0),
                            MAX_CENTROID_SAMPLES)
                values = self.complex_samples(count).sum(axis=1) / count
                self._centroids = np.stack((values.real, values.imag), axis=-1)
        return self._centroids


def _block(za: ComplexArray, zb: ComplexArray) -> tuple[FloatArray, BoolArray]:
    """Eq. (1) for every pair of a block: ``za`` ``(R, n)`` against ``zb`` ``(C, n)``.

    Returns distances ``(R, C)`` and reversed flags ``(R, C)``.
    """
    return curve_kernels.distance_block(np.ascontiguousarray(za), np.ascontiguousarray(zb))


def distance_matrix(curves_a: Sequence[FloatArray] | CurveSampler,
                    curves_b: Sequence[FloatArray] | CurveSampler,
                    ) -> tuple[FloatArray, BoolArray]:
    """Eq. (1) between every curve of ``a`` and every curve of ``b``.

    Args:
        curves_a: ``Na`` curves (control points ``(3n+1, 2)``) or a sampler over them.
        curves_b: ``Nb`` curves or a sampler over them.

    Returns:
        ``(distance, reversed)``: the distances, float64 ``(Na, Nb)`` in canvas units, and
        ``reversed[i, j]`` true when ``b[j]`` runs the other way (dfw > dbw).
    """
    sampler_a = curves_a if isinstance(curves_a, CurveSampler) else CurveSampler(curves_a)
    sampler_b = curves_b if isinstance(curves_b, CurveSampler) else CurveSampler(curves_b)
    distance, flipped = moved_distance_matrices(sampler_a, [IDENTITY], sampler_b)
    return distance[0], flipped[0]


def _own_batch(sampler: CurveSampler) -> CurveBatch:
    """The batch of a sampler's curves as they stand (a moved sampler's curves are made)."""
    batch, factor, shift = sampler.placed_batch()
    if factor == 1.0 and shift == 0.0:
        return batch
    return CurveSampler(sampler.curves).placed_batch()[0]


def moved_distance_matrices(sampler_a: CurveSampler, moves: Sequence[Similarity],
                            sampler_b: CurveSampler) -> tuple[FloatArray, BoolArray]:
    """:func:`distance_matrix` of ``sampler_a.moved(move)`` against ``sampler_b`` for several
    similarities at once, in one compiled pass.

    Returns:
        distances and reversed flags, ``(H, Na, Nb)`` each for ``H`` moves.
    """
    count_a, count_b, count_h = len(sampler_a), len(sampler_b), len(moves)
    if count_a == 0 or count_b == 0 or count_h == 0:
        return (np.zeros((count_h, count_a, count_b)),
                np.zeros((count_h, count_a, count_b), dtype=bool))
    batch_a, _, _ = sampler_a.placed_batch()
    factors = np.empty(count_h, dtype=np.complex128)
    shifts = np.empty(count_h, dtype=np.complex128)
    for index, move in enumerate(moves):
        placed = sampler_a if move is IDENTITY else sampler_a.moved(move)
        _, factors[index], shifts[index] = placed.placed_batch()
    return curve_kernels.distance_matrix_mixed(*batch_a.flattened(), factors, shifts,
                                                *_own_batch(sampler_b).flattened(),
                                                SAMPLES_PER_SEGMENT, MIXED_TABLE_ELEMENTS)


def pair_distances(curves_a: Sequence[FloatArray] | CurveSampler,
                   curves_b: Sequence[FloatArray] | CurveSampler,
                   rows: npt.ArrayLike, columns: npt.ArrayLike,
                   ) -> tuple[FloatArray, BoolArray]:
    """Eq. (1) for chosen pairs ``(a[rows[k]], b[columns[k]])`` only (sparse candidates).

    Args:
        curves_a: ``Na`` curves or a sampler over them.
        curves_b: ``Nb`` curves or a sampler over them.
        rows: indices into ``a``, shape ``(P,)``.
        columns: indices into ``b``, shape ``(P,)``.

    Returns:
        ``(distance, reversed)``, each of shape ``(P,)``.
    """
    sampler_a = curves_a if isinstance(curves_a, CurveSampler) else CurveSampler(curves_a)
    sampler_b = curves_b if isinstance(curves_b, CurveSampler) else CurveSampler(curves_b)
    row_index = np.asarray(rows, dtype=np.intp).ravel()
    column_index = np.asarray(columns, dtype=np.intp).ravel()
    distance = np.zeros(row_index.shape[0])
    flipped = np.zeros(row_index.shape[0], dtype=bool)
    if row_index.shape[0] == 0:
        return distance, flipped
    batch_a, factor_a, shift_a = sampler_a.placed_batch()
    return curve_kernels.distance_pairs_mixed(
        *batch_a.flattened(), factor_a, shift_a, *_own_batch(sampler_b).flattened(),
        row_index, column_index, SAMPLES_PER_SEGMENT)


def distance_matrix_fixed(samples_a: FloatArray, samples_b: FloatArray,
                          ) -> tuple[FloatArray, BoolArray]:
    """Eq. (1)'s formula on samples already taken at one common count ``n``.

    A faster approximation for callers that sample every curve at the same ``n`` whatever
    its segment count (one batched operation instead of one per distinct ``n``). The engine
    itself uses the exact per-pair ``n``: grouping makes it nearly as fast.

    Args:
        samples_a: shape ``(Na, n, 2)``.
        samples_b: shape ``(Nb, n, 2)``.

    Returns:
        ``(distance, reversed)``, each of shape ``(Na, Nb)``.
    """
    za = samples_a[..., 0] + 1j * samples_a[..., 1]
    zb = samples_b[..., 0] + 1j * samples_b[..., 1]
    return _block(za, zb)


def curve_distance(points_a: FloatArray, points_b: FloatArray) -> tuple[float, bool]:
    """Eq. (1) for one pair: ``(distance, reversed)``."""
    distance, flipped = distance_matrix([points_a], [points_b])
    return float(distance[0, 0]), bool(flipped[0, 0])
