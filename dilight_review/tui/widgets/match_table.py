"""The match table: the selected layer's matches in the current pair, and its unmatched
curves."""

from __future__ import annotations

from collections.abc import Collection, Iterable
from dataclasses import dataclass
from typing import ClassVar

from rich.text import Text
from textual.binding import BindingType
from textual.widgets import DataTable
from textual.widgets.data_table import CellDoesNotExist

from dilight_review.engine.types import LayerCorrespondence, Match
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


@dataclass(frozen=True)
class MatchRow:
    """What a row of the table stands for.

    Attributes:
        a: the curve of key i, or ``None`` for an unmatched curve of key j.
        b: the curve of key j, or ``None`` for an unmatched curve of key i.
        match: the match, for a matched pair.
        forbidden: for an unmatched curve, the partners a user forbade.
        reviewed: for a match, whether a user marked it as reviewed.
    """

    a: str | None
    b: str | None
    match: Match | None = None
    forbidden: tuple[str, ...] = ()
    reviewed: bool = False

    @property
    def key(self) -> str:
        """The row key in the table."""
        return f"{self.a or ''}\x1f{self.b or ''}"

    def names(self, side: str, curve_id: str) -> bool:
        """Whether this row is about curve ``curve_id`` of side ``"a"`` or ``"b"``."""
        return (self.a if side == "a" else self.b) == curve_id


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


def rows_of(result: LayerCorrespondence, forbidden: Iterable[tuple[str, str]] = (),
            order_a: Iterable[str] = (),
            reviewed: Collection[tuple[str, str]] = ()) -> list[MatchRow]:
    """The table's rows: matches and key i's unmatched curves in key i's drawing order, then
    key j's unmatched curves; ``reviewed`` names the ``(a, b)`` matches marked reviewed."""
    forbids = list(forbidden)
    position = {curve_id: index for index, curve_id in enumerate(order_a)}
    rows = [MatchRow(match.a, match.b, match, reviewed=(match.a, match.b) in reviewed)
            for match in result.matches]
    rows += [MatchRow(a, None, forbidden=tuple(b for fa, b in forbids if fa == a))
             for a in result.unmatched_a]
    rows.sort(key=lambda row: position.get(row.a or "", len(position)))
    rows += [MatchRow(None, b, forbidden=tuple(a for a, fb in forbids if fb == b))
             for b in result.unmatched_b]
    return rows


class MatchTable(DataTable[Text | str]):
    """Rows of key-i curve, key-j curve, distance, confidence and state."""

    BINDINGS: ClassVar[list[BindingType]] = keymap.bindings(keymap.LIST_KEYS)

    DEFAULT_CSS = """
    MatchTable {
        height: 1fr;
    }
    """

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id, cursor_type="row", zebra_stripes=True)
        self.rows_by_key: dict[str, MatchRow] = {}
        self._shown: tuple[tuple[int, int], list[MatchRow]] | None = None
        self._id_width = DEFAULT_ID_WIDTH

    def id_width(self) -> int:
        """What the width leaves each curve-id column (two ids, three fixed columns, the
        padding of five cells and a scroll bar)."""
        width = self.size.width
        if width <= 0:
            return DEFAULT_ID_WIDTH
        fixed = DISTANCE_WIDTH + CONFIDENCE_WIDTH + STATE_WIDTH + 10 * self.cell_padding + 2
        return max(MIN_ID_WIDTH, min(MAX_ID_WIDTH, (width - fixed) // 2))

    def on_resize(self) -> None:
        if self._shown is not None and self.id_width() != self._id_width:
            frames, rows = self._shown
            self.show_rows(frames, rows)

    def show_message(self, frames: tuple[int, int], message: str) -> None:
        """Empty the table and show a message in it (while matching, or on an error)."""
        self._shown = None
        self._columns_for(frames, [], first_width=len(message))
        self.rows_by_key = {}
        self.add_row(Text(printable(message), style="dim", no_wrap=True), "", "", "", "",
                     key="\x1fmessage")

    def show_rows(self, frames: tuple[int, int], rows: list[MatchRow],
                  keep: tuple[str, str] | None = None) -> None:
        """Show rows, keeping the cursor on the curve ``keep = (side, id)`` when it is
        still there."""
        previous_row = self.cursor_row
        if self._shown == (frames, rows) and self._id_width == self.id_width():
            # the same rows: only the cursor may move (no repaint of the whole table)
            if keep is not None:
                side, curve_id = keep
                for index, row in enumerate(rows):
                    if row.names(side, curve_id) and index != previous_row:
                        self.move_cursor(row=index, animate=False)
                        break
            return
        self._shown = (frames, list(rows))
        self._id_width = self.id_width()
        self._columns_for(frames, rows)
        self.rows_by_key = {}
        for row in rows:
            self.rows_by_key[row.key] = row
            self.add_row(*self._cells(row, self._id_width), key=row.key)
        target = previous_row
        if keep is not None:
            side, curve_id = keep
            for index, row in enumerate(rows):
                if row.names(side, curve_id):
                    target = index
                    break
        if rows:
            self.move_cursor(row=min(max(target, 0), len(rows) - 1), animate=False)

    def _columns_for(self, frames: tuple[int, int], rows: list[MatchRow],
                     first_width: int = 0) -> None:
        """Empty the table and set its columns, as wide as the rows need (ids capped)."""
        label_a, label_b = f"key {frames[0]}", f"key {frames[1]}"
        cap = self._id_width
        width_a = max([len(label_a), first_width,
                       *(min(len(printable(row.a)), cap) for row in rows if row.a)])
        width_b = max([len(label_b), *(min(len(printable(row.b)), cap) for row in rows if row.b)])
        self.clear(columns=True)
        self.add_column(label_a, key="a", width=width_a)
        self.add_column(label_b, key="b", width=width_b)
        self.add_column("dist", key="distance", width=DISTANCE_WIDTH)
        self.add_column("conf", key="confidence", width=CONFIDENCE_WIDTH)
        self.add_column("state", key="state", width=STATE_WIDTH)

    @staticmethod
    def _cells(row: MatchRow, id_width: int) -> tuple[Text | str, ...]:
        a = Text(short_id(printable(row.a), id_width) if row.a is not None else NO_PARTNER)
        b = Text(short_id(printable(row.b), id_width) if row.b is not None else NO_PARTNER)
        match = row.match
        if match is None:
            state = Text("forbid" if row.forbidden else "alone", style="red")
            return a, b, "", "", state
        distance = Text(format_distance(match.distance), justify="right")
        low = (match.source == "auto" and not row.reviewed
               and match.confidence < DOUBTFUL_CONFIDENCE)
        confidence = Text(f"{match.confidence:.2f}", justify="right",
                          style="bold yellow" if low else "")
        if match.source == "forced":
            state = Text("fixed", style="bold green")
        elif row.reviewed:
            state = Text("ok", style="green")
        else:
            state = Text("auto?" if low else "auto", style="yellow" if low else "dim")
        if match.reversed:
            state.append("↺", style="dim")
        return a, b, distance, confidence, state

    @property
    def selected(self) -> MatchRow | None:
        """The row under the cursor, if it is a curve row."""
        if not self.row_count:
            return None
        try:
            key = self.coordinate_to_cell_key(self.cursor_coordinate).row_key.value
        except CellDoesNotExist:
            return None
        return self.rows_by_key.get(key or "")
