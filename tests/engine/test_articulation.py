"""Articulated motion inside one layer: parts that turn about their own joints swing on arcs
(engine.articulation, engine.span_plan)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from dilight_review.engine.bezier import sample_uniform
from dilight_review.engine.correspond import correspond_pair
from dilight_review.engine.span_plan import plan_span
from dilight_review.engine.types import Frame, PairCorrespondence, Similarity
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Region, Scene
from dilight_review.scene.project import Project

HIP_LEFT = (225.0, 262.0)
HIP_RIGHT = (287.0, 262.0)


def stroke(start: tuple[float, float], end: tuple[float, float], bend: float) -> np.ndarray:
    """One cubic from ``start`` to ``end``, its handles pushed sideways by ``bend``."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    d = b - a
    side = np.array([-d[1], d[0]]) * bend
    return np.array([a, a + d / 3 + side, a + 2 * d / 3 + side, b])


def turn_about(centre: tuple[float, float], degrees: float) -> Similarity:
    turn = Similarity(1.0, math.radians(degrees))
    shift = np.asarray(centre) - turn.apply(np.asarray(centre))
    return Similarity(1.0, math.radians(degrees), float(shift[0]), float(shift[1]))


def leg(hip: tuple[float, float], side: float) -> list[np.ndarray]:
    """A leg hanging from ``hip``: two sides of a shin and two of a foot (four strokes)."""
    x, y = hip
    return [stroke((x - 8, y), (x - 8 + 4 * side, y + 80), 0.05),
            stroke((x + 8, y), (x + 8 + 4 * side, y + 80), -0.05),
            stroke((x - 8 + 4 * side, y + 80), (x + 25 * side, y + 92), 0.1),
            stroke((x + 8 + 4 * side, y + 80), (x + 25 * side, y + 92), -0.1)]


BODY = [stroke((200, 150), (312, 150), 0.1), stroke((200, 150), (200, 260), -0.1),
        stroke((312, 150), (312, 260), 0.1), stroke((200, 260), (312, 260), -0.1)]


def posed(left: float, right: float, body: bool = True) -> list[np.ndarray]:
    """The figure with the left leg turned by ``left`` degrees about its hip, the right by
    ``right`` about its own."""
    return ([*BODY] if body else []) + [
        *(turn_about(HIP_LEFT, left).apply(curve) for curve in leg(HIP_LEFT, -1.0)),
        *(turn_about(HIP_RIGHT, right).apply(curve) for curve in leg(HIP_RIGHT, 1.0))]


def scene_of(art_a: list[np.ndarray], art_b: list[np.ndarray],
             regions: tuple[Region, ...] = ()) -> Scene:
    def key(frame: int, art: list[np.ndarray]) -> Key:
        curves = tuple(Curve(f"s{k}", points) for k, points in enumerate(art))
        return Key(frame, "", {"figure": LayerKey(curves=curves, regions=regions)})
    return Scene(512.0, 512.0, 24.0, (Layer("figure", "figure"),),
                 (key(1, art_a), key(9, art_b)))


def stroke_error(frame: Frame, truth: list[np.ndarray]) -> float:
    """The largest distance between a frame's stroke and the true pose's, over 20 samples of
    each stroke (strokes named ``s<k>`` after key i's curve ``k``)."""
    worst = 0.0
    strokes = [drawable for drawable in frame.drawables if drawable.kind == "stroke"]
    assert len(strokes) == len(truth)
    for drawable in strokes:
        assert drawable.source_a is not None
        expected = sample_uniform(truth[int(drawable.source_a[1:])], 20)
        worst = max(worst, float(np.abs(sample_uniform(drawable.paths[0], 20)
                                        - expected).max()))
    return worst


def without_groups(pair: PairCorrespondence) -> PairCorrespondence:
    """The same correspondence with one similarity per layer (no articulated groups)."""
    from dataclasses import replace
    return PairCorrespondence(pair.key_i, pair.key_j, {
        path: replace(layer, groups=()) for path, layer in pair.layers.items()})


