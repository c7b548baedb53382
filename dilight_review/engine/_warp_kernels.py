"""Compiled refinement rounds of the correspondence warp, for layers small enough for the
dense path (``correspond._guide_warp`` and ``correspond._art_iterations``).

A round carries key i's final art by M∘A (refitted under M), finds the sure pairs (each
curve's nearest by centroid, Eq. (1) for those, mutual nearest under the automatic cut) and
fits M (and, without guidelines, A) again on their samples. In Python every step is a few
numpy calls on arrays of 5–20 curves; here a whole loop is one call, the layer's curves kept
flattened between rounds, calling the compiled loops of :mod:`._curve_kernels` and
:mod:`._mffd_kernels` for sampling, distances, refitting and the multilevel fit.

Each step computes exactly what the Python code computes, to the last bit: numpy's sums are
added in numpy's pairwise order (:func:`pairwise_sum`, :func:`pairwise_sum_complex`),
complex numbers divided by a real as numpy divides them, a median as ``np.median``
takes it. The tests compare the fused loops with the Python ones bit for bit.

Curves are passed as ``flat`` ``(P, 2)`` control points, curve ``k`` being the next
``3·segment_counts[k] + 1`` rows; a batch (``batch_*``) is the tuple
``_curve_kernels.flatten_curves`` returns without the lengths. A warp is its lattice's
``origin_x, origin_y, spacing, control`` (``control`` ``(my + 3, mx + 3, 2)``), with
``has_warp`` false for none. Settings come from the calling modules as arguments (compiled
code would otherwise freeze their values in its cache).

Cached compiled code is stamped with all kernel modules' sources (``_kernel_cache``): a
change to any of them recompiles this module's kernels too.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from llvmlite import ir
from numba import njit, types
from numba.core.extending import intrinsic

from dilight_review.engine import _curve_kernels, _mffd_kernels, distance, mffd, refit, similarity

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
#: Flattened curves as the sampling kernels take them: segments ``(S, 4, 2)``, the global
#: parameter at each segment's end ``(S,)``, each curve's first segment ``(N,)``, segment
#: count ``(N,)`` and first point ``(N, 2)``.
Batch = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


class RoundSettings(NamedTuple):
    """Everything the rounds need besides the layer (the calling modules' constants).

    Attributes:
        samples_per_segment: Eq. (1)'s samples per cubic segment.
        max_centroid_samples: centroids are means of at most this many samples.
        neighbours: nearest curves by centroid compared per curve, both ways.
        median_factor: the automatic cut is this many times the median distance of the
            mutual nearest pairs ...
        min_cut_floors: ... and never below this many distance floors.
        min_pairs: fewer sure pairs than this: nothing to fit (guided rounds stop).
        rounds: most refinement rounds.
        levels: most MFFD levels; the finest lattice's cells are the domain's longer side
            over ``2**(levels − 1)``.
        margin: MFFD lattice margin per side, fraction of the data's larger extent.
        relative_tolerance: MFFD levels stop under this fraction of the domain's side.
        check_local: the one-to-one check grid's local parameters per cell ``(K,)``.
        min_jacobian: least Jacobian determinant a level may leave.
        damping_steps: halvings of a folding level before it is dropped.
        fit_basis: the refit's Bernstein basis at its samples ``(S, 4)``.
        fit_solve: the refit's least-squares solve ``(2, S)``.
        refit_limit: largest sample distance a refitted piece may keep, canvas units.
        refit_depth: most halvings of a segment in the refit.
        degenerate_spread: similarity fit: spread under which only a translation is fitted.
        min_scale: similarity fit: least scale.
        product_rule: how numpy multiplies complex arrays here (:func:`product_rule`).
    """

    samples_per_segment: int
    max_centroid_samples: int
    neighbours: int
    median_factor: float
    min_cut_floors: float
    min_pairs: int
    rounds: int
    levels: int
    margin: float
    relative_tolerance: float
    check_local: FloatArray
    min_jacobian: float
    damping_steps: int
    fit_basis: FloatArray
    fit_solve: FloatArray
    refit_limit: float
    refit_depth: int
    degenerate_spread: float
    min_scale: float
    product_rule: int


def flatten(curves: Sequence[FloatArray]) -> tuple[FloatArray, IntArray] | None:
    """Curves as ``flat`` ``(P, 2)`` float64 control points and segment counts ``(N,)``;
    ``None`` when one is not a ``(3n+1, 2)`` array."""
    rows = []
    for points in curves:
        shape = points.shape
        if len(shape) != 2 or shape[1] != 2 or shape[0] % 3 != 1:
            return None
        rows.append(shape[0])
    counts = np.array(rows, dtype=np.int64) // 3
    if not curves:
        return np.zeros((0, 2)), counts
    return np.concatenate(curves).astype(np.float64, copy=False), counts


def flatten_small_layer(limit: int, art_a: Sequence[FloatArray], art_b: Sequence[FloatArray],
                        *others: Sequence[FloatArray]) -> list[tuple[FloatArray, IntArray]] | None:
    """:func:`flatten` of a layer's final art ``art_a``, ``art_b`` and other curve lists, when
    the rounds here apply: both sides of the art have curves, at most ``limit`` each, and
    every curve is a ``(3n+1, 2)`` array; ``None`` otherwise."""
    if not art_a or not art_b or max(len(art_a), len(art_b)) > limit:
        return None
    return small_layer(limit, *(flatten(curves) for curves in (art_a, art_b, *others)))


def small_layer(limit: int, *flats: tuple[FloatArray, IntArray] | None,
                ) -> list[tuple[FloatArray, IntArray]] | None:
    """:func:`flatten_small_layer` of curve lists already flattened (the first two the final
    art; ``None`` for one that :func:`flatten` refused)."""
    art_a, art_b = flats[0], flats[1]
    if art_a is None or art_b is None or not art_a[1].shape[0] or not art_b[1].shape[0]:
        return None
    if max(art_a[1].shape[0], art_b[1].shape[0]) > limit:
        return None
    result = []
    for flat in flats:
        if flat is None:
            return None
        result.append(flat)
    return result


# numpy's arithmetic, step by step ------------------------------------------------------------


#: numpy sums blocks of at most this many floats directly, larger ones by halves.
PAIRWISE_BLOCK = 128


@njit(cache=True, nogil=True)
def _block_sum(values: np.ndarray, start: int, count: int) -> float:
    """numpy's sum of ``values[start:start + count]``, ``count ≤ PAIRWISE_BLOCK``: in order
    below 8 values, else with 8 accumulators."""
    if count < 8:
        total = -0.0
        for i in range(start, start + count):
            total += values[i]
        return total
    r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
    r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
    i = 8
    while i < count - count % 8:
        at = start + i
        r0 += values[at]
        r1 += values[at + 1]
        r2 += values[at + 2]
        r3 += values[at + 3]
        r4 += values[at + 4]
        r5 += values[at + 5]
        r6 += values[at + 6]
        r7 += values[at + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < count:
        total += values[start + i]
        i += 1
    return total


@njit(cache=True, nogil=True)
def _block_sum_complex(values: np.ndarray, start: int, count: int) -> complex:
    """numpy's sum of ``values[start:start + count]`` (complex), ``2·count ≤
    PAIRWISE_BLOCK`` floats: in order below 4 values, else with 4 accumulators."""
    if count < 4:
        real, imag = -0.0, -0.0
        for i in range(start, start + count):
            real += values[i].real
            imag += values[i].imag
        return complex(real, imag)
    r0, r1 = values[start].real, values[start].imag
    r2, r3 = values[start + 1].real, values[start + 1].imag
    r4, r5 = values[start + 2].real, values[start + 2].imag
    r6, r7 = values[start + 3].real, values[start + 3].imag
    i = 4
    while i < count - count % 4:
        at = start + i
        r0 += values[at].real
        r1 += values[at].imag
        r2 += values[at + 1].real
        r3 += values[at + 1].imag
        r4 += values[at + 2].real
        r5 += values[at + 2].imag
        r6 += values[at + 3].real
        r7 += values[at + 3].imag
        i += 4
    real = (r0 + r2) + (r4 + r6)
    imag = (r1 + r3) + (r5 + r7)
    while i < count:
        real += values[start + i].real
        imag += values[start + i].imag
        i += 1
    return complex(real, imag)


@njit(cache=True, nogil=True)
def _pairwise_halves(count: int, unit: int) -> tuple[np.ndarray, np.ndarray]:
    """numpy's pairwise split of ``count`` values of ``unit`` floats each: the blocks
    (start, count) ``(B,)`` in order, and the merges as a postfix program ``(2B − 1,)``
    (−1: add the last two results, else push block k)."""
    limit = PAIRWISE_BLOCK // unit
    blocks = np.empty((2 * count // limit + 2, 2), dtype=np.int64)
    program = np.empty(2 * blocks.shape[0], dtype=np.int64)
    pending = np.empty((64, 3), dtype=np.int64)  # start, count, halves done
    pending[0, 0], pending[0, 1], pending[0, 2] = 0, count, 0
    depth, found, steps = 0, 0, 0
    while depth >= 0:
        start, size, done = pending[depth, 0], pending[depth, 1], pending[depth, 2]
        if size <= limit:
            blocks[found, 0], blocks[found, 1] = start, size
            program[steps] = found
            found += 1
            steps += 1
            depth -= 1
            continue
        half = (unit * size) // 2
        half = (half - half % 8) // unit
        if done == 2:
            program[steps] = -1
            steps += 1
            depth -= 1
            continue
        pending[depth, 2] = done + 1
        depth += 1
        if done == 0:
            pending[depth, 0], pending[depth, 1] = start, half
        else:
            pending[depth, 0], pending[depth, 1] = start + half, size - half
        pending[depth, 2] = 0
    return blocks[:found], program[:steps]


@njit(cache=True, nogil=True)
def pairwise_sum(values: np.ndarray, start: int, count: int) -> float:
    """``values[start:start + count].sum()`` ``(N,)`` float64, added in numpy's pairwise
    order (blocks of 8 accumulators, halves above 128 values), without the reduction's
    initial 0."""
    if count <= PAIRWISE_BLOCK:
        return _block_sum(values, start, count)
    blocks, program = _pairwise_halves(count, 1)
    stack = np.empty(64)
    top = 0
    for step in program:
        if step < 0:
            stack[top - 2] = stack[top - 2] + stack[top - 1]
            top -= 1
        else:
            stack[top] = _block_sum(values, start + blocks[step, 0], blocks[step, 1])
            top += 1
    return stack[0]


@njit(cache=True, nogil=True)
def pairwise_sum_complex(values: np.ndarray, start: int, count: int) -> complex:
    """``values[start:start + count].sum()`` ``(N,)`` complex128 in numpy's pairwise order
    (numpy sums the ``2·count`` interleaved floats: 4 complex accumulators), without the
    reduction's initial 0."""
    if 2 * count <= PAIRWISE_BLOCK:
        return _block_sum_complex(values, start, count)
    blocks, program = _pairwise_halves(count, 2)
    stack = np.empty(64, dtype=np.complex128)
    top = 0
    for step in program:
        if step < 0:
            stack[top - 2] = complex(stack[top - 2].real + stack[top - 1].real,
                                     stack[top - 2].imag + stack[top - 1].imag)
            top -= 1
        else:
            stack[top] = _block_sum_complex(values, start + blocks[step, 0], blocks[step, 1])
            top += 1
    return stack[0]


@intrinsic
def _fused_multiply_add(typingctx, first, second, third):
    """``first · second + third`` rounded once (float64)."""
    signature = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, arguments):
        double = ir.DoubleType()
        function = builder.module.declare_intrinsic(
            "llvm.fma", [double], ir.FunctionType(double, [double, double, double]))
        return builder.call(function, arguments)

    return signature, codegen


