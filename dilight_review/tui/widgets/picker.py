"""The partner picker: a panel beside the light table listing the candidates for a curve's
partner in the other key, nearest first.

Typing filters the candidates by id or label; the arrow keys move through them and the preview
draws the one under the cursor; Enter makes it the partner, Escape closes the panel. The
panel only says what the user did (``PartnerPicker.Highlighted``, ``Chosen``, ``Closed``):
the review screen draws the candidate and makes the edit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from rich.text import Text
from textual import events, work
from textual.app import ComposeResult
from textual.binding import BindingType
from textual.containers import Vertical
from textual.message import Message
from textual.widgets import Input, Label, OptionList, Static
from textual.widgets.option_list import Option
from textual.worker import get_current_worker

from dilight_review.errors import InputError
from dilight_review.scene.model import Curve
from dilight_review.session import Candidate, Session, Side
from dilight_review.terminal_text import printable
from dilight_review.tui import keymap
from dilight_review.tui.messages import WorkFailed
from dilight_review.tui.widgets.match_table import format_distance, short_id
from dilight_review.tui.widgets.text_input import TextInput

#: Option id of "no partner" (curve ids never start with a NUL).
UNMATCH_OPTION = "\x00unmatch"
#: How many candidates the picker lists (the nearest of those the filter keeps).
CANDIDATE_LIMIT = 20
#: Width of a candidate's id in the list (longer ids are cut in the middle), and of the
#: panel (border, padding, the row and a scroll bar).
CANDIDATE_ID_WIDTH = 17
PICKER_WIDTH = CANDIDATE_ID_WIDTH + 22


@dataclass
class CandidatesFound(Message):
    """The candidates were computed (in a worker): every curve of the other key, nearest
    first."""

    candidates: list[Candidate]


class CandidateList(OptionList, can_focus=False):
    """The candidates; never focused, so that typed keys stay in the filter field (a click
    on a row still picks it)."""


def candidate_prompt(candidate: Candidate, partner: str | None,
                     forbidden: tuple[str, ...]) -> Text:
    """A list row: ``id  distance  ↺`` (reversed), and ``current`` or ``forbidden``."""
    shown = short_id(printable(candidate.curve_id), CANDIDATE_ID_WIDTH)
    prompt = Text(shown.ljust(CANDIDATE_ID_WIDTH) + " ")
    prompt.append(f"{format_distance(candidate.distance):>5}", style="bold")
    prompt.append(" ↺" if candidate.reversed else "  ", style="dim")
    if candidate.curve_id == partner:
        prompt.append(" current", style="green")
    elif candidate.curve_id in forbidden:
        prompt.append(" forbid", style="red")
    return prompt


class PartnerPicker(Vertical):
    """Candidates ``id  distance  (↺ reversed)`` for the partner of ``curve_id``, filtered by
    what is typed."""

    BINDINGS: ClassVar[list[BindingType]] = keymap.bindings(keymap.PICKER_KEYS)

    DEFAULT_CSS = f"""
    PartnerPicker {{
        width: {PICKER_WIDTH};
        height: 1fr;
        border: round $accent;
        padding: 0 1;
    }}
    PartnerPicker #picker-title {{
        text-style: bold;
        width: 100%;
    }}
    PartnerPicker #picker-filter {{
        height: 1;
        border: none;
        padding: 0 1;
        margin: 1 0;
        background: $boost;
    }}
    PartnerPicker #picker-filter:focus {{
        background: $primary 35%;
    }}
    PartnerPicker #candidates {{
        height: 1fr;
        border: none;
        padding: 0;
    }}
    PartnerPicker #picker-count {{
        height: auto;
        color: $text-muted;
    }}
    """

    @dataclass
    class Highlighted(Message):
        """The cursor is on a candidate (``None``: on no candidate)."""

        curve_id: str | None

    @dataclass
    class Chosen(Message):
        """The user picked a partner (``None``: no partner, unmatch the curve)."""

        partner: str | None

    class Closed(Message):
        """The user closed the picker without a choice."""

    def __init__(self, session: Session, pair_index: int, layer: str, side: Side,
                 curve_id: str, partner: str | None, forbidden: tuple[str, ...] = ()) -> None:
        super().__init__(id="picker")
        self.border_title = "partner"
        self.session = session
        self.pair_index = pair_index
        self.layer_path = layer
        self.side: Side = side
        self.curve_id = curve_id
        self.partner = partner
        self.forbidden = forbidden
        self.candidates: list[Candidate] | None = None
        self._highlighted: str | None = None

    @property
    def candidate_side(self) -> Side:
        """The side the candidates come from: the other key."""
        return "b" if self.side == "a" else "a"

    def compose(self) -> ComposeResult:
        frame_i, frame_j = self.session.pair_frames(self.pair_index)
        own, other = (frame_i, frame_j) if self.side == "a" else (frame_j, frame_i)
        yield Label(Text(f"Partner of {printable(self.curve_id)} (key {own}) in key {other}"),
                    id="picker-title")
        yield TextInput(placeholder="type to filter by id or label", id="picker-filter")
        yield CandidateList(Option(Text("finding candidates…", style="dim"), disabled=True),
                            id="candidates")
        yield Static(id="picker-count")

    def on_mount(self) -> None:
        self.filter_field.focus()
        self.find_candidates()

    @property
    def filter_field(self) -> Input:
        """The field whose text filters the candidates."""
        return self.query_one("#picker-filter", Input)

    @property
    def options(self) -> OptionList:
        """The list of candidates."""
        return self.query_one("#candidates", OptionList)

    @property
    def highlighted(self) -> str | None:
        """The id of the candidate under the cursor."""
        return self._highlighted

    @work(thread=True, exclusive=True, exit_on_error=False)
    def find_candidates(self) -> None:
        """Compute the candidates off the interface thread."""
        try:
            found = self.session.candidates(self.pair_index, self.layer_path, self.side,
                                            self.curve_id, limit=len(self._other_curves()))
        except Exception as error:
            problem = error.one_line() if isinstance(error, InputError) else (
                f"{type(error).__name__}: {error}")
            self.post_message(WorkFailed("finding candidates", problem))
            return
        if not get_current_worker().is_cancelled:
            self.post_message(CandidatesFound(found))

    def _other_curves(self) -> tuple[Curve, ...]:
        key_i, key_j = self.session.pair_keys(self.pair_index)
        return self.session.layer_curves(key_j if self.side == "a" else key_i,
                                         self.layer_path)

    def on_candidates_found(self, message: CandidatesFound) -> None:
        message.stop()
        self.candidates = message.candidates
        self.show_candidates()

    def on_work_failed(self, message: WorkFailed) -> None:
        message.stop()
        self.notify(f"{message.task} failed: {message.problem}", severity="error")
        self.post_message(self.Closed())

    def matching(self) -> list[Candidate]:
        """The candidates whose id or label contains the typed text (any case), nearest
        first."""
        wanted = self.filter_field.value.strip().casefold()
        return [candidate for candidate in self.candidates or ()
                if wanted in candidate.curve_id.casefold()
                or wanted in candidate.label.casefold()]

    def show_candidates(self) -> None:
        """List the nearest candidates the filter keeps, the cursor staying on its
        candidate when it is still listed."""
        if self.candidates is None:
            return
        keep = self._highlighted
        found = self.matching()
        shown = found[:CANDIDATE_LIMIT]
        options = self.options
        options.clear_options()
        options.add_options([Option(candidate_prompt(candidate, self.partner, self.forbidden),
                                    id=candidate.curve_id) for candidate in shown])
        if not shown:
            typed = self.filter_field.value.strip()
            options.add_option(Option(Text(f"no stroke id or label contains "
                                           f"{printable(typed)!r}"
                                           if typed else "no curve in the other key",
                                           style="dim"), disabled=True))
        if self.partner is not None:
            options.add_option(None)
            options.add_option(Option(Text("no partner (unmatch)", style="red"),
                                      id=UNMATCH_OPTION))
        ids = [candidate.curve_id for candidate in shown]
        options.highlighted = ids.index(keep) if keep in ids else (0 if shown else None)
        if not shown:
            self._announce(None)
        total = len(self.candidates)
        count = f"{len(found)} of {total} match" if len(found) != total else (
            f"{total} candidates")
        if len(shown) < len(found):
            count += f", nearest {len(shown)} listed"
        self.query_one("#picker-count", Static).update(
            Text(f"{count} · ↺ reversed", style="dim"))

    def _announce(self, curve_id: str | None) -> None:
        if curve_id != self._highlighted:
            self._highlighted = curve_id
            self.post_message(self.Highlighted(curve_id))

    def on_input_changed(self, event: Input.Changed) -> None:
        event.stop()
        self.show_candidates()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.action_pick()

    def on_option_list_option_highlighted(self, event: OptionList.OptionHighlighted) -> None:
        event.stop()
        option_id = event.option.id
        self._announce(None if option_id in (None, UNMATCH_OPTION) else option_id)

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        event.stop()
        self._choose(event.option.id)

    def on_click(self, event: events.Click) -> None:
        # a click on the list keeps the typing in the filter field
        self.filter_field.focus()

    def _choose(self, option_id: str | None) -> None:
        if option_id is None:
            self.app.bell()
            return
        self.post_message(self.Chosen(None if option_id == UNMATCH_OPTION else option_id))

    def action_move(self, rows: int) -> None:
        """Move the cursor through the listed candidates."""
        options = self.options
        count = options.option_count
        if not count:
            return
        current = options.highlighted
        target = (0 if rows > 0 else count - 1) if current is None else current + rows
        target = min(max(target, 0), count - 1)
        step = 1 if rows > 0 else -1
        # skip the separator and disabled rows, as the list's own keys do
        while 0 <= target < count and options.get_option_at_index(target).disabled:
            target += step
        if 0 <= target < count:
            options.highlighted = target
        else:
            self.app.bell()

    def action_pick(self) -> None:
        """Make the highlighted candidate (or "no partner") the partner."""
        options = self.options
        index = options.highlighted
        if index is None:
            self.app.bell()
            return
        self._choose(options.get_option_at_index(index).id)

    def action_close(self) -> None:
        """Close without changes."""
        self.post_message(self.Closed())
