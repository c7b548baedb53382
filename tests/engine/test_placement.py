"""Placement (Eq. 3 and 5): exact keys for any pivots, arcs about the pivot, the hierarchy;
and the settings it reads (pivot and z precedence)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dilight_review.engine.pivots_and_depth import (
    default_pivot,
    resolved_pivot,
    resolved_z,
    span_pivots,
    span_z,
)
from dilight_review.engine.placement import (
    check_similarity,
    intermediate_similarity,
    layer_motion,
    place,
    place_blend,
    placement_rows,
)
from dilight_review.engine.types import IDENTITY, Similarity
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Scene
from dilight_review.scene.project import Project

coordinates = st.floats(-2000.0, 2000.0, allow_nan=False, allow_infinity=False)
points_2d = st.tuples(coordinates, coordinates)
similarities = st.builds(Similarity, st.floats(0.2, 5.0), st.floats(-math.pi, math.pi),
                         coordinates, coordinates)


def rotation_about(centre: tuple[float, float], angle: float, scale: float = 1.0) -> Similarity:
    """The similarity turning by ``angle`` (and scaling) about ``centre``."""
    linear = Similarity(scale, angle)
    moved = linear.apply(np.array(centre))
    return Similarity(scale, angle, centre[0] - moved[0], centre[1] - moved[1])


@given(similarities, points_2d, points_2d, st.lists(points_2d, min_size=1, max_size=20))
@settings(max_examples=200, deadline=None)
def test_keys_are_exact_whatever_the_pivots(similarity: Similarity, pivot_i: tuple[float, float],
                                            pivot_j: tuple[float, float],
                                            points: list[tuple[float, float]]) -> None:
    key_i = np.array(points)
    motion = layer_motion(similarity, pivot_i, pivot_j)
    in_j = similarity.apply(key_i)
    assert np.allclose(place(in_j, motion, 0.0), key_i, atol=1e-9, rtol=0)
    assert np.array_equal(place(in_j, motion, 1.0), in_j)
    assert motion.at(1.0) == IDENTITY


@given(similarities, similarities, points_2d, points_2d, points_2d, points_2d,
       st.lists(points_2d, min_size=1, max_size=10))
@settings(max_examples=150, deadline=None)
def test_sub_layer_keys_are_exact(parent_similarity: Similarity, own: Similarity,
                                  parent_pivot_i: tuple[float, float],
                                  parent_pivot_j: tuple[float, float],
                                  pivot_i: tuple[float, float], pivot_j: tuple[float, float],
                                  points: list[tuple[float, float]]) -> None:
    parent = layer_motion(parent_similarity, parent_pivot_i, parent_pivot_j)
    full = own.compose(parent_similarity)       # A ∘ A_p
    child = layer_motion(full, pivot_i, pivot_j, parent)
    key_i = np.array(points)
    in_j = full.apply(key_i)
    assert np.allclose(place(in_j, child, 0.0), key_i, atol=1e-8, rtol=0)
    assert np.array_equal(place(in_j, child, 1.0), in_j)
    # the child's own similarity is the stored A when the chain is consistent
    assert child.relative.scale == pytest.approx(own.scale, rel=1e-9)
    assert math.remainder(child.relative.angle - own.angle, 2 * math.pi) == pytest.approx(
        0.0, abs=1e-9)


def test_keys_stay_exact_with_an_inconsistent_parent() -> None:
    parent = layer_motion(rotation_about((5.0, 5.0), 1.0), (5.0, 5.0), (5.0, 5.0))
    # the child's stored parent similarity is not the parent's: keys must still be exact
    full = Similarity(2.0, 0.3, 4.0, -1.0).compose(Similarity(1.0, 0.2, 3.0, 3.0))
    child = layer_motion(full, (1.0, 2.0), (7.0, 3.0), parent)
    key_i = np.array([[0.0, 0.0], [10.0, 3.0]])
    assert np.allclose(place(full.apply(key_i), child, 0.0), key_i, atol=1e-9)


@given(points_2d, st.floats(-math.pi, math.pi), st.lists(points_2d, min_size=1, max_size=10),
       st.lists(st.floats(0.0, 1.0), min_size=1, max_size=10))
@settings(max_examples=150, deadline=None)
def test_pure_rotation_about_the_pivot_is_an_arc(pivot: tuple[float, float], angle: float,
                                                 points: list[tuple[float, float]],
                                                 alphas: list[float]) -> None:
    turn = rotation_about(pivot, angle)
    key_i = np.array(points)
    key_j = turn.apply(key_i)
    motion = layer_motion(turn, pivot, pivot)
    radius = np.linalg.norm(key_i - np.array(pivot), axis=1)
    for alpha in alphas:
        frame = place_blend(turn.apply(key_i), key_j, motion, alpha)
        distance = np.linalg.norm(frame - np.array(pivot), axis=1)
        assert np.allclose(distance, radius, atol=1e-8 * (1 + radius.max()), rtol=0)
        # and it is the rotation by α·angle, not a chord
        assert np.allclose(frame, rotation_about(pivot, alpha * angle).apply(key_i),
                           atol=1e-8 * (1 + radius.max()), rtol=0)


def test_the_angle_is_kept_as_the_similarity_gives_it() -> None:
    # 170° one way: the inbetween turns 85° at half time, never -95°
    turn = rotation_about((0.0, 0.0), math.radians(170))
    motion = layer_motion(turn, (0.0, 0.0), (0.0, 0.0))
    half = motion.at(0.5)
    assert math.degrees(half.angle) == pytest.approx(-85.0)  # A⁻¹ half way: -85°
    point = place(turn.apply(np.array([[1.0, 0.0]])), motion, 0.5)[0]
    assert math.degrees(math.atan2(point[1], point[0])) == pytest.approx(85.0)


@given(similarities, points_2d, points_2d, st.floats(0.0, 1.0))
@settings(max_examples=100, deadline=None)
def test_the_pivot_travels_on_a_straight_line(similarity: Similarity,
                                              pivot_i: tuple[float, float],
                                              pivot_j: tuple[float, float],
                                              alpha: float) -> None:
    moved = intermediate_similarity(similarity, pivot_i, pivot_j, alpha)
    blend_pivot = ((1 - alpha) * similarity.apply(np.array(pivot_i))
                   + alpha * np.array(pivot_j))
    expected = (1 - alpha) * np.array(pivot_i) + alpha * np.array(pivot_j)
    assert np.allclose(moved.apply(blend_pivot), expected, atol=1e-8, rtol=0)
    assert moved.scale == pytest.approx((1 - alpha) / similarity.scale + alpha)


def test_scale_and_rotation_interpolate_toward_the_identity() -> None:
    similarity = Similarity(2.0, 0.8, 10.0, -4.0)
    quarter = intermediate_similarity(similarity, (0.0, 0.0), (0.0, 0.0), 0.25)
    assert quarter.scale == pytest.approx(0.75 * 0.5 + 0.25)
    assert quarter.angle == pytest.approx(-0.75 * 0.8)


def test_bad_similarities_are_refused() -> None:
    check_similarity(Similarity(1.0, 0.0), "layer")
    for bad in (Similarity(0.0), Similarity(-1.0), Similarity(1.0, math.nan),
                Similarity(1.0, 0.0, math.inf)):
        with pytest.raises(ValueError, match="positive scale"):
            check_similarity(bad, "layer arm")


# Settings -----------------------------------------------------------------------------------


def _curve(curve_id: str, points: list[tuple[float, float]]) -> Curve:
    return Curve(curve_id, np.array(points, dtype=float))


def _scene() -> Scene:
    guides = (_curve("g", [(0, 0), (1, 0), (2, 0), (3, 0)]),)
    curves = (_curve("c", [(10, 10), (11, 10), (12, 10), (14, 10)]),)
    return Scene(200.0, 100.0, layers=(Layer("arm", "arm"), Layer("leg", "leg"),
                                       Layer("empty", "empty")),
                 keys=(Key(1, layers={"arm": LayerKey(guides=guides, curves=curves, z=2.0),
                                      "leg": LayerKey(curves=curves, pivot=(5.0, 6.0)),
                                      "empty": LayerKey()}),
                       Key(9, layers={"arm": LayerKey(curves=curves, z=-1.0)})))


def test_pivot_precedence() -> None:
    scene = _scene()
    project = Project()
    assert resolved_pivot(scene, project, 0, "arm") == (1.5, 0.0)      # guide barycentre
    assert resolved_pivot(scene, project, 1, "arm") == (11.75, 10.0)   # curve barycentre
    assert resolved_pivot(scene, project, 0, "leg") == (5.0, 6.0)      # the drawing's
    assert resolved_pivot(scene, project, 0, "empty") == (100.0, 50.0)  # canvas centre
    assert default_pivot(scene, 0, "leg") == (11.75, 10.0)
    project = project.with_key_layer_settings(1, "leg", pivot=(-3.0, 4.0))
    assert resolved_pivot(scene, project, 0, "leg") == (-3.0, 4.0)     # the project's
    with pytest.raises(IndexError):
        resolved_pivot(scene, project, 2, "leg")


def test_z_precedence() -> None:
    scene = _scene()
    project = Project()
    assert resolved_z(scene, project, 0, "arm") == 2.0
    assert resolved_z(scene, project, 1, "arm") == -1.0
    assert resolved_z(scene, project, 1, "leg") == 0.0
    project = project.with_key_layer_settings(9, "arm", z=7.5)
    assert resolved_z(scene, project, 1, "arm") == 7.5
    assert span_z(scene, project, 0, 1, "arm") == (2.0, 7.5)
    assert span_z(scene, Project(), 0, 1, "leg") == (0.0, 0.0)
    leg_scene = Scene(10, 10, layers=(Layer("leg", "leg"),),
                      keys=(Key(1, layers={"leg": LayerKey(z=3.0)}), Key(2)))
    assert span_z(leg_scene, Project(), 0, 1, "leg") == (3.0, 3.0)   # absent: the other's


def test_span_pivots_follow_the_similarity_when_missing() -> None:
    scene = _scene()
    carry = Similarity(2.0, 0.5, 3.0, 4.0)
    o_i, o_j = span_pivots(scene, Project(), 0, 1, "arm", carry)
    assert o_i == (1.5, 0.0)
    assert np.allclose(o_j, carry.apply(np.array(o_i)))
    o_i, o_j = span_pivots(scene, Project(), 0, 1, "leg", carry)     # only key i has one
    assert o_i == (5.0, 6.0) and np.allclose(o_j, carry.apply(np.array([5.0, 6.0])))
    project = Project().with_key_layer_settings(9, "arm", pivot=(1.0, 1.0))
    o_i, o_j = span_pivots(scene, project, 0, 1, "arm", carry)       # only key j has one
    assert o_j == (1.0, 1.0) and np.allclose(carry.apply(np.array(o_i)), o_j)
    project = project.with_key_layer_settings(1, "arm", pivot=(2.0, 2.0))
    assert span_pivots(scene, project, 0, 1, "arm", carry) == ((2.0, 2.0), (1.0, 1.0))


@given(st.lists(st.tuples(similarities, points_2d, points_2d), min_size=1, max_size=3),
       st.lists(st.floats(-0.5, 1.5, allow_nan=False), min_size=1, max_size=5))
@settings(max_examples=100, deadline=None)
def test_placement_rows_are_the_motions_at_each_alpha(
        chain: list[tuple[Similarity, tuple[float, float], tuple[float, float]]],
        values: list[float]) -> None:
    """placement_rows gives LayerMotion.at for every motion of a hierarchy, bit for bit."""
    motions = []
    parent = None
    for similarity, pivot_i, pivot_j in chain:
        parent = layer_motion(similarity, pivot_i, pivot_j, parent)
        motions.append(parent)
    values = [0.0, 1.0, *values]
    rows = placement_rows(motions, np.array(values))
    assert rows.shape == (len(values), len(motions), 5)
    for f, alpha in enumerate(values):
        for m, motion in enumerate(motions):
            at = motion.at(alpha)
            assert rows[f, m].tolist() == [at.scale * math.cos(at.angle),
                                           at.scale * math.sin(at.angle), at.tx, at.ty,
                                           1.0 if at == IDENTITY else 0.0]
