"""The list of fixes: every hand-made match of the shot, those that no longer fit the drawing
flagged; Enter goes to one."""

from __future__ import annotations

from typing import ClassVar

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import BindingType
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Label, OptionList, Static
from textual.widgets.option_list import Option

from dilight_review.session import FixState
from dilight_review.terminal_text import printable
from dilight_review.tui import keymap

#: What marks a fix that no longer fits the drawing (a word, not only a colour).
STALE_MARK = "✗ stale"


def fix_prompt(state: FixState) -> Text:
    """One line: ``force arm-1 → arm-2 · upper_arm · keys 1 → 13`` and, for a fix that no
    longer fits, the mark and why."""
    fix = state.fix
    arrow = "→" if fix.kind == "force" else "✕"
    prompt = Text()
    if state.problem:
        prompt.append(f"{STALE_MARK}  ", style="bold red")
    prompt.append(f"{fix.kind} {printable(fix.a)} {arrow} {printable(fix.b)}")
    prompt.append(f" · {printable(fix.layer)} · keys {fix.from_frame} → {fix.to_frame}",
                  style="dim")
    if state.problem:
        prompt.append(f"  ({printable(state.problem)})", style="red")
    return prompt


class FixesScreen(ModalScreen[FixState | None]):
    """Every fix of the project, oldest first; Enter shows one, Escape closes."""

    BINDINGS: ClassVar[list[BindingType]] = keymap.bindings(keymap.DIALOG_KEYS)

    def __init__(self, states: list[FixState]) -> None:
        super().__init__(classes="dialog-screen")
        self.states = states

    def compose(self) -> ComposeResult:
        stale = sum(1 for state in self.states if state.problem)
        with Vertical(classes="dialog", id="fixes"):
            yield Label(f"Fixes: {len(self.states)}, {stale} no longer fit the drawing",
                        classes="dialog-title")
            yield Static("Enter goes to the fix's pair and layer; c there clears it.",
                         classes="dialog-hint")
            options = [Option(fix_prompt(state), id=str(index),
                              disabled=state.pair_index is None)
                       for index, state in enumerate(self.states)]
            if not options:
                options = [Option(Text("no fix yet", style="dim"), disabled=True)]
            yield OptionList(*options, id="fix-list")

    def on_mount(self) -> None:
        self.query_one("#fix-list", OptionList).focus()

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        event.stop()
        if event.option.id is not None:
            self.dismiss(self.states[int(event.option.id)])

    def action_close(self) -> None:
        """Close without going anywhere."""
        self.dismiss(None)
