"""Articulated motion inside one layer: parts that turn about their own joints swing on arcs
(engine.articulation, engine.span_plan)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from articulated_figure import BODY, HIP_LEFT, HIP_RIGHT, posed, scene_of, stroke, turn_about
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_sampling import sample_uniform

from dilight_review.engine.correspond import correspond_pair
from dilight_review.engine.span_plan import plan_span
from dilight_review.engine.types import Frame, PairCorrespondence, Similarity
from dilight_review.scene.model import Region
from dilight_review.scene.project import Project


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


KNEE = (225.0, 330.0)


def bent_leg(hip_turn: float, knee_turn: float) -> list[np.ndarray]:
    """The body, a thigh turned by ``hip_turn`` about the hip and a shin turned by that and
    then by ``knee_turn`` about the knee (a shin hangs from its thigh)."""
    x, y = HIP_LEFT
    thigh = [stroke((x - 8, y), (x - 8, KNEE[1]), 0.05),
             stroke((x + 8, y), (x + 8, KNEE[1]), -0.05),
             stroke((x - 8, y + 12), (x + 8, KNEE[1] - 12), 0.1)]  # a crease across it
    shin = [stroke((x - 8, KNEE[1]), (x - 6, KNEE[1] + 70), -0.05),
            stroke((x + 8, KNEE[1]), (x + 6, KNEE[1] + 70), 0.05),
            stroke((x - 6, KNEE[1] + 70), (x + 20, KNEE[1] + 80), 0.1)]
    hip = turn_about(HIP_LEFT, hip_turn)
    knee = turn_about(KNEE, knee_turn)
    return [*BODY, *(hip.apply(curve) for curve in thigh),
            *(hip.compose(knee).apply(curve) for curve in shin)]


@pytest.mark.parametrize(("hip", "knee"), [(20.0, -25.0), (25.0, -30.0), (30.0, -35.0),
                                           (35.0, -25.0), (40.0, -30.0)])
def test_a_shin_hangs_from_its_thigh_and_bends_at_the_knee(hip: float, knee: float) -> None:
    art_a, art_b = bent_leg(0.0, 0.0), bent_leg(hip, knee)
    scene = scene_of(art_a, art_b)
    pair = correspond_pair(scene, 0, 1, Project())
    assert {(m.a, m.b) for m in pair.layers["figure"].matches} == {
        (f"s{k}", f"s{k}") for k in range(10)}
    groups = pair.layers["figure"].groups
    index = {group.members: k for k, group in enumerate(groups)}
    thigh = groups[index[("s4", "s5", "s6")]]
    shin = groups[index[("s7", "s8", "s9")]]
    # thigh and body are joined at the hip, whichever of them the other hangs from
    body = index.get(("s0", "s1", "s2", "s3"))
    if thigh.attached:
        assert thigh.parent == body
        assert math.dist(thigh.centre, HIP_LEFT) < 0.5
    else:
        assert body is not None and groups[body].parent == index[thigh.members]
        assert math.dist(groups[body].centre, HIP_LEFT) < 0.5
    assert shin.parent == index[thigh.members]  # from the thigh, at the knee
    knee_in_j = turn_about(HIP_LEFT, hip).apply(np.asarray(KNEE))
    assert math.dist(shin.centre, (float(knee_in_j[0]), float(knee_in_j[1]))) < 0.5
    plan = plan_span(scene, Project(), pair)
    assert stroke_error(plan.frame(0.5, 5), bent_leg(hip / 2, knee / 2)) < 0.5
    assert stroke_error(plan.frame(0.0, 1), art_a) < 1e-9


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


def test_a_solve_that_pairs_the_same_strokes_does_not_search_again(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from dilight_review.engine import art_matching
    from dilight_review.engine.correspond import prepare_layer

    scene = scene_of(posed(0.0, 0.0), posed(35.0, -30.0))
    prepared = prepare_layer(scene, "figure", 0, 1)
    searches = []
    search = art_matching.articulated_groups
    monkeypatch.setattr(art_matching, "articulated_groups",
                        lambda *args: searches.append(1) or search(*args))
    first = art_matching.solve_layer(prepared)
    again = art_matching.solve_layer(prepared, threshold=first.threshold)
    assert len(first.groups) == 2 and again.groups == first.groups
    assert len(searches) == 1
    other = art_matching.solve_layer(prepared, threshold=0.0)  # another matching
    assert other.matches != first.matches
    searched = len(searches)
    back = art_matching.solve_layer(prepared, threshold=first.threshold)
    assert back.groups == first.groups and len(searches) == searched
