"""The match table: the selected layer's matches in the current pair, and its unmatched
curves, sorted and filtered as the user chose (the border's subtitle says how).

The table draws its rows itself, one kept line per row (Textual's line API): a cursor move
repaints the two rows it leaves and reaches, and new rows after an edit repaint only the
lines that show something new, instead of the whole panel.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

from rich.segment import Segment
from rich.style import Style
from rich.text import Text
from textual import events
from textual.binding import Binding, BindingType
from textual.geometry import Region, Size
from textual.message import Message
from textual.scroll_view import ScrollView
from textual.strip import Strip
from textual.widget import Widget

from dilight_review.engine.types import LayerCorrespondence, Match, RunMatch
from dilight_review.session import DOUBTFUL_CONFIDENCE
from dilight_review.terminal_text import printable
from dilight_review.tui import keymap

#: The other side of an unmatched curve.
NO_PARTNER = "—"
#: Curve ids get what the table's width leaves them, within these bounds (longer ones are
#: shortened in the middle, keeping both ends).
MIN_ID_WIDTH, MAX_ID_WIDTH, DEFAULT_ID_WIDTH = 6, 24, 9
#: Widths of the number and state columns.
DISTANCE_WIDTH, CONFIDENCE_WIDTH, STATE_WIDTH = 4, 4, 6

RowState = Literal["doubtful", "alone", "forbid", "auto", "split", "merge", "reviewed",
                   "fixed"]
#: States in the order the state sort puts them: what needs a look first.
STATE_ORDER: tuple[RowState, ...] = ("doubtful", "alone", "forbid", "auto", "split", "merge",
                                     "reviewed", "fixed")

SortKey = Literal["drawing", "confidence", "state", "id"]
#: The sorts ``s`` steps through, and how the table's subtitle names them.
SORTS: tuple[SortKey, ...] = ("drawing", "confidence", "state", "id")
SORT_NAMES: dict[SortKey, str] = {"drawing": "drawing order", "confidence": "confidence",
                                  "state": "state", "id": "id"}

RowFilter = Literal["all", "doubtful", "alone", "fixed", "unreviewed"]
#: The filters ``v`` steps through, and how the table's subtitle names them.
FILTERS: tuple[RowFilter, ...] = ("all", "doubtful", "alone", "fixed", "unreviewed")
FILTER_NAMES: dict[RowFilter, str] = {"all": "all", "doubtful": "doubtful",
                                      "alone": "alone", "fixed": "fixed",
                                      "unreviewed": "not reviewed"}


@dataclass(frozen=True)
class MatchRow:
    """What a row of the table stands for.

    A stroke matched to a run of strokes of the other key (a split or a merge) has a row per
    member of the run: the single stroke beside each member in turn.

    Attributes:
        a: the curve of key i, or ``None`` for an unmatched curve of key j.
        b: the curve of key j, or ``None`` for an unmatched curve of key i.
        match: the match, for a matched pair.
        forbidden: for an unmatched curve, the partners a user forbade.
        reviewed: for a match, whether a user marked it as reviewed.
        run: for a member of a split or merge, the run.
    """

    a: str | None
    b: str | None
    match: Match | None = None
    forbidden: tuple[str, ...] = ()
    reviewed: bool = False
    run: RunMatch | None = None

    @property
    def key(self) -> str:
        """The row key in the table."""
        return f"{self.a or ''}\x1f{self.b or ''}"

    def names(self, side: str, curve_id: str) -> bool:
        """Whether this row is about curve ``curve_id`` of side ``"a"`` or ``"b"``."""
        return (self.a if side == "a" else self.b) == curve_id

    @property
    def cursor(self) -> tuple[str, str]:
        """``(side, curve id)`` naming this row: its key-i curve, else its key-j curve (the
        member's side for a member of a run: the single stroke is on every row of it)."""
        if self.run is not None and self.run.kind == "split":
            return "b", self.b or ""
        return ("a", self.a) if self.a is not None else ("b", self.b or "")

    @property
    def highlighted(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """The key-i and the key-j strokes the preview highlights for this row: the row's
        two, or the whole run for a member of one."""
        if self.run is not None:
            return self.run.a, self.run.b
        return ((self.a,) if self.a is not None else (),
                (self.b,) if self.b is not None else ())

    @property
    def member(self) -> int | None:
        """For a member of a run, its place along the single stroke (0 first)."""
        run = self.run
        if run is None:
            return None
        return run.members.index((self.b if run.kind == "split" else self.a) or "")

    @property
    def state(self) -> RowState:
        """What the state column says: ``doubtful`` for an automatic match below
        ``DOUBTFUL_CONFIDENCE`` nobody marked reviewed, ``alone`` or ``forbid`` for an
        unmatched curve (``forbid`` when a user forbade partners of it), ``fixed`` for a
        match a user chose, ``split`` or ``merge`` for a member of a run."""
        match = self.match
        if self.run is not None:
            return self.run.kind
        if match is None:
            return "forbid" if self.forbidden else "alone"
        if match.source == "forced":
            return "fixed"
        if self.reviewed:
            return "reviewed"
        return "doubtful" if match.confidence < DOUBTFUL_CONFIDENCE else "auto"


def shows(row: MatchRow, row_filter: RowFilter) -> bool:
    """Whether a filter keeps a row: ``doubtful`` automatic matches; ``alone``, the
    unmatched curves; ``fixed``, the user's fixes (chosen matches and curves with forbidden
    partners); ``unreviewed``, the automatic matches not marked reviewed."""
    state = row.state
    if row_filter == "doubtful":
        return state == "doubtful"
    if row_filter == "alone":
        return state in ("alone", "forbid")
    if row_filter == "fixed":
        return state in ("fixed", "forbid")
    if row_filter == "unreviewed":
        return state in ("doubtful", "auto")
    return True


def sorted_rows(rows: Sequence[MatchRow], sort: SortKey,
                descending: bool = False) -> list[MatchRow]:
    """Rows in a sort's order; ties keep the drawing order of ``rows``. Sorting by
    confidence puts the unmatched curves (no confidence) last either way; by state, in the
    order of ``STATE_ORDER`` (lowest confidence first within a state); by id, key i's curve
    (key j's for a key-j curve alone), any case."""
    if sort == "drawing":
        return list(reversed(rows)) if descending else list(rows)
    if sort == "confidence":
        matched = sorted((row for row in rows if row.match is not None),
                         key=lambda row: row.match.confidence if row.match else 0.0,
                         reverse=descending)
        return matched + [row for row in rows if row.match is None]
    if sort == "state":
        rank = {state: index for index, state in enumerate(STATE_ORDER)}
        return sorted(rows, key=lambda row: (rank[row.state],
                                             row.match.confidence if row.match else 0.0),
                      reverse=descending)
    return sorted(rows, key=lambda row: ((row.a if row.a is not None else row.b or "")
                                         .casefold(), (row.b or "").casefold()),
                  reverse=descending)


def short_id(curve_id: str, width: int) -> str:
    """A curve id in at most ``width`` characters: cut in the middle, keeping both ends
    (``eye_near-left-lid`` → ``eye_ne…ft-lid``), since ids that share a start differ at
    their end."""
    if len(curve_id) <= width:
        return curve_id
    if width <= 1:
        return "…"[:width]
    tail = (width - 1) // 2
    head = width - 1 - tail
    return curve_id[:head] + "…" + (curve_id[-tail:] if tail else "")


def format_distance(distance: float) -> str:
    """A distance in at most four characters (``3.8``, ``12.3``, ``123``, ``1e+04``)."""
    if distance < 99.95:
        return f"{distance:.1f}"
    if distance < 9999.5:
        return f"{distance:.0f}"
    return f"{distance:.0e}".replace("e+0", "e")


def run_rows(run: RunMatch) -> list[MatchRow]:
    """A run's rows: the single stroke beside each member, in order along it."""
    if run.kind == "split":
        return [MatchRow(run.a[0], member, run=run) for member in run.b]
    return [MatchRow(member, run.b[0], run=run) for member in run.a]


def rows_of(result: LayerCorrespondence, forbidden: Iterable[tuple[str, str]] = (),
            order_a: Iterable[str] = (),
            reviewed: Collection[tuple[str, str]] = ()) -> list[MatchRow]:
    """The table's rows: matches, runs (a row per member, together, where the run's first
    key-i stroke is drawn) and key i's unmatched curves in key i's drawing order, then key
    j's unmatched curves; ``reviewed`` names the ``(a, b)`` matches marked reviewed."""
    forbids = list(forbidden)
    position = {curve_id: index for index, curve_id in enumerate(order_a)}
    last = len(position)
    placed: list[tuple[int, int, MatchRow]] = [
        (position.get(match.a, last), 0, MatchRow(match.a, match.b, match,
                                                  reviewed=(match.a, match.b) in reviewed))
        for match in result.matches]
    for run in result.runs:
        first = min(position.get(a, last) for a in run.a)
        placed += [(first, index, row) for index, row in enumerate(run_rows(run))]
    placed += [(position.get(a, last), 0,
                MatchRow(a, None, forbidden=tuple(b for fa, b in forbids if fa == a)))
               for a in result.unmatched_a]
    placed.sort(key=lambda entry: entry[:2])
    rows = [row for _, _, row in placed]
    rows += [MatchRow(None, b, forbidden=tuple(a for a, fb in forbids if fb == b))
             for b in result.unmatched_b]
    return rows


#: Blank cells either side of every cell's text.
CELL_PADDING = 1
#: A row's lines kept drawn (per content, column widths, stripe, cursor and hover).
STRIP_CACHE_SIZE = 1024
#: What a line of the table is drawn from: the row (or the message shown instead of rows),
#: its stripe, whether the cursor is on it and whether the mouse is over it.
LineKey = tuple[object, int, bool, bool]


class _RowMessage(Message):
    """A message about one row of a :class:`MatchTable`: the table, the row (``None`` when
    the table is empty) and the cursor's line."""

    def __init__(self, table: MatchTable, row: MatchRow | None, cursor_row: int) -> None:
        super().__init__()
        self.table = table
        self.row = row
        self.cursor_row = cursor_row

    @property
    def control(self) -> MatchTable:
        return self.table


class MatchTable(ScrollView, can_focus=True):
    """Rows of key-i curve, key-j curve, distance, confidence and state, in the sort and
    filter chosen (kept across pairs and layers); the cursor stays on its curve when either
    changes. A header line above the rows stays in place when they scroll.

    Each line is drawn once and kept (``Strip`` per row content, column widths, stripe and
    cursor state); a change repaints only the lines it changes.
    """

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("enter", "select_cursor", "Select", show=False),
        Binding("up", "cursor_up", "Cursor up", show=False),
        Binding("down", "cursor_down", "Cursor down", show=False),
        Binding("left", "scroll_left", "Scroll left", show=False),
        Binding("right", "scroll_right", "Scroll right", show=False),
        Binding("pageup", "page_up", "Page up", show=False),
        Binding("pagedown", "page_down", "Page down", show=False),
        Binding("ctrl+home", "first_row", "Top", show=False),
        Binding("ctrl+end", "last_row", "Bottom", show=False),
        Binding("home", "scroll_home", "Home", show=False),
        Binding("end", "scroll_end", "End", show=False),
        *keymap.bindings(keymap.LIST_KEYS),
    ]

    COMPONENT_CLASSES: ClassVar[set[str]] = {
        "match-table--header",
        "match-table--cursor",
        "match-table--hover",
        "match-table--even-row",
        "match-table--odd-row",
    }

    DEFAULT_CSS = """
    MatchTable {
        height: 1fr;
        background: $surface;
        color: $foreground;
        &:focus {
            background-tint: $foreground 5%;
            & > .match-table--cursor {
                background: $block-cursor-background;
                color: $block-cursor-foreground;
                text-style: $block-cursor-text-style;
            }
            & > .match-table--header {
                background-tint: $foreground 5%;
            }
        }
        &:dark {
            & > .match-table--even-row {
                background: $surface-darken-1 40%;
            }
        }
        & > .match-table--header {
            text-style: bold;
            background: $panel;
            color: $foreground;
        }
        &:ansi > .match-table--header {
            background: ansi_bright_blue;
            color: ansi_default;
        }
        & > .match-table--odd-row {
        }
        & > .match-table--even-row {
            background: $surface-lighten-1 50%;
        }
        & > .match-table--cursor {
            background: $block-cursor-blurred-background;
            color: $block-cursor-blurred-foreground;
            text-style: $block-cursor-blurred-text-style;
        }
        & > .match-table--hover {
            background: $block-hover-background;
        }
    }
    """

    class RowHighlighted(_RowMessage):
        """The cursor reached another row (or the row under it became another)."""

    class RowSelected(_RowMessage):
        """Enter on the cursor's row, or a click on it."""

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.rows_by_key: dict[str, MatchRow] = {}
        self.sort_key: SortKey = "drawing"
        self.descending = False
        self.row_filter: RowFilter = "all"
        #: The row under the cursor, counted from the first row shown (0 when empty).
        self.cursor_row = 0
        self._all_rows: list[MatchRow] = []
        self._frames: tuple[int, int] | None = None
        self._visible: list[MatchRow] = []
        self._shown: tuple[object, ...] | None = None
        self._id_width = DEFAULT_ID_WIDTH
        self._subtitle = ""
        #: The line shown instead of rows (``matching…``, ``no doubtful row here``).
        self._message: Text | None = None
        self._labels: tuple[str, ...] = ()
        self._widths: tuple[int, ...] = ()
        self._cells_of: dict[tuple[MatchRow, int], tuple[Text, ...]] = {}
        self._strips: dict[tuple[object, ...], Strip] = {}
        self._style_state: object = None
        self._base_style = Style()
        self._hover_row: int | None = None
        self._announced: tuple[str | None, int] | None = None

    # What the table shows --------------------------------------------------------------

    def id_width(self) -> int:
        """What the width leaves each curve-id column (two ids, three fixed columns, the
        padding of five cells and a scroll bar)."""
        width = self.size.width
        if width <= 0:
            return DEFAULT_ID_WIDTH
        fixed = DISTANCE_WIDTH + CONFIDENCE_WIDTH + STATE_WIDTH + 10 * CELL_PADDING + 2
        return max(MIN_ID_WIDTH, min(MAX_ID_WIDTH, (width - fixed) // 2))

    def on_resize(self) -> None:
        if self._frames is not None and self.id_width() != self._id_width:
            self.show_rows(self._frames, self._all_rows)
        self._scroll_to_cursor()

    @property
    def visible_rows(self) -> list[MatchRow]:
        """The rows on screen, in their order (the filter's, sorted)."""
        return list(self._visible)

    @property
    def row_count(self) -> int:
        """Lines below the header: the rows shown, or one for a message."""
        return len(self._visible) if self._message is None else 1

    def get_row_at(self, index: int) -> tuple[Text, ...]:
        """The cells of the ``index``-th line below the header (a message is one line, its
        text in the first cell).

        Raises:
            IndexError: when the table has no such line.
        """
        if not 0 <= index < self.row_count:
            raise IndexError(f"the table has no row {index}")
        if self._message is not None:
            return (self._message, Text(), Text(), Text(), Text())
        return self._row_cells(self._visible[index])

    def view_text(self) -> str:
        """The sort and filter in force and how many rows they show
        (``confidence ↑ · doubtful 3 of 13``)."""
        arrow = " ↓" if self.descending else " ↑"
        sort = SORT_NAMES[self.sort_key] + ("" if self.sort_key == "drawing" and not self.descending
                                        else arrow)
        total = len(self._all_rows)
        if self.row_filter == "all":
            return f"{sort} · all {total}"
        return f"{sort} · {FILTER_NAMES[self.row_filter]} {len(self._visible)} of {total}"

    def _show_view_text(self) -> None:
        text = self.view_text() if self._frames is not None else ""
        if text != self._subtitle:
            # a new subtitle repaints the whole panel: set it only when it changes
            self._subtitle = text
            self.border_subtitle = text

    def show_message(self, frames: tuple[int, int], message: str) -> None:
        """Empty the table and show a message in it (while matching, or on an error)."""
        self._shown = None
        self._frames = None
        self._all_rows = []
        self.rows_by_key = {}
        self._replace(frames, [], Text(printable(message), style="dim", no_wrap=True), 0)
        self._show_view_text()

    def show_rows(self, frames: tuple[int, int], rows: list[MatchRow],
                  keep: tuple[str, str] | None = None, reveal: bool = False) -> bool:
        """Show rows in the sort and filter in force, keeping the cursor on the curve
        ``keep = (side, id)`` when it is still shown (else on the row at the same place).

        With ``reveal``, a ``keep`` curve the filter hides turns the filter off so that it
        shows; returns true when that happened.
        """
        revealed = False
        if (reveal and keep is not None and self.row_filter != "all"
                and not any(row.names(*keep) and shows(row, self.row_filter) for row in rows)
                and any(row.names(*keep) for row in rows)):
            self.row_filter = "all"
            revealed = True
        previous_row = self.cursor_row
        self._frames, self._all_rows = frames, list(rows)
        visible = sorted_rows([row for row in rows if shows(row, self.row_filter)],
                              self.sort_key, self.descending)
        target = previous_row
        if keep is not None:
            for index, row in enumerate(visible):
                if row.names(*keep):
                    target = index
                    break
        shown = (frames, visible, self.sort_key, self.descending, self.row_filter)
        if self._shown == shown and self._id_width == self.id_width():
            # the same rows: only the cursor may move
            if keep is not None and target != previous_row:
                self.move_cursor(row=target)
            self._show_view_text()
            return revealed
        self._shown = shown
        self._id_width = self.id_width()
        self.rows_by_key = {row.key: row for row in visible}
        message = None
        if not visible:
            hidden = len(rows)
            message = Text(f"no {FILTER_NAMES[self.row_filter]} row here"
                           + (f" ({hidden} hidden)" if hidden else ""), style="dim",
                           no_wrap=True)
        self._replace(frames, visible, message, min(max(target, 0), max(len(visible) - 1, 0)))
        self._show_view_text()
        return revealed

    def set_view(self, sort: SortKey | None = None, descending: bool | None = None,
                 row_filter: RowFilter | None = None) -> None:
        """Change the sort, its direction or the filter, the cursor staying on its curve;
        when the filter hides that curve, on the next row of the old order still shown (or
        the one before)."""
        before = self._visible
        selected = self.selected
        if sort is not None:
            self.sort_key = sort
        if descending is not None:
            self.descending = descending
        if row_filter is not None:
            self.row_filter = row_filter
        if self._frames is None:
            self._show_view_text()
            return
        keep = selected.cursor if selected is not None else None
        if selected is not None and not shows(selected, self.row_filter):
            index = before.index(selected) if selected in before else 0
            neighbours = [*before[index + 1:], *reversed(before[:index])]
            near = next((row for row in neighbours if shows(row, self.row_filter)), None)
            keep = near.cursor if near is not None else None
        self.show_rows(self._frames, self._all_rows, keep)
        if keep is None and self._visible:
            self.move_cursor(row=0)

    def select_curve(self, side: str, curve_id: str) -> bool:
        """Put the cursor on the row of a curve, turning the filter off when it hides the
        row; false when the table has no row for it."""
        if self._frames is None or not any(row.names(side, curve_id)
                                           for row in self._all_rows):
            return False
        self.show_rows(self._frames, self._all_rows, (side, curve_id), reveal=True)
        return True

    @property
    def selected(self) -> MatchRow | None:
        """The row under the cursor, if it is a curve row."""
        if self._message is not None or not 0 <= self.cursor_row < len(self._visible):
            return None
        return self._visible[self.cursor_row]

    # The cursor ------------------------------------------------------------------------

    def move_cursor(self, *, row: int, animate: bool = False, scroll: bool = True) -> None:
        """Put the cursor on the ``row``-th row shown (kept within the rows); ``animate``
        is accepted for callers of a data table's cursor and ignored (the table jumps)."""
        count = self.row_count
        target = min(max(row, 0), count - 1) if count else 0
        if target != self.cursor_row:
            before = self.cursor_row
            self.cursor_row = target
            self._refresh_row(before)
            self._refresh_row(target)
        if scroll:
            self._scroll_to_cursor()
        self._announce()

    def action_cursor_down(self) -> None:
        """Down a row."""
        self._keyboard()
        self.move_cursor(row=self.cursor_row + 1)

    def action_cursor_up(self) -> None:
        """Up a row."""
        self._keyboard()
        self.move_cursor(row=self.cursor_row - 1)

    def action_page_down(self) -> None:
        """Down a page of rows."""
        self._keyboard()
        self.move_cursor(row=self.cursor_row + max(self._body_height(), 1))

    def action_page_up(self) -> None:
        """Up a page of rows."""
        self._keyboard()
        self.move_cursor(row=self.cursor_row - max(self._body_height(), 1))

    def action_first_row(self) -> None:
        """The first row."""
        self._keyboard()
        self.move_cursor(row=0)

    def action_last_row(self) -> None:
        """The last row."""
        self._keyboard()
        self.move_cursor(row=self.row_count - 1)

    def action_scroll_home(self) -> None:
        """Back to the left edge of the rows (the cursor stays)."""
        self.scroll_to(x=0, animate=False)

    def action_scroll_end(self) -> None:
        """To the right edge of the rows (the cursor stays)."""
        self.scroll_to(x=self.max_scroll_x, animate=False)

    def action_select_cursor(self) -> None:
        """Say that the cursor's row was chosen (enter)."""
        self._keyboard()
        if self.row_count:
            self.post_message(self.RowSelected(self, self.selected, self.cursor_row))

    def _keyboard(self) -> None:
        """Keys move the cursor: the mouse's highlight goes."""
        self._set_hover(None)

    def _announce(self) -> None:
        """Post ``RowHighlighted`` when the cursor's row is another than last said."""
        row = self.selected
        now = (row.key if row is not None else None, self.cursor_row)
        if now != self._announced:
            self._announced = now
            self.post_message(self.RowHighlighted(self, row, self.cursor_row))

    def _body_height(self) -> int:
        """Rows that fit below the header."""
        return max(self.scrollable_content_region.height - 1, 0)

    def _scroll_to_cursor(self) -> None:
        body = self._body_height()
        if not body:
            return
        top = round(self.scroll_y)
        if self.cursor_row < top:
            self.scroll_to(y=self.cursor_row, animate=False)
        elif self.cursor_row >= top + body:
            self.scroll_to(y=self.cursor_row - body + 1, animate=False)

    # The mouse -------------------------------------------------------------------------

    def _row_at(self, event: events.MouseEvent) -> int | None:
        """The row under the mouse (``None`` on the header or below the rows)."""
        offset = event.get_content_offset(self)
        if offset is None or offset.y < 1:
            return None
        index = offset.y - 1 + round(self.scroll_y)
        return index if 0 <= index < self.row_count else None

    def on_click(self, event: events.Click) -> None:
        index = self._row_at(event)
        if index is None:
            return
        event.stop()
        self._set_hover(index)
        if index == self.cursor_row:
            self.post_message(self.RowSelected(self, self.selected, index))
        else:
            self.move_cursor(row=index)

    def on_mouse_move(self, event: events.MouseMove) -> None:
        self._set_hover(self._row_at(event))

    def on_leave(self, event: events.Leave) -> None:
        self._set_hover(None)

    def _set_hover(self, index: int | None) -> None:
        if index != self._hover_row:
            before, self._hover_row = self._hover_row, index
            if before is not None:
                self._refresh_row(before)
            if index is not None:
                self._refresh_row(index)

    # Drawing ---------------------------------------------------------------------------

    def _replace(self, frames: tuple[int, int], visible: list[MatchRow],
                 message: Text | None, cursor_row: int) -> None:
        """Show new rows (or a message) with the cursor on ``cursor_row``: the columns are
        as wide as the rows need (ids capped); only the lines that now show something else
        are repainted, unless the columns or the number of lines changed."""
        top, body = round(self.scroll_y), self._body_height()
        lines_before = [self._line_key(index) for index in range(top, top + body)]
        label_a, label_b = f"key {frames[0]}", f"key {frames[1]}"
        cap = self._id_width
        width_a = max([len(label_a), message.cell_len if message is not None else 0,
                       *(min(len(printable(row.a)), cap) for row in visible if row.a)])
        width_b = max([len(label_b), *(min(len(printable(row.b)), cap)
                                       for row in visible if row.b)])
        labels = (label_a, label_b, "dist", "conf", "state")
        widths = (width_a, width_b, DISTANCE_WIDTH, CONFIDENCE_WIDTH, STATE_WIDTH)
        widths_changed = widths != self._widths
        labels_changed = labels != self._labels
        self._labels, self._widths = labels, widths
        self._visible, self._message = visible, message
        self._hover_row = None
        self.cursor_row = cursor_row
        lines = len(visible) if message is None else 1
        size = Size(sum(widths) + 2 * CELL_PADDING * len(widths), lines + 1)
        scroll_bars_changed = size != self.virtual_size and self._set_virtual_size(size)
        self._scroll_to_cursor()
        if widths_changed or scroll_bars_changed or round(self.scroll_y) != top:
            self.refresh()
        else:
            if labels_changed:
                self.refresh(Region(0, 0, self.size.width, 1))
            for index, before in enumerate(lines_before, start=top):
                if self._line_key(index) != before:
                    self._refresh_row(index)
        self._announce()

    def _set_virtual_size(self, size: Size) -> bool:
        """Make ``size`` the size of the rows. The table is as tall as its panel whatever
        its rows, so the screen is laid out again only when a scroll bar comes or goes
        (true then): a layout of the whole screen costs more than the table's new lines."""
        before = (self.show_vertical_scrollbar, self.show_horizontal_scrollbar)
        self.set_reactive(Widget.virtual_size, size)
        self._scroll_update(size)
        if (self.show_vertical_scrollbar, self.show_horizontal_scrollbar) == before:
            return False
        self.refresh(layout=True)
        return True

    def _refresh_row(self, index: int) -> None:
        """Repaint the line of the ``index``-th row, if on screen."""
        y = index + 1 - round(self.scroll_y)
        if 1 <= y < self.size.height:
            self.refresh(Region(0, y, self.size.width, 1))

    def _line_key(self, index: int) -> LineKey | None:
        """What the ``index``-th line below the header shows (``None``: nothing)."""
        if self._message is not None:
            content: object = ("message", self._message.plain) if index == 0 else None
        else:
            content = self._visible[index] if 0 <= index < len(self._visible) else None
        if content is None:
            return None
        return (content, index % 2, index == self.cursor_row, index == self._hover_row)

    def _row_cells(self, row: MatchRow) -> tuple[Text, ...]:
        key = (row, self._id_width)
        cells = self._cells_of.get(key)
        if cells is None:
            if len(self._cells_of) > STRIP_CACHE_SIZE:
                self._cells_of.clear()
            cells = self._cells_of[key] = self._cells(row, self._id_width)
        return cells

    def notify_style_update(self) -> None:
        super().notify_style_update()
        self._strips.clear()
        self._style_state = None

    def render_line(self, y: int) -> Strip:
        state = (self.get_pseudo_class_state(), self.app.current_theme.name)
        if state != self._style_state:
            self._style_state = state
            self._strips.clear()
            self._base_style = self.rich_style
        width = self.size.width
        scroll_x = round(self.scroll_x)
        if y == 0:
            strip = self._strip(None, self._labels)
        else:
            index = y - 1 + round(self.scroll_y)
            key = self._line_key(index)
            if key is None:
                return Strip.blank(width, self._base_style)
            cells = (self.get_row_at(index) if self._message is not None
                     else self._row_cells(self._visible[index]))
            strip = self._strip(key, cells)
        return strip.crop(scroll_x, scroll_x + width)

    def _strip(self, key: LineKey | None, cells: Sequence[Text | str]) -> Strip:
        """The whole line of the header (``key`` ``None``) or of a row, drawn once per
        content, column widths, stripe and cursor state."""
        line_width = max(self.virtual_size.width, self.size.width)
        cache_key = (key, self._widths, line_width)
        strip = self._strips.get(cache_key)
        if strip is not None:
            return strip
        if key is None:
            row_style = self.get_component_rich_style("match-table--header")
            component = Style()
        else:
            _, stripe, cursor, hover = key
            row_style = self.get_component_rich_style(
                "match-table--odd-row" if stripe else "match-table--even-row")
            component = Style()
            if hover:
                component += self.get_component_rich_style("match-table--hover")
            if cursor:
                component += self.get_component_rich_style("match-table--cursor")
        pre = row_style + component
        # the cursor's colours win over a cell's own (the confidence's yellow)
        post = Style.from_color(component.color, component.bgcolor)
        console = self.app.console
        segments: list[Segment] = []
        for cell, width in zip(cells, self._widths, strict=True):
            text = cell.copy() if isinstance(cell, Text) else Text(cell)
            if text.cell_len > width:
                text.truncate(width)
            if text.justify == "right":
                text.pad_left(width - text.cell_len)
            else:
                text.truncate(width, pad=True)
            text.pad(CELL_PADDING)
            # ``render`` leaves out the text's own style (``dim``, ``bold yellow``)
            base = pre + console.get_style(text.style) if text.style else pre
            segments.extend(Segment(part.text, base + part.style + post)
                            for part in text.render(console))
        used = sum(width + 2 * CELL_PADDING for width in self._widths)
        if line_width > used:
            segments.append(Segment(" " * (line_width - used), pre))
        strip = Strip(segments).adjust_cell_length(line_width, self._base_style).simplify()
        if len(self._strips) > STRIP_CACHE_SIZE:
            self._strips.clear()
        self._strips[cache_key] = strip
        return strip

    @staticmethod
    def _cells(row: MatchRow, id_width: int) -> tuple[Text, ...]:
        a = Text(short_id(printable(row.a), id_width) if row.a is not None else NO_PARTNER)
        b = Text(short_id(printable(row.b), id_width) if row.b is not None else NO_PARTNER)
        match = row.match
        state = row.state
        run = row.run
        if run is not None:
            member = row.member or 0
            shown = Text(state, style="cyan")
            if run.reversed[member]:
                shown.append("↺", style="dim")
            return a, b, Text(format_distance(run.distance), justify="right"), Text(), shown
        if match is None:
            return a, b, Text(), Text(), Text(state, style="red")
        distance = Text(format_distance(match.distance), justify="right")
        low = state == "doubtful"
        confidence = Text(f"{match.confidence:.2f}", justify="right",
                          style="bold yellow" if low else "")
        if state == "fixed":
            shown = Text("fixed", style="bold green")
        elif state == "reviewed":
            shown = Text("ok", style="green")
        else:
            shown = Text("auto?" if low else "auto", style="yellow" if low else "dim")
        if match.reversed:
            shown.append("↺", style="dim")
        return a, b, distance, confidence, shown
