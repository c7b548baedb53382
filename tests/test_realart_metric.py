"""The real-art benchmark's metric and baselines on synthetic outlines."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.realart import (
    arc_samples,
    chamfer,
    flatten_cubic,
    in_layers,
    outline_samples,
    read_corpus,
    shuffled_ids,
    straight_blend,
)
from dilight_review.errors import InputError
from dilight_review.scene.model import Curve, Key, LayerKey, Region

coordinates = st.floats(-200.0, 200.0, allow_nan=False, allow_infinity=False)


def line(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """A straight cubic from (x0, y0) to (x1, y1)."""
    return np.linspace((x0, y0), (x1, y1), 4)


@given(coordinates, coordinates, st.floats(10.0, 300.0), st.floats(0.0, 2 * np.pi))
@settings(max_examples=40, deadline=None)
def test_chamfer_of_identical_outlines_is_zero(x: float, y: float, length: float,
                                               angle: float) -> None:
    end = (x + length * np.cos(angle), y + length * np.sin(angle))
    samples = arc_samples(flatten_cubic(line(x, y, *end)))
    assert chamfer(samples, samples.copy(), 1e3) == 0.0


@given(st.floats(20.0, 300.0), st.floats(0.5, 40.0), st.floats(0.0, 2 * np.pi))
@settings(max_examples=40, deadline=None)
def test_chamfer_of_an_outline_moved_across_itself_is_the_move(length: float, shift: float,
                                                               angle: float) -> None:
    direction = np.array([np.cos(angle), np.sin(angle)])
    normal = np.array([-direction[1], direction[0]])
    start, end = np.zeros(2), length * direction
    first = arc_samples(flatten_cubic(line(*start, *end)))
    second = arc_samples(flatten_cubic(line(*(start + shift * normal), *(end + shift * normal))))
    assert chamfer(first, second, 1e3) == pytest.approx(shift, rel=1e-6)


def test_arc_samples_are_one_pixel_apart_on_a_circle() -> None:
    # a circle of radius 50 as four cubic quarters
    k = 0.5522847498 * 50.0
    points = np.array([(50, 0), (50, k), (k, 50), (0, 50), (-k, 50), (-50, k), (-50, 0),
                       (-50, -k), (-k, -50), (0, -50), (k, -50), (50, -k), (50, 0)], float)
    samples = arc_samples(flatten_cubic(points, closed=True))
    steps = np.linalg.norm(np.diff(samples, axis=0), axis=1)
    assert samples.shape[0] == pytest.approx(2 * np.pi * 50 + 1, abs=2)
    assert np.all(steps <= 1.0 + 1e-9) and np.all(steps > 0.95)
    assert np.allclose(np.linalg.norm(samples, axis=1), 50.0, atol=0.05)


def test_chamfer_with_one_side_empty_is_the_given_penalty() -> None:
    samples = arc_samples(flatten_cubic(line(0, 0, 10, 0)))
    assert chamfer(samples, np.zeros((0, 2)), 777.0) == 777.0
    assert chamfer(np.zeros((0, 2)), np.zeros((0, 2)), 777.0) == 0.0


def drawing(*polylines: tuple[str, str, np.ndarray]) -> list[tuple[str, str, np.ndarray]]:
    return [(layer, kind, flatten_cubic(points, kind == "fill")) for layer, kind, points
            in polylines]


def test_straight_blend_gives_the_keys_at_alpha_zero_and_one() -> None:
    key_a = drawing(("arm", "stroke", line(0, 0, 100, 0)), ("arm", "stroke", line(0, 10, 0, 90)),
                    ("arm", "stroke", line(5, 5, 6, 6)), ("body", "fill", line(0, 0, 50, 50)))
    key_c = drawing(("arm", "stroke", line(30, 30, 60, 90)), ("arm", "stroke", line(9, 9, 99, 9)),
                    ("body", "fill", line(10, 0, 0, 70)), ("leg", "stroke", line(1, 2, 3, 4)))
    for alpha, key in ((0.0, key_a), (1.0, key_c)):
        blended = straight_blend(key_a, key_c, alpha)
        assert chamfer(outline_samples(blended), outline_samples(key), 1e3) == pytest.approx(
            0.0, abs=1e-9)


def test_straight_blend_pairs_strokes_by_document_order_within_a_layer() -> None:
    key_a = drawing(("arm", "stroke", line(0, 0, 100, 0)),
                    ("leg", "stroke", line(0, 50, 100, 50)))
    key_c = drawing(("leg", "stroke", line(0, 70, 100, 70)),
                    ("arm", "stroke", line(0, 20, 100, 20)))
    blended = {layer: polyline for layer, _, polyline in straight_blend(key_a, key_c, 0.5)}
    assert np.allclose(blended["arm"][:, 1], 10.0)
    assert np.allclose(blended["leg"][:, 1], 60.0)


def test_keyed_layers_include_their_sub_layers() -> None:
    assert in_layers("R hand/Outlines", ["R hand"])
    assert in_layers("cola", ["cola"])
    assert not in_layers("R hand 2", ["R hand"])


def test_shuffled_ids_keep_every_curve_and_its_region() -> None:
    curves = tuple(Curve(f"arm-{k}", line(k, 0, k, 10)) for k in range(6))
    region = Region("fill-1", ("arm-2", "arm-3"))
    key = Key(1, "", {"arm": LayerKey(curves=curves, regions=(region,))})
    shuffled = shuffled_ids(key, random.Random(3)).layer("arm")
    assert [curve.id for curve in shuffled.curves] != [curve.id for curve in curves]
    by_id = {curve.id: curve for curve in shuffled.curves}
    assert sorted(by_id) == sorted(curve.id for curve in curves)
    bounded = [by_id[curve_id].points for curve_id in shuffled.regions[0].contour]
    assert np.array_equal(bounded[0], curves[2].points)
    assert np.array_equal(bounded[1], curves[3].points)


def test_a_missing_corpus_is_named(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not there"):
        read_corpus(tmp_path / "nowhere")
    with pytest.raises(InputError, match="no sequence"):
        read_corpus(tmp_path)
