"""Strokes that split or merge between keys (engine.stroke_runs): one stroke of a key drawn
as a run of strokes end to end in the other is matched to the run, interpolated piece by
piece, reported, and frozen; strokes that merely end near each other stay one-to-one."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dilight_review.cli import cli
from dilight_review.engine.bezier import evaluate
from dilight_review.engine.correspond import correspond_pair
from dilight_review.engine.inbetween import key_frame, plan_span, span_frames
from dilight_review.engine.stroke_runs import join_run, split_at, split_by_length
from dilight_review.engine.types import Frame, LayerCorrespondence, Similarity
from dilight_review.export.frozen import frozen_document, match_inputs, read_frozen, write_frozen
from dilight_review.scene.json_format import dumps_scene
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Scene
from dilight_review.scene.project import Fix, Project
from dilight_review.workspace import sample_key_files
from tests.engine.test_inbetween import same_drawing
from tests.engine.test_motion import about_centre, drawing

#: Samples of a stroke when checking that a drawn piece lies on it: about 0.002 px apart
#: on the test drawings' strokes (about 125 px long), so a point on the stroke is within
#: 0.001 px of a sample.
ON_CURVE_SAMPLES = 60_000
ON_CURVE = 0.002


def trace(points: np.ndarray, count: int = 600) -> np.ndarray:
    return evaluate(points, np.linspace(0.0, 1.0, count))


def off_curve(points: np.ndarray, curve: np.ndarray) -> float:
    """Largest distance from samples of ``points`` to the curve ``curve`` (its dense
    samples)."""
    from scipy.spatial import cKDTree

    distances, _ = cKDTree(trace(curve, ON_CURVE_SAMPLES)).query(trace(points, 400))
    return float(np.max(distances))


def chamfer(first: np.ndarray, second: np.ndarray) -> float:
    """Symmetric mean nearest-sample distance of two sample sets ``(N, 2)``."""
    gaps = np.sqrt(((first[:, None, :] - second[None, :, :]) ** 2).sum(-1))
    return float(0.5 * (gaps.min(1).mean() + gaps.min(0).mean()))


def key_of(frame: int, art: list[tuple[str, np.ndarray]], guides: list[np.ndarray]) -> Key:
    return Key(frame, "", {"art": LayerKey(
        guides=tuple(Curve(f"g{k}", points) for k, points in enumerate(guides)),
        curves=tuple(Curve(name, points) for name, points in art))})


def scene_of(art_i: list[tuple[str, np.ndarray]], art_j: list[tuple[str, np.ndarray]],
             guides_i: list[np.ndarray], guides_j: list[np.ndarray]) -> Scene:
    return Scene(512.0, 512.0, 24.0, (Layer("art", "art"),),
                 (key_of(1, art_i, guides_i), key_of(9, art_j, guides_j)))


def split_scene(seed: int, cuts: list[float], turned: list[bool], order: list[int],
                motion: Similarity | None = None) -> tuple[Scene, Scene, list[str]]:
    """Key i: six strokes; key j: them moved by a similarity, stroke ``s0`` drawn as
    ``len(cuts) + 1`` pieces (cut at those arc-length fractions, listed in ``order``, piece
    ``k`` turned when ``turned[k]``). The guidelines (the unsplit art) fix the motion.

    Returns the split scene, the same scene with ``s0`` whole in key j, and the pieces' ids in
    order along ``s0``."""
    art = drawing(seed, 6)
    move = motion if motion is not None else about_centre(art, 1.15, 14.0)
    moved = [move.apply(points) for points in art]
    pieces = split_by_length(moved[0], cuts)
    names = [f"s0-{k}" for k in range(len(pieces))]
    split = [(names[k], pieces[k][::-1] if turned[k] else pieces[k]) for k in order]
    rest = [(f"s{k}", moved[k]) for k in range(1, 6)]
    original = [(f"s{k}", points) for k, points in enumerate(art)]
    return (scene_of(original, split + rest, art, moved),
            scene_of(original, [("s0", moved[0]), *rest], art, moved), names)


def layer_of(scene: Scene, project: Project | None = None) -> LayerCorrespondence:
    return correspond_pair(scene, 0, 1, project or Project()).layers["art"]


def pieces_drawn(frame: Frame, single: str, side: str) -> dict[str, np.ndarray]:
    """The run's drawables of one frame by member id (``side``: where the members are)."""
    found = {}
    for drawable in frame.drawables:
        if drawable.kind != "stroke" or drawable.guide:
            continue
        if side == "b" and drawable.source_a == single:
            assert drawable.source_b is not None
            found[drawable.source_b] = drawable.paths[0]
        if side == "a" and drawable.source_b == single:
            assert drawable.source_a is not None
            found[drawable.source_a] = drawable.paths[0]
    return found


