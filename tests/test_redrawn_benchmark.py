"""The redrawn line-art benchmark's generator: valid key files in the real-art layout, the same
files for the same seed, redraw effects that do what they say, and the engine against the
draw-order blend on a redrawn sequence."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchmarks.realart import read_corpus, score_corpus
from benchmarks.redrawn import (
    DEFAULT_STRENGTHS,
    Redraw,
    figure,
    write_corpus,
    write_sequence,
)
from dilight_review.scene.io import load_scene

MODEL, CHAINS = figure()
#: The ``turn`` motion: the figure turns its head and swings its arms across the sequence.
TURN = 3


def files(folder: Path) -> dict[str, bytes]:
    return {str(path.relative_to(folder)): path.read_bytes()
            for path in sorted(folder.rglob("*")) if path.is_file()}


def test_every_drawing_loads_as_a_key_of_one_layer_sharing_no_ids(tmp_path: Path) -> None:
    write_corpus(tmp_path, 2, 4, DEFAULT_STRENGTHS, seed=5)
    corpus = read_corpus(tmp_path)
    assert [animation.name for animation in corpus] == ["walk-1", "wave-1"]
    for animation in corpus:
        assert [drawing.frame for drawing in animation.drawings] == [1, 3, 5, 7]
        assert all(drawing.keyed_layers == ("figure",) for drawing in animation.drawings)
        scene = load_scene([drawing.path for drawing in animation.drawings])
        assert scene.warnings == ()
        assert [key.frame for key in scene.keys] == [1, 3, 5, 7]
        ids = [[curve.id for curve in key.layer("figure").curves] for key in scene.keys]
        assert all(len(MODEL) - len(CHAINS) <= len(drawn) <= 2 * len(MODEL) for drawn in ids)
        every = [curve_id for drawn in ids for curve_id in drawn]
        assert len(set(every)) == len(every)


def test_the_same_seed_writes_the_same_files_and_another_seed_others(tmp_path: Path) -> None:
    for name, seed in (("first", 11), ("again", 11), ("other", 12)):
        write_corpus(tmp_path / name, 1, 3, DEFAULT_STRENGTHS, seed)
    assert files(tmp_path / "first") == files(tmp_path / "again")
    assert files(tmp_path / "first").keys() == files(tmp_path / "other").keys()
    assert files(tmp_path / "first") != files(tmp_path / "other")


@pytest.mark.parametrize(("redraw", "count"), [
    (Redraw(), len(MODEL)),
    (Redraw(merge=1.0), len(MODEL) - len(CHAINS)),
    (Redraw(ids=True, order=1.0, refit=1.0, boil=1.0, reverse=1.0), len(MODEL)),
])
def test_redraw_effects_change_the_strokes_as_they_say(tmp_path: Path, redraw: Redraw,
                                                       count: int) -> None:
    folder = write_sequence(tmp_path, TURN, 3, redraw, seed=2)
    scene = load_scene(sorted(folder.glob("*.svg")))
    names = [stroke.name for stroke in MODEL]
    for key in scene.keys:
        drawn = [curve.id for curve in key.layer("figure").curves]
        assert len(drawn) == count
        if redraw == Redraw():
            assert drawn == names
        if redraw.ids:
            assert not set(drawn) & set(names)


def test_split_strokes_are_drawn_as_two_that_meet(tmp_path: Path) -> None:
    folder = write_sequence(tmp_path, TURN, 3, Redraw(split=1.0), seed=4)
    key = load_scene(sorted(folder.glob("*.svg"))).keys[0]
    curves = {curve.id: curve.points for curve in key.layer("figure").curves}
    halves = sorted(curve_id[:-2] for curve_id in curves if curve_id.endswith(".1"))
    assert len(halves) >= len(MODEL) // 2
    for name in halves:
        assert np.allclose(curves[f"{name}.1"][-1], curves[f"{name}.2"][0], atol=0.01)


def test_the_engine_beats_the_draw_order_blend_when_strokes_come_in_a_new_order(
        tmp_path: Path) -> None:
    # Same shapes, same poses: only document order and ids differ between the two corpora.
    write_sequence(tmp_path / "kept", TURN, 5, Redraw(ids=True), seed=0)
    write_sequence(tmp_path / "shuffled", TURN, 5, Redraw(ids=True, order=1.0), seed=0)
    kept, _ = score_corpus(tmp_path / "kept", [3], ["stable"], progress=False, printed=False)
    shuffled, _ = score_corpus(tmp_path / "shuffled", [3], ["stable"], progress=False,
                               printed=False)
    assert len(shuffled) == len(kept) == 3
    for case in shuffled:
        assert case.keyed["engine"] < case.keyed["blend"]
    # document order is no evidence: in another order the engine makes the same inbetweens
    assert [case.keyed["engine"] for case in shuffled] == pytest.approx(
        [case.keyed["engine"] for case in kept], rel=1e-6)
