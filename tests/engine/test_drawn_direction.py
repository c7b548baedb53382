"""A stroke's drawn direction as evidence when the files keep it, never over clear shape
(engine.art_matching, engine.motion, engine.correspond)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from reference_sampling import sample_uniform

from dilight_review.engine import motion
from dilight_review.engine.art_matching import solve_layer
from dilight_review.engine.correspond import (
    candidates,
    correspond_pair,
    direction_evidence,
    prepare_with_transform,
)
from dilight_review.engine.distance import oriented_pair_distances, pair_distances
from dilight_review.engine.prepared import PreparedLayers
from dilight_review.engine.span_plan import plan_span
from dilight_review.engine.types import Frame, PairCorrespondence, Similarity
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Scene
from dilight_review.scene.project import Project
from tests.engine.test_motion import drawing

BASE = (300.0, 300.0)
BODY_STROKES = 16


def bends(start: tuple[float, float], pieces: list[tuple[float, float]]) -> np.ndarray:
    """A stroke drawn from ``start`` heading along +x: circular arcs one after another, each
    ``(length, turn in degrees)``, one cubic segment each (control points ``(3n+1, 2)``)."""
    point, heading = np.asarray(start, dtype=float), 0.0
    points = [point]
    for length, turn_degrees in pieces:
        turn = math.radians(turn_degrees)
        handle = 4.0 / 3.0 * math.tan(abs(turn) / 4.0) * length / abs(turn)
        chord = 2.0 * length / abs(turn) * math.sin(abs(turn) / 2.0)
        end = point + chord * np.array([math.cos(heading + turn / 2), math.sin(heading + turn / 2)])
        points += [point + handle * np.array([math.cos(heading), math.sin(heading)]),
                   end - handle * np.array([math.cos(heading + turn),
                                            math.sin(heading + turn)]), end]
        point, heading = end, heading + turn
    return np.array(points)


def turn_about(centre: tuple[float, float], degrees: float) -> Similarity:
    turn = Similarity(1.0, math.radians(degrees))
    shift = np.asarray(centre) - turn.apply(np.asarray(centre))
    return Similarity(1.0, math.radians(degrees), float(shift[0]), float(shift[1]))


def tail(bend: float, swing: float) -> np.ndarray:
    """A tail hanging from :data:`BASE`: an S of two arcs turning by ``bend`` and ``−bend``
    degrees, swung by ``swing`` degrees about its base."""
    return turn_about(BASE, swing).apply(bends(BASE, [(80.0, bend), (80.0, -bend)]))


def cat(tail_a: np.ndarray, tail_b: np.ndarray, body_seed: int = 3,
        reversed_in_b: tuple[bool, ...] = ()) -> Scene:
    """Key i (frame 1) and key j (frame 9): a still ``body`` layer of
    :data:`BODY_STROKES` strokes (``b<k>``) and a one-stroke ``tail`` layer (``t``), drawn
    without guidelines; key j's strokes run backwards where ``reversed_in_b`` says (body
    strokes first, then the tail)."""
    body = drawing(body_seed, BODY_STROKES)
    flips = list(reversed_in_b) + [False] * (BODY_STROKES + 1 - len(reversed_in_b))

    def key(frame: int, tail_points: np.ndarray, flip: list[bool]) -> Key:
        strokes = [*body, tail_points]
        drawn = [points[::-1] if back else points for points, back in zip(strokes, flip,
                                                                         strict=True)]
        return Key(frame, "", {
            "body": LayerKey(curves=tuple(Curve(f"b{k}", points)
                                          for k, points in enumerate(drawn[:-1]))),
            "tail": LayerKey(curves=(Curve("t", drawn[-1]),))})
    return Scene(512.0, 512.0, 24.0, (Layer("body", "body"), Layer("tail", "tail")),
                 (key(1, tail_a, [False] * (BODY_STROKES + 1)), key(9, tail_b, flips)))


def tail_stroke(frame: Frame) -> np.ndarray:
    """The frame's tail stroke, 20 samples ``(20, 2)``."""
    found = [drawable for drawable in frame.drawables if drawable.source_a == "t"]
    assert len(found) == 1
    return sample_uniform(found[0].paths[0], 20)


def test_a_tail_swinging_about_its_base_swings_instead_of_turning_over() -> None:
    # an S-shaped tail swings 60° about its base and bends a little more: laid backwards, key
    # i's tail fits key j's as well as forwards (an S turned half a turn is an S run the
    # other way), and by shape alone the engine turned it over through 132°
    tail_a, tail_b = tail(60.0, 0.0), tail(80.0, -60.0)
    scene = cat(tail_a, tail_b)
    pair = correspond_pair(scene, 0, 1, Project())
    layer = pair.layers["tail"]
    assert [(m.a, m.b, m.reversed) for m in layer.matches] == [("t", "t", False)]
    assert abs(math.degrees(layer.similarity.angle)) < 90.0
    plan = plan_span(scene, Project(), pair)
    halfway = tail_stroke(plan.frame(0.5, 5))
    truth = sample_uniform(tail(70.0, -30.0), 20)
    assert math.dist(halfway[0], BASE) < 10.0  # the tail stays on the body
    assert float(np.hypot(*(halfway - truth).T).max()) < 15.0  # a tail 160 long
    # the keys are the keys
    assert float(np.abs(tail_stroke(plan.frame(0.0, 1)) - sample_uniform(tail_a, 20)).max()
                 ) < 1e-9
    assert float(np.abs(tail_stroke(plan.frame(1.0, 9)) - sample_uniform(tail_b, 20)).max()
                 ) < 1e-9


