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

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from dilight_review.engine.curves import SAMPLES_PER_SEGMENT, Curves, as_curves
from dilight_review.engine.kernels.compiled import curves as curve_kernels
from dilight_review.engine.types import IDENTITY, Similarity

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]
ComplexArray = npt.NDArray[np.complex128]

#: Largest number of samples (complex numbers) that one compiled distance-matrix pass holds
#: of both sides at every count they need (32 MiB); larger problems are sampled one count at
#: a time.
MIXED_TABLE_ELEMENTS = 1 << 21


def sample_count(segments_a: int, segments_b: int) -> int:
    """Eq. (1)'s ``n = 5·max(n_a, n_b)``; a pair of one-point curves still gets 5 samples."""
    return SAMPLES_PER_SEGMENT * max(segments_a, segments_b, 1)


def _block(za: ComplexArray, zb: ComplexArray) -> tuple[FloatArray, BoolArray]:
    """Eq. (1) for every pair of a block: ``za`` ``(R, n)`` against ``zb`` ``(C, n)``.

    Returns distances ``(R, C)`` and reversed flags ``(R, C)``.
    """
    return curve_kernels.distance_block(np.ascontiguousarray(za), np.ascontiguousarray(zb))


def distance_matrix(curves_a: Sequence[FloatArray] | Curves,
                    curves_b: Sequence[FloatArray] | Curves,
                    ) -> tuple[FloatArray, BoolArray]:
    """Eq. (1) between every curve of ``a`` and every curve of ``b``.

    Args:
        curves_a: ``Na`` curves (control points ``(3n+1, 2)``) or a sampler over them.
        curves_b: ``Nb`` curves or a sampler over them.

    Returns:
        ``(distance, reversed)``: the distances, float64 ``(Na, Nb)`` in canvas units, and
        ``reversed[i, j]`` true when ``b[j]`` runs the other way (dfw > dbw).
    """
    sampler_a, sampler_b = as_curves(curves_a), as_curves(curves_b)
    distance, flipped = moved_distance_matrices(sampler_a, [IDENTITY], sampler_b)
    return distance[0], flipped[0]


def moved_distance_matrices(sampler_a: Curves, moves: Sequence[Similarity],
                            sampler_b: Curves) -> tuple[FloatArray, BoolArray]:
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
        _, factors[index], shifts[index] = sampler_a.moved(move).placed_batch()
    return curve_kernels.distance_matrix_mixed(*batch_a, factors, shifts,
                                                *sampler_b.batch(),
                                                SAMPLES_PER_SEGMENT, MIXED_TABLE_ELEMENTS)


def pair_distances(curves_a: Sequence[FloatArray] | Curves,
                   curves_b: Sequence[FloatArray] | Curves,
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
    sampler_a, sampler_b = as_curves(curves_a), as_curves(curves_b)
    row_index = np.asarray(rows, dtype=np.intp).ravel()
    column_index = np.asarray(columns, dtype=np.intp).ravel()
    distance = np.zeros(row_index.shape[0])
    flipped = np.zeros(row_index.shape[0], dtype=bool)
    if row_index.shape[0] == 0:
        return distance, flipped
    batch_a, factor_a, shift_a = sampler_a.placed_batch()
    return curve_kernels.distance_pairs_mixed(
        *batch_a, factor_a, shift_a, *sampler_b.batch(),
        row_index, column_index, SAMPLES_PER_SEGMENT)


class OrientedDistances(NamedTuple):
    """Eq. (1) of chosen pairs both ways, ``(P,)`` each, canvas units.

    Attributes:
        forward: the mean distance of corresponding samples, ``b`` taken as it runs.
        backward: the same with ``b`` reversed.
        forward_shape: ``dfw / n``: the same after both curves are centred on their sample
            means (Eq. 1's orientation test compares this ...)
        backward_shape: ``dbw / n``: ... with this.
    """

    forward: FloatArray
    backward: FloatArray
    forward_shape: FloatArray
    backward_shape: FloatArray


def oriented_pair_distances(curves_a: Sequence[FloatArray] | Curves,
                            curves_b: Sequence[FloatArray] | Curves,
                            rows: npt.ArrayLike, columns: npt.ArrayLike) -> OrientedDistances:
    """Eq. (1)'s terms both ways for chosen pairs ``(a[rows[k]], b[columns[k]])``, each pair at
    its own count ``n`` (:func:`sample_count`); :func:`pair_distances` is the smaller way's
    distance, reversed exactly when ``backward_shape < forward_shape``.

    Meant for a few pairs (a layer's sure or matched pairs): the samples are compared in
    numpy, one count at a time.
    """
    sampler_a, sampler_b = as_curves(curves_a), as_curves(curves_b)
    row_index = np.asarray(rows, dtype=np.intp).ravel()
    column_index = np.asarray(columns, dtype=np.intp).ravel()
    values = np.zeros((4, row_index.shape[0]))
    if row_index.shape[0] == 0:
        return OrientedDistances(*values)
    batch_a, factor_a, shift_a = sampler_a.placed_batch()
    batch_b, factor_b, shift_b = sampler_b.placed_batch()
    counts = SAMPLES_PER_SEGMENT * np.maximum(np.maximum(
        sampler_a.segment_counts[row_index], sampler_b.segment_counts[column_index]), 1)
    for count in np.unique(counts).tolist():
        chosen = np.flatnonzero(counts == count)
        za = factor_a * curve_kernels.sample_curves(*batch_a, row_index[chosen], count) + shift_a
        zb = factor_b * curve_kernels.sample_curves(*batch_b, column_index[chosen],
                                                    count) + shift_b
        centred_a = za - za.mean(axis=1, keepdims=True)
        centred_b = zb - zb.mean(axis=1, keepdims=True)
        values[0, chosen] = np.abs(za - zb).mean(axis=1)
        values[1, chosen] = np.abs(za - zb[:, ::-1]).mean(axis=1)
        values[2, chosen] = np.abs(centred_a - centred_b).mean(axis=1)
        values[3, chosen] = np.abs(centred_a - centred_b[:, ::-1]).mean(axis=1)
    return OrientedDistances(*values)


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
