"""Small dialogs: typed values (threshold, pivot and z) and the span's easing.

A dialog does not edit anything itself: it hands what was typed to a ``submit`` callback
that makes the edit through the session and returns an error message, or ``None`` when the
edit was made. An error is shown in the dialog, which stays open for a correction; the
project is unchanged until the callback succeeds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar, TypeVar

from textual.app import ComposeResult
from textual.binding import BindingType
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Label, OptionList, Static
from textual.widgets.option_list import Option

from dilight_review.terminal_text import markup_safe
from dilight_review.tui import keymap
from dilight_review.tui.widgets.text_input import TextInput

#: Returns an error message, or ``None`` when the values were applied.
SubmitValues = Callable[[dict[str, str]], str | None]
SubmitText = Callable[[str], str | None]


@dataclass(frozen=True)
class Field:
    """One input of a ``ValueDialog``.

    Attributes:
        name: the key of the value in the submitted dict.
        label: what the user reads beside the input.
        value: the initial text.
        placeholder: shown while the input is empty.
    """

    name: str
    label: str
    value: str = ""
    placeholder: str = ""


ResultT = TypeVar("ResultT")


class FormDialog(ModalScreen[ResultT]):
    """A form with Apply and Cancel buttons: Enter in an input or Apply calls ``apply``;
    Cancel or the close key dismisses with ``cancelled``."""

    BINDINGS: ClassVar[list[BindingType]] = keymap.bindings(keymap.DIALOG_KEYS)

    def __init__(self, cancelled: ResultT, classes: str | None = None) -> None:
        super().__init__(classes=classes)
        self.cancelled = cancelled

    def apply(self) -> None:
        """Check the form and dismiss with its result (subclasses)."""
        raise NotImplementedError

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.apply()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        if event.button.id == "apply":
            self.apply()
        else:
            self.dismiss(self.cancelled)

    def action_close(self) -> None:
        """Close without changes."""
        self.dismiss(self.cancelled)


class ValueDialog(FormDialog[bool]):
    """Labelled inputs, an error line, Apply and Cancel; dismisses with ``True`` once the
    submit callback accepted the values, ``False`` on cancel."""

    def __init__(self, title: str, fields: Sequence[Field], submit: SubmitValues,
                 hint: str = "") -> None:
        super().__init__(False, classes="dialog-screen")
        self.dialog_title = title
        self.fields = tuple(fields)
        self.submit = submit
        self.hint = hint

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.dialog_title, classes="dialog-title")
            for field in self.fields:
                with Horizontal(classes="field"):
                    yield Label(field.label, classes="field-label")
                    yield TextInput(field.value, placeholder=field.placeholder,
                                id=f"field-{field.name}")
            if self.hint:
                yield Static(self.hint, classes="dialog-hint")
            yield Static("", id="dialog-error", classes="dialog-error")
            with Horizontal(classes="dialog-buttons"):
                yield Button("Apply", variant="primary", id="apply")
                yield Button("Cancel", id="cancel")

    def values(self) -> dict[str, str]:
        """The text of every input, by field name."""
        return {field.name: self.query_one(f"#field-{field.name}", TextInput).value
                for field in self.fields}

    def apply(self) -> None:
        """Hand the values to the callback; close on success, show the error otherwise."""
        error = self.submit(self.values())
        if error is None:
            self.dismiss(True)
        else:
            self.query_one("#dialog-error", Static).update(markup_safe(error))


class EasingDialog(ModalScreen[bool]):
    """The span's easing: pick a preset or type ``cubic-bezier(x1, y1, x2, y2)``."""

    BINDINGS: ClassVar[list[BindingType]] = keymap.bindings(keymap.DIALOG_KEYS)

    def __init__(self, title: str, current: str, presets: Sequence[str],
                 submit: SubmitText) -> None:
        super().__init__(classes="dialog-screen")
        self.dialog_title = title
        self.current = current
        self.presets = tuple(presets)
        self.submit = submit

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.dialog_title, classes="dialog-title")
            yield OptionList(*(Option(name, id=name) for name in self.presets),
                             id="easing-presets")
            with Horizontal(classes="field"):
                yield Label("easing", classes="field-label")
                yield TextInput(self.current, placeholder="cubic-bezier(0.4, 0, 0.2, 1)",
                            id="easing-text")
            yield Static("Enter on a preset applies it; or type a cubic-bezier and press "
                         "Enter.", classes="dialog-hint")
            yield Static("", id="dialog-error", classes="dialog-error")

    def on_mount(self) -> None:
        options = self.query_one("#easing-presets", OptionList)
        if self.current in self.presets:
            options.highlighted = self.presets.index(self.current)
        options.focus()

    def apply(self, text: str) -> None:
        """Hand the text to the callback; close on success, show the error otherwise."""
        error = self.submit(text)
        if error is None:
            self.dismiss(True)
        else:
            self.query_one("#dialog-error", Static).update(markup_safe(error))

    def on_option_list_option_highlighted(self, event: OptionList.OptionHighlighted) -> None:
        if event.option.id is not None:
            self.query_one("#easing-text", Input).value = event.option.id

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        event.stop()
        if event.option.id is not None:
            self.apply(event.option.id)

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.apply(event.value)

    def action_close(self) -> None:
        """Close without changes."""
        self.dismiss(False)
