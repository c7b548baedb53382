"""The similarity A: the closed-form fit and the guideline matching with rotation search."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dilight_review.engine.similarity import fit_similarity, match_guides
from dilight_review.engine.types import IDENTITY, Similarity

similarities = st.builds(
    Similarity,
    scale=st.floats(0.5, 2.0),
    angle=st.floats(-math.pi, math.pi),
    tx=st.floats(-2000.0, 2000.0),
    ty=st.floats(-2000.0, 2000.0),
)

#: Guidelines of a figure: a spine, a head circle, two limbs, a hip line (distinct shapes).
GUIDES = [
    np.array([[400, 200], [410, 260], [405, 330], [400, 400.0]]),
    np.array([[400, 150], [440, 150], [440, 110], [400, 110], [360, 110], [360, 150],
              [400, 150.0]]),
    np.array([[400, 240], [450, 250], [490, 280], [520, 330.0]]),
    np.array([[400, 240], [350, 260], [330, 300], [300, 310], [280, 320], [270, 340],
              [262, 372.0]]),
    np.array([[360, 400], [390, 395], [420, 398], [445, 405.0]]),
]


def angle_error(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


def assert_same(found: Similarity, expected: Similarity, tolerance: float) -> None:
    assert found.scale == pytest.approx(expected.scale, abs=tolerance)
    assert angle_error(found.angle, expected.angle) < tolerance
    assert found.tx == pytest.approx(expected.tx, abs=tolerance)
    assert found.ty == pytest.approx(expected.ty, abs=tolerance)


@settings(max_examples=100, deadline=None)
@given(similarities, st.integers(0, 2**32 - 1))
def test_the_fit_recovers_a_known_similarity_from_points(expected: Similarity,
                                                         seed: int) -> None:
    points = np.random.default_rng(seed).uniform(-300, 300, (20, 2))
    assert_same(fit_similarity(points, expected.apply(points)), expected, 1e-9)


@settings(max_examples=60, deadline=None)
@given(similarities, st.integers(0, 2**32 - 1))
def test_guides_recover_a_known_similarity_whatever_order_and_direction(
        expected: Similarity, seed: int) -> None:
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(GUIDES))
    moved = [expected.apply(GUIDES[k]) for k in order]
    moved = [points[::-1].copy() if rng.random() < 0.5 else points for points in moved]
    matching = match_guides(GUIDES, moved)
    assert_same(matching.similarity, expected, 1e-6)
    assert sorted(matching.pairs) == sorted((int(k), position)
                                            for position, k in enumerate(order))
    assert np.all(matching.distances < 1e-6)


def test_rotations_half_a_turn_away_are_found() -> None:
    for degrees in (0.0, 22.5, 67.5, 112.5, 157.5, 180.0, -135.0):
        expected = Similarity(1.3, math.radians(degrees), 50.0, -20.0)
        matching = match_guides(GUIDES, [expected.apply(points) for points in GUIDES])
        assert_same(matching.similarity, expected, 1e-6)


def test_a_rotation_step_other_than_45_degrees() -> None:
    expected = Similarity(0.8, math.radians(100.0), 0.0, 0.0)
    matching = match_guides(GUIDES, [expected.apply(points) for points in GUIDES],
                            rotation_step_deg=30.0)
    assert_same(matching.similarity, expected, 1e-6)


def test_extra_guides_on_one_side_are_left_out() -> None:
    expected = Similarity(1.1, 0.4, 10.0, 5.0)
    stray = np.array([[900, 900], [950, 920], [980, 980], [990, 1040.0]])
    matching = match_guides(GUIDES, [expected.apply(points) for points in GUIDES] + [stray])
    assert len(matching.pairs) == len(GUIDES)
    assert all(b != len(GUIDES) for _, b in matching.pairs)
    assert_same(matching.similarity, expected, 1e-6)


def test_degenerate_input_gives_a_usable_similarity() -> None:
    assert fit_similarity(np.zeros((0, 2)), np.zeros((0, 2))) == IDENTITY
    same_point = fit_similarity(np.ones((5, 2)), np.full((5, 2), 3.0))
    assert (same_point.scale, same_point.angle) == (1.0, 0.0)
    assert (same_point.tx, same_point.ty) == pytest.approx((2.0, 2.0))
    collapsed = fit_similarity(np.random.default_rng(0).normal(size=(5, 2)), np.zeros((5, 2)))
    assert collapsed.scale > 0.0 and math.isfinite(collapsed.inverse().scale)
    assert match_guides([], GUIDES).similarity == IDENTITY
    dots = [np.full((1, 2), 5.0), np.full((4, 2), 7.0)]
    result = match_guides(dots, dots)
    values = (result.similarity.scale, result.similarity.angle, result.similarity.tx,
              result.similarity.ty)
    assert all(math.isfinite(value) for value in values) and result.similarity.scale > 0


