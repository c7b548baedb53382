"""Pilot tests of exporting from the reviewer: the dialog, the background export, its
progress and its outcome."""

from __future__ import annotations

from pathlib import Path

from textual.widgets import Input, RadioButton
from tui_helpers import press, review_screen, settle

from dilight_review.session import Session
from dilight_review.tui.app import make_app
from dilight_review.tui.screens.export import ExportDialog, parse_size

SIZE = (100, 30)


async def test_export_svg_frames_in_the_background(session: Session, tmp_path: Path) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "e")
        dialog = app.screen
        assert isinstance(dialog, ExportDialog)
        dialog.query_one("#kind-svg", RadioButton).value = True
        await settle(pilot)
        pattern = dialog.query_one("#export-pattern", Input)
        assert pattern.value.endswith(".svg")
        frame_i = session.pair_frames(0)[0]
        dialog.query_one("#export-frames", Input).value = f"{frame_i}-{frame_i + 3}"
        pattern.value = str(tmp_path / "out" / "arm.####.svg")
        pattern.focus()
        await press(pilot, "enter")
        assert not isinstance(app.screen, ExportDialog)
        await settle(pilot)
        written = sorted(path.name for path in (tmp_path / "out").iterdir())
        assert written == [f"arm.{frame:04d}.svg" for frame in range(frame_i, frame_i + 4)]
        assert any("wrote 4 SVG frames" in note.message for note in app._notifications)
        assert not review_screen(app).query_one("#export-status").display


async def test_export_png_relative_to_the_project(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "e")
        dialog = app.screen
        frame = session.scene.first_frame
        dialog.query_one("#export-frames", Input).value = str(frame)
        dialog.query_one("#export-size", Input).value = "10%"
        await press(pilot, "enter")
        await settle(pilot)
        assert session.project_path is not None
        renders = session.project_path.parent / "renders"
        assert [path.name for path in renders.iterdir()] == [f"arm.{frame:04d}.png"]
        assert (renders / f"arm.{frame:04d}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


async def test_bad_export_options_stay_in_the_dialog(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "e")
        dialog = app.screen
        dialog.query_one("#export-frames", Input).value = "99999"
        await press(pilot, "enter")
        assert isinstance(app.screen, ExportDialog)
        assert "outside the shot" in str(dialog.query_one("#dialog-error").render())
        dialog.query_one("#export-frames", Input).value = "1"
        dialog.query_one("#export-size", Input).value = "huge"
        await press(pilot, "enter")
        assert "not a width" in str(dialog.query_one("#dialog-error").render())
        await press(pilot, "escape")
        assert not isinstance(app.screen, ExportDialog)


async def test_an_export_that_fails_is_reported(session: Session, tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "e")
        dialog = app.screen
        dialog.query_one("#export-frames", Input).value = str(session.scene.first_frame)
        dialog.query_one("#export-pattern", Input).value = str(blocker / "x.####.png")
        await press(pilot, "enter")
        await settle(pilot)
        assert any(note.severity == "error" and "export failed" in note.message
                   for note in app._notifications)
        assert app.is_running


def test_size_field() -> None:
    assert parse_size("") == (None, None)
    assert parse_size("1920") == (1920, None)
    assert parse_size("50%") == (None, 0.5)
    assert parse_size("2x") == (None, 2.0)
