"""Curve ids as evidence in the final-art matching, never over shape (engine.art_matching)."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from dilight_review.engine.confidence import with_likelihood_ratios
from dilight_review.engine.correspond import correspond_pair
from dilight_review.engine.types import LayerCorrespondence
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Scene
from dilight_review.scene.project import Project
from tests.engine.test_motion import drawing


def scene_of(art_a: list[np.ndarray], ids_a: list[str], art_b: list[np.ndarray],
             ids_b: list[str], labels_a: list[str] | None = None,
             labels_b: list[str] | None = None) -> Scene:
    def key(frame: int, art: list[np.ndarray], ids: list[str],
            labels: list[str] | None) -> Key:
        names = labels if labels is not None else [""] * len(ids)
        curves = tuple(Curve(curve_id, points, label=label) for curve_id, points, label
                       in zip(ids, art, names, strict=True))
        return Key(frame, "", {"art": LayerKey(curves=curves)})
    return Scene(512.0, 512.0, 24.0, (Layer("art", "art"),),
                 (key(1, art_a, ids_a, labels_a), key(9, art_b, ids_b, labels_b)))


def hline(x0: float, y: float, length: float) -> np.ndarray:
    return np.stack([np.linspace(x0, x0 + length, 4), np.full(4, y)], axis=1)


def art_layer(scene: Scene) -> LayerCorrespondence:
    return correspond_pair(scene, 0, 1, Project()).layers["art"]


def pairs_by_position(layer: LayerCorrespondence, ids_a: list[str],
                      ids_b: list[str]) -> set[tuple[int, int, bool]]:
    """The matches as ``(position in key i, position in key j, reversed)``."""
    return {(ids_a.index(m.a), ids_b.index(m.b), m.reversed) for m in layer.matches}


def crossing_strands(seed: int = 0) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Eight strokes redrawn with a little noise, and two close parallel strands that cross
    between the keys: each strand's partner is farther than the other strand (strokes 8
    and 9 of each key)."""
    rng = np.random.default_rng(seed)
    base = drawing(5, 8)
    art_a = [*base, hline(300, 420, 90), hline(300, 428, 90)]
    art_b = [*(curve + rng.normal(0.0, 2.0, curve.shape) for curve in base),
             hline(300, 424.5, 90), hline(300, 423.5, 90)]
    return art_a, art_b


STABLE = [f"s{k}" for k in range(10)]
ELSEWHERE = [f"path{4000 + k}" for k in range(10)]  # ids that say nothing


def test_kept_ids_settle_crossing_strands_that_shape_gets_wrong() -> None:
    art_a, art_b = crossing_strands()
    by_shape = pairs_by_position(art_layer(scene_of(art_a, STABLE, art_b, ELSEWHERE)),
                                 STABLE, ELSEWHERE)
    assert {(8, 9, False), (9, 8, False)} <= by_shape  # shape alone swaps the strands
    with_ids = pairs_by_position(art_layer(scene_of(art_a, STABLE, art_b, STABLE)),
                                 STABLE, STABLE)
    assert {(k, k) for k in range(10)} == {(a, b) for a, b, _ in with_ids}


def test_a_shared_id_on_a_far_stroke_does_not_force_a_match() -> None:
    art_a, art_b = crossing_strands()
    wrong = list(STABLE)
    wrong[0], wrong[5] = wrong[5], wrong[0]  # two far-apart strokes trade ids in key j
    layer = art_layer(scene_of(art_a, STABLE, art_b, wrong))
    found = pairs_by_position(layer, STABLE, wrong)
    assert {(0, 0), (5, 5)} <= {(a, b) for a, b, _ in found}  # matched by shape
    assert {(8, 8), (9, 9)} <= {(a, b) for a, b, _ in found}  # the other ids still count
    assert all(m.a != "s0" or m.b != "s0" for m in layer.matches)