fractions = st.lists(st.floats(0.15, 0.85), min_size=1, max_size=2, unique=True).map(
    sorted).filter(lambda cuts: all(b - a >= 0.2 for a, b in itertools.pairwise(cuts)))


@given(st.integers(0, 10_000), fractions, st.data())
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_a_stroke_split_in_the_next_key_is_matched_to_its_run_and_interpolated(
        seed: int, cuts: list[float], data: st.DataObject) -> None:
    count = len(cuts) + 1
    turned = data.draw(st.lists(st.booleans(), min_size=count, max_size=count))
    order = data.draw(st.permutations(list(range(count))))
    scene, whole, names = split_scene(seed, cuts, turned, order)
    layer = layer_of(scene)
    assert len(layer.runs) == 1
    run = layer.runs[0]
    assert (run.kind, run.a, run.b) == ("split", ("s0",), tuple(names))
    assert run.reversed == tuple(turned)
    assert np.allclose(run.cuts, cuts, atol=0.01)
    # every other stroke keeps the one-to-one match it has without the split
    assert {(m.a, m.b) for m in layer.matches} == {
        (m.a, m.b) for m in layer_of(whole).matches if m.a != "s0"}
    assert layer.unmatched_a == () and layer.unmatched_b == ()

    project = Project()
    pair = correspond_pair(scene, 0, 1, project)
    frames = span_frames(scene, project, pair)
    same_drawing(frames[0], key_frame(scene, project, 0))
    same_drawing(frames[-1], key_frame(scene, project, 1))
    plan = plan_span(scene, project, pair)
    single = scene.keys[0].layer("art").curves[0].points
    members = {curve.id: curve.points for curve in scene.keys[1].layer("art").curves}
    # α = 0: the pieces are key i's stroke exactly, cut where the run says
    at_i = pieces_drawn(plan.frame(0.0, 1), "s0", "b")
    assert set(at_i) == set(names)
    expected = split_by_length(single, run.cuts)
    for name, piece in zip(names, expected, strict=True):
        assert np.allclose(at_i[name][[0, -1]], piece[[0, -1]], atol=1e-9, rtol=0)
        assert off_curve(at_i[name], piece) < ON_CURVE
    # α = 1: each member is key j's stroke exactly
    at_j = pieces_drawn(plan.frame(1.0, 9), "s0", "b")
    for name, back in zip(names, turned, strict=True):
        member = members[name][::-1] if back else members[name]
        assert np.allclose(at_j[name][[0, -1]], member[[0, -1]], atol=1e-9, rtol=0)
        assert off_curve(at_j[name], member) < ON_CURVE
    # α = 0.5: the pieces end to end are the whole stroke's inbetween
    half = pieces_drawn(plan.frame(0.5, 5), "s0", "b")
    joined = join_run([half[name] for name in names], [False] * count)
    whole_pair = correspond_pair(whole, 0, 1, project)
    whole_half = {d.source_a: d.paths[0] for d in plan_span(whole, project, whole_pair)
                  .frame(0.5, 5).drawables if d.kind == "stroke" and not d.guide}["s0"]
    length = float(np.hypot(*np.diff(trace(single, ON_CURVE_SAMPLES), axis=0).T).sum())
    assert chamfer(trace(joined), trace(whole_half)) < 0.005 * length


