"""interp: exact at the keys, G1 restored only where both inputs are G1, batches agree."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dilight_review.engine.interpolate import BlendBatch, g1_joints, interp

coordinates = st.floats(-1000.0, 1000.0, allow_nan=False, allow_infinity=False)
alphas = st.floats(0.0, 1.0, allow_nan=False)


@st.composite
def curve_pairs(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    segments = draw(st.integers(1, 5))
    size = 3 * segments + 1
    first = draw(st.lists(st.tuples(coordinates, coordinates), min_size=size, max_size=size))
    second = draw(st.lists(st.tuples(coordinates, coordinates), min_size=size, max_size=size))
    return np.array(first, dtype=float), np.array(second, dtype=float)


@st.composite
def smooth_curves(draw: st.DrawFn, segments: int) -> np.ndarray:
    """A curve with G1 joints: each joint's handles on one line through it."""
    points = np.array(draw(st.lists(st.tuples(coordinates, coordinates),
                                    min_size=3 * segments + 1, max_size=3 * segments + 1)))
    for joint in range(3, 3 * segments, 3):
        angle = draw(st.floats(0.0, 2 * math.pi))
        direction = np.array([math.cos(angle), math.sin(angle)])
        points[joint - 1] = points[joint] - draw(st.floats(1.0, 200.0)) * direction
        points[joint + 1] = points[joint] + draw(st.floats(1.0, 200.0)) * direction
    return points


def turn_at(points: np.ndarray, joint: int) -> float:
    """Angle between the incoming and outgoing handle directions at a joint (0 when G1)."""
    before = points[joint] - points[joint - 1]
    after = points[joint + 1] - points[joint]
    cross = before[0] * after[1] - before[1] * after[0]
    return abs(math.atan2(cross, float(before @ after)))


@given(curve_pairs())
@settings(max_examples=100, deadline=None)
def test_exact_at_the_keys(pair: tuple[np.ndarray, np.ndarray]) -> None:
    first, second = pair
    assert np.array_equal(interp(first, second, 0.0), first)
    assert np.array_equal(interp(first, second, 1.0), second)


@given(st.integers(2, 5).flatmap(lambda n: st.tuples(smooth_curves(n), smooth_curves(n))),
       st.floats(0.01, 0.99))
@settings(max_examples=100, deadline=None)
def test_g1_kept_where_both_inputs_are_g1(pair: tuple[np.ndarray, np.ndarray],
                                          alpha: float) -> None:
    first, second = pair
    joints = np.intersect1d(g1_joints(first), g1_joints(second))
    assert joints.size == (first.shape[0] - 1) // 3 - 1
    blended = interp(first, second, alpha)
    plain = (1 - alpha) * first + alpha * second
    for joint in joints:
        if np.linalg.norm(plain[joint + 1] - plain[joint - 1]) < 1e-6:
            continue
        assert turn_at(blended, int(joint)) < 1e-7
        # the joint itself and the handle lengths stay
        assert np.array_equal(blended[joint], plain[joint])
        for handle in (joint - 1, joint + 1):
            assert np.linalg.norm(blended[handle] - blended[joint]) == pytest.approx(
                np.linalg.norm(plain[handle] - plain[joint]), rel=1e-9, abs=1e-9)


def test_nearly_g1_inputs_keep_their_own_angle() -> None:
    # joint 3 is G1 only within the tolerance (about 0.1°): blending the curve with itself,
    # or going toward another curve, must not wobble it
    nearly = np.array([[0, 0], [0, 0], [0.00390625, 3.0], [0, 1], [0, 0], [0, 0], [0, 0]])
    assert g1_joints(nearly).tolist() == [3]
    for alpha in (1e-9, 0.25, 0.5, 0.999):
        assert np.allclose(interp(nearly, nearly, alpha), nearly, atol=1e-12, rtol=0)
    other = nearly * 2.0 + 1.0
    assert np.allclose(interp(nearly, other, 1e-9), nearly, atol=1e-6, rtol=0)
    assert np.allclose(interp(nearly, other, 1 - 1e-9), other, atol=1e-6, rtol=0)


def test_a_corner_in_either_input_is_left_alone() -> None:
    smooth = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0], [6, 0]], dtype=float)
    corner = np.array([[0, 0], [1, 1], [2, 2], [3, 3], [4, 2], [5, 1], [6, 0]], dtype=float)
    assert g1_joints(smooth).tolist() == [3]
    assert g1_joints(corner).tolist() == []
    blended = interp(smooth, corner, 0.5)
    assert np.array_equal(blended, 0.5 * smooth + 0.5 * corner)