#: :data:`RoundSettings.product_rule` values: numpy multiplies complex arrays with two
#: roundings per part, with one (fused multiply-add, its SIMD loops on CPUs that have it), or
#: neither of those (a similarity fit cannot then be matched here).
PLAIN_PRODUCTS, FUSED_PRODUCTS, UNKNOWN_PRODUCTS = 0, 1, -1


@njit(cache=True, nogil=True)
def _product(first: complex, second: complex, rule: int) -> complex:
    """``first · second`` as numpy multiplies complex arrays under ``rule``."""
    if rule == FUSED_PRODUCTS:
        return complex(
            _fused_multiply_add(first.real, second.real,  # type: ignore[call-arg]
                                -(first.imag * second.imag)),
            _fused_multiply_add(first.real, second.imag,  # type: ignore[call-arg]
                                first.imag * second.real))
    return complex(first.real * second.real - first.imag * second.imag,
                   first.real * second.imag + first.imag * second.real)


@njit(cache=True, nogil=True)
def products(first: np.ndarray, second: np.ndarray, rule: int) -> np.ndarray:
    """:func:`_product` of two complex arrays ``(N,)``, element by element."""
    result = np.empty(first.shape[0], dtype=np.complex128)
    for k in range(first.shape[0]):
        result[k] = _product(first[k], second[k], rule)
    return result


