"""A text input that applies every key in the order it was typed.

Textual's ``Input`` inserts a printable character as soon as its key event reaches the input,
but its editing keys (Backspace, Delete, the arrows, Home, End …) are bindings, run only
after the key event has bubbled up to the application. When the terminal delivers several
keys in one read (fast typing, a paste of keys, a slow SSH link) a character that follows
Backspace is inserted before the Backspace is applied: typing ``ab``, Backspace, ``c`` gives
``ab`` instead of ``ac``. :class:`TextInput` runs its own bindings as soon as their key
reaches it, so the keys apply in order.
"""

from __future__ import annotations

from textual import events
from textual.widgets import Input


class TextInput(Input):
    """An ``Input`` whose editing keys apply in the order they were typed."""

    async def _on_key(self, event: events.Key) -> None:
        if not event.is_printable:
            for binding in self._bindings.key_to_bindings.get(event.key, ()):
                if not binding.priority and await self.app.run_action(binding.action, self):
                    event.stop()
                    event.prevent_default()
                    self._restart_blink()
                    return
        await super()._on_key(event)
