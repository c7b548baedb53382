"""Inbetween frames: exact keys, spans and whole scenes, policies, z order, hierarchy, hidden
layers, guides, degenerate drawings."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dilight_review.engine.bezier import line_to_cubic
from dilight_review.engine.inbetween import key_frame, plan_span, scene_frames, span_frames
from dilight_review.engine.types import (
    Frame,
    LayerCorrespondence,
    Match,
    PairCorrespondence,
    RegionMatch,
    Similarity,
)
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Region, Scene
from dilight_review.scene.project import Project


def polyline(points: list[tuple[float, float]]) -> np.ndarray:
    parts = [np.asarray(points[0], dtype=float)[None]]
    for start, end in itertools.pairwise(points):
        parts.append(line_to_cubic(start, end)[1:])
    return np.concatenate(parts)


def rotation_about(centre: tuple[float, float], angle: float, scale: float = 1.0) -> Similarity:
    linear = Similarity(scale, angle)
    moved = linear.apply(np.array(centre))
    return Similarity(scale, angle, centre[0] - moved[0], centre[1] - moved[1])


def moved_curve(curve: Curve, similarity: Similarity) -> Curve:
    return curve.with_points(similarity.apply(curve.points))


def strokes(frame: Frame, layer: str | None = None) -> dict[str, np.ndarray]:
    """Stroke geometry by source id (key j's id where present, else key i's)."""
    return {(d.source_b or d.source_a or ""): d.paths[0] for d in frame.drawables
            if d.kind == "stroke" and not d.guide and (layer is None or d.layer == layer)}


def all_finite(frames: list[Frame]) -> bool:
    return all(np.all(np.isfinite(path)) for frame in frames for d in frame.drawables
               for path in d.paths)


def same_drawing(frame: Frame, expected: Frame) -> None:
    """Two frames paint the same things, points to 1e-9."""
    assert len(frame.drawables) == len(expected.drawables)
    for got, want in zip(frame.drawables, expected.drawables, strict=True):
        assert (got.layer, got.kind, got.guide) == (want.layer, want.kind, want.guide)
        assert len(got.paths) == len(want.paths)
        for path, other in zip(got.paths, want.paths, strict=True):
            assert path.shape == other.shape
            assert np.allclose(path, other, atol=1e-9, rtol=0)


def one_layer_scene(curves_i: tuple[Curve, ...], curves_j: tuple[Curve, ...],
                    frames: tuple[int, int] = (1, 9), **layer_key: object) -> Scene:
    return Scene(400.0, 300.0, layers=(Layer("art", "art"),),
                 keys=(Key(frames[0], layers={"art": LayerKey(curves=curves_i)}),
                       Key(frames[1], layers={"art": LayerKey(curves=curves_j)})))


WAVE = Curve("wave", np.array([[0, 0], [10, 20], [30, -20], [40, 0], [50, 20], [70, 20],
                               [80, 0]], dtype=float))
BAR = Curve("bar", polyline([(0, 50), (40, 50), (80, 60)]))

coordinates = st.floats(-500.0, 500.0, allow_nan=False, allow_infinity=False)
similarities = st.builds(Similarity, st.floats(0.3, 3.0), st.floats(-math.pi, math.pi),
                         coordinates, coordinates)
pivots = st.one_of(st.none(), st.tuples(coordinates, coordinates))


@given(similarities, pivots, pivots, st.booleans())
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_keys_are_exact_whatever_the_pivots(similarity: Similarity,
                                            pivot_i: tuple[float, float] | None,
                                            pivot_j: tuple[float, float] | None,
                                            with_warp: bool) -> None:
    # key j is key i moved by the similarity, with one curve reshaped too
    bent = BAR.with_points(BAR.points + np.array([[0, 0], [0, 5], [0, 5], [0, 0], [3, 0],
                                                  [3, 0], [0, 0]]))
    scene = one_layer_scene((WAVE, BAR), (moved_curve(WAVE, similarity),
                                           moved_curve(bent, similarity)))
    project = Project()
    if pivot_i is not None:
        project = project.with_key_layer_settings(1, "art", pivot=pivot_i)
    if pivot_j is not None:
        project = project.with_key_layer_settings(9, "art", pivot=pivot_j)

    def warp(points: np.ndarray) -> np.ndarray:
        return points + 3.0 * np.sin(points[:, ::-1] / 40.0)

    layer = LayerCorrespondence("art", 0, 1, similarity=similarity,
                                warp=warp if with_warp else None,
                                matches=(Match("wave", "wave", 0.0), Match("bar", "bar", 1.0)))
    pair = PairCorrespondence(0, 1, {"art": layer})
    frames = span_frames(scene, project, pair)
    assert [frame.number for frame in frames] == list(range(1, 10))
    same_drawing(frames[0], key_frame(scene, project, 0))
    assert frames[0].alpha == 0.0 and frames[0].key_index == 0
    assert frames[-1].alpha == 1.0 and frames[-1].key_index == 1
    for got, want in zip(frames[-1].drawables, key_frame(scene, project, 1).drawables,
                         strict=True):
        assert np.array_equal(got.paths[0], want.paths[0])
    assert all_finite(frames)
    # The interpolation itself meets the keys: the curve whose shape did not change keeps its
    # segments, so its points are key i's at α = 0 and key j's at α = 1.
    plan = plan_span(scene, project, pair)
    at_i, at_j = strokes(plan.frame(0.0, 1)), strokes(plan.frame(1.0, 9))
    assert np.allclose(at_i["wave"], WAVE.points, atol=1e-9, rtol=0)
    assert np.allclose(at_j["wave"], similarity.apply(WAVE.points), atol=1e-9, rtol=0)
    assert np.allclose(at_i["bar"][[0, -1]], BAR.points[[0, -1]], atol=1e-9, rtol=0)


def test_pure_rotation_about_the_pivot_draws_arcs() -> None:
    pivot = (100.0, 100.0)
    turn = rotation_about(pivot, math.radians(120))
    arm = Curve("arm", polyline([(100, 100), (200, 100), (260, 140)]))
    scene = one_layer_scene((arm,), (moved_curve(arm, turn),))
    project = Project().with_key_layer_settings(1, "art", pivot=pivot) \
        .with_key_layer_settings(9, "art", pivot=pivot)
    pair = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, similarity=turn, matches=(Match("arm", "arm", 0.0),))})
    radius = np.linalg.norm(arm.points - np.array(pivot), axis=1)
    for frame in span_frames(scene, project, pair):
        points = strokes(frame)["arm"]
        assert np.allclose(np.linalg.norm(points - np.array(pivot), axis=1), radius,
                           atol=1e-9)


def test_scene_frames_emit_every_frame_once() -> None:
    curve = Curve("c", polyline([(0, 0), (10, 0)]))
    keys = tuple(Key(frame, layers={"art": LayerKey(curves=(curve,))}) for frame in (1, 4, 9))
    scene = Scene(100, 100, layers=(Layer("art", "art"),), keys=keys)
    layer = LayerCorrespondence("art", 0, 1, matches=(Match("c", "c", 0.0),))
    pairs = [PairCorrespondence(1, 2, {"art": LayerCorrespondence(
        "art", 1, 2, matches=(Match("c", "c", 0.0),))}), PairCorrespondence(0, 1, {"art": layer})]
    frames = scene_frames(scene, Project(), pairs)
    assert [frame.number for frame in frames] == list(range(1, 10))
    assert [frame.key_index for frame in frames if frame.key_index is not None] == [0, 1, 2]
    by_number = {frame.number: frame for frame in frames}
    assert by_number[1].span == (0, 1) and by_number[1].alpha == 0.0
    assert by_number[4].span == (0, 1) and by_number[4].alpha == 1.0
    assert by_number[5].span == (1, 2)
    assert by_number[9].span == (1, 2) and by_number[9].alpha == 1.0
    assert by_number[2].alpha == pytest.approx(1 / 3)
    some = scene_frames(scene, Project(), pairs, frames=[9, 2, 2])
    assert [frame.number for frame in some] == [2, 9]
    # only the spans asked for are computed: a missing pair matters only when needed
    assert [f.number for f in scene_frames(scene, Project(), pairs[1:], frames=[3, 4])] == [3, 4]
    with pytest.raises(ValueError, match="no correspondence"):
        scene_frames(scene, Project(), pairs[1:], frames=[5])
    with pytest.raises(ValueError, match="outside the shot"):
        scene_frames(scene, Project(), pairs, frames=[0])


def test_one_key_and_empty_scenes() -> None:
    curve = Curve("c", polyline([(0, 0), (10, 0)]))
    scene = Scene(100, 100, layers=(Layer("art", "art"),),
                  keys=(Key(3, layers={"art": LayerKey(curves=(curve,))}),))
    (frame,) = scene_frames(scene, Project(), [])
    assert frame.number == 3 and frame.span == (0, 0) and frame.key_index == 0
    assert np.array_equal(frame.drawables[0].paths[0], curve.points)
    assert scene_frames(Scene(10, 10), Project(), []) == []


def test_easing_sets_alpha() -> None:
    scene = one_layer_scene((BAR,), (BAR,), frames=(1, 5))
    project = Project().with_easing(1, 5, "ease-in")
    pair = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, matches=(Match("bar", "bar", 0.0),))})
    alphas = [frame.alpha for frame in span_frames(scene, project, pair)]
    assert alphas[0] == 0.0 and alphas[-1] == 1.0
    assert alphas[1] < 0.25 and alphas[2] < 0.5
    assert len(span_frames(scene, project, pair, include_keys=False)) == 3


def _two_layer_scene(z_first: tuple[float, float], z_second: tuple[float, float]) -> Scene:
    curve = Curve("c", polyline([(0, 0), (10, 0)]))
    return Scene(100, 100, layers=(Layer("front", "front"), Layer("back", "back")), keys=(
        Key(1, layers={"front": LayerKey(curves=(curve,), z=z_first[0]),
                       "back": LayerKey(curves=(curve,), z=z_second[0])}),
        Key(11, layers={"front": LayerKey(curves=(curve,), z=z_first[1]),
                        "back": LayerKey(curves=(curve,), z=z_second[1])})))


def _identity_pair(*layers: str) -> PairCorrespondence:
    return PairCorrespondence(0, 1, {layer: LayerCorrespondence(
        layer, 0, 1, matches=(Match("c", "c", 0.0),)) for layer in layers})


def test_z_order_swaps_mid_span() -> None:
    scene = _two_layer_scene((0.0, 1.0), (1.0, 0.0))
    frames = span_frames(scene, Project(), _identity_pair("front", "back"))
    orders = {frame.number: [path for path, _ in frame.layer_order] for frame in frames}
    for number in range(1, 6):      # α ≤ 0.5: front (z rising from 0) paints first
        assert orders[number] == ["front", "back"]
    for number in range(7, 12):
        assert orders[number] == ["back", "front"]
    middle = {path: z for path, z in frames[5].layer_order}
    assert middle == {"front": 0.5, "back": 0.5}      # a tie keeps the scene order
    painted = [d.layer for d in frames[8].drawables]
    assert painted == ["back", "front"]
    assert frames[8].drawables[0].z == pytest.approx(0.2)


def test_project_z_overrides_the_drawing() -> None:
    scene = _two_layer_scene((0.0, 0.0), (1.0, 1.0))
    project = Project().with_key_layer_settings(1, "front", z=5.0)
    frames = span_frames(scene, project, _identity_pair("front", "back"))
    assert [path for path, _ in frames[0].layer_order] == ["back", "front"]
    assert [path for path, _ in frames[-1].layer_order] == ["front", "back"]


def test_child_layer_follows_its_parent() -> None:
    shoulder = (100.0, 100.0)
    swing = rotation_about(shoulder, math.radians(90))
    upper = Curve("upper", polyline([(100, 100), (200, 100)]))
    hand = Curve("hand", polyline([(200, 100), (230, 100), (230, 130)]))
    scene = Scene(400, 400, layers=(Layer("arm", "arm"), Layer("arm/hand", "hand", "arm")),
                  keys=(Key(1, layers={"arm": LayerKey(curves=(upper,), pivot=shoulder),
                                       "arm/hand": LayerKey(curves=(hand,), pivot=(200, 100))}),
                        Key(9, layers={"arm": LayerKey(curves=(moved_curve(upper, swing),),
                                                       pivot=shoulder),
                                       "arm/hand": LayerKey(curves=(moved_curve(hand, swing),),
                                                            pivot=(100, 200))})))
    pair = PairCorrespondence(0, 1, {
        "arm": LayerCorrespondence("arm", 0, 1, similarity=swing,
                                   matches=(Match("upper", "upper", 0.0),)),
        # rigidly attached: nothing left to fit once the parent's similarity is applied
        "arm/hand": LayerCorrespondence("arm/hand", 0, 1, similarity=Similarity(),
                                        parent_similarity=swing,
                                        matches=(Match("hand", "hand", 0.0),))})
    frames = span_frames(scene, Project(), pair)
    for frame in frames:
        turn = rotation_about(shoulder, math.radians(90) * frame.alpha)
        assert np.allclose(strokes(frame, "arm/hand")["hand"], turn.apply(hand.points),
                           atol=1e-9)
        assert np.allclose(strokes(frame, "arm")["upper"], turn.apply(upper.points), atol=1e-9)
    middle = strokes(frames[4], "arm/hand")["hand"]
    assert np.allclose(middle[0], [100 + 100 / math.sqrt(2), 100 + 100 / math.sqrt(2)])


def _policy_scene() -> tuple[Scene, PairCorrespondence]:
    shared = Curve("shared", polyline([(0, 0), (50, 0)]))
    only_i = Curve("only_i", polyline([(0, 10), (20, 10)]), stroke="#ff0000")
    only_j = Curve("only_j", polyline([(0, -10), (20, -10)]))
    shift = Similarity(1.0, 0.0, 100.0, 0.0)
    scene = one_layer_scene((shared, only_i), (moved_curve(shared, shift), only_j))
    pair = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, similarity=shift, matches=(Match("shared", "shared", 0.0),),
        unmatched_a=("only_i",), unmatched_b=("only_j",))})
    return scene, pair


def test_carried_curves_switch_at_half_time_and_follow_the_layer() -> None:
    scene, pair = _policy_scene()
    frames = span_frames(scene, Project(), pair)
    assert set(strokes(frames[0])) == {"shared", "only_i"}
    assert set(strokes(frames[-1])) == {"shared", "only_j"}
    for frame in frames[1:-1]:
        drawn = strokes(frame)
        offset = 100.0 * frame.alpha
        if frame.alpha < 0.5:
            assert set(drawn) == {"shared", "only_i"}
            original = scene.keys[0].layer("art").curves[1].points
            assert np.allclose(drawn["only_i"], original + np.array([offset, 0.0]))
        else:
            assert set(drawn) == {"shared", "only_j"}
            assert np.allclose(drawn["only_j"], scene.keys[1].layer("art").curves[1].points
                               - [100.0 - offset, 0.0])
    carried = next(d for d in frames[2].drawables if d.source_a == "only_i")
    assert carried.source_b is None and carried.color == "#ff0000"


def test_dropped_curves_only_at_their_keys() -> None:
    scene, pair = _policy_scene()
    project = Project().with_layer_settings("art", unmatched="drop")
    frames = span_frames(scene, project, pair)
    assert set(strokes(frames[0])) == {"shared", "only_i"}
    assert set(strokes(frames[-1])) == {"shared", "only_j"}
    for frame in frames[1:-1]:
        assert set(strokes(frame)) == {"shared"}


def test_hidden_layers_follow_the_nearer_key() -> None:
    curve = Curve("c", polyline([(0, 0), (10, 0)]))
    scene = Scene(100, 100, layers=(Layer("art", "art"),), keys=(
        Key(1, layers={"art": LayerKey(curves=(curve,))}),
        Key(5, layers={"art": LayerKey(curves=(curve,), hidden=True)})))
    frames = span_frames(scene, Project(), _identity_pair("art"))
    shown = [bool(frame.drawables) for frame in frames]
    assert shown == [True, True, False, False, False]   # α 0, .25 | .5, .75, 1
    assert [path for path, _ in frames[1].layer_order] == ["art"]
    assert frames[3].layer_order == ()


def test_a_layer_under_a_hidden_parent_is_hidden() -> None:
    curve = Curve("c", polyline([(0, 0), (10, 0)]))
    layers = (Layer("body", "body"), Layer("body/arm", "arm", "body"))
    scene = Scene(100, 100, layers=layers, keys=(
        Key(1, layers={"body": LayerKey(hidden=True), "body/arm": LayerKey(curves=(curve,))}),
        Key(3, layers={"body": LayerKey(), "body/arm": LayerKey(curves=(curve,))})))
    assert key_frame(scene, Project(), 0).drawables == ()
    assert len(key_frame(scene, Project(), 1).drawables) == 1


def test_guides_are_interpolated_and_flagged() -> None:
    guide_i = Curve("g", polyline([(0, 0), (0, 40)]), stroke="#00aaff")
    guide_j = Curve("g", polyline([(20, 0), (20, 40)]), stroke="#00aaff")
    stray = Curve("stray", polyline([(5, 5), (9, 9)]))
    scene = Scene(100, 100, layers=(Layer("art", "art"),), keys=(
        Key(1, layers={"art": LayerKey(guides=(guide_i, stray), curves=(BAR,))}),
        Key(5, layers={"art": LayerKey(guides=(guide_j,), curves=(BAR,))})))
    pair = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, guides=(Match("g", "g", 0.0),), matches=(Match("bar", "bar", 0.0),))})
    frames = span_frames(scene, Project(), pair)
    for frame in frames:
        assert [d.guide for d in frame.drawables if d.kind == "stroke"][-1] is True
        assert frame.drawables[-1].guide      # guidelines paint last
    quarter = [d for d in frames[1].drawables if d.guide]
    assert [d.source_a for d in quarter] == ["g", "stray"]     # the unmatched one carried
    matched = quarter[0]
    assert matched.source_b == "g"
    assert np.allclose(matched.paths[0][:, 0], 5.0)
    assert matched.color == "#00aaff"
    assert [d.source_b for d in frames[2].drawables if d.guide] == ["g"]
    assert [d.source_a for d in frames[0].drawables if d.guide] == ["g", "stray"]


def test_regions_fill_below_strokes_and_blend_colours() -> None:
    outline_i = Curve("o", polyline([(0, 0), (10, 0), (10, 10), (0, 10), (0, 0)]), closed=True)
    outline_j = outline_i.with_points(outline_i.points * 2.0)
    scene = Scene(100, 100, layers=(Layer("art", "art"),), keys=(
        Key(1, layers={"art": LayerKey(curves=(outline_i,),
                                       regions=(Region("r", ("o",), fill="#000000"),))}),
        Key(3, layers={"art": LayerKey(curves=(outline_j,),
                                       regions=(Region("r", ("o",), fill="#ffffff",
                                                       opacity=0.5),))})))
    pair = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, similarity=Similarity(2.0), matches=(Match("o", "o", 0.0),),
        regions=(RegionMatch("r", "r"),))})
    frames = span_frames(scene, Project(), pair)
    fill = frames[1].drawables[0]
    assert fill.kind == "fill" and frames[1].drawables[1].kind == "stroke"
    assert fill.color == "#bcbcbc" and fill.opacity == pytest.approx(0.75)
    assert (fill.source_a, fill.source_b) == ("r", "r")
    (loop,) = fill.paths
    assert np.array_equal(loop[0], loop[-1])
    assert np.allclose(loop.max(axis=0), 15.0)


def test_unmatched_regions_follow_the_policy() -> None:
    square = Curve("sq", polyline([(0, 0), (5, 0), (5, 5), (0, 5), (0, 0)]), closed=True)
    scene = Scene(100, 100, layers=(Layer("art", "art"),), keys=(
        Key(1, layers={"art": LayerKey(curves=(square,), regions=(Region("r", ("sq",)),))}),
        Key(5, layers={"art": LayerKey(curves=(square,))})))
    pair = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, matches=(Match("sq", "sq", 0.0),))})
    carried = span_frames(scene, Project(), pair)
    assert [any(d.kind == "fill" for d in f.drawables) for f in carried] == [
        True, True, False, False, False]
    dropped = span_frames(scene, Project().with_layer_settings("art", unmatched="drop"), pair)
    assert [any(d.kind == "fill" for d in f.drawables) for f in dropped] == [
        True, False, False, False, False]


def test_degenerate_drawings_never_give_nan() -> None:
    dot = Curve("dot", np.array([[5.0, 5.0]]))
    flat = Curve("flat", np.zeros((4, 2)))
    stacked = Curve("stacked", np.array([[1, 1], [1, 1], [1, 1], [1, 1], [2, 2], [2, 2],
                                         [2, 2]], dtype=float))
    line = Curve("line", polyline([(0, 0), (30, 0)]))
    scene = Scene(100, 100, layers=(Layer("art", "art"), Layer("empty", "empty"),
                                    Layer("gone", "gone")), keys=(
        Key(1, layers={"art": LayerKey(curves=(dot, flat, stacked),
                                       regions=(Region("r", ("dot", "flat")),)),
                       "empty": LayerKey(), "gone": LayerKey(curves=(line,))}),
        Key(9, layers={"art": LayerKey(curves=(line, flat, dot),
                                       regions=(Region("r", ("line",)),)),
                       "empty": LayerKey()})))
    pair = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, matches=(Match("dot", "line", 0.0), Match("flat", "flat", 0.0),
                              Match("stacked", "dot", 0.0)),
        regions=(RegionMatch("r", "r"),))})
    frames = span_frames(scene, Project(), pair)
    assert all_finite(frames)
    assert len(frames) == 9
    fills = [d for frame in frames for d in frame.drawables if d.kind == "fill"]
    assert all(np.array_equal(path[0], path[-1]) for d in fills for path in d.paths)


def test_a_layer_missing_from_the_correspondence_carries_everything() -> None:
    scene, _ = _policy_scene()
    frames = span_frames(scene, Project(), PairCorrespondence(0, 1, {}))
    assert set(strokes(frames[2])) == {"shared", "only_i"}
    assert all_finite(frames)


def test_bad_correspondences_are_refused() -> None:
    scene, _ = _policy_scene()
    wrong_id = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, matches=(Match("nope", "shared", 0.0),))})
    with pytest.raises(ValueError, match="'nope'"):
        span_frames(scene, Project(), wrong_id)
    flat = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, similarity=Similarity(0.0))})
    with pytest.raises(ValueError, match="positive scale"):
        span_frames(scene, Project(), flat)
    with pytest.raises(ValueError, match="two keys"):
        span_frames(scene, Project(), PairCorrespondence(1, 0, {}))


def test_timings_are_reported_per_stage() -> None:
    scene, pair = _policy_scene()
    timings: dict[str, float] = {}
    span_frames(scene, Project(), pair, timings=timings)
    assert {"equalisation", "interpolation", "preparation"} <= set(timings)
    assert all(value >= 0.0 for value in timings.values())


def test_with_the_correspondence_engine() -> None:
    correspond = pytest.importorskip("dilight_review.engine.correspond")
    guide = Curve("guide", polyline([(0, 0), (60, 0), (60, 30)]), stroke="#00ffff")
    art = (Curve("a", np.array([[0, 5], [20, 15], [40, -5], [60, 5]], dtype=float)),
           Curve("b", polyline([(0, 40), (30, 45), (60, 40)])))
    turn = rotation_about((30.0, 20.0), math.radians(25), 1.1)
    scene = Scene(200, 200, layers=(Layer("art", "art"),), keys=(
        Key(1, layers={"art": LayerKey(guides=(guide,), curves=art)}),
        Key(6, layers={"art": LayerKey(guides=(moved_curve(guide, turn),),
                                       curves=tuple(moved_curve(c, turn) for c in art))})))
    pair = correspond.correspond_pair(scene, 0, 1, Project())
    frames = span_frames(scene, Project(), pair)
    assert len(frames) == 6 and all_finite(frames)
    same_drawing(frames[0], key_frame(scene, Project(), 0))
    middle = strokes(frames[3])
    assert set(middle) == {"a", "b"}
