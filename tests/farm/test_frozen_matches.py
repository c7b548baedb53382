"""Frozen matches: the frames rendered from them are the frames computed afresh, and a file
frozen from other keys, thresholds or fixes is refused in one line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from farm_helpers import dilight

from dilight_review import api
from dilight_review.export.frozen import freeze_matches, read_frozen, write_frozen
from dilight_review.export.svg import build_svg
from dilight_review.scene.io import write_scene_json
from dilight_review.session import Session


def _fixed(project: Path) -> Session:
    """The project with a threshold set and one match swapped by hand (saved)."""
    session = Session.open([project])
    for layer in session.scene.layers:
        found = session.layer_correspondence(0, layer.path)
        if len(found.matches) >= 2:
            first, second = found.matches[:2]
            session.set_threshold(layer.path, 60.0)
            session.force(0, layer.path, first.a, second.b)
            return session
    raise AssertionError("the sample has no layer with two matches")


def test_frames_from_frozen_matches_are_the_computed_frames(project: Path,
                                                            tmp_path: Path) -> None:
    session = _fixed(project)
    shot = api.load([project])
    frozen = tmp_path / "arm.matches.json"
    write_frozen(frozen, freeze_matches(shot.scene, shot.project))
    computed = api.ShotFrames(shot.scene, shot.project)
    from_file = api.ShotFrames(shot.scene, shot.project)
    from_file.pairs.update(read_frozen(frozen, shot.scene, shot.project))
    numbers = list(range(shot.scene.first_frame, shot.scene.last_frame + 1))
    canvas = (float(shot.scene.width), float(shot.scene.height))
    for mine, theirs in zip(computed(numbers), from_file(numbers), strict=True):
        assert build_svg(mine, canvas, layers=shot.scene.layers) == build_svg(
            theirs, canvas, layers=shot.scene.layers)
    forced = [match for pair in from_file.pairs.values() for layer in pair.layers.values()
              for match in layer.matches if match.source == "forced"]
    assert len(forced) == len(session.project.fixes) == 1


def test_frames_from_frozen_matches_keep_the_articulated_groups(tmp_path: Path) -> None:
    from tests.engine.articulated_figure import posed, scene_of

    figure, drawing = tmp_path / "figure.json", tmp_path / "figure.drawing"
    drawing.write_text("the keys' drawing\n")  # what the keys say they were read from
    write_scene_json(scene_of(posed(0.0, 0.0), posed(35.0, -30.0), source=str(drawing)),
                     figure)
    shot = api.load([figure])
    frozen = tmp_path / "figure.matches.json"
    write_frozen(frozen, freeze_matches(shot.scene, shot.project))
    from_file = api.ShotFrames(shot.scene, shot.project)
    from_file.pairs.update(read_frozen(frozen, shot.scene, shot.project))
    computed = api.ShotFrames(shot.scene, shot.project)
    assert [len(pair.layers["figure"].groups) for pair in from_file.pairs.values()] == [2]
    numbers = list(range(shot.scene.first_frame, shot.scene.last_frame + 1))
    for mine, theirs in zip(computed(numbers), from_file(numbers), strict=True):
        for first, second in zip(mine.drawables, theirs.drawables, strict=True):
            assert np.array_equal(first.paths[0], second.paths[0])


def _refusal(project: Path, frozen: Path, tmp_path: Path) -> str:
    result = dilight("export", project, "--svg", tmp_path / "out" / "arm.####.svg",
                     "--frames", "2", "--matches", frozen)
    assert result.exit_code == 2, result.output
    assert not (tmp_path / "out").exists()
    lines = [line for line in result.stderr.splitlines() if "changed since the project was "
             "saved" not in line]  # the project's own warning about a redrawn key
    assert len(lines) == 1, lines
    return lines[0]


@pytest.fixture
def frozen(project: Path, tmp_path: Path) -> Path:
    path = tmp_path / "arm.matches.json"
    result = dilight("freeze", project, "-o", path)
    assert result.exit_code == 0, result.output
    return path


def test_a_changed_key_hash_is_refused(project: Path, frozen: Path, tmp_path: Path) -> None:
    document = json.loads(frozen.read_text())
    document["keys"][1]["sha256"] = "0" * 64
    frozen.write_text(json.dumps(document))
    line = _refusal(project, frozen, tmp_path)
    assert line.startswith(f"dilight: {frozen}: keys[1].sha256: ")
    assert "arm.0013.svg" in line and "changed" in line


def test_a_redrawn_key_is_refused(project: Path, frozen: Path, tmp_path: Path) -> None:
    key = project.parent / "arm.0025.svg"
    key.write_text(key.read_text().replace("</svg>", "<!-- redrawn --></svg>"))
    line = _refusal(project, frozen, tmp_path)
    assert f"{frozen}: keys[2].sha256: the key file arm.0025.svg (frame 25) changed" in line


def test_changed_fixes_or_thresholds_are_refused(project: Path, frozen: Path,
                                                 tmp_path: Path) -> None:
    session = Session.open([project])
    layer = session.scene.layers[0].path
    session.set_threshold(layer, 42.0)
    assert f"thresholds: the threshold of layer {layer} changed" in _refusal(
        project, frozen, tmp_path)
    session.set_threshold(layer, None)
    found = next(session.layer_correspondence(0, path.path) for path in session.scene.layers
                 if session.layer_correspondence(0, path.path).matches)
    session.forbid(0, found.layer, found.matches[0].a, found.matches[0].b)
    assert "fixes: the project's fixes changed" in _refusal(project, frozen, tmp_path)


def test_a_threshold_set_for_one_span_is_refused(project: Path, frozen: Path,
                                                 tmp_path: Path) -> None:
    """A threshold the reviewer set for one key pair changes that pair's matches: a file
    frozen before it is stale."""
    session = Session.open([project])
    session.set_pair_threshold(1, session.scene.layers[0].path, 33.0)
    assert "span_thresholds: the thresholds set for single spans changed" in _refusal(
        project, frozen, tmp_path)


def test_not_a_frozen_file_is_refused(project: Path, tmp_path: Path) -> None:
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "dilight-project", "version": 1}))
    assert f"{other}: format: " in _refusal(project, other, tmp_path)


def test_freeze_keeps_a_current_file_and_replaces_a_stale_one(project: Path,
                                                              frozen: Path) -> None:
    before = frozen.read_bytes()
    frozen.write_bytes(before.replace(b'"format"', b' "format"', 1))  # same document
    kept = dilight("freeze", project, "-o", frozen)
    assert kept.exit_code == 0 and kept.stdout.startswith(f"kept {frozen}")
    assert frozen.read_bytes() != before
    Session.open([project]).set_threshold(Session.open([project]).scene.layers[0].path, 30.0)
    rewritten = dilight("freeze", project, "-o", frozen)
    assert rewritten.exit_code == 0 and rewritten.stdout.startswith(f"wrote {frozen}")
    assert json.loads(frozen.read_text())["thresholds"][0]["threshold"] == 30.0


def test_a_curve_the_keys_lack_is_refused(project: Path, frozen: Path, tmp_path: Path) -> None:
    document = json.loads(frozen.read_text())
    layer = next(layer for layer in document["pairs"][0]["layers"] if layer["matches"])
    layer["matches"][0]["a"] = "no-such-stroke"
    frozen.write_text(json.dumps(document))
    line = _refusal(project, frozen, tmp_path)
    assert ".matches[0].a: layer " in line and "has no 'no-such-stroke' in key 1" in line
