"""The status line: the keys that matter in the current context, as the keymap binds them."""

from __future__ import annotations

from collections.abc import Mapping

from textual.content import Content
from textual.widgets import Static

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
    """One line of keys and what they do, for the focused panel or the playback."""

    DEFAULT_CSS = """
    KeyBar {
        height: 1;
        background: $panel;
        padding: 0 1;
        text-wrap: nowrap;
        text-overflow: ellipsis;
    }
    """

    def show_context(self, context: str, keys: Mapping[str, str]) -> None:
        """Show the keys of a context."""
        self.update(status_content(context, keys))
