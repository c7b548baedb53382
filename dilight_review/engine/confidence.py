"""How sure the final-art matching is of each match: the reviewer's doubt order
(``docs/architecture.md``, ``docs/confidence.md``).

A match ``(a, b)`` (``a`` of key i carried by M∘A∘A_p, ``b`` of key j, Eq. (1) distance
``d``, distance floor ``f``) is judged by three pieces of evidence, each unitless
(:data:`EVIDENCE`, :func:`match_evidence`):

* ``rival_gap``: ``(alt − d) / (max(alt, d) + f)`` in [−1, 1], ``alt`` the smallest Eq. (1)
  distance of ``a`` to another curve of key j or of ``b`` to another curve of key i
  (forbidden pairs left out, whatever the threshold); 1 without a rival. It is negative
  exactly when the round trip i→j→i fails: ``a``'s nearest curve of key j is not ``b``, or
  ``b``'s nearest of key i is not ``a``;
* ``length_change``: ``|log((ℓ_b + f) / (ℓ_a + f))|``, ``ℓ`` the arc lengths (``a``'s after
  M∘A∘A_p): a stroke keeps its length from one key to the next much better than two
  different strokes share one;
* ``residual``: ``log((d + f) / (s + f))`` with ``s = (ℓ_a + ℓ_b) / 2``: the distance left
  after the local transform M∘A∘A_p as a share of the strokes' own size (a residual that a
  long contour shrugs off is a different stroke for a short one).

The confidence is the product of two logistic factors (:func:`calibrated`)::

    P(right) = σ(w_gap · rival_gap + c_gap)
             · σ(w_length · length_change + w_residual · residual + c_stroke)

the first "no rival is as close", the second "the partner is the same stroke"; a small
residual cannot make up for a rival as close (two tracings of one stroke a noise apart),
nor a clear lead for a partner of another length. Each weight is held to its evidence's
sense (:data:`EVIDENCE_SENSE`), so the confidence is monotone in every piece of evidence.
:data:`WEIGHTS` and :data:`BIASES` are fitted by maximum likelihood on generated scenes
with injected wrong matches only (``python -m benchmarks.doubt --fit``:
``benchmarks.scenes``, seeds 2000–2002, three motions; the automatic threshold's own
errors, a 100 % threshold's forced pairs of strokes only one key has, swapped partners of
neighbouring matches, strokes traced twice), never on the bundled samples or artists'
drawings, which are the benchmark's test. A match a person forced gets 1.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from dilight_review.engine.prepared import PreparedLayer

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: The evidence behind a match's confidence, the columns of :func:`match_evidence`.
EVIDENCE = ("rival_gap", "length_change", "residual")

#: +1 for evidence that speaks for a match, −1 against: the sign each weight is held to.
EVIDENCE_SENSE = (1, -1, -1)

#: Weights of :data:`EVIDENCE` (the first in the rival factor, the others in the stroke
#: factor) and the two factors' biases ``(c_gap, c_stroke)``, printed by
#: ``python -m benchmarks.doubt --fit`` (module docstring).
WEIGHTS = (7.004, -3.835, -2.801)
BIASES = (0.042, -0.478)


def match_evidence(prepared: PreparedLayer, rows: IntArray, columns: IntArray,
                   distances: FloatArray, rivals: FloatArray) -> FloatArray:
    """The evidence ``(P, 3)`` (columns :data:`EVIDENCE`, module docstring) for matched pairs
    ``(rows[k], columns[k])`` of ``prepared`` at Eq. (1) ``distances`` with nearest
    ``rivals`` (``(P,)`` each, canvas units; an infinite rival: none)."""
    rows = np.asarray(rows, dtype=np.intp)
    columns = np.asarray(columns, dtype=np.intp)
    distance = np.asarray(distances, dtype=np.float64)
    rival = np.asarray(rivals, dtype=np.float64)
    floor = max(float(prepared.floor), 1e-12)
    evidence = np.zeros((rows.shape[0], len(EVIDENCE)))
    if rows.shape[0] == 0:
        return evidence
    finite = np.isfinite(rival)
    known = np.where(finite, rival, 0.0)
    evidence[:, 0] = np.where(finite, (known - distance) / (np.maximum(known, distance) + floor),
                              1.0)
    length_a = prepared.art_a.lengths()[rows]
    length_b = prepared.art_b.lengths()[columns]
    evidence[:, 1] = np.abs(np.log((length_b + floor) / (length_a + floor)))
    evidence[:, 2] = np.log((distance + floor) / (0.5 * (length_a + length_b) + floor))
    return evidence


def _sigmoid(score: FloatArray) -> FloatArray:
    """The logistic function of ``score`` (any shape), in [0, 1] without overflow."""
    return np.asarray(0.5 * (1.0 + np.tanh(0.5 * score)), dtype=np.float64)


def calibrated(evidence: FloatArray, weights: Sequence[float] = WEIGHTS,
               biases: Sequence[float] = BIASES) -> FloatArray:
    """The confidence ``(P,)`` in [0, 1] of matches with ``evidence`` ``(P, 3)``
    (:func:`match_evidence`): the rival factor times the stroke factor (module docstring),
    the share of such matches that were right on the generated scenes it was fitted on.
    ``weights`` ``(3,)`` and ``biases`` ``(2,)``: the fitted ones unless a fit tries others."""
    values = np.asarray(evidence, dtype=np.float64).reshape(-1, len(EVIDENCE))
    weight = np.asarray(weights, dtype=np.float64)
    rival = _sigmoid(weight[0] * values[:, 0] + biases[0])
    stroke = _sigmoid(values[:, 1:] @ weight[1:] + biases[1])
    return np.asarray(rival * stroke, dtype=np.float64)


def match_confidences(prepared: PreparedLayer, rows: IntArray, columns: IntArray,
                      distances: FloatArray, rivals: FloatArray,
                      forced: BoolArray | None = None) -> FloatArray:
    """Confidence ``(P,)`` in [0, 1] of matched pairs ``(rows[k], columns[k])`` of
    ``prepared`` at Eq. (1) ``distances`` with nearest ``rivals`` (``(P,)`` each, canvas
    units): :func:`calibrated` of :func:`match_evidence`; 1 where ``forced`` ``(P,)`` (a
    person decided them)."""
    confidence = calibrated(match_evidence(prepared, rows, columns, distances, rivals))
    if forced is not None:
        confidence = np.where(np.asarray(forced, dtype=bool), 1.0, confidence)
    return confidence