def test_files_that_keep_directions_are_trusted_and_freely_drawn_ones_are_not() -> None:
    tail_a, tail_b = tail(60.0, 0.0), tail(80.0, -60.0)
    assert direction_evidence(PreparedLayers(kept := cat(tail_a, tail_b)), 0, 1)
    assert correspond_pair(kept, 0, 1, Project()).layers["tail"].matches[0].reversed is False
    rng = np.random.default_rng(7)
    free = cat(tail_a, tail_b, reversed_in_b=tuple(bool(b) for b in rng.random(17) < 0.5))
    assert not direction_evidence(PreparedLayers(free), 0, 1)


def correspondence_without_directions(scene: Scene) -> PairCorrespondence:
    """The correspondence with drawn directions never used as evidence."""
    cache = PreparedLayers(scene)
    cache.directions[(0, 1)] = False
    return correspond_pair(scene, 0, 1, Project(), cache=cache)


@given(st.integers(0, 10_000), st.lists(st.booleans(), min_size=BODY_STROKES + 1,
                                        max_size=BODY_STROKES + 1))
@settings(max_examples=20, deadline=None)
def test_strokes_drawn_either_way_give_exactly_the_matches_of_no_direction_evidence(
        seed: int, flips: list[bool]) -> None:
    # a third of the strokes or more run the other way in key j: strokes drawn either way
    assume(BODY_STROKES / 3 <= sum(flips) <= 2 * BODY_STROKES / 3 + 1)
    scene = cat(tail(60.0, 0.0), tail(80.0, -60.0), body_seed=seed,
                reversed_in_b=tuple(flips))
    assert not direction_evidence(PreparedLayers(scene), 0, 1)
    found = correspond_pair(scene, 0, 1, Project())
    expected = correspondence_without_directions(scene)
    for path in ("body", "tail"):
        layer, other = found.layers[path], expected.layers[path]
        assert layer.similarity == other.similarity
        assert [(m.a, m.b, m.reversed) for m in layer.matches] == [
            (m.a, m.b, m.reversed) for m in other.matches]
        assert [m.distance for m in layer.matches] == [m.distance for m in other.matches]
        assert [m.confidence for m in layer.matches] == [m.confidence
                                                         for m in other.matches]


def test_the_directed_cost_charges_a_stroke_laid_on_its_partner_backwards() -> None:
    stroke = bends((100.0, 100.0), [(80.0, 60.0), (80.0, -60.0)])
    forward, backward = [stroke], [stroke[::-1].copy()]
    for directed in (False, True):
        judge = motion.MotionJudge(forward, forward, directed)
        assert judge.costs([Similarity()])[0] < 1e-9
    assert motion.MotionJudge(forward, backward).costs([Similarity()])[0] < 1e-9
    directed = motion.MotionJudge(forward, backward, directed=True)
    assert directed.costs([Similarity()])[0] == pytest.approx(directed.cap)


@given(st.integers(0, 10_000))
@settings(max_examples=20, deadline=None)
def test_both_ways_of_a_pair_agree_with_the_eq1_distance_and_its_orientation(
        seed: int) -> None:
    rng = np.random.default_rng(seed)
    first = [rng.normal(0.0, 30.0, (3 * int(n) + 1, 2)) for n in rng.integers(1, 5, 6)]
    second = [rng.normal(0.0, 30.0, (3 * int(n) + 1, 2)) for n in rng.integers(1, 5, 6)]
    rows, columns = rng.integers(0, 6, 12), rng.integers(0, 6, 12)
    ways = oriented_pair_distances(first, second, rows, columns)
    distances, flipped = pair_distances(first, second, rows, columns)
    assert np.array_equal(flipped, ways.backward_shape < ways.forward_shape)
    assert np.allclose(np.where(flipped, ways.backward, ways.forward), distances,
                       rtol=1e-12, atol=1e-9)


def test_a_pair_shape_barely_reverses_keeps_its_drawn_direction() -> None:
    # a bar turned by 95° under no motion: reversed it is a little closer than forwards
    bar = np.array([[200.0, 250.0], [240.0, 250.0], [280.0, 250.0], [320.0, 250.0]])
    turned = turn_about((260.0, 250.0), 95.0).apply(bar)
    still = drawing(5, 6)
    scene = Scene(512.0, 512.0, 24.0, (Layer("art", "art"),), tuple(
        Key(frame, "", {"art": LayerKey(curves=tuple(
            Curve(f"s{k}", points) for k, points in enumerate([*still, stroke])))})
        for frame, stroke in ((1, bar), (9, turned))))
    prepared = prepare_with_transform(scene, "art", 0, 1)  # no motion; every pair allowed
    by_shape = {m.a: m for m in solve_layer(prepared, 100.0).matches}
    assert by_shape["s6"].b == "s6" and by_shape["s6"].reversed
    kept = {m.a: m for m in solve_layer(replace(prepared, directed=True), 100.0).matches}
    assert kept["s6"].b == "s6" and not kept["s6"].reversed
    ways = oriented_pair_distances(prepared.art_a, prepared.art_b, [6], [6])
    assert kept["s6"].distance == ways.forward[0] > by_shape["s6"].distance
    # pairs that run forwards already are as shape left them
    assert all(kept[k].distance == by_shape[k].distance and not kept[k].reversed
               for k in kept if k != "s6")
    # the picker offers the pair as the matching would make it
    offered = {other: (distance, back) for other, distance, back in candidates(
        replace(prepared, directed=True), "a", "s6")}
    assert offered["s6"] == (kept["s6"].distance, False)