def test_g1_correction_is_the_paper_formula() -> None:
    first = np.array([[0, 0], [0, 1], [1, 2], [2, 2], [3, 2], [4, 1], [4, 0]], dtype=float)
    second = np.array([[0, 0], [0, 1], [1, 3], [2, 2], [3, 1], [4, 1], [4, 0]], dtype=float)
    assert g1_joints(first).tolist() == [3] and g1_joints(second).tolist() == [3]
    blended = interp(first, second, 0.3)
    plain = 0.7 * first + 0.3 * second
    p, q, r = plain[2], plain[3], plain[4]
    u, v, d = p - q, r - q, r - p
    assert np.allclose(blended[2], q - np.linalg.norm(u) / np.linalg.norm(d) * d)
    assert np.allclose(blended[4], q + np.linalg.norm(v) / np.linalg.norm(d) * d)


def test_closed_loops_keep_g1_at_their_start() -> None:
    def circle(radius: float) -> np.ndarray:
        k = 4 * (math.sqrt(2) - 1) / 3 * radius
        return np.array([[radius, 0], [radius, k], [k, radius], [0, radius], [-k, radius],
                         [-radius, k], [-radius, 0], [-radius, -k], [-k, -radius],
                         [0, -radius], [k, -radius], [radius, -k], [radius, 0]], dtype=float)

    first, second = circle(1.0), circle(3.0)
    second[1] += [0.5, 0.0]       # bend the handle after the start: not G1 there any more
    assert 0 not in g1_joints(second, closed=True)
    third = circle(3.0) @ np.array([[1.0, 0.2], [0.0, 1.0]])  # sheared, still G1 everywhere
    assert 0 in g1_joints(first, closed=True) and 0 in g1_joints(third, closed=True)
    blended = interp(first, third, 0.5, closed=True)
    before, after = blended[0] - blended[-2], blended[1] - blended[0]
    assert abs(before[0] * after[1] - before[1] * after[0]) < 1e-9


def test_shapes_must_agree() -> None:
    with pytest.raises(ValueError):
        interp(np.zeros((4, 2)), np.zeros((7, 2)), 0.5)


def test_degenerate_handles_give_no_nan() -> None:
    point = np.zeros((7, 2))
    line = np.array([[0, 0], [0, 0], [1, 0], [1, 0], [1, 0], [2, 0], [2, 0]], dtype=float)
    for alpha in (0.0, 0.3, 0.5, 1.0):
        assert np.all(np.isfinite(interp(point, line, alpha)))
        assert np.all(np.isfinite(interp(line, line, alpha, closed=True)))


@given(st.lists(st.integers(1, 5).flatmap(lambda n: st.tuples(smooth_curves(n),
                                                               smooth_curves(n))),
                min_size=1, max_size=5), st.floats(0.0, 1.0))
@settings(max_examples=50, deadline=None)
def test_batch_equals_one_by_one(pairs: list[tuple[np.ndarray, np.ndarray]],
                                 alpha: float) -> None:
    batch = BlendBatch([(first, second, False) for first, second in pairs])
    assert len(batch) == len(pairs)
    for result, (first, second) in zip(batch.at(alpha), pairs, strict=True):
        assert np.allclose(result, interp(first, second, alpha), atol=1e-9, rtol=0)


@given(st.lists(curve_pairs(), min_size=1, max_size=4), st.lists(alphas, min_size=1, max_size=6),
       st.lists(st.booleans(), min_size=4, max_size=4))
@settings(max_examples=60, deadline=None)
def test_frames_at_once_equal_one_by_one(pairs: list[tuple[np.ndarray, np.ndarray]],
                                         values: list[float], closed: list[bool]) -> None:
    """blended_many: each frame is blended() at its α (exact at 0 and 1), then placed."""
    batch = BlendBatch([(first, second, flag) for (first, second), flag
                        in zip(pairs, closed, strict=False)])
    values = [0.0, 1.0, *values]
    count = batch.point_count
    groups = np.zeros(count, dtype=np.intp)
    identity = np.tile([1.0, 0.0, 0.0, 0.0, 1.0], (len(values), 1, 1))
    together = batch.blended_many(np.array(values), groups, identity)
    for frame, alpha in zip(together, values, strict=True):
        one = batch.blended(alpha)
        if alpha in (0.0, 1.0):
            assert np.array_equal(frame, one)
        else:
            np.testing.assert_allclose(frame, one, rtol=0, atol=1e-9)
    turn = np.tile([0.0, 2.0, 5.0, -3.0, 0.0], (len(values), 1, 1))  # scale 2, 90°
    moved = batch.blended_many(np.array(values), groups, turn)
    expected = np.stack((-2.0 * together[..., 1] + 5.0, 2.0 * together[..., 0] - 3.0), axis=-1)
    np.testing.assert_allclose(moved, expected, rtol=0, atol=1e-9)