@functools.cache
def product_rule() -> int:
    """Which rule numpy's complex multiplication follows on this machine (compared on a
    fixed set of products, once per process)."""
    rng = np.random.default_rng(20240611)
    first = rng.normal(size=256) + 1j * rng.normal(size=256)
    second = rng.normal(size=256) + 1j * rng.normal(size=256)
    expected = first * second
    for rule in (FUSED_PRODUCTS, PLAIN_PRODUCTS):
        if np.array_equal(products(first, second, rule), expected):
            return rule
    return UNKNOWN_PRODUCTS


@njit(cache=True, nogil=True)
def _over_real(value: complex, divisor: float) -> complex:
    """``value / divisor`` as numpy divides a complex number by a real one (Smith's rule:
    by the reciprocal)."""
    ratio = 0.0 / divisor
    scale = 1.0 / (divisor + 0.0 * ratio)
    return complex((value.real + value.imag * ratio) * scale,
                   (value.imag - value.real * ratio) * scale)


@njit(cache=True, nogil=True)
def _nan_max(first: float, second: float) -> float:
    """``np.maximum``: NaN when either is."""
    if first != first or second != second:
        return math.nan
    return first if first >= second else second


@njit(cache=True, nogil=True)
def _first_max(first: float, second: float) -> float:
    """Python's ``max(first, second)``: ``second`` only when greater."""
    return second if second > first else first


@njit(cache=True, nogil=True)
def _first_min(first: float, second: float) -> float:
    """Python's ``min(first, second)``: ``second`` only when smaller."""
    return second if second < first else first


