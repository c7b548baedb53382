"""Keymaps: every binding has an id and a description, and keys can be remapped from the
user's keymap file and from the project."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
from tui_helpers import press, review_screen, saved, settle

from dilight_review.scene.project import save_project
from dilight_review.session import Session
from dilight_review.tui import keymap
from dilight_review.tui.app import make_app

SIZE = (100, 30)


def test_every_binding_has_a_unique_id_and_a_description() -> None:
    ids = [spec.id for spec in keymap.ALL_KEYS]
    assert len(ids) == len(set(ids))
    for spec in keymap.ALL_KEYS:
        assert spec.description and spec.group in keymap.GROUPS
        binding = spec.binding()
        assert binding.id == spec.id and binding.tooltip == spec.description


def test_user_keymap_path_respects_xdg(tmp_path: Path) -> None:
    assert keymap.user_keymap_path({"XDG_CONFIG_HOME": str(tmp_path)}) == (
        tmp_path / "dilight-review" / "keymap.json")
    assert keymap.user_keymap_path({"XDG_CONFIG_HOME": "relative"}) == (
        Path.home() / ".config" / "dilight-review" / "keymap.json")


def test_bad_keymap_entries_are_warnings(tmp_path: Path) -> None:
    path = tmp_path / "keymap.json"
    path.write_text(json.dumps({"match.unmatch": "X", "no.such": "y", "match.lock": 3}))
    found, warnings = keymap.read_keymap_file(path)
    assert found == {"match.unmatch": "X"}
    assert len(warnings) == 2
    path.write_text("{not json")
    assert keymap.read_keymap_file(path)[0] == {}


async def test_user_keymap_file_remaps_a_key(session: Session, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    config = tmp_path / "xdg"
    (config / "dilight-review").mkdir(parents=True)
    (config / "dilight-review" / "keymap.json").write_text(json.dumps({"match.unmatch": "X"}))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(config))
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "x")
        assert saved(session)["fixes"] == []
        await press(pilot, "X")
        assert [fix["kind"] for fix in saved(session)["fixes"]] == ["forbid"]
        status = str(review_screen(app).query_one("#key-bar").render())
        assert "X unmatch" in status


async def test_project_keymap_wins_over_the_user_file(session: Session, tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    config = tmp_path / "xdg"
    (config / "dilight-review").mkdir(parents=True)
    (config / "dilight-review" / "keymap.json").write_text(json.dumps({"match.lock": "L"}))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(config))
    assert session.project_path is not None
    save_project(replace(session.project, keymap={"match.lock": "ctrl+l"}),
                 session.project_path)
    reopened = Session.open([session.project_path])
    app = make_app(reopened)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "L")
        assert saved(reopened)["fixes"] == []
        await press(pilot, "ctrl+l")
        assert [fix["kind"] for fix in saved(reopened)["fixes"]] == ["force"]


async def test_a_broken_keymap_file_is_a_notice(session: Session, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    config = tmp_path / "xdg"
    (config / "dilight-review").mkdir(parents=True)
    (config / "dilight-review" / "keymap.json").write_text("[1, 2")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(config))
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert any("ignored" in note.message for note in app._notifications)
        await press(pilot, "x")
        assert len(saved(session)["fixes"]) == 1