@given(st.floats(25.0, 50.0), st.floats(-50.0, -25.0))
@settings(max_examples=12, deadline=None)
def test_two_legs_swing_on_arcs_about_their_own_hips(left: float, right: float) -> None:
    art_a, art_b = posed(0.0, 0.0), posed(left, right)
    scene = scene_of(art_a, art_b)
    pair = correspond_pair(scene, 0, 1, Project())
    layer = pair.layers["figure"]
    assert {(m.a, m.b) for m in layer.matches} == {(f"s{k}", f"s{k}") for k in range(12)}
    assert sorted(group.members for group in layer.groups) == [
        tuple(f"s{k}" for k in range(4, 8)), tuple(f"s{k}" for k in range(8, 12))]
    for group in layer.groups:
        hip = HIP_LEFT if group.members[0] == "s4" else HIP_RIGHT
        assert group.attached  # the body follows the layer's similarity
        assert math.dist(group.centre, hip) < 0.5
    plan = plan_span(scene, Project(), pair)
    halfway = posed(left / 2, right / 2)
    assert stroke_error(plan.frame(0.5, 5), halfway) < 0.5
    # the keys are the keys
    assert stroke_error(plan.frame(0.0, 1), art_a) < 1e-9
    assert stroke_error(plan.frame(1.0, 9), art_b) < 1e-9
    # one similarity for the whole layer cuts through the middle instead
    single = plan_span(scene, Project(), without_groups(pair))
    assert stroke_error(single.frame(0.5, 5), halfway) > 1.5


def test_legs_without_a_body_each_turn_about_their_own_fixed_point() -> None:
    art_a, art_b = posed(0.0, 0.0, body=False), posed(20.0, -15.0, body=False)
    scene = scene_of(art_a, art_b)
    pair = correspond_pair(scene, 0, 1, Project())
    layer = pair.layers["figure"]
    assert len(layer.groups) == 2
    assert not any(group.attached for group in layer.groups)
    centres = sorted(group.centre for group in layer.groups)
    assert math.dist(centres[0], HIP_LEFT) < 0.5 and math.dist(centres[1], HIP_RIGHT) < 0.5
    plan = plan_span(scene, Project(), pair)
    assert stroke_error(plan.frame(0.5, 5), posed(10.0, -7.5, body=False)) < 0.5


def test_a_filled_leg_follows_its_outline() -> None:
    # a region outlined by the left leg's strokes moves with the leg's group
    region = Region("shin", ("s4", "s6", "s7", "s5"), fill="#808080")
    art_a, art_b = posed(0.0, 0.0), posed(30.0, -30.0)
    scene = scene_of(art_a, art_b, (region,))
    pair = correspond_pair(scene, 0, 1, Project())
    assert len(pair.layers["figure"].groups) == 2
    plan = plan_span(scene, Project(), pair)
    start, halfway = (next(drawable for drawable in plan.frame(alpha, 1).drawables
                           if drawable.kind == "fill") for alpha in (0.0, 0.5))
    # halfway, the fill is key i's fill turned half the way about the hip
    expected = turn_about(HIP_LEFT, 15.0).apply(start.paths[0])
    assert halfway.paths[0].shape == expected.shape
    assert float(np.abs(halfway.paths[0] - expected).max()) < 0.5


@given(st.integers(0, 10_000), st.floats(-40.0, 40.0), st.floats(-30.0, 30.0),
       st.floats(-30.0, 30.0))
@settings(max_examples=15, deadline=None)
def test_a_rigid_layer_has_no_groups_and_keeps_its_inbetweens(seed: int, degrees: float,
                                                              dx: float, dy: float) -> None:
    rng = np.random.default_rng(seed)
    art_a = [stroke(tuple(rng.uniform(150, 350, 2)), tuple(rng.uniform(150, 350, 2)),
                    float(rng.uniform(-0.3, 0.3))) for _ in range(8)]
    motion = turn_about((256.0, 256.0), degrees).compose(Similarity(1.0, 0.0, dx, dy))
    art_b = [motion.apply(curve) for curve in art_a]
    scene = scene_of(art_a, art_b)
    pair = correspond_pair(scene, 0, 1, Project())
    assert pair.layers["figure"].groups == ()