@njit(cache=True, nogil=True)
def median_cut(distances: np.ndarray, floor: float, median_factor: float,
               min_cut_floors: float) -> tuple[bool, float]:
    """``correspond.automatic_threshold``: ``(False, 0)`` for fewer than two distances
    ``(P,)``, else ``(True, max(median_factor · median, min_cut_floors · floor))`` (NaN when
    a distance is)."""
    count = distances.shape[0]
    if count < 2:
        return False, 0.0
    ordered = np.sort(distances)
    if ordered[count - 1] != ordered[count - 1]:
        median = math.nan
    elif count % 2:
        median = -0.0 + ordered[count // 2]
    else:
        median = (-0.0 + ordered[count // 2 - 1] + ordered[count // 2]) / 2.0
    return True, _first_max(median_factor * median, min_cut_floors * floor)


@njit(cache=True, nogil=True)
def _placement(scale: float, angle: float, tx: float, ty: float) -> tuple[complex, complex]:
    """The sampler placement ``z ↦ factor·z + shift`` of a similarity (as
    ``CurveSampler.placed_batch``: ``scale · complex(cos, sin)`` multiplied out as Python
    multiplies a float by a complex number)."""
    cosine, sine = math.cos(angle), math.sin(angle)
    return (complex(scale * cosine - 0.0 * sine, scale * sine + 0.0 * cosine),
            complex(tx, ty))


@njit(cache=True, nogil=True)
def _move(points: np.ndarray, scale: float, angle: float, tx: float, ty: float) -> np.ndarray:
    """``Similarity(scale, angle, tx, ty).apply`` of points ``(P, 2)``: ``(P, 2)``."""
    c, s = scale * math.cos(angle), scale * math.sin(angle)
    moved = np.empty_like(points)
    for p in range(points.shape[0]):
        x, y = points[p, 0], points[p, 1]
        moved[p, 0] = c * x - s * y + tx
        moved[p, 1] = s * x + c * y + ty
    return moved


@njit(cache=True, nogil=True)
def _bounds(points: np.ndarray) -> tuple[float, float, float, float]:
    """``min``/``max`` over the rows of ``points`` ``(P, 2)``, ``P ≥ 1``, NaN-propagating
    as numpy's: ``(min_x, min_y, max_x, max_y)``."""
    low_x, low_y = points[0, 0], points[0, 1]
    high_x, high_y = low_x, low_y
    for p in range(1, points.shape[0]):
        low_x = -_nan_max(-low_x, -points[p, 0])
        low_y = -_nan_max(-low_y, -points[p, 1])
        high_x = _nan_max(high_x, points[p, 0])
        high_y = _nan_max(high_y, points[p, 1])
    return low_x, low_y, high_x, high_y


@njit(cache=True, nogil=True)
def _union(box: np.ndarray, low_x: float, low_y: float, high_x: float, high_y: float) -> None:
    """``correspond._union_bounds`` of ``box`` ``(4,)`` (updated in place) and another box."""
    box[0] = _first_min(box[0], low_x)
    box[1] = _first_min(box[1], low_y)
    box[2] = _first_max(box[2], high_x)
    box[3] = _first_max(box[3], high_y)


@njit(cache=True, nogil=True)
def _batch(flat: np.ndarray, segment_counts: np.ndarray) -> tuple[Batch, np.ndarray]:
    """``CurveBatch`` of flattened curves: (segments, ends, first segment, segment counts,
    first points) and the arc lengths ``(N,)``."""
    segments, ends, first_segment, first_points, lengths = _curve_kernels.flatten_curves(
        flat, segment_counts)
    return (segments, ends, first_segment, segment_counts, first_points), lengths


@njit(cache=True, nogil=True)
def centroids(segments: np.ndarray, ends: np.ndarray, first_segment: np.ndarray,
              segment_counts: np.ndarray, first_points: np.ndarray,
              samples_per_segment: int, max_samples: int) -> np.ndarray:
    """``CurveSampler.centroids`` of a batch: each curve's mean of ``m`` uniform samples,
    ``m = min(samples_per_segment · max(largest segment count, 1), max_samples)``:
    ``(N, 2)``."""
    curves = segment_counts.shape[0]
    result = np.zeros((curves, 2))
    if curves == 0:
        return result
    largest = 1
    for k in range(curves):
        largest = max(largest, segment_counts[k])
    count = min(samples_per_segment * largest, max_samples)
    samples = np.empty(count, dtype=np.complex128)
    for k in range(curves):
        _curve_kernels._sample_curve(segments, ends, first_segment, segment_counts,
                                     first_points, k, count, samples)
        mean = _over_real(0.0 + pairwise_sum_complex(samples, 0, count), float(count))
        result[k, 0], result[k, 1] = mean.real, mean.imag
    return result


@njit(cache=True, nogil=True)
def fit_similarity(source: np.ndarray, target: np.ndarray, degenerate_spread: float,
                   min_scale: float, product_rule: int) -> tuple[float, float, float, float]:
    """``similarity.fit_similarity`` (unit weights) of points ``(P, 2)`` onto ``(P, 2)``,
    numpy's complex products taken by ``product_rule``: ``(scale, angle, tx, ty)``."""
    count = source.shape[0]
    if count == 0:
        return 1.0, 0.0, 0.0, 0.0
    total = float(count)
    zx = np.empty(count, dtype=np.complex128)
    zy = np.empty(count, dtype=np.complex128)
    for p in range(count):
        zx[p] = complex(source[p, 0], source[p, 1])
        zy[p] = complex(target[p, 0], target[p, 1])
    mean_x = _over_real(0.0 + pairwise_sum_complex(zx, 0, count), total)
    mean_y = _over_real(0.0 + pairwise_sum_complex(zy, 0, count), total)
    squares = np.empty(count)
    crossed = np.empty(count, dtype=np.complex128)
    for p in range(count):
        cx = zx[p] - mean_x
        cy = zy[p] - mean_y
        squares[p] = cx.real * cx.real + cx.imag * cx.imag
        crossed[p] = _product(complex(cx.real, -cx.imag), cy, product_rule)
    spread = 0.0 + pairwise_sum(squares, 0, count)
    if spread <= degenerate_spread * _first_max(1.0, math.pow(abs(mean_x), 2.0)) * total:
        factor = 1.0 + 0.0j
    else:
        factor = _over_real(0.0 + pairwise_sum_complex(crossed, 0, count), spread)
        if abs(factor) < min_scale:
            factor = min_scale + 0.0j
    shift_x = mean_y.real - (factor.real * mean_x.real - factor.imag * mean_x.imag)
    shift_y = mean_y.imag - (factor.real * mean_x.imag + factor.imag * mean_x.real)
    return abs(factor), math.atan2(factor.imag, factor.real), shift_x, shift_y


@njit(cache=True, nogil=True)
def _fit_warp(source: np.ndarray, target: np.ndarray, has_bounds: bool, bounds: np.ndarray,
              settings: RoundSettings):
    """``correspond._fit_warp`` of points ``(P, 2)``, ``P ≥ 1``, onto ``(P, 2)``: the MFFD
    over ``bounds`` ``(4,)`` (when ``has_bounds``) and the points; ``(origin_x, origin_y,
    spacing, control, levels, residual)``."""
    low_x, low_y, high_x, high_y = _bounds(source)
    domain = np.array([low_x, low_y, high_x, high_y])
    if has_bounds:
        domain[:] = bounds
        _union(domain, low_x, low_y, high_x, high_y)
    low_x, low_y, high_x, high_y = _bounds(target)
    _union(domain, low_x, low_y, high_x, high_y)
    domain_side = _first_max(domain[2] - domain[0], domain[3] - domain[1])
    min_spacing = domain_side / 2 ** (settings.levels - 1) if domain_side > 0.0 else 0.0
    corners = np.empty((2, 2))
    corners[0, 0], corners[0, 1], corners[1, 0], corners[1, 1] = (domain[0], domain[1],
                                                                  domain[2], domain[3])
    low_x, low_y, high_x, high_y = _mffd_kernels.bounding_box(source, target, corners)
    extent = high_x - low_x if (high_x - low_x != high_x - low_x
                                or high_x - low_x >= high_y - low_y) else high_y - low_y
    if not extent > 0.0:
        extent = 1.0
    low_x, low_y = low_x - settings.margin * extent, low_y - settings.margin * extent
    high_x, high_y = high_x + settings.margin * extent, high_y + settings.margin * extent
    side = high_x - low_x if (high_x - low_x != high_x - low_x
                              or high_x - low_x >= high_y - low_y) else high_y - low_y
    cells_x = max(1, math.ceil((high_x - low_x) / side - 1e-9))
    cells_y = max(1, math.ceil((high_y - low_y) / side - 1e-9))
    values = np.empty_like(source)
    for p in range(source.shape[0]):
        values[p, 0] = target[p, 0] - source[p, 0]
        values[p, 1] = target[p, 1] - source[p, 1]
    control, spacing, levels, residual, _ = _mffd_kernels.fit_levels(
        source, values, low_x, low_y, side, cells_x, cells_y, settings.levels,
        settings.relative_tolerance * side, min_spacing, settings.check_local,
        settings.min_jacobian, settings.damping_steps)
    return low_x, low_y, spacing, control, levels, residual


@njit(cache=True, nogil=True)
def _carry(moved: np.ndarray, segment_counts: np.ndarray, has_warp: bool, origin_x: float,
           origin_y: float, spacing: float, control: np.ndarray,
           settings: RoundSettings) -> tuple[np.ndarray, np.ndarray]:
    """``refit.transform_curves`` of flattened curves (already moved by A) under a warp
    (unchanged without one): the carried curves flattened and their segment counts."""
    curves = segment_counts.shape[0]
    if not has_warp:
        return moved, segment_counts
    with_segments = 0
    rows = 0
    for k in range(curves):
        if segment_counts[k] > 0:
            with_segments += 1
            rows += 3 * segment_counts[k] + 1
    chosen = np.empty((rows, 2))
    sizes = np.empty(with_segments, dtype=np.int64)
    at, row, member = 0, 0, 0
    for k in range(curves):
        size = 3 * segment_counts[k] + 1
        if segment_counts[k] > 0:
            chosen[row:row + size] = moved[at:at + size]
            sizes[member] = size
            row += size
            member += 1
        at += size
    refitted, offsets = _mffd_kernels.refit_through_warp(
        chosen, sizes, settings.fit_basis, settings.fit_solve, settings.refit_limit,
        settings.refit_depth, origin_x, origin_y, spacing, control)
    carried = np.empty((refitted.shape[0] + curves - with_segments, 2))
    carried_counts = np.empty(curves, dtype=np.int64)
    at, row, member = 0, 0, 0
    for k in range(curves):
        if segment_counts[k] > 0:
            size = offsets[member + 1] - offsets[member]
            carried[row:row + size] = refitted[offsets[member]:offsets[member + 1]]
            carried_counts[k] = (size - 1) // 3
            member += 1
            at += 3 * segment_counts[k] + 1
        else:
            _mffd_kernels._displace_into(moved[at:at + 1], origin_x, origin_y, spacing,
                                         control, True, carried[row:row + 1])
            carried_counts[k] = 0
            size = 1
            at += 1
        row += size
    return carried, carried_counts


@njit(cache=True, nogil=True)
def _sample_table(segments: np.ndarray, ends: np.ndarray, first_segment: np.ndarray,
                  segment_counts: np.ndarray, first_points: np.ndarray, factor: complex,
                  shift: complex, used: np.ndarray, level_counts: np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples of the curves at the counts they are used at: curve ``k`` at
    ``level_counts[l]`` points where ``used[k, l]``, placed by ``z ↦ factor·z + shift``.

    Returns the samples of all, one after the other ``(Σ,)``, where each starts
    ``(N, L)`` (−1 where unused), and their means ``(N, L)``.
    """
    curves, levels = used.shape
    starts = np.full((curves, levels), -1, dtype=np.int64)
    total = 0
    for k in range(curves):
        for level in range(levels):
            if used[k, level]:
                starts[k, level] = total
                total += level_counts[level]
    samples = np.empty(total, dtype=np.complex128)
    means = np.zeros((curves, levels), dtype=np.complex128)
    for k in range(curves):
        for level in range(levels):
            start = starts[k, level]
            if start < 0:
                continue
            count = level_counts[level]
            row = samples[start:start + count]
            _curve_kernels._sample_curve(segments, ends, first_segment, segment_counts,
                                         first_points, k, count, row)
            mean = 0.0 + 0.0j
            for m in range(count):
                row[m] = factor * row[m] + shift
                mean += row[m]
            means[k, level] = mean / count
    return samples, starts, means


#: A pair whose sample means are farther apart than a row's best distance found so far by
#: more than this fraction cannot be that row's nearest (Eq. (1) is at least the gap of the
#: means); the margin keeps rounding from deciding it.
GAP_MARGIN = 1e-9


@njit(cache=True, nogil=True)
def mutual_nearest_pairs(batch_a: Batch, factor_a: complex, shift_a: complex,
                         batch_b: Batch, rows: np.ndarray, columns: np.ndarray,
                         samples_per_segment: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_curve_kernels.mutual_nearest`` of the pairs ``(a[rows[p]], b[columns[p]])``
    ``(P,)`` (sorted by row) under Eq. (1), ``a`` placed by ``z ↦ factor_a·z + shift_a``,
    without the distances that cannot matter.

    Eq. (1) is at least the gap between the two curves' sample means, so a row's pairs are
    tried nearest means first and one whose gap exceeds the row's best distance so far is
    left out: it is not the row's nearest. A column holding a row's nearest then gets every
    pair left out whose gap could undercut that distance, so each column's minimum is exact
    wherever the mutual test reads it. The chosen pairs are exactly those of the full
    computation (ties included).

    Returns the chosen pairs' indices ``(K,)`` by row, and the distances and reversed flags
    ``(P,)`` (∞ and false where left out).
    """
    pairs = rows.shape[0]
    distance = np.full(pairs, np.inf)
    flipped = np.zeros(pairs, dtype=np.bool_)
    segment_counts_a, segment_counts_b = batch_a[3], batch_b[3]
    count_a, count_b = segment_counts_a.shape[0], segment_counts_b.shape[0]
    if pairs == 0:
        return np.zeros(0, dtype=np.int64), distance, flipped
    largest = 1
    for p in range(pairs):
        largest = max(largest, segment_counts_a[rows[p]], segment_counts_b[columns[p]])
    level_of = np.full(largest + 1, -1, dtype=np.int64)
    pair_level = np.empty(pairs, dtype=np.int64)
    levels = 0
    for p in range(pairs):
        size = max(segment_counts_a[rows[p]], segment_counts_b[columns[p]], 1)
        if level_of[size] < 0:
            level_of[size] = levels
            levels += 1
        pair_level[p] = level_of[size]
    level_counts = np.empty(levels, dtype=np.int64)
    for size in range(largest + 1):
        if level_of[size] >= 0:
            level_counts[level_of[size]] = samples_per_segment * size
    used_a = np.zeros((count_a, levels), dtype=np.bool_)
    used_b = np.zeros((count_b, levels), dtype=np.bool_)
    for p in range(pairs):
        used_a[rows[p], pair_level[p]] = True
        used_b[columns[p], pair_level[p]] = True
    samples_a, starts_a, means_a = _sample_table(*batch_a, factor_a, shift_a, used_a,
                                                 level_counts)
    samples_b, starts_b, means_b = _sample_table(*batch_b, 1.0 + 0.0j, 0.0j, used_b,
                                                 level_counts)
    gap = np.empty(pairs)
    for p in range(pairs):
        between = means_a[rows[p], pair_level[p]] - means_b[columns[p], pair_level[p]]
        gap[p] = math.sqrt(between.real * between.real + between.imag * between.imag)
    known = np.zeros(pairs, dtype=np.bool_)
    best_row = np.full(count_a, np.inf)
    first = 0
    while first < pairs:
        last = first + 1
        while last < pairs and rows[last] == rows[first]:
            last += 1
        best = np.inf
        for p in first + np.argsort(gap[first:last]):
            if gap[p] * (1.0 - GAP_MARGIN) > best:
                continue
            _known_pair(samples_a, starts_a, means_a, samples_b, starts_b, means_b, rows,
                        columns, pair_level, level_counts, p, distance, flipped, known)
            best = min(best, distance[p])
        best_row[rows[first]] = best
        first = last
    # the largest row-nearest distance in each column, then whatever could undercut it
    column_needs = np.full(count_b, -np.inf)
    for p in range(pairs):
        if known[p] and distance[p] <= best_row[rows[p]]:
            column_needs[columns[p]] = max(column_needs[columns[p]], distance[p])
    for p in range(pairs):
        if not known[p] and not gap[p] * (1.0 - GAP_MARGIN) > column_needs[columns[p]]:
            _known_pair(samples_a, starts_a, means_a, samples_b, starts_b, means_b, rows,
                        columns, pair_level, level_counts, p, distance, flipped, known)
    return (_curve_kernels.mutual_nearest(rows, columns, distance, count_a, count_b),
            distance, flipped)


@njit(cache=True, nogil=True)
def _known_pair(samples_a: np.ndarray, starts_a: np.ndarray, means_a: np.ndarray,
                samples_b: np.ndarray, starts_b: np.ndarray, means_b: np.ndarray,
                rows: np.ndarray, columns: np.ndarray, pair_level: np.ndarray,
                level_counts: np.ndarray, p: int, distance: np.ndarray, flipped: np.ndarray,
                known: np.ndarray) -> None:
    """Eq. (1) of pair ``p`` from the sample tables, into ``distance``, ``flipped`` and
    ``known``."""
    r, c, level = rows[p], columns[p], pair_level[p]
    count = level_counts[level]
    start_a, start_b = starts_a[r, level], starts_b[c, level]
    distance[p], flipped[p] = _curve_kernels._pair_distance_rows(
        samples_a[start_a:start_a + count], samples_b[start_b:start_b + count], count,
        means_a[r, level], means_b[c, level])
    known[p] = True


@njit(cache=True, nogil=True)
def _sure_pairs(batch_a: Batch, factor_a: complex, shift_a: complex,
                centroids_a: np.ndarray, batch_b: Batch, centroids_b: np.ndarray, floor: float,
                settings: RoundSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``correspond._inlier_pairs`` (both ways) of ``a`` placed by ``z ↦ factor_a·z +
    shift_a`` against ``b``, both non-empty: rows, columns and reversed flags ``(P,)``."""
    count_a, count_b = centroids_a.shape[0], centroids_b.shape[0]
    rows, columns = _curve_kernels.nearest_pairs(
        centroids_a, centroids_b, min(settings.neighbours, count_b),
        min(settings.neighbours, count_a))
    chosen, distances, flipped = mutual_nearest_pairs(batch_a, factor_a, shift_a, batch_b,
                                                      rows, columns,
                                                      settings.samples_per_segment)
    has_cut, cut = median_cut(distances[chosen], floor, settings.median_factor,
                              settings.min_cut_floors)
    if has_cut:
        chosen = chosen[distances[chosen] <= cut]
    return rows[chosen], columns[chosen], flipped[chosen]


@njit(cache=True, nogil=True)
def _same_pairs(rows: np.ndarray, columns: np.ndarray, previous_rows: np.ndarray,
                previous_columns: np.ndarray) -> bool:
    """Whether two pair lists ``(P,)`` and ``(Q,)`` are the same, in the same order."""
    if rows.shape[0] != previous_rows.shape[0]:
        return False
    for p in range(rows.shape[0]):
        if rows[p] != previous_rows[p] or columns[p] != previous_columns[p]:
            return False
    return True


@njit(cache=True, nogil=True)
def _pair_samples(batch_a: Batch, factor_a: complex, shift_a: complex,
                  batch_b: Batch, rows: np.ndarray, columns: np.ndarray, flipped: np.ndarray,
                  counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``counts[p]`` samples of each pair ``(a[rows[p]], b[columns[p]])`` ``(P,)``, pairs
    grouped by count (stable), ``a`` placed by ``z ↦ factor_a·z + shift_a``: ``(Σ, 2)``
    points of ``a`` and their partners on ``b``."""
    order = np.argsort(counts, kind="mergesort")
    return _curve_kernels.paired_samples(*batch_a, factor_a, shift_a, *batch_b, 1.0 + 0.0j,
                                         0.0j, rows[order], columns[order], counts[order],
                                         flipped[order])


@njit(cache=True, nogil=True)
def _eq1_counts(segment_counts_a: np.ndarray, segment_counts_b: np.ndarray, rows: np.ndarray,
                columns: np.ndarray, samples_per_segment: int) -> np.ndarray:
    """Eq. (1)'s sample count ``samples_per_segment · max(n_a, n_b, 1)`` of each pair."""
    counts = np.empty(rows.shape[0], dtype=np.int64)
    for p in range(rows.shape[0]):
        counts[p] = samples_per_segment * max(segment_counts_a[rows[p]],
                                              segment_counts_b[columns[p]], 1)
    return counts


@njit(cache=True, nogil=True)
def guide_pair_samples(flat_a: np.ndarray, segment_counts_a: np.ndarray, flat_b: np.ndarray,
                       segment_counts_b: np.ndarray, rows: np.ndarray, columns: np.ndarray,
                       flipped: np.ndarray, spacing: float, samples_per_segment: int,
                       count_step: int, max_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """``correspond._dense_pair_samples`` of flattened curves: the pairs ``(a[rows[p]],
    b[columns[p]])`` ``(P,)`` sampled about ``spacing`` apart along the longer curve (at
    least Eq. (1)'s count, in multiples of ``count_step``, at most ``max_samples``; Eq.
    (1)'s count when ``spacing`` is 0): ``(Σ, 2)`` points of ``a`` and of ``b``."""
    batch_a, lengths_a = _batch(flat_a, segment_counts_a)
    batch_b, lengths_b = _batch(flat_b, segment_counts_b)
    counts = _eq1_counts(segment_counts_a, segment_counts_b, rows, columns, samples_per_segment)
    if spacing > 0.0:
        for p in range(rows.shape[0]):
            length = _nan_max(lengths_a[rows[p]], lengths_b[columns[p]])
            wanted = math.ceil(length / spacing) + 1
            wanted = count_step * math.ceil(wanted / count_step)
            counts[p] = min(max(max(counts[p], wanted), 1), max_samples)
    return _pair_samples(batch_a, 1.0 + 0.0j, 0.0j, batch_b, rows, columns, flipped, counts)


@njit(cache=True, nogil=True)
def guide_rounds(guides_a: np.ndarray, guide_counts_a: np.ndarray,
                 guides_b: np.ndarray, guide_counts_b: np.ndarray, guide_rows: np.ndarray,
                 guide_columns: np.ndarray, guide_flipped: np.ndarray, art_a: np.ndarray,
                 segment_counts_a: np.ndarray, art_b: np.ndarray, segment_counts_b: np.ndarray,
                 has_bounds: bool, drawing_bounds: np.ndarray, scale: float, angle: float,
                 tx: float, ty: float, floor: float, settings: RoundSettings,
                 count_step: int, max_guide_samples: int):
    """``correspond._guide_warp`` for a small layer: M fitted on the matched guidelines,
    then refitted with the sure final-art pairs until they settle.

    Args:
        guides_a: key i's guidelines (after the parent's similarity), flattened, at least
            one; guides_b: key j's.
        guide_rows, guide_columns, guide_flipped: the guideline pairs ``(G,)``.
        art_a: key i's final art (after the parent's similarity), flattened, at least one
            curve; art_b: key j's, at least one.
        has_bounds, drawing_bounds: the drawings' ``(min_x, min_y, max_x, max_y)`` ``(4,)``,
            when there is one.
        scale, angle, tx, ty: A.
        floor: the distance floor, canvas units.
        count_step, max_guide_samples: guideline pairs' sample counts are multiples of
            ``count_step``, at most ``max_guide_samples``.

    Returns:
        ``(has_warp, origin_x, origin_y, spacing, control, levels, residual, settled,
        carried, carried_counts)``: M (``has_warp`` false for none) and, when the pairs
        settled (``settled``), key i's art carried by M∘A, flattened.
    """
    moved_guides = _move(guides_a, scale, angle, tx, ty)
    moved = _move(art_a, scale, angle, tx, ty)
    low_x, low_y, high_x, high_y = _bounds(moved)
    domain = np.array([low_x, low_y, high_x, high_y])
    if has_bounds:
        domain[:] = drawing_bounds
        _union(domain, low_x, low_y, high_x, high_y)
    covered = domain.copy()
    low_x, low_y, high_x, high_y = _bounds(moved_guides)
    _union(covered, low_x, low_y, high_x, high_y)
    side = _first_max(covered[2] - covered[0], covered[3] - covered[1])
    guide_source, guide_target = guide_pair_samples(
        moved_guides, guide_counts_a, guides_b, guide_counts_b, guide_rows, guide_columns,
        guide_flipped, side / 2 ** (settings.levels - 1) if side > 0.0 else 0.0,
        settings.samples_per_segment, count_step, max_guide_samples)
    has_warp = guide_source.shape[0] > 0
    origin_x, origin_y, spacing, residual, levels = 0.0, 0.0, 1.0, 0.0, 0
    control = np.zeros((4, 4, 2))
    if has_warp:
        origin_x, origin_y, spacing, control, levels, residual = _fit_warp(
            guide_source, guide_target, True, domain, settings)
    factor, shift = _placement(scale, angle, tx, ty)
    batch_a, _ = _batch(art_a, segment_counts_a)
    batch_b, _ = _batch(art_b, segment_counts_b)
    centroids_b = centroids(*batch_b, settings.samples_per_segment,
                            settings.max_centroid_samples)
    previous_rows = np.zeros(0, dtype=np.int64)
    previous_columns = np.zeros(0, dtype=np.int64)
    for round_index in range(settings.rounds):
        carried, carried_counts = _carry(moved, segment_counts_a, has_warp, origin_x,
                                         origin_y, spacing, control, settings)
        batch_c, _ = _batch(carried, carried_counts)
        centroids_c = centroids(*batch_c, settings.samples_per_segment,
                                settings.max_centroid_samples)
        rows, columns, flipped = _sure_pairs(batch_c, 1.0 + 0.0j, 0.0j, centroids_c, batch_b,
                                             centroids_b, floor, settings)
        if rows.shape[0] < settings.min_pairs or (round_index > 0 and _same_pairs(
                rows, columns, previous_rows, previous_columns)):
            return (has_warp, origin_x, origin_y, spacing, control, levels, residual, True,
                    carried, carried_counts)
        previous_rows, previous_columns = rows, columns
        counts = _eq1_counts(segment_counts_a, segment_counts_b, rows, columns,
                             settings.samples_per_segment)
        art_source, art_target = _pair_samples(batch_a, factor, shift, batch_b, rows, columns,
                                               flipped, counts)
        source = np.concatenate((guide_source, art_source))
        target = np.concatenate((guide_target, art_target))
        origin_x, origin_y, spacing, control, levels, residual = _fit_warp(
            source, target, True, domain, settings)
        has_warp = True
    return (has_warp, origin_x, origin_y, spacing, control, levels, residual, False,
            np.zeros((0, 2)), np.zeros(0, dtype=np.int64))


@njit(cache=True, nogil=True)
def art_rounds(art_a: np.ndarray, segment_counts_a: np.ndarray,
               art_b: np.ndarray, segment_counts_b: np.ndarray, has_bounds: bool,
               bounds: np.ndarray, scale: float, angle: float, tx: float, ty: float,
               floor: float, settings: RoundSettings):
    """``correspond._art_iterations`` for a small layer: alternate the sure pairs and the
    fit of A (then A and M) on them.

    Args:
        art_a: key i's final art (after the parent's similarity), flattened, at least one
            curve; art_b: key j's, at least one.
        has_bounds, bounds: the drawings' ``(min_x, min_y, max_x, max_y)`` ``(4,)``, when
            there is one.
        scale, angle, tx, ty: the first A.
        floor: the distance floor, canvas units.

    Returns:
        ``(scale, angle, tx, ty, has_warp, origin_x, origin_y, spacing, control, levels,
        residual, settled, carried, carried_counts)``: A, M and, when the pairs settled,
        key i's art carried by M∘A, flattened.
    """
    has_warp = False
    origin_x, origin_y, spacing, residual, levels = 0.0, 0.0, 1.0, 0.0, 0
    control = np.zeros((4, 4, 2))
    batch_a, _ = _batch(art_a, segment_counts_a)
    batch_b, _ = _batch(art_b, segment_counts_b)
    base_centroids = centroids(*batch_a, settings.samples_per_segment,
                               settings.max_centroid_samples)
    centroids_b = centroids(*batch_b, settings.samples_per_segment,
                            settings.max_centroid_samples)
    previous_rows = np.zeros(0, dtype=np.int64)
    previous_columns = np.zeros(0, dtype=np.int64)
    with_warp = False
    for iteration in range(settings.rounds):
        if has_warp:
            carried, carried_counts = _carry(_move(art_a, scale, angle, tx, ty),
                                             segment_counts_a, True, origin_x, origin_y,
                                             spacing, control, settings)
            batch_c, _ = _batch(carried, carried_counts)
            centroids_c = centroids(*batch_c, settings.samples_per_segment,
                                    settings.max_centroid_samples)
            rows, columns, flipped = _sure_pairs(batch_c, 1.0 + 0.0j, 0.0j, centroids_c,
                                                 batch_b, centroids_b, floor, settings)
        else:
            # under A alone: key i's samples and centroids, moved
            carried, carried_counts = art_a, segment_counts_a
            factor, shift = _placement(scale, angle, tx, ty)
            rows, columns, flipped = _sure_pairs(batch_a, factor, shift,
                                                 _move(base_centroids, scale, angle, tx, ty),
                                                 batch_b, centroids_b, floor, settings)
        if rows.shape[0] == 0:
            break
        if iteration > 0 and _same_pairs(rows, columns, previous_rows, previous_columns):
            if with_warp:
                return (scale, angle, tx, ty, has_warp, origin_x, origin_y, spacing, control,
                        levels, residual, True, carried, carried_counts)
            with_warp = True
        previous_rows, previous_columns = rows, columns
        with_warp = with_warp or iteration >= settings.rounds - 2
        counts = _eq1_counts(segment_counts_a, segment_counts_b, rows, columns,
                             settings.samples_per_segment)
        source, target = _pair_samples(batch_a, 1.0 + 0.0j, 0.0j, batch_b, rows, columns,
                                       flipped, counts)
        scale, angle, tx, ty = fit_similarity(source, target, settings.degenerate_spread,
                                              settings.min_scale, settings.product_rule)
        if with_warp:
            origin_x, origin_y, spacing, control, levels, residual = _fit_warp(
                _move(source, scale, angle, tx, ty), target, has_bounds, bounds, settings)
            has_warp = True
    return (scale, angle, tx, ty, has_warp, origin_x, origin_y, spacing, control, levels,
            residual, False, np.zeros((0, 2)), np.zeros(0, dtype=np.int64))


@functools.cache
def round_settings(neighbours: int, median_factor: float, min_cut_floors: float,
                   min_pairs: int, rounds: int, levels: int) -> RoundSettings:
    """:class:`RoundSettings` with the given correspondence constants and the sampling,
    MFFD, refit and similarity-fit modules' own (one object per set of arguments)."""
    return RoundSettings(
        samples_per_segment=distance.SAMPLES_PER_SEGMENT,
        max_centroid_samples=distance.MAX_CENTROID_SAMPLES, neighbours=neighbours,
        median_factor=median_factor, min_cut_floors=min_cut_floors, min_pairs=min_pairs,
        rounds=rounds, levels=levels, margin=mffd.MARGIN_FRACTION,
        relative_tolerance=mffd.RELATIVE_TOLERANCE, check_local=mffd._CHECK_LOCAL,
        min_jacobian=mffd.MIN_JACOBIAN, damping_steps=mffd.MAX_DAMPING_STEPS,
        fit_basis=refit._FIT_BASIS, fit_solve=refit._SOLVE,
        refit_limit=refit.DEFAULT_TOLERANCE * refit.EPSILON, refit_depth=refit.MAX_DEPTH,
        degenerate_spread=similarity.DEGENERATE_SPREAD, min_scale=similarity.MIN_SCALE,
        product_rule=product_rule())