@given(st.integers(0, 10_000), st.permutations(list(range(10))))
@settings(max_examples=25, deadline=None)
def test_shuffled_ids_give_exactly_the_matches_of_ids_that_say_nothing(
        seed: int, order: list[int]) -> None:
    # ids that agree with shape on more than two strokes are evidence, not a shuffle
    assume(sum(k == position for position, k in enumerate(order)) <= 2)
    art_a, art_b = crossing_strands(seed)
    shuffled = [STABLE[k] for k in order]
    with_ids = art_layer(scene_of(art_a, STABLE, art_b, shuffled))
    without = art_layer(scene_of(art_a, STABLE, art_b, ELSEWHERE))
    assert pairs_by_position(with_ids, STABLE, shuffled) == pairs_by_position(
        without, STABLE, ELSEWHERE)
    assert [m.distance for m in with_ids.matches] == [m.distance for m in without.matches]
    assert [m.confidence for m in with_ids.matches] == [m.confidence
                                                        for m in without.matches]


def confidence_by_position(layer: LayerCorrespondence, ids_a: list[str],
                           ids_b: list[str]) -> dict[tuple[int, int], float]:
    return {(ids_a.index(m.a), ids_b.index(m.b)): m.confidence for m in layer.matches}


def test_matches_against_kept_ids_come_first_in_the_doubt_order() -> None:
    art_a, art_b = crossing_strands()
    traded = list(STABLE)
    traded[0], traded[5] = traded[5], traded[0]  # two far-apart strokes trade ids in key j
    with_ids = confidence_by_position(art_layer(scene_of(art_a, STABLE, art_b, traded)),
                                      STABLE, traded)
    by_shape = confidence_by_position(art_layer(scene_of(art_a, STABLE, art_b, ELSEWHERE)),
                                      STABLE, ELSEWHERE)
    against = {(0, 0), (5, 5)}  # matched by shape, against the files' ids
    assert against <= set(with_ids) & set(by_shape)
    confirmed = [pair for pair in with_ids if pair[0] == pair[1] and pair not in against
                 and by_shape.get(pair, 0.0) > 0.99]  # ids agree and shape has no rival
    assert len(confirmed) == 6
    assert max(with_ids[pair] for pair in against) < min(with_ids[pair] for pair in confirmed)
    for pair in set(with_ids) & set(by_shape):
        confidence = with_ids[pair]
        if pair in against:
            assert confidence < by_shape[pair]
        else:
            assert confidence >= by_shape[pair]


@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20),
       st.floats(1e-3, 1e3))
def test_evidence_updates_confidence_by_its_likelihood_ratio(
        confidences: list[float], ratio: float) -> None:
    values = np.asarray(confidences)
    assert np.allclose(with_likelihood_ratios(values, np.ones_like(values)),
                       np.clip(values, 1e-12, 1 - 1e-12))
    updated = with_likelihood_ratios(values, np.full_like(values, ratio))
    assert np.all((updated >= 0.0) & (updated <= 1.0))
    inner = (values > 1e-9) & (values < 1 - 1e-9)
    odds = values[inner] / (1 - values[inner])
    assert np.allclose(updated[inner] / (1 - updated[inner]), odds * ratio, rtol=1e-6)
    order = np.argsort(values, kind="stable")
    assert np.all(np.diff(updated[order]) >= -1e-12)  # the order of equal evidence stays


NAMES = [f"stroke {k}" for k in range(10)]  # an artist's labels for the strokes


def test_kept_labels_settle_crossing_strands_when_the_ids_are_new() -> None:
    art_a, art_b = crossing_strands()
    with_labels = pairs_by_position(
        art_layer(scene_of(art_a, STABLE, art_b, ELSEWHERE, NAMES, NAMES)), STABLE, ELSEWHERE)
    assert {(k, k) for k in range(10)} == {(a, b) for a, b, _ in with_labels}


def test_labels_given_to_several_strokes_are_no_evidence() -> None:
    art_a, art_b = crossing_strands()
    repeated = ["line"] * 10
    by_shape = art_layer(scene_of(art_a, STABLE, art_b, ELSEWHERE))
    with_labels = art_layer(scene_of(art_a, STABLE, art_b, ELSEWHERE, repeated, repeated))
    assert with_labels.matches == by_shape.matches
