"""Typing in the reviewer's dialogs never loses or reorders a key, even when the terminal
delivers several keys in one read."""

from __future__ import annotations

from textual import events
from textual.widgets import Input
from tui_helpers import press, saved, settle

from dilight_review.session import Session
from dilight_review.tui.app import make_app
from dilight_review.tui.screens.dialogs import ValueDialog
from dilight_review.tui.widgets.text_input import TextInput


def typed_at_once(keys: list[str]) -> list[events.Key]:
    """Key events as the driver posts them from one read of the terminal."""
    names = {"\x7f": "backspace", "\x1b[D": "left", "\x1b[H": "home", "\x1b[3~": "delete"}
    return [events.Key(names[key], None) if key in names else events.Key(key, key)
            for key in keys]


async def test_backspace_and_characters_in_one_read_apply_in_order(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=(100, 30)) as pilot:
        await settle(pilot)
        await press(pilot, "percent_sign")
        dialog = app.screen
        assert isinstance(dialog, ValueDialog)
        field = dialog.query_one("#field-layer", Input)
        assert isinstance(field, TextInput)
        field.focus()
        field.value = ""
        await pilot.pause()
        # "45", Backspace, "2", Left, "3", Home, Delete: 432 → 32
        for event in typed_at_once(["4", "5", "\x7f", "2", "\x1b[D", "3", "\x1b[H",
                                    "\x1b[3~"]):
            app.post_message(event)
        await pilot.pause()
        await pilot.pause()
        assert field.value == "32"
        await press(pilot, "enter")
        layer = next(iter(saved(session)["layers"]))
        assert saved(session)["layers"][layer]["threshold"] == 32.0
