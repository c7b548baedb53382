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
drawings, which are the benchmark's test.

When a key pair's files keep curve ids (``art_matching.ids_trusted``), a match's ids are
evidence independent of its shape: the shape's confidence, read as odds, is multiplied by
the likelihood ratio of the match's ids (:func:`id_likelihood_ratios`), so a match that
pairs different ids against the files' own naming comes up early in the doubt order and one
the ids confirm comes later. With ids that are not evidence nothing changes. A match a
person forced gets 1.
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


def id_likelihood_ratios(prepared: PreparedLayer, rows: IntArray, columns: IntArray,
                         agreement: float) -> FloatArray:
    """How much more likely each match's names are if it is right than if it is wrong,
    ``(P,)``, for a key pair whose files keep curve ids or labels
    (``art_matching.ids_trusted``; names paired by :meth:`PreparedLayer.name_partners`).

    A curve keeps its name with chance ``agreement``; so a right match joins curves named
    alike with that chance, and a wrong one only when the right partner's name went to
    another of the ``n − 1`` other shared names: ``(1 − agreement)/(n − 1)``. With ``n`` the
    names both keys of the layer have, the ratio is ``agreement·(n − 1)/(1 − agreement)``
    for a pair named alike and ``(1 − agreement)/(1 − (1 − agreement)/(n − 1))`` for a pair
    named otherwise of which one curve has a namesake on the other side. 1 (no evidence)
    where neither has one or ``n < 2``.
    """
    ratios = np.ones(np.asarray(rows).shape[0])
    count = prepared.shared_names()
    if count < 2 or ratios.shape[0] == 0:
        return ratios
    stray = (1.0 - agreement) / (count - 1)
    alike, known = prepared.names_alike(rows, columns)
    ratios[known & ~alike] = (1.0 - agreement) / (1.0 - stray)
    ratios[alike] = agreement / stray
    return ratios


def with_likelihood_ratios(confidence: FloatArray, ratios: FloatArray) -> FloatArray:
    """Bayes' rule on odds: each confidence ``(P,)`` (a probability of being right) updated
    by the likelihood ratio ``(P,)`` of further evidence independent of the shape's."""
    probability = np.clip(np.asarray(confidence, dtype=np.float64), 1e-12, 1.0 - 1e-12)
    odds = probability / (1.0 - probability) * np.asarray(ratios, dtype=np.float64)
    return np.asarray(odds / (1.0 + odds), dtype=np.float64)


def match_confidences(prepared: PreparedLayer, rows: IntArray, columns: IntArray,
                      distances: FloatArray, rivals: FloatArray,
                      forced: BoolArray | None = None,
                      id_agreement: float | None = None) -> FloatArray:
    """Confidence ``(P,)`` in [0, 1] of matched pairs ``(rows[k], columns[k])`` of
    ``prepared`` at Eq. (1) ``distances`` with nearest ``rivals`` (``(P,)`` each, canvas
    units): :func:`calibrated` of :func:`match_evidence`, then, when the key pair's files
    keep curve ids (``id_agreement``: the chance a curve keeps its id; ``None`` when ids are
    not evidence), updated by :func:`id_likelihood_ratios`; 1 where ``forced`` ``(P,)`` (a
    person decided them)."""
    confidence = calibrated(match_evidence(prepared, rows, columns, distances, rivals))
    if id_agreement is not None:
        confidence = with_likelihood_ratios(
            confidence, id_likelihood_ratios(prepared, rows, columns, id_agreement))
    if forced is not None:
        confidence = np.where(np.asarray(forced, dtype=bool), 1.0, confidence)
    return confidence
