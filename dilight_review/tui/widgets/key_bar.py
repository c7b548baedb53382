"""The status line: the keys that matter in the current context, as the keymap binds them,
or for a few seconds what the last edit did."""

from __future__ import annotations

from collections.abc import Mapping

from textual.content import Content
from textual.widgets import Static

from dilight_review.terminal_text import printable
from dilight_review.tui import keymap


def status_content(context: str, keys: Mapping[str, str]) -> Content:
    """``[ ] pair  m partner  x unmatch …`` for a context of ``keymap.STATUS_LINES``."""
    parts: list[str | tuple[str, str]] = []
    for binding_ids, label in keymap.STATUS_LINES[context]:
        if parts:
            parts.append("  ")
        shown = " ".join(keymap.first_key_display(keymap.spec_by_id(binding_id), keys)
                         for binding_id in binding_ids)
        if shown:
            parts.append((shown, "bold $accent"))
            parts.append(" ")
        parts.append(label)
    return Content.assemble(*parts)


class KeyBar(Static):
    """One line of keys and what they do, for the focused panel or the playback; a message
    (``say``) takes the line until the keys are shown again.

    The line is one row whatever it shows (cut with an ellipsis): a new text repaints the
    line and never lays the screen out again.
    """

    DEFAULT_CSS = """
    KeyBar {
        height: 1;
        background: $panel;
        padding: 0 1;
        text-wrap: nowrap;
        text-overflow: ellipsis;
    }
    """

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self._keys = Content()
        #: The message shown instead of the keys, if any.
        self.message: str | None = None

    def show_context(self, context: str, keys: Mapping[str, str]) -> None:
        """Show the keys of a context (in place of a message)."""
        self._keys = status_content(context, keys)
        self.message = None
        self.update(self._keys, layout=False)

    def say(self, message: str) -> None:
        """Show ``message`` instead of the keys, as written (names in it from the user's
        files are never read as markup)."""
        self.message = message
        self.update(Content.assemble(("✓ ", "bold $success"), printable(message)),
                    layout=False)

    def show_keys(self) -> None:
        """Show the keys again after a message."""
        if self.message is not None:
            self.message = None
            self.update(self._keys, layout=False)
