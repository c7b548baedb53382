"""The alignment loops of the engine (``engine.alignment``) written with numpy, step by step:
a reference the compiled loops are compared with, within a tolerance (tests only).

``guide_warp`` refines M on the sure final-art pairs of a layer with guidelines;
``art_iterations`` alternates the fits of A and M on a layer without. Both probe the same
strokes as the engine (``alignment.probe_subset``) and take their sure pairs the same way
(mutual nearest by Eq. 1 among centroid neighbours, under the automatic cut).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from reference_guides import paired_samples

from dilight_review.engine.alignment import (
    _COUNT_STEP,
    ART_ITERATIONS,
    ART_REFINE_ROUNDS,
    MAX_MFFD_SAMPLES_PER_CURVE,
    MFFD_LEVELS,
    MIN_GUIDES,
    Alignment,
    carry,
    move_curves,
    probe_subset,
)
from dilight_review.engine.art_matching import knn_candidates, mutual_nearest
from dilight_review.engine.curves import SAMPLES_PER_SEGMENT, Curves
from dilight_review.engine.kernels import curves as curve_kernels
from dilight_review.engine.mffd import MFFDWarp, fit_mffd
from dilight_review.engine.prepared import Box, curve_bounds, union_bounds
from dilight_review.engine.similarity import GuideMatching, fit_similarity
from dilight_review.engine.thresholds import automatic_threshold
from dilight_review.engine.types import Similarity

FloatArray = npt.NDArray[np.float64]


def _dense_pair_samples(curves_a: Sequence[FloatArray], curves_b: Sequence[FloatArray],
                        pairs: Sequence[tuple[int, int]], flipped: Sequence[bool],
                        spacing: float) -> tuple[FloatArray, FloatArray]:
    """Samples of matched pairs, about ``spacing`` apart along the longer curve of each.

    Every pair gets at least its Eq. (1) count ``5·max(n_a, n_b)`` (exactly that when
    ``spacing`` is 0) and at most ``MAX_MFFD_SAMPLES_PER_CURVE``.

    Returns ``(P, 2)`` points of ``a`` and their partners ``(P, 2)`` on ``b`` (reversed
    where the pair runs the other way).
    """
    if not pairs:
        return np.zeros((0, 2)), np.zeros((0, 2))
    rows = np.array([r for r, _ in pairs], dtype=np.intp)
    columns = np.array([c for _, c in pairs], dtype=np.intp)
    back = np.asarray(flipped, dtype=bool)
    batch_a, batch_b = Curves(curves_a), Curves(curves_b)
    counts = SAMPLES_PER_SEGMENT * np.maximum(np.maximum(batch_a.segment_counts[rows],
                                                         batch_b.segment_counts[columns]), 1)
    if spacing > 0.0:
        lengths = np.maximum(batch_a.lengths()[rows], batch_b.lengths()[columns])
        wanted = np.ceil(lengths / spacing).astype(np.intp) + 1
        wanted = _COUNT_STEP * np.ceil(wanted / _COUNT_STEP).astype(np.intp)
        counts = np.clip(np.maximum(counts, wanted), 1, MAX_MFFD_SAMPLES_PER_CURVE)
    # grouped by count, pairs in order within a group
    order = np.argsort(counts, kind="stable")
    return curve_kernels.paired_samples(*batch_a.batch(), 1.0 + 0.0j, 0.0j,
                                         *batch_b.batch(), 1.0 + 0.0j, 0.0j, rows[order],
                                         columns[order], counts[order].astype(np.intp),
                                         back[order])

def _fit_warp(source: FloatArray, target: FloatArray,
              bounds: Box | None) -> MFFDWarp | None:
    """M carrying ``source`` points ``(P, 2)`` (after A) onto ``target`` points ``(P, 2)``.

    The lattice covers the points and ``bounds`` (the drawings) plus the MFFD's margin; its
    finest level has ``MFFD_LEVELS` − 1 halvings (see ``_mffd_spacing`).
    """
    if source.shape[0] == 0:
        return None
    domain = union_bounds(bounds, _point_bounds(source), _point_bounds(target))
    return fit_mffd(source, target, bounds=domain, min_spacing=_mffd_spacing(domain),
                    max_levels=MFFD_LEVELS)

def _point_bounds(points: FloatArray) -> Box | None:
    if points.shape[0] == 0:
        return None
    low, high = points.min(axis=0), points.max(axis=0)
    return float(low[0]), float(low[1]), float(high[0]), float(high[1])

def _mffd_spacing(domain: Box | None) -> float:
    """Cell size of the MFFD's finest level over ``domain`` (the spacing guideline samples
    are taken at, so that consecutive samples fit in a cell of that level, section 4.2)."""
    if domain is None:
        return 0.0
    side = max(domain[2] - domain[0], domain[3] - domain[1])
    return side / 2 ** (MFFD_LEVELS - 1) if side > 0.0 else 0.0

def _inlier_pairs(sampler_a: Curves, sampler_b: Curves, floor: float,
                  both_ways: bool = True) -> tuple[list[tuple[int, int]], list[bool]]:
    """Pairs a transform can be fitted on: mutual nearest neighbours under the automatic cut.

    Each curve of ``sampler_a`` (key i's, carried into key j's space) is compared (Eq. 1)
    with its ``NEIGHBOURS` nearest curves of ``b`` by centroid (and, when ``both_ways``,
    each curve of ``b`` with its nearest of ``a``); a pair whose curves are each other's
    nearest among those and whose distance is under ``automatic_threshold` of all such
    pairs is kept. No matching is solved: this
    only has to find pairs that are surely right, not every pair.
    """
    rows, columns, distances, back = knn_candidates(sampler_a, sampler_b, both_ways)
    chosen = mutual_nearest(rows, columns, distances, (len(sampler_a), len(sampler_b)))
    cut = automatic_threshold(distances[chosen], floor)
    if cut is not None:
        chosen = chosen[distances[chosen] <= cut]
    pairs = [(int(r), int(c)) for r, c in zip(rows[chosen], columns[chosen], strict=True)]
    return pairs, [bool(b) for b in back[chosen]]


def guide_warp(guides_a: Sequence[FloatArray], guides_b: Sequence[FloatArray],
                matching: GuideMatching, art_a: Sequence[FloatArray],
                art_b: Sequence[FloatArray], drawing_bounds: Box | None,
                floor: float) -> Alignment:
    """M from the matched guidelines, then refined with the sure final-art pairs.

    ``guides_a`` and ``art_a`` are key i's after the parent's similarity. The guideline pairs
    are sampled about one finest-lattice cell apart (section 4.2); each refinement round
    carries key i's art (a spread subset of it on a big layer) by M∘A, takes the sure pairs
    (``_inlier_pairs`) and fits M again on the guidelines plus those pairs' Eq. (1)
    samples, until the pairs stop changing or after ``ART_REFINE_ROUNDS` rounds.
    """
    similarity = matching.similarity
    moved_guides = move_curves(guides_a, similarity)
    domain = union_bounds(drawing_bounds, curve_bounds(move_curves(art_a, similarity)))
    guide_source, guide_target = _dense_pair_samples(
        moved_guides, guides_b, list(matching.pairs), matching.reversed.tolist(),
        _mffd_spacing(union_bounds(domain, curve_bounds(moved_guides))))
    warp = _fit_warp(guide_source, guide_target, domain)
    if not art_a or not art_b:
        return Alignment(similarity, warp)
    probe = probe_subset(len(art_a))
    whole = len(probe) == len(art_a)
    probe_a = [art_a[k] for k in probe]
    moved_sampler = Curves(probe_a).moved(similarity)
    sampler_b = Curves(art_b)
    previous: list[tuple[int, int]] | None = None
    for _ in range(ART_REFINE_ROUNDS):
        carried = Curves(carry(probe_a, similarity, warp))
        pairs, flips = _inlier_pairs(carried, sampler_b, floor, both_ways=whole)
        if len(pairs) < MIN_GUIDES or pairs == previous:
            # settled (or nothing to fit): the last probe was under the final M
            return Alignment(similarity, warp, carried if whole else None, sampler_b)
        previous = pairs
        art_source, art_target = paired_samples(moved_sampler, sampler_b, pairs, flips)
        warp = _fit_warp(np.concatenate((guide_source, art_source)),
                         np.concatenate((guide_target, art_target)), domain)
    return Alignment(similarity, warp, None, sampler_b)


def art_iterations(art_a: Sequence[FloatArray], art_b: Sequence[FloatArray],
                    bounds: Box | None, floor: float,
                    similarity: Similarity) -> Alignment:
    """``art_alignment` from the first A on: the alternation of matching and fitting."""
    warp: MFFDWarp | None = None
    probe = probe_subset(len(art_a))
    whole = len(probe) == len(art_a)
    probe_a = [art_a[k] for k in probe]
    sampler_a, sampler_b = Curves(probe_a), Curves(art_b)
    previous: list[tuple[int, int]] | None = None
    with_warp = False
    for iteration in range(ART_ITERATIONS):
        # under A alone the samples are key i's, moved (sampling commutes with similarities)
        carried = (sampler_a.moved(similarity) if warp is None
                   else Curves(carry(probe_a, similarity, warp)))
        pairs, flipped = _inlier_pairs(carried, sampler_b, floor, both_ways=whole)
        if not pairs:
            break
        if pairs == previous:
            if with_warp:  # settled under this very A and M
                return Alignment(similarity, warp, carried if whole else None, sampler_b)
            with_warp = True  # the similarity has settled: add M
        previous = pairs
        with_warp = with_warp or iteration >= ART_ITERATIONS - 2
        source, target = paired_samples(sampler_a, sampler_b, pairs, flipped)
        similarity = fit_similarity(source, target)
        if with_warp:
            warp = _fit_warp(similarity.apply(source), target, bounds)
    return Alignment(similarity, warp, None, sampler_b)
