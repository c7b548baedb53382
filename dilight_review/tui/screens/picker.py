"""The partner picker: the candidates for a curve's partner in the other key, nearest first."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import BindingType
from textual.containers import Vertical
from textual.message import Message
from textual.screen import ModalScreen
from textual.widgets import Label, OptionList, Static
from textual.widgets.option_list import Option
from textual.worker import get_current_worker

from dilight_review.errors import InputError
from dilight_review.session import Candidate, Session, Side
from dilight_review.terminal_text import markup_safe, printable
from dilight_review.tui import keymap
from dilight_review.tui.messages import WorkFailed

#: Option id of "no partner" (curve ids never start with a NUL).
UNMATCH_OPTION = "\x00unmatch"
#: How many candidates the picker lists.
CANDIDATE_LIMIT = 20


@dataclass(frozen=True)
class PickerChoice:
    """What the user chose: a partner id, or ``None`` to leave the curve without one."""

    partner: str | None


@dataclass
class CandidatesFound(Message):
    """The candidates were computed (in a worker)."""

    candidates: list[Candidate]


class PartnerPicker(ModalScreen[PickerChoice | None]):
    """Lists candidates ``id  distance  (reversed)``; Enter picks one, Escape cancels."""

    BINDINGS: ClassVar[list[BindingType]] = keymap.bindings(keymap.DIALOG_KEYS)

    def __init__(self, session: Session, pair_index: int, layer: str, side: Side,
                 curve_id: str, partner: str | None, forbidden: tuple[str, ...] = ()) -> None:
        super().__init__(classes="dialog-screen")
        self.session = session
        self.pair_index = pair_index
        self.layer_path = layer
        self.side: Side = side
        self.curve_id = curve_id
        self.partner = partner
        self.forbidden = forbidden

    def compose(self) -> ComposeResult:
        frame_i, frame_j = self.session.pair_frames(self.pair_index)
        own, other = (frame_i, frame_j) if self.side == "a" else (frame_j, frame_i)
        with Vertical(classes="dialog", id="picker"):
            yield Label(f"Partner of {markup_safe(self.curve_id)} (key {own}) in key {other}",
                        classes="dialog-title")
            yield Static(f"layer {markup_safe(self.layer_path)} · nearest first · distance "
                         "after the light-table warp", classes="dialog-hint")
            yield OptionList(Option(Text("finding candidates…", style="dim"), disabled=True),
                             id="candidates")

    def on_mount(self) -> None:
        self.query_one("#candidates", OptionList).focus()
        self.find_candidates()

    @work(thread=True, exclusive=True, exit_on_error=False)
    def find_candidates(self) -> None:
        """Compute the candidates off the interface thread."""
        try:
            found = self.session.candidates(self.pair_index, self.layer_path, self.side,
                                            self.curve_id, limit=CANDIDATE_LIMIT)
        except Exception as error:
            problem = error.one_line() if isinstance(error, InputError) else (
                f"{type(error).__name__}: {error}")
            self.post_message(WorkFailed("finding candidates", problem))
            return
        if not get_current_worker().is_cancelled:
            self.post_message(CandidatesFound(found))

    def on_candidates_found(self, message: CandidatesFound) -> None:
        options = self.query_one("#candidates", OptionList)
        options.clear_options()
        width = max((len(printable(candidate.curve_id)) for candidate in message.candidates),
                    default=4)
        for candidate in message.candidates:
            prompt = Text(f"{printable(candidate.curve_id):<{width}}  ")
            prompt.append(f"{candidate.distance:9.2f}", style="bold")
            if candidate.reversed:
                prompt.append("  ↺ reversed", style="dim")
            if candidate.curve_id == self.partner:
                prompt.append("  current", style="green")
            if candidate.curve_id in self.forbidden:
                prompt.append("  forbidden", style="red")
            options.add_option(Option(prompt, id=candidate.curve_id))
        if not message.candidates:
            options.add_option(Option(Text("no curve in the other key", style="dim"),
                                      disabled=True))
        if self.partner is not None:
            options.add_option(None)
            options.add_option(Option(Text("no partner (unmatch)", style="red"),
                                      id=UNMATCH_OPTION))
        options.highlighted = 0 if message.candidates else None

    def on_work_failed(self, message: WorkFailed) -> None:
        self.notify(f"{message.task} failed: {message.problem}", severity="error")
        self.dismiss(None)

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        event.stop()
        option_id = event.option.id
        if option_id is None:
            return
        self.dismiss(PickerChoice(None if option_id == UNMATCH_OPTION else option_id))

    def action_close(self) -> None:
        """Close without changes."""
        self.dismiss(None)
