"""Regions: contour loops, matched regions with unmatched runs, closure, colours."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from dilight_review.engine.bezier import line_to_cubic
from dilight_review.engine.equalise import equalise_many
from dilight_review.engine.interpolate import interp
from dilight_review.engine.regions import (
    AnchorPair,
    blend_colour,
    blend_value,
    contour_loops,
    join_pieces,
    parse_colour,
    plan_regions,
    region_loops,
)
from dilight_review.engine.types import IDENTITY, Similarity
from dilight_review.scene.model import Curve, LayerKey, Region


def polyline(points: list[tuple[float, float]]) -> np.ndarray:
    parts = [np.asarray(points[0], dtype=float)[None]]
    for start, end in itertools.pairwise(points):
        parts.append(line_to_cubic(start, end)[1:])
    return np.concatenate(parts)


def curve(curve_id: str, points: list[tuple[float, float]], closed: bool = False) -> Curve:
    return Curve(curve_id, polyline(points), closed=closed)


def dense(points: np.ndarray, count: int = 200) -> np.ndarray:
    segments = (points.shape[0] - 1) // 3
    u = np.linspace(0.0, 1.0, count)[:, None]
    out = [points[:1]]
    for k in range(segments):
        p0, p1, p2, p3 = points[3 * k:3 * k + 4]
        out.append((1 - u) ** 3 * p0 + 3 * (1 - u) ** 2 * u * p1 + 3 * (1 - u) * u * u * p2
                   + u ** 3 * p3)
    return np.concatenate(out)


def same_outline(first: np.ndarray, second: np.ndarray, tolerance: float = 0.05) -> bool:
    a, b = dense(first), dense(second)
    return bool(cKDTree(b).query(a)[0].max() < tolerance
                and cKDTree(a).query(b)[0].max() < tolerance)


def anchors_for(pairs: list[tuple[Curve, Curve]], carry: Similarity) -> dict:
    """Equalised anchors for matched curves, as the inbetweening engine makes them."""
    results = equalise_many([(carry.apply(a.points), b.points) for a, b in pairs],
                            [a.closed and b.closed for a, b in pairs])
    return {(a.id, b.id): AnchorPair(result.a, result.b, result.b_reversed)
            for (a, b), result in zip(pairs, results, strict=True)}


def test_open_curves_chain_into_one_loop_closed_by_a_line() -> None:
    bottom = curve("bottom", [(0, 0), (10, 0)])
    right = curve("right", [(10, 10), (10, 0)])        # stored the wrong way round
    top = curve("top", [(10, 10), (0, 10)])
    layer = LayerKey(curves=(bottom, right, top))
    region = Region("r", ("bottom", "right", "top", "missing"))
    loops = contour_loops(layer, region)
    assert len(loops) == 1
    assert [piece.curve_id for piece in loops[0]] == ["bottom", "right", "top"]
    assert [piece.flipped for piece in loops[0]] == [False, True, False]
    (path,) = region_loops(layer, region)
    assert np.array_equal(path[0], path[-1])
    square = polyline([(0, 0), (10, 0), (10, 10), (0, 10), (0, 0)])
    assert same_outline(path, square, 1e-9)


def test_a_closed_curve_is_a_loop_of_its_own() -> None:
    ring = curve("ring", [(0, 0), (4, 0), (4, 4), (0, 4), (0, 0)], closed=True)
    hole = curve("hole", [(1, 1), (2, 1), (2, 2)], closed=True)   # closed but not explicit
    layer = LayerKey(curves=(ring, hole))
    loops = region_loops(layer, Region("r", ("ring", "hole")))
    assert len(loops) == 2
    assert all(np.array_equal(loop[0], loop[-1]) for loop in loops)
    assert loops[1].shape[0] == hole.points.shape[0] + 3   # the closing line was added


def test_join_pieces_bridges_and_hits_the_ends_exactly() -> None:
    start, end = np.array([0.0, 0.0]), np.array([5.0, 5.0])
    assert join_pieces(start, [], start).shape == (1, 2)
    joined = join_pieces(start, [polyline([(1, 0), (2, 0)])], end)
    assert np.array_equal(joined[0], start) and np.array_equal(joined[-1], end)
    assert joined.shape == (10, 2)     # bridge, piece, bridge


def _square_regions(carry: Similarity) -> tuple:
    bottom = curve("bottom", [(0, 0), (10, 0)])
    right = curve("right", [(10, 0), (10, 10)])
    top = curve("top", [(10, 10), (0, 10)])
    key_i = LayerKey(curves=(bottom, right, top),
                     regions=(Region("r", ("bottom", "right", "top"), fill="#ff0000"),))
    # key j: the right side is gone, bottom runs straight into a diagonal
    bottom_j = curve("b2", [(0, 0), (12, 0)])
    diagonal = curve("d2", [(12, 0), (0, 12)])
    key_j = LayerKey(curves=(bottom_j, diagonal),
                     regions=(Region("s", ("b2", "d2"), fill="#00ff00"),))
    anchors = anchors_for([(bottom, bottom_j), (top, diagonal)], carry)
    return key_i, key_j, anchors


@pytest.mark.parametrize("carry", [IDENTITY, Similarity(1.5, 0.4, 20.0, -3.0)])
def test_region_with_unmatched_runs_stays_closed(carry: Similarity) -> None:
    key_i, key_j, anchors = _square_regions(carry)
    (blend,) = plan_regions([(key_i.regions[0], key_j.regions[0])], key_i, key_j, carry,
                            anchors)
    assert len(blend.loops) == 1
    loop_a, loop_b = blend.loops[0]
    assert loop_a.shape == loop_b.shape
    for alpha in np.linspace(0.0, 1.0, 11):
        path = interp(loop_a, loop_b, float(alpha), closed=True)
        assert np.all(np.isfinite(path))
        assert np.array_equal(path[0], path[-1])
    # at the keys the loops are the keys' outlines
    assert same_outline(loop_a, carry.apply(region_loops(key_i, key_i.regions[0])[0]), 1e-6)
    assert same_outline(loop_b, region_loops(key_j, key_j.regions[0])[0], 1e-6)


def test_the_vanishing_side_shrinks_to_the_junction() -> None:
    key_i, key_j, anchors = _square_regions(IDENTITY)
    (blend,) = plan_regions([(key_i.regions[0], key_j.regions[0])], key_i, key_j, IDENTITY,
                            anchors)
    loop_a, loop_b = blend.loops[0]
    # the points of key j that come from key i's right side all sit at the junction (12, 0)
    on_right = np.isclose(loop_a[:, 0], 10.0) & (loop_a[:, 1] > 1e-9) & (loop_a[:, 1] < 10.0)
    assert on_right.any()
    assert np.allclose(loop_b[on_right], [12.0, 0.0])


def test_loops_without_anchors_pair_as_closed_curves() -> None:
    ring_i = curve("ring", [(0, 0), (4, 0), (4, 4), (0, 4), (0, 0)], closed=True)
    ring_j = curve("other", [(6, 6), (6, 1), (1, 1), (1, 6), (6, 6)], closed=True)
    key_i = LayerKey(curves=(ring_i,), regions=(Region("r", ("ring",)),))
    key_j = LayerKey(curves=(ring_j,), regions=(Region("s", ("other",)),))
    (blend,) = plan_regions([(key_i.regions[0], key_j.regions[0])], key_i, key_j, IDENTITY, {})
    loop_a, loop_b = blend.loops[0]
    assert loop_a.shape == loop_b.shape
    middle = interp(loop_a, loop_b, 0.5, closed=True)
    assert np.array_equal(middle[0], middle[-1])
    # corners meet corners: the middle is the square between the two
    assert same_outline(middle, polyline([(0.5, 0.5), (5, 0.5), (5, 5), (0.5, 5), (0.5, 0.5)]),
                        1e-6)


def test_a_hole_that_disappears_shrinks_to_a_point() -> None:
    ring = curve("ring", [(0, 0), (9, 0), (9, 9), (0, 9), (0, 0)], closed=True)
    hole = curve("hole", [(3, 3), (6, 3), (6, 6), (3, 6), (3, 3)], closed=True)
    key_i = LayerKey(curves=(ring, hole), regions=(Region("r", ("ring", "hole")),))
    key_j = LayerKey(curves=(ring,), regions=(Region("r", ("ring",)),))
    anchors = anchors_for([(ring, ring)], IDENTITY)
    (blend,) = plan_regions([(key_i.regions[0], key_j.regions[0])], key_i, key_j, IDENTITY,
                            anchors)
    assert len(blend.loops) == 2
    hole_a, hole_b = blend.loops[1]
    assert same_outline(hole_a, hole.points, 1e-9)
    assert np.allclose(hole_b, hole_b[0]) and np.allclose(hole_b[0], hole.points.mean(axis=0))


def test_degenerate_contours_give_no_nan() -> None:
    dot = Curve("dot", np.array([[3.0, 3.0]]))
    flat = Curve("flat", np.zeros((4, 2)))
    key_i = LayerKey(curves=(dot, flat), regions=(Region("r", ("dot", "flat")),))
    key_j = LayerKey(curves=(flat,), regions=(Region("s", ("flat",)),))
    anchors = anchors_for([(flat, flat)], IDENTITY)
    (blend,) = plan_regions([(key_i.regions[0], key_j.regions[0])], key_i, key_j, IDENTITY,
                            anchors)
    for loop_a, loop_b in blend.loops:
        for alpha in (0.0, 0.5, 1.0):
            path = interp(loop_a, loop_b, alpha, closed=True)
            assert np.all(np.isfinite(path)) and np.array_equal(path[0], path[-1])
    assert region_loops(LayerKey(), Region("none", ("x",))) == []


def test_colours_blend_in_linear_light() -> None:
    assert blend_colour("#ff0000", "#00ff00", 0.0) == "#ff0000"
    assert blend_colour("#ff0000", "#00ff00", 1.0) == "#00ff00"
    assert blend_colour("#000000", "#ffffff", 0.5) == "#bcbcbc"   # linear 0.5 → sRGB 188
    assert blend_colour("#abc", "#abc", 0.3) == "#abc"
    assert blend_colour("red", "#00ff00", 0.4) == "red"            # unreadable: switch
    assert blend_colour("red", "#00ff00", 0.6) == "#00ff00"
    assert parse_colour("#AbC") == (0xAA, 0xBB, 0xCC)
    assert parse_colour("#12345") is None


@given(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255), st.floats(0.0, 1.0))
@settings(max_examples=100, deadline=None)
def test_colour_blends_stay_between_their_ends(r: int, g: int, b: int, alpha: float) -> None:
    colour = f"#{r:02x}{g:02x}{b:02x}"
    mixed = parse_colour(blend_colour(colour, "#808080", alpha))
    assert mixed is not None
    for channel, end in zip(mixed, (r, g, b), strict=True):
        assert min(end, 128) - 1 <= channel <= max(end, 128) + 1


def test_blend_value_is_exact_at_the_ends() -> None:
    assert blend_value(0.1, 0.7, 0.0) == 0.1
    assert blend_value(0.1, 0.7, 1.0) == 0.7
    assert blend_value(0.0, 1.0, 0.25) == 0.25
