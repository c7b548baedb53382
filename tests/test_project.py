"""The project file: round trip, validation errors that name the field, atomic saves, and the
report of what changed under a project."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from dilight_review.errors import InputError
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Scene
from dilight_review.scene.project import (
    Fix,
    KeyFile,
    LastView,
    Project,
    ReviewedMatch,
    check_project,
    project_for_keys,
    project_from_dict,
    project_to_dict,
    read_project,
    save_project,
)


def full_project() -> Project:
    project = Project(keys=(KeyFile("a.0001.svg", "0" * 64, 1), KeyFile("a.0009.svg", "", 9)),
                      fps=12.0)
    project = project.with_layer_settings("arm", threshold=35.0, unmatched="drop")
    project = project.with_key_layer_settings(1, "arm", pivot=(10.5, -3.0), z=2.0)
    project = project.with_easing(1, 9, "cubic-bezier(0.1, 0.7, 1, 0.1)")
    project = project.with_fix(Fix("arm", 1, 9, "force", "upper", "upper-2"))
    project = project.with_fix(Fix("arm", 1, 9, "forbid", "hand", "thumb"))
    project = project.with_pair_threshold("arm", 1, 9, 20.0)
    project = project.with_pair_threshold("leg", 1, 9, None)
    project = project.with_reviewed([ReviewedMatch("arm", 1, 9, "elbow", "elbow-2")])
    project = project.with_last_view(LastView(1, 9, "arm"))
    return project.with_keymap({"match.next_doubtful": "N"})


def test_save_and_read_give_back_every_setting_and_fix(tmp_path: Path) -> None:
    path = tmp_path / "shot.dilight.json"
    project = full_project()
    save_project(project, path)
    assert read_project(path) == project
    assert read_project(path).fixes_for("arm", 1, 9)[1].kind == "forbid"


def test_a_new_force_replaces_an_older_force_of_the_same_curve() -> None:
    project = Project().with_fix(Fix("arm", 1, 9, "force", "a", "b"))
    project = project.with_fix(Fix("arm", 1, 9, "force", "a", "c"))
    assert [(fix.a, fix.b) for fix in project.fixes] == [("a", "c")]
    project = project.with_fix(Fix("arm", 1, 9, "forbid", "a", "c"))
    assert [(fix.kind, fix.b) for fix in project.fixes] == [("forbid", "c")]


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d.update(version=7), "version"),
        (lambda d: d["layers"]["arm"].update(threshold="high"), "layers.arm.threshold"),
        (lambda d: d["fixes"][0].pop("b"), "fixes[0]"),
        (lambda d: d["key_layers"][0].update(pivot=[1]), "key_layers[0].pivot"),
        (lambda d: d["keys"][0].update(sha256="xyz"), "keys[0].sha256"),
    ],
)
def test_a_bad_field_is_named_in_one_line(tmp_path: Path, mutate, field: str) -> None:
    document = project_to_dict(full_project())
    mutate(document)
    path = tmp_path / "bad.dilight.json"
    path.write_text(json.dumps(document))
    with pytest.raises(InputError) as raised:
        read_project(path)
    message = raised.value.one_line()
    assert str(path) in message and field in message and "\n" not in message


@pytest.mark.parametrize("content", [b"", b"{", b"\xff\xfe\x00junk", b"[1, 2]"])
def test_unreadable_project_files_are_refused(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "broken.dilight.json"
    path.write_bytes(content)
    with pytest.raises(InputError, match=r"broken\.dilight\.json"):
        read_project(path)


def test_a_save_leaves_no_temporary_file_and_replaces_a_symlink(tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere.json"
    elsewhere.write_text("keep me")
    link = tmp_path / "shot.dilight.json"
    os.symlink(elsewhere, link)
    save_project(full_project(), link)
    assert elsewhere.read_text() == "keep me"
    assert not link.is_symlink() and read_project(link) == full_project()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere.json", "shot.dilight.json"]


def _scene_with_curves(ids_a: list[str], ids_b: list[str]) -> Scene:
    def key(frame: int, ids: list[str]) -> Key:
        curves = tuple(Curve(curve_id, [[0, 0], [1, 1], [2, 1], [3, 0]]) for curve_id in ids)
        return Key(frame, "", {"arm": LayerKey(curves=curves)})

    return Scene(100, 100, layers=(Layer("arm", "arm"),), keys=(key(1, ids_a), key(9, ids_b)))


def test_a_changed_key_file_and_orphan_fixes_are_reported_and_kept(tmp_path: Path) -> None:
    first, second = tmp_path / "a.0001.svg", tmp_path / "a.0009.svg"
    first.write_text("<svg/>")
    second.write_text("<svg/>")
    project_path = tmp_path / "a.dilight.json"
    project = project_for_keys([first, second], project_path)
    project = project.with_fix(Fix("arm", 1, 9, "force", "upper", "gone"))
    project = project.with_fix(Fix("arm", 1, 9, "force", "lower", "lower"))
    save_project(project, project_path)
    second.write_text("<svg><path d='M0 0L1 1'/></svg>")

    report = check_project(read_project(project_path), project_path,
                           _scene_with_curves(["upper", "lower"], ["lower"]))
    assert report.changed_keys == ("a.0009.svg",)
    assert [fix.b for fix in report.orphan_fixes] == ["gone"]
    lines = report.messages(project_path)
    assert any("a.0009.svg changed" in line for line in lines)
    assert any("gone" in line and "kept" in line for line in lines)
    assert len(read_project(project_path).fixes) == 2


def test_pair_thresholds_override_the_layer_and_older_files_still_load() -> None:
    project = full_project()
    assert project.threshold_for("arm", 1, 9) == 20.0
    assert project.threshold_for("arm", 9, 17) == 35.0
    assert project.threshold_for("leg", 1, 9) is None
    document = project_to_dict(project)
    assert {"layer": "leg", "from_frame": 1, "to_frame": 9, "threshold": None} in document[
        "pair_thresholds"]
    del document["pair_thresholds"]
    older = project_from_dict(document)
    assert older.pair_thresholds == {}
    assert older.threshold_for("arm", 1, 9) == 35.0
    assert project.without_pair_threshold("arm", 1, 9).threshold_for("arm", 1, 9) == 35.0
