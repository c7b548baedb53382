"""The cache of prepared layers is the caller's: kept where it is passed, nowhere else."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dilight_review.engine import correspond
from dilight_review.engine.correspond import correspond_pair, prepare_layer_cached
from dilight_review.engine.prepared import PreparedLayers
from dilight_review.engine.types import Similarity
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Scene
from dilight_review.scene.project import Project
from dilight_review.session import Session


def arc(identifier: str, centre: tuple[float, float], radius: float, turn: float) -> Curve:
    angles = turn + np.linspace(0.0, 0.8 * math.pi, 7)
    return Curve(identifier, np.stack((centre[0] + radius * np.cos(angles),
                                       centre[1] + radius * np.sin(angles)), axis=-1))


def small_scene() -> Scene:
    move = Similarity(1.0, 0.3, 20.0, -10.0)

    def key(frame: int, moved: bool) -> Key:
        curves = [arc(f"c{k}", (100 + 30 * k, 100), 20 + 5 * k, 0.4 * k) for k in range(5)]
        guides = [arc("g0", (120, 110), 60, 0.0), arc("g1", (160, 90), 40, 1.0)]
        if moved:
            curves = [curve.with_points(move.apply(curve.points)) for curve in curves]
            guides = [guide.with_points(move.apply(guide.points)) for guide in guides]
        return Key(frame, f"key {frame}", {"body": LayerKey(guides=tuple(guides),
                                                            curves=tuple(curves))})

    return Scene(400.0, 300.0, layers=(Layer("body", "body"),),
                 keys=(key(1, False), key(5, True)))


def counting_prepare(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    calls: list[str] = []
    original = correspond.prepare_layer

    def counting(*args: object, **kwargs: object) -> object:
        calls.append("prepare")
        return original(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(correspond, "prepare_layer", counting)
    return calls


def test_a_cache_passed_in_prepares_each_layer_once(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = small_scene()
    calls = counting_prepare(monkeypatch)
    cache = PreparedLayers(scene)
    first = correspond_pair(scene, 0, 1, Project(), cache=cache)
    again = correspond_pair(scene, 0, 1, Project(), thresholds={"body": 50.0}, cache=cache)
    assert calls == ["prepare"] and len(cache) == 1
    assert {(m.a, m.b) for m in first.layers["body"].matches} == {
        (f"c{k}", f"c{k}") for k in range(5)}
    assert again.layers["body"].threshold == 50.0


def test_without_a_cache_nothing_is_kept_between_calls(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = small_scene()
    calls = counting_prepare(monkeypatch)
    correspond_pair(scene, 0, 1, Project())
    correspond_pair(scene, 0, 1, Project())
    assert calls == ["prepare", "prepare"]


def test_a_cache_serves_only_its_own_scene() -> None:
    with pytest.raises(ValueError, match="another scene"):
        correspond_pair(small_scene(), 0, 1, Project(), cache=PreparedLayers(small_scene()))


def test_beyond_its_budget_the_cache_drops_the_least_recently_used() -> None:
    scene = small_scene()
    cache = PreparedLayers(scene, budget=1)
    first = prepare_layer_cached(cache, "body", 0, 1)
    assert len(cache) == 1  # the one just kept stays, whatever its size
    moved = correspond.correspond_layer(scene, "body", 0, 1, Project())
    second = prepare_layer_cached(cache, "body", 0, 1, parent=moved)
    assert len(cache) == 1 and second is not first
    assert prepare_layer_cached(cache, "body", 0, 1, parent=moved) is second


def test_each_session_holds_its_own_prepared_layers(monkeypatch: pytest.MonkeyPatch) -> None:
    scene = small_scene()
    calls = counting_prepare(monkeypatch)
    one, other = Session(scene, Project()), Session(scene, Project())
    one.layer_correspondence(0, "body")
    one.set_threshold("body", 40.0)
    one.layer_correspondence(0, "body")
    one.candidates(0, "body", "a", "c0")
    assert calls == ["prepare"]
    other.layer_correspondence(0, "body")
    assert calls == ["prepare", "prepare"]
