"""On a machine's first run the reviewer says that the engine is compiling, and for how
long, until it is done."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from textual.widgets import Label
from tui_helpers import open_session, review_screen, settle

from dilight_review.tui import app as app_module
from dilight_review.tui.screens.review import COMPILING


async def test_first_run_says_the_engine_is_compiling(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    finish = threading.Event()

    def compiling() -> threading.Thread:
        thread = threading.Thread(target=finish.wait, daemon=True)
        thread.start()
        return thread

    monkeypatch.setattr(app_module, "compiled_loops_ready", lambda: False)
    monkeypatch.setattr(app_module, "start_warm_up", compiling)
    session = open_session(tmp_path / "shot")
    app = app_module.make_app(session, read_user_keymap=False)
    async with app.run_test(size=(100, 30)) as pilot:
        screen = review_screen(app)
        status = screen.query_one("#compile-status")
        assert status.display
        await pilot.pause(1.2)
        label = str(screen.query_one("#compile-label", Label).render())
        assert label.startswith(COMPILING) and label.endswith(" s")
        finish.set()
        await pilot.pause(1.2)
        await settle(pilot)
        assert not status.display
        assert session.cached_correspondence(0) is not None
        assert screen.match_table.selected is not None


async def test_a_warm_machine_shows_no_compile_notice(tmp_path: Path) -> None:
    app = app_module.make_app(open_session(tmp_path / "shot"), read_user_keymap=False)
    async with app.run_test(size=(100, 30)) as pilot:
        await settle(pilot)
        assert not review_screen(app).query_one("#compile-status").display