@given(st.integers(0, 10_000), fractions)
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_strokes_merged_into_one_in_the_next_key_are_matched_to_it(
        seed: int, cuts: list[float]) -> None:
    # the split scene played backwards: key i has the pieces, key j the whole stroke
    count = len(cuts) + 1
    art = drawing(seed, 6)
    move = about_centre(art, 0.87, -11.0)
    pieces = split_by_length(art[0], cuts)
    names = [f"s0-{k}" for k in range(count)]
    art_i = [*zip(names, pieces, strict=True)] + [(f"s{k}", art[k]) for k in range(1, 6)]
    moved = [move.apply(points) for points in art]
    scene = scene_of(art_i, [(f"s{k}", points) for k, points in enumerate(moved)], art, moved)
    layer = layer_of(scene)
    assert [(run.kind, run.a, run.b) for run in layer.runs] == [
        ("merge", tuple(names), ("s0",))]
    assert {(m.a, m.b) for m in layer.matches} == {(f"s{k}", f"s{k}") for k in range(1, 6)}
    project = Project()
    pair = correspond_pair(scene, 0, 1, project)
    plan = plan_span(scene, project, pair)
    at_i = pieces_drawn(plan.frame(0.0, 1), "s0", "a")
    at_j = pieces_drawn(plan.frame(1.0, 9), "s0", "a")
    expected = split_by_length(moved[0], layer.runs[0].cuts)
    for name, piece, member in zip(names, expected, pieces, strict=True):
        assert np.allclose(at_i[name][[0, -1]], member[[0, -1]], atol=1e-9, rtol=0)
        assert off_curve(at_i[name], member) < ON_CURVE
        assert np.allclose(at_j[name][[0, -1]], piece[[0, -1]], atol=1e-9, rtol=0)
        assert off_curve(at_j[name], piece) < ON_CURVE
    same_drawing(span_frames(scene, project, pair)[-1], key_frame(scene, project, 1))


@given(st.integers(0, 10_000), st.floats(0.3, 0.7), st.floats(0.0, 2.0))
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_strokes_that_end_near_each_other_and_are_matched_stay_one_to_one(
        seed: int, share: float, wobble: float) -> None:
    # key i's stroke s0 is drawn as two strokes in both keys, redrawn a little in key j
    art = drawing(seed, 6)
    first, second = split_by_length(art[0], [share])
    art_i = [("p", first), ("q", second)] + [(f"s{k}", art[k]) for k in range(1, 6)]
    move = about_centre(art, 1.1, 9.0)
    rng = np.random.default_rng(seed)
    art_j = [(name, move.apply(points) + rng.normal(0.0, wobble, points.shape))
             for name, points in art_i]
    layer = layer_of(scene_of(art_i, art_j, art, [move.apply(c) for c in art]))
    assert layer.runs == ()
    assert {(m.a, m.b) for m in layer.matches} == {(name, name) for name, _ in art_i}


@given(st.integers(0, 10_000), st.floats(0.2, 0.5))
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_a_stroke_continued_by_a_new_one_keeps_its_match(seed: int, share: float) -> None:
    # key j draws s0 on, a new stroke continuing it from its end: s0 keeps s0, the new one
    # stays unmatched
    art = drawing(seed, 6)
    move = about_centre(art, 1.0, 10.0)
    moved = [move.apply(points) for points in art]
    tail = moved[0][-1] + (moved[0][-1] - moved[0][-4]) * np.linspace(0.0, share * 3, 4)[:,
                                                                                          None]
    art_j = [(f"s{k}", points) for k, points in enumerate(moved)] + [("more", tail)]
    layer = layer_of(scene_of([(f"s{k}", c) for k, c in enumerate(art)], art_j, art, moved))
    assert layer.runs == ()
    assert {(m.a, m.b) for m in layer.matches} == {(f"s{k}", f"s{k}") for k in range(6)}
    assert layer.unmatched_b == ("more",)


def test_a_forbidden_pair_or_a_forced_match_undoes_a_run() -> None:
    scene, _, names = split_scene(3, [0.4], [False, False], [0, 1])
    assert len(layer_of(scene).runs) == 1
    forbid = Project(fixes=(Fix("art", 1, 9, "forbid", "s0", names[1]),))
    assert layer_of(scene, forbid).runs == ()
    force = Project(fixes=(Fix("art", 1, 9, "force", "s0", names[0]),))
    layer = layer_of(scene, force)
    assert layer.runs == ()
    assert ("s0", names[0], "forced") in {(m.a, m.b, m.source) for m in layer.matches}
    assert layer.unmatched_b == (names[1],)


@pytest.mark.parametrize("sample", ["bouncing-ball", "head-turn", "limb-swing"])
def test_the_bundled_samples_have_no_runs(sample: str) -> None:
    # with no split stroke the matches are the one-to-one matching's, pair for pair
    from dilight_review.scene.io import load_scene

    scene = load_scene(sample_key_files(sample))
    for key_i, key_j in scene.pairs:
        for layer in correspond_pair(scene, key_i, key_j, Project()).layers.values():
            assert layer.runs == ()


