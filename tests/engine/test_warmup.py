"""The warm-up shot the reviewer corresponds in the background at launch."""

from __future__ import annotations

from dilight_review.engine.warmup import start_warm_up, warm_up


def test_the_warm_up_shot_matches_every_stroke_to_itself() -> None:
    pair = warm_up()
    for layer, curves in (("guided", 5), ("plain", 4)):
        matches = pair.layers[layer].matches
        assert len(matches) == curves and all(match.a == match.b for match in matches)
    assert {(m.a, m.b) for m in pair.layers["guided"].guides} == {("g1", "g1"), ("g2", "g2")}


def test_the_warm_up_runs_in_a_background_thread() -> None:
    thread = start_warm_up()
    assert thread.daemon
    thread.join(timeout=120)
    assert not thread.is_alive()
