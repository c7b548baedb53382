"""Guideline matching (section 4.1) and the least-squares similarity A (section 4.2).

:func:`fit_similarity` is Umeyama's closed form written with complex numbers (Eq. 2):
for points ``x`` and ``y`` as ``x + iy``, with means ``μx``, ``μy`` and centred ``x̃``, ``ỹ``,
``a = Σ conj(x̃)·ỹ / Σ|x̃|²``, scale ``|a|``, angle ``arg a``, translation ``μy − a·μx``. It
minimises ``Σ |A(x_k) − y_k|²`` over all similarities without reflection.

:func:`match_guides` finds which guideline of key i goes with which of key j, in one compiled
call (:mod:`.kernels.guides`); at most :data:`MAX_SEARCH_CURVES` longest curves per side
are searched:

1. both keys' guidelines are moved so that the barycentre of their control points is the
   origin, and key i's are scaled by ``max(w_j, h_j) / max(w_i, h_i)`` (control-point
   bounding boxes);
2. for each trial rotation ``k·step`` (45° by default) of key i's normalised guides, Eq. (1)
   distances to key j's (at a common count of :data:`HYPOTHESIS_SAMPLES` samples, all
   trials in one array operation) and an unthresholded assignment (the paper's search).
   For the :data:`REFINED_TRIALS` best trials, the similarity fitted on those pairs is
   applied and the maximum-cardinality, minimum-distance matching solved again with exact
   Eq. (1), so that a rotation between two trial angles is not judged by its up to 22.5°
   error;
3. a second family of starting points does not rely on the normalisation (which one
   guideline drawn in one key only can throw far off): for pairs of long guidelines, the
   similarity carrying one onto the other (``pair_hypotheses``); its best few are refined
   the same way;
4. the best refined candidate wins: the most pairs first (without a threshold every
   candidate pairs ``min(N_i, N_j)`` guides), then the smallest total distance of its
   pairs. Totals are comparable across candidates: they are all measured in key j's
   frame and, at equal cardinality, sum the same number of terms;
5. A is fitted on the original samples of the matched pairs (Eq. 2), the samples ``p_j``
   reversed where the pair runs the other way, and the matching solved again under it
   (:data:`REFINE_ROUNDS` times at most, until it stops changing), over every curve unless the
   caller asks for the searched ones only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from dilight_review.engine.curves import SAMPLES_PER_SEGMENT, Curves, as_curves
from dilight_review.engine.distance import MIXED_TABLE_ELEMENTS
from dilight_review.engine.kernels.compiled import guides as guide_kernels
from dilight_review.engine.kernels.compiled import matching as match_kernels
from dilight_review.engine.kernels.interface import (
    DEGENERATE_SPREAD,
    MIN_SCALE,
    SEARCHED,
)
from dilight_review.engine.types import IDENTITY, Similarity

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: The paper's rotation step (section 4.1): 45°, 8 trials.
DEFAULT_ROTATION_STEP_DEG = 45.0

#: Match → fit → match again rounds for the winning candidate (each candidate gets one
#: round before they are compared). Two rounds take a trial from up to 22.5° off to the
#: fitted rotation; more seldom change a matching.
REFINE_ROUNDS = 2

#: How many of the best trial rotations (by their unrefined total distance), and of the
#: best single-pair hypotheses, are refined and compared. The true rotation is within half
#: a step of some trial; keeping two guards against a symmetric drawing whose wrong trial
#: scores well unrefined (three scored the same on the benchmark).
REFINED_TRIALS = 2

#: Single-pair hypotheses: the longest curves of each side that propose one (every pair of
#: them, both directions: 2·6·6 = 72 hypotheses), and the samples per curve that score them.
HYPOTHESIS_CURVES = 6
HYPOTHESIS_SAMPLES = 16

#: Single-pair hypotheses are scored on the matching of this many longest curves per side.
SCORING_CURVES = 12

#: Largest number of curves per side used to score the trial rotations (the longest ones).
#: Guidelines are few; when the final art stands in for them, its longest strokes carry the
#: motion and the rest would only slow the search down.
MAX_SEARCH_CURVES = 48



def fit_similarity(source: npt.ArrayLike, target: npt.ArrayLike) -> Similarity:
    """The similarity ``A`` minimising ``Σ |A(source_k) − target_k|²`` (Eq. 2), computed by
    the compiled loop every fit of A goes through (``matching.similarity_of_samples``).

    Args:
        source: points ``(N, 2)``.
        target: points ``(N, 2)``, paired with ``source`` row by row.

    Returns:
        ``A``. With no points, the identity; with all source points at one place, the
        translation between the means.
    """
    x = np.asarray(source, dtype=np.float64).reshape(-1, 2)
    y = np.asarray(target, dtype=np.float64).reshape(-1, 2)
    if x.shape != y.shape:
        raise ValueError(f"source and target differ in shape: {x.shape} vs {y.shape}")
    if x.shape[0] == 0:
        return IDENTITY
    scale, angle, tx, ty = match_kernels.similarity_of_samples(
        np.ascontiguousarray(x[:, 0] + 1j * x[:, 1]), np.ascontiguousarray(y[:, 0] + 1j * y[:, 1]),
        DEGENERATE_SPREAD, MIN_SCALE).tolist()
    return Similarity(scale, angle, tx, ty)


@dataclass(frozen=True)
class GuideMatching:
    """Which guidelines of key i go with which of key j, and the similarity between them.

    Attributes:
        pairs: ``(index in a, index in b)`` of each pair, by index in ``a``.
        distances: Eq. (1) distance of each pair after ``similarity``, canvas units, ``(P,)``.
        reversed: true where ``b``'s guideline runs the other way, ``(P,)``.
        similarity: ``A``, fitted on the pairs' samples, key i's space to key j's.
        rotation_trial: the trial angle that won, in degrees (NaN when a single-pair
            hypothesis won).
        distance_matrix: Eq. (1) between every guideline of ``a`` after ``A`` and every one
            of ``b``, ``(Na, Nb)`` (for confidences); only the searched curves when the
            final matching was limited to them.
        search_a: indices of ``a``'s curves that ``pairs`` and ``distance_matrix`` refer to
            through their position (all of them unless ``match_all`` was false).
        search_b: the same for ``b``.
    """

    pairs: tuple[tuple[int, int], ...]
    distances: FloatArray
    reversed: BoolArray
    similarity: Similarity
    rotation_trial: float
    distance_matrix: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    search_a: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    search_b: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))


def _trial_count(step_deg: float) -> int:
    """How many trial rotations a step of ``step_deg`` degrees makes: ``360/step`` rounded up."""
    return max(1, math.ceil(360.0 / step_deg - 1e-9))


def match_guides(guides_a: Sequence[FloatArray] | Curves,
                 guides_b: Sequence[FloatArray] | Curves, *,
                 rotation_step_deg: float = DEFAULT_ROTATION_STEP_DEG,
                 search_limit: int = MAX_SEARCH_CURVES,
                 match_all: bool = True) -> GuideMatching:
    """Match key i's guidelines to key j's and fit the similarity A between them, in one
    compiled call (:func:`guide_kernels.search_guides`).

    Args:
        guides_a: key i's guidelines (or control points ``(3n+1, 2)`` of each), already
            carried by the parent's similarity for a sub-layer (Eq. 4).
        guides_b: key j's guidelines.
        rotation_step_deg: the trial rotation step; ``360/step`` trials (rounded up).
        search_limit: at most this many longest curves per side score the trials.
        match_all: whether the final matching and fit use every curve (dense ``Na × Nb``);
            when false they use the searched curves only (for thousands of curves).

    Returns:
        the matching and ``A``; pair indices are into ``guides_a`` and ``guides_b``. With no
        curves on a side, no pairs and the identity.

    Raises:
        ValueError: a control point is not finite.
    """
    curves_a, curves_b = as_curves(guides_a), as_curves(guides_b)
    if not len(curves_a) or not len(curves_b):
        return GuideMatching((), np.zeros(0), np.zeros(0, dtype=bool), IDENTITY, 0.0)
    (status, fitted, angle, chosen_a, chosen_b, rows, columns, distance,
     flipped) = guide_kernels.search_guides(
        *curves_a.flat, *curves_b.flat, int(search_limit), bool(match_all),
        _trial_count(rotation_step_deg), float(rotation_step_deg), HYPOTHESIS_CURVES,
        HYPOTHESIS_SAMPLES, SCORING_CURVES,
        REFINED_TRIALS, REFINE_ROUNDS, SAMPLES_PER_SEGMENT, MIXED_TABLE_ELEMENTS,
        DEGENERATE_SPREAD, MIN_SCALE)
    if status != SEARCHED:
        raise ValueError("guideline control points and their distances must be finite")
    scale, angle_rad, tx, ty = fitted.tolist()
    pairs = tuple((int(chosen_a[r]), int(chosen_b[c]))
                  for r, c in zip(rows.tolist(), columns.tolist(), strict=True))
    return GuideMatching(pairs, distance[rows, columns], flipped[rows, columns],
                         Similarity(scale, angle_rad, tx, ty), float(angle), distance,
                         chosen_a.astype(np.intp), chosen_b.astype(np.intp))
