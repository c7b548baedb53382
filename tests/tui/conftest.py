"""Fixtures of the reviewer's tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from textual.widgets import Input
from tui_helpers import open_session

from dilight_review.session import Session


@pytest.fixture(autouse=True)
def no_cursor_blink(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Inputs do not blink: a snapshot must not depend on when it was taken."""
    monkeypatch.setattr(Input.cursor_blink, "_default", False)
    yield


@pytest.fixture(autouse=True)
def isolated_config(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """No user keymap or data folder of the machine running the tests leaks in."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))


@pytest.fixture
def session(tmp_path: Path) -> Session:
    """A session over a copy of the limb-swing sample, project file created."""
    return open_session(tmp_path / "shot")