def test_split_at_traces_the_curve_exactly() -> None:
    curve = np.array([[0, 0], [10, 30], [40, 30], [50, 0], [60, -30], [90, -30], [100, 0]],
                     float)
    pieces = split_at(curve, [0.25, 0.5, 0.9])
    assert len(pieces) == 4
    assert np.array_equal(pieces[0][0], curve[0]) and np.array_equal(pieces[-1][-1], curve[-1])
    joined = join_run(pieces, [False] * 4)
    assert off_curve(joined, curve) < ON_CURVE and off_curve(curve, joined) < ON_CURVE
    assert np.allclose(pieces[1][-1], curve[3])  # a cut at a segment end splits nothing


def test_match_reports_runs_in_json_and_text_and_frozen_files_keep_them(
        tmp_path: Path) -> None:
    scene, _, names = split_scene(5, [0.5], [False, True], [1, 0])
    path = tmp_path / "shot.json"
    path.write_text(dumps_scene(scene), encoding="utf-8")
    runner = CliRunner()
    result = runner.invoke(cli, ["match", str(path), "--format", "json"],
                           catch_exceptions=False)
    assert result.exit_code == 0
    layer = json.loads(result.stdout)["pairs"][0]["layers"][0]
    assert layer["runs"] == [{"kind": "split", "a": ["s0"], "b": names,
                              "distance": pytest.approx(layer["runs"][0]["distance"]),
                              "cuts": [pytest.approx(0.5, abs=0.01)],
                              "reversed": [False, True]}]
    assert layer["runs"][0]["distance"] < 1.0
    assert not {"s0", *names} & ({m["a"] for m in layer["matches"]}
                                 | {m["b"] for m in layer["matches"]})
    text = runner.invoke(cli, ["match", str(path)], catch_exceptions=False).stdout
    assert f"s0 -> {names[0]} + {names[1]}" in text and "split: drawn as 2 strokes" in text
    # the frozen file keeps the runs, and its frames are the computed ones
    loaded = Scene(scene.width, scene.height, scene.fps, scene.layers,
                   tuple(Key(key.frame, str(path), key.layers) for key in scene.keys))
    pair = correspond_pair(loaded, 0, 1, Project())
    frozen = tmp_path / "shot.matches.json"
    write_frozen(frozen, frozen_document(match_inputs(loaded, Project()), [pair]))
    again = read_frozen(frozen, loaded, Project())[(0, 1)]
    assert again.layers["art"].runs == pair.layers["art"].runs
    for got, want in zip(span_frames(loaded, Project(), again),
                         span_frames(loaded, Project(), pair), strict=True):
        same_drawing(got, want)
    assert math.isfinite(again.layers["art"].runs[0].distance)


def test_the_review_session_works_with_runs_and_a_fix_undoes_one() -> None:
    from dilight_review.session import Session

    scene, _, names = split_scene(7, [0.45], [True, False], [0, 1])
    session = Session(scene, Project())
    assert len(session.layer_correspondence(0, "art").runs) == 1
    assert all(found.match.a != "s0" for found in session.doubtful())
    assert not session.needs_review(session.layer_correspondence(0, "art"))
    assert len(session.span_frames(0)) == 9
    session.forbid(0, "art", "s0", names[0])
    result = session.layer_correspondence(0, "art")
    assert result.runs == ()
    assert session.project.fixes == (Fix("art", 1, 9, "forbid", "s0", names[0]),)
    assert len(session.span_frames(0)) == 9
    session.undo()
    assert len(session.layer_correspondence(0, "art").runs) == 1


@given(st.integers(0, 10_000), st.floats(0.3, 0.7), st.floats(0.0, 0.05))
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_a_split_redrawn_with_a_gap_is_still_a_run(seed: int, share: float,
                                                   gap: float) -> None:
    # the two strokes of key j leave a gap of up to 5 % of the stroke between them
    art = drawing(seed, 6)
    move = about_centre(art, 1.05, -8.0)
    moved = [move.apply(points) for points in art]
    pieces = split_by_length(moved[0], [share - gap / 2, share + gap / 2])
    art_j = [("s0-0", pieces[0]), ("s0-1", pieces[2])] + [
        (f"s{k}", moved[k]) for k in range(1, 6)]
    layer = layer_of(scene_of([(f"s{k}", c) for k, c in enumerate(art)], art_j, art, moved))
    assert [(run.kind, run.a, run.b) for run in layer.runs] == [
        ("split", ("s0",), ("s0-0", "s0-1"))]
    assert abs(layer.runs[0].cuts[0] - share) < gap / 2 + 0.01
