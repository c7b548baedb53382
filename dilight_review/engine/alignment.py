"""The alignment of a layer's keys: A from the guidelines, M fitted on them and refined on the
sure final-art pairs (sections 4.2, 5.3; ``docs/architecture.md``).

Refinement (beyond the paper, which fits M on the guidelines alone): guidelines are few and
the final art lies off them, where M only extrapolates. Once M∘A has brought the art close,
the pairs that are sure (each curve the other's nearest, under the automatic threshold) are
added to the MFFD's data and M is fitted again, until those pairs stop changing
(:data:`ART_REFINE_ROUNDS` at most). A stays the guidelines' similarity. On the benchmark
this adds little for layers of 60 strokes (99.0 → 99.2 % of curves handled right, broad
motion) and a great deal for big ones (80 → 97 % on a 2,000-stroke layer, where the strokes
are close together and the guidelines far apart).

Big layers (above ``DENSE_LIMIT`` curves): their art reaches far beyond the guidelines,
where M fitted on the guidelines only extrapolates, at 10,000 strokes per key by up to 400
canvas units against some 23 between neighbouring strokes, so no sure pair forms there and
the rounds never reach it (recall 0.76). The first M is then fitted on the guidelines plus
a coarse field of the art's displacement (:func:`coarse_field`: each finest-lattice block
of key i's art found in key j's drawing by correlation); the rounds go on from there.

Layers without guidelines (fewer than :data:`MIN_GUIDES` on either side): the final art
stands in. Its longest strokes find the rotation and A as guidelines would; then matching
and fitting alternate (first the similarity alone, then the similarity and M) on the sure
pairs until they stop changing, :data:`ART_ITERATIONS` rounds at most.
``guides_from_art`` is then true and ``guides`` empty.

Each loop is one compiled call (:mod:`.kernels.warp`): key i's final art (a spread subset of
at most :data:`MAX_PROBE_CURVES` strokes of a big layer, the "probe") is carried by M∘A,
its sure pairs with key j's art found and the fit redone on them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from dilight_review.engine import curves, mffd, refit
from dilight_review.engine.curves import Curves
from dilight_review.engine.kernels.compiled import warp as warp_kernels
from dilight_review.engine.kernels.interface import DEGENERATE_SPREAD, MIN_SCALE, RoundSettings
from dilight_review.engine.mffd import MFFDWarp
from dilight_review.engine.prepared import (
    DENSE_LIMIT,
    NEIGHBOURS,
    Box,
    union_bounds,
)
from dilight_review.engine.refit import transform_curves
from dilight_review.engine.similarity import MAX_SEARCH_CURVES, GuideMatching, match_guides
from dilight_review.engine.stopwatch import STAGE_GUIDES, STAGE_WARP, Timings, timed
from dilight_review.engine.thresholds import AUTO_MEDIAN_FACTOR, MIN_CUT_FLOORS
from dilight_review.engine.types import IDENTITY, PointMap, Similarity

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: Fewer guidelines than this on a side: the final art stands in (one guideline gives a
#: similarity but cannot tell a rotation of a symmetric stroke from its mirror).
MIN_GUIDES = 2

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

#: Sample counts for the MFFD are rounded up to a multiple of this, so that pairs share
#: counts and are sampled together.
_COUNT_STEP = 8

#: Big layers' coarse field (:func:`coarse_field`): raster cells across a block (one
#: finest-lattice cell of the drawing), ...
FIELD_CELLS_PER_BLOCK = 32
#: ... and a block is looked for up to this many blocks from where M∘A puts it.
FIELD_REACH_BLOCKS = 1.0

#: Samples per curve drawn into the field's rasters.
FIELD_SAMPLES_PER_CURVE = 24

#: A block is measured when key i's art covers at least this many of its raster cells (a
#: stroke across it).
FIELD_MIN_CELLS = FIELD_CELLS_PER_BLOCK

#: Points per measured block the first M is fitted on (key i's samples there, spread).
FIELD_POINTS_PER_BLOCK = 32


_NO_POINTS = np.zeros((0, 2))
_NO_BOX = np.zeros(4)


def round_settings(rounds: int) -> RoundSettings:
    """The compiled loops' settings: ``rounds`` rounds at most, and the correspondence's,
    sampling's, MFFD's, refit's and similarity fit's constants."""
    return RoundSettings(
        samples_per_segment=curves.SAMPLES_PER_SEGMENT,
        max_centroid_samples=curves.MAX_CENTROID_SAMPLES, neighbours=NEIGHBOURS,
        median_factor=AUTO_MEDIAN_FACTOR, min_cut_floors=MIN_CUT_FLOORS, min_pairs=MIN_GUIDES,
        rounds=rounds, levels=MFFD_LEVELS, margin=mffd.MARGIN_FRACTION,
        relative_tolerance=mffd.RELATIVE_TOLERANCE, check_local=mffd.CHECK_LOCAL,
        min_jacobian=mffd.MIN_JACOBIAN, damping_steps=mffd.MAX_DAMPING_STEPS,
        fit_basis=refit.FIT_BASIS, fit_solve=refit.FIT_SOLVE,
        refit_limit=refit.DEFAULT_TOLERANCE * refit.EPSILON, refit_depth=refit.MAX_DEPTH,
        degenerate_spread=DEGENERATE_SPREAD, min_scale=MIN_SCALE)


def move_curves(curves: Sequence[FloatArray], similarity: Similarity) -> list[FloatArray]:
    """Control points of many curves moved by one similarity (one array operation)."""
    if not curves:
        return []
    if similarity == IDENTITY:
        return [np.asarray(points, dtype=np.float64) for points in curves]
    sizes = np.array([points.shape[0] for points in curves])
    moved = similarity.apply(np.concatenate(curves))
    return np.split(moved, np.cumsum(sizes)[:-1])

def carry(curves: Sequence[FloatArray], similarity: Similarity,
           warp: PointMap | None) -> list[FloatArray]:
    """Curves moved by ``similarity``, then refitted under ``warp`` (section 3)."""
    moved = move_curves(curves, similarity)
    return transform_curves(moved, warp) if warp is not None else moved

@dataclass
class Alignment:
    """A and M for a layer, and what computing them left that the art stage can reuse.

    Attributes:
        similarity: A.
        warp: M, or ``None``.
        carried: all of key i's final art carried by exactly this M∘A∘A_p (the last
            refinement probe, when it covered the whole layer), else ``None``.
        art_b: key j's final art, when the alignment read it.
    """

    similarity: Similarity
    warp: MFFDWarp | None
    carried: Curves | None = None
    art_b: Curves | None = None

def probe_subset(count: int) -> IntArray:
    """Indices of at most :data:`MAX_PROBE_CURVES` curves spread evenly over ``count``."""
    if count <= MAX_PROBE_CURVES:
        return np.arange(count, dtype=np.intp)
    return np.unique(np.linspace(0, count - 1, MAX_PROBE_CURVES).round().astype(np.intp))


def _probe(art: Curves) -> tuple[tuple[FloatArray, npt.NDArray[np.int64]], bool]:
    """The probed strokes of a layer's art (:func:`probe_subset`) as the compiled loops take
    them (``Curves.flat``), and whether they are all of them."""
    flat, counts = art.flat
    probe = probe_subset(counts.shape[0])
    if probe.shape[0] == counts.shape[0]:
        return art.flat, True
    ends = np.cumsum(3 * counts + 1)
    starts = ends - (3 * counts + 1)
    rows = np.concatenate([np.arange(starts[k], ends[k]) for k in probe])
    return (flat[rows], counts[probe]), False


def _warp(has_warp: bool, origin_x: float, origin_y: float, spacing: float,
          control: FloatArray, levels: int, residual: float) -> MFFDWarp | None:
    return MFFDWarp((origin_x, origin_y), spacing, control, levels, residual) if has_warp \
        else None


_BLUR = (1 / 16, 4 / 16, 6 / 16, 4 / 16, 1 / 16)


def _raster(points: FloatArray, origin: FloatArray, cell: float,
            shape: tuple[int, int]) -> FloatArray:
    """Occupancy of points ``(P, 2)`` (all inside) in cells ``cell`` wide from ``origin``,
    blurred by the binomial kernel (1, 4, 6, 4, 1)/16 along each axis (about a Gaussian of
    one cell): ``(rows, columns)``, rows along y."""
    index = np.floor((points - origin) / cell).astype(np.intp)
    image = np.zeros(shape)
    image[index[:, 1], index[:, 0]] = 1.0
    for axis in (0, 1):
        padded = np.pad(image, [(2, 2) if a == axis else (0, 0) for a in (0, 1)])
        length = image.shape[axis]
        blurred = np.zeros(image.shape)
        for offset, weight in enumerate(_BLUR):
            blurred += weight * np.take(padded, np.arange(offset, offset + length), axis=axis)
        image = blurred
    return image


def coarse_field(points_a: FloatArray, points_b: FloatArray, block: float,
                 ) -> tuple[FloatArray, BoolArray, IntArray]:
    """How far key i's drawing (points ``(P, 2)`` after M∘A) lies from key j's (``(Q, 2)``),
    block by block: each block ``block`` canvas units wide that key i's art covers
    (:data:`FIELD_MIN_CELLS`) is looked for in key j's drawing, up to
    :data:`FIELD_REACH_BLOCKS` blocks around, by correlating their occupancies in cells of
    ``block`` / :data:`FIELD_CELLS_PER_BLOCK` blurred by one cell (one batch of FFTs);
    each block's shift is then the median of its own and its measured neighbours' (a block
    of repeated strokes can find the wrong copy; its neighbours do not all).

    Returns each point's displacement ``(P, 2)`` (its block's), whether its block was
    measured ``(P,)`` and its block's number ``(P,)``.
    """
    cell = block / FIELD_CELLS_PER_BLOCK
    size = FIELD_CELLS_PER_BLOCK
    reach = math.ceil(FIELD_REACH_BLOCKS * size)
    low = np.minimum(points_a.min(axis=0), points_b.min(axis=0))
    high = np.maximum(points_a.max(axis=0), points_b.max(axis=0))
    blocks = np.maximum(np.ceil((high - low) / block).astype(np.intp), 1)  # (x, y)
    origin = low - reach * cell
    shape = (int(blocks[1]) * size + 2 * reach, int(blocks[0]) * size + 2 * reach)
    raster_a, raster_b = _raster(points_a, origin, cell, shape), _raster(points_b, origin,
                                                                         cell, shape)
    cells = np.floor((points_a - origin) / cell).astype(np.intp)
    covered = np.zeros(shape, dtype=np.intp)
    covered[cells[:, 1], cells[:, 0]] = 1
    counts = covered[reach:reach + int(blocks[1]) * size, reach:reach + int(blocks[0]) * size]
    counts = counts.reshape(int(blocks[1]), size, int(blocks[0]), size).sum(axis=(1, 3))
    measured = counts >= FIELD_MIN_CELLS
    rows, columns = np.nonzero(measured)
    shifts = np.zeros((int(blocks[1]), int(blocks[0]), 2))
    if rows.shape[0]:
        side = size + 2 * reach
        windows = np.stack([raster_b[r * size:r * size + side, c * size:c * size + side]
                            for r, c in zip(rows.tolist(), columns.tolist(), strict=True)])
        pieces = np.zeros_like(windows)
        for k, (r, c) in enumerate(zip(rows.tolist(), columns.tolist(), strict=True)):
            piece = raster_a[reach + r * size:reach + (r + 1) * size,
                             reach + c * size:reach + (c + 1) * size]
            pieces[k, :size, :size] = piece - piece.mean()
        # circular correlation; shifts 0..2·reach never wrap (the window is that much larger)
        score = np.fft.irfft2(np.fft.rfft2(windows) * np.conj(np.fft.rfft2(pieces)),
                              s=(side, side))[:, :2 * reach + 1, :2 * reach + 1]
        best = score.reshape(rows.shape[0], -1).argmax(axis=1)
        dy, dx = np.unravel_index(best, (2 * reach + 1, 2 * reach + 1))
        shifts[rows, columns, 0] = (dx - reach) * cell
        shifts[rows, columns, 1] = (dy - reach) * cell
    smoothed = shifts.copy()
    for row, column in zip(rows.tolist(), columns.tolist(), strict=True):
        around = measured[max(row - 1, 0):row + 2, max(column - 1, 0):column + 2]
        values = shifts[max(row - 1, 0):row + 2, max(column - 1, 0):column + 2][around]
        smoothed[row, column] = np.median(values, axis=0)
    place = np.clip(np.floor((points_a - low) / block).astype(np.intp), 0, blocks - 1)
    return (smoothed[place[:, 1], place[:, 0]], measured[place[:, 1], place[:, 0]],
            place[:, 1] * blocks[0] + place[:, 0])


def _field_start(moved_art: Curves, warp: MFFDWarp | None, art_b: Curves,
                 block: float) -> tuple[FloatArray, FloatArray]:
    """Point pairs for the first M of a big layer: key i's art after A (``moved_art``) and
    where M∘A plus the :func:`coarse_field` puts it, :data:`FIELD_POINTS_PER_BLOCK` per
    measured block at most; ``(S, 2)`` each."""
    source = moved_art.samples(FIELD_SAMPLES_PER_CURVE).reshape(-1, 2)
    placed = warp(source) if warp is not None else source
    target_points = art_b.samples(FIELD_SAMPLES_PER_CURVE).reshape(-1, 2)
    shift, measured, codes = coarse_field(placed, target_points, block)
    chosen = np.zeros(source.shape[0], dtype=bool)
    order = np.argsort(codes, kind="stable")
    starts = np.searchsorted(codes[order], np.unique(codes))
    ends = np.append(starts[1:], order.shape[0])
    for start, end in zip(starts.tolist(), ends.tolist(), strict=True):
        members = order[start:end]
        step = max(1, members.shape[0] // FIELD_POINTS_PER_BLOCK)
        chosen[members[::step][:FIELD_POINTS_PER_BLOCK]] = True
    chosen &= measured
    return (np.ascontiguousarray(source[chosen]),
            np.ascontiguousarray(placed[chosen] + shift[chosen]))


def guide_warp(matching: GuideMatching, guides_a: Curves, guides_b: Curves, art_a: Curves,
               art_b: Curves, drawing_bounds: Box | None, floor: float) -> Alignment:
    """M from the matched guidelines, then refined with the sure final-art pairs.

    ``guides_a`` and ``art_a`` are key i's after the parent's similarity. The
    guideline pairs are sampled about one finest-lattice cell apart (section 4.2) and M
    fitted on them; each refinement round carries the probed art by M∘A, takes the sure
    pairs and fits M again on the guidelines plus those pairs' Eq. (1) samples, until the
    pairs stop changing or after :data:`ART_REFINE_ROUNDS` rounds. The lattice covers key
    j's drawing and key i's art after A. On a big layer (above ``DENSE_LIMIT`` curves) the
    first M is fitted on the guidelines plus the pairs of :func:`_field_start` (the
    guidelines' M corrected by the :func:`coarse_field`).
    """
    similarity_a = matching.similarity
    moved_art = similarity_a.apply(art_a.points) if len(art_a) else _NO_POINTS
    art_box = (warp_kernels.point_bounds(moved_art) if moved_art.shape[0] else None)
    domain = union_bounds(drawing_bounds, art_box)
    assert domain is not None  # key j has guidelines: its drawing has a box
    guide_rows = np.array([r for r, _ in matching.pairs], dtype=np.int64)
    guide_columns = np.array([c for _, c in matching.pairs], dtype=np.int64)
    guide_flipped = np.asarray(matching.reversed, dtype=np.bool_)
    placement = (similarity_a.scale, similarity_a.angle, similarity_a.tx, similarity_a.ty)
    box = np.asarray(domain, dtype=np.float64)

    def fitted_on_guides() -> tuple[Any, ...]:  # M from the guidelines alone
        return warp_kernels.guide_fit(*guides_a.flat, *guides_b.flat, guide_rows,
                                      guide_columns, guide_flipped, box, *placement,
                                      round_settings(0), _COUNT_STEP,
                                      MAX_MFFD_SAMPLES_PER_CURVE)

    if not len(art_a) or not len(art_b):
        return Alignment(similarity_a, _warp(*fitted_on_guides()[:7]))
    start_source, start_target = _NO_POINTS, _NO_POINTS
    if max(len(art_a), len(art_b)) > DENSE_LIMIT:
        block = max(box[2] - box[0], box[3] - box[1]) / 2 ** (MFFD_LEVELS - 1)
        if block > 0.0:
            start_source, start_target = _field_start(
                Curves.stacked(moved_art, art_a.segment_counts),
                _warp(*fitted_on_guides()[:7]), art_b, block)
    probed, whole = _probe(art_a)
    (has_warp, origin_x, origin_y, spacing, control, levels, residual, settled, carried,
     carried_counts) = warp_kernels.guide_rounds(
        *guides_a.flat, *guides_b.flat, guide_rows, guide_columns, guide_flipped, *probed,
        *art_b.flat,
        whole, box, *placement, floor, round_settings(ART_REFINE_ROUNDS), _COUNT_STEP,
        MAX_MFFD_SAMPLES_PER_CURVE, start_source, start_target)
    return Alignment(similarity_a,
                     _warp(has_warp, origin_x, origin_y, spacing, control, levels, residual),
                     Curves.stacked(carried, carried_counts) if settled and whole else None,
                     art_b)


def art_alignment(art_a: Curves, art_b: Curves, bounds: Box | None, floor: float,
                  timings: Timings | None = None, start: Similarity | None = None) -> Alignment:
    """A and M from the final art alone (no guidelines): alternate matching and fitting.

    ``art_a`` is key i's art after the parent's similarity, non-empty, as is key j's;
    returns A and M for it. The longest strokes give the first A (the guideline search);
    then the sure pairs refit A, and once they stop changing A and M, until they stop
    changing again or after :data:`ART_ITERATIONS` rounds (the last two always fit M). On a
    big layer the probe stands for key i's strokes.
    ``start``, when given, is the first A instead of the guideline search's (a motion
    hypothesis of :mod:`.motion`).
    """
    if start is not None:
        first = start
    else:
        dense = max(len(art_a), len(art_b)) <= DENSE_LIMIT
        with timed(timings, STAGE_GUIDES):
            first = match_guides(art_a, art_b, search_limit=MAX_SEARCH_CURVES,
                                 match_all=dense).similarity
    with timed(timings, STAGE_WARP):
        probed, whole = _probe(art_a)
        (scale, angle, tx, ty, has_warp, origin_x, origin_y, spacing, control, levels,
         residual, settled, carried, carried_counts) = warp_kernels.art_rounds(
            *probed, *art_b.flat, whole, bounds is not None,
            np.asarray(bounds, dtype=np.float64) if bounds is not None else _NO_BOX,
            first.scale, first.angle, first.tx, first.ty, floor,
            round_settings(ART_ITERATIONS))
        fitted = Similarity(scale, angle, tx, ty)
        return Alignment(
            first if fitted == first else fitted,
            _warp(has_warp, origin_x, origin_y, spacing, control, levels, residual),
            Curves.stacked(carried, carried_counts) if settled and whole else None, art_b)
