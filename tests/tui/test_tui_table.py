"""Sorting and filtering the match table: the order and the rows each choice gives, the
cursor staying on its curve, what the table says it shows, and ``n`` whatever the order;
what the table repaints and shows as the cursor moves, and ``n`` ranking the shot once
until an edit."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from textual.pilot import Pilot
from textual.widgets import Static
from tui_helpers import press, record_calls, review_screen, reviewing, settle

from dilight_review.engine.types import Match
from dilight_review.session import DOUBTFUL_CONFIDENCE, DoubtfulMatch, Session
from dilight_review.tui.app import make_app
from dilight_review.tui.widgets import match_table as match_table_module
from dilight_review.tui.widgets.match_table import (
    FILTERS,
    STATE_ORDER,
    MatchRow,
    MatchTable,
    short_id,
    shows,
    sorted_rows,
)

SIZE = (120, 36)
HEAD = "torso/head"

ROWS = [
    MatchRow("a1", "b1", Match("a1", "b1", 1.0, 0.9)),
    MatchRow("a2", None),
    MatchRow("a3", "b3", Match("a3", "b3", 2.0, 0.2)),
    MatchRow("a4", "b4", Match("a4", "b4", 1.0, 0.3), reviewed=True),
    MatchRow("a5", "b5", Match("a5", "b5", 3.0, 0.6, source="forced")),
    MatchRow(None, "b6", forbidden=("a9",)),
]


def test_each_filter_keeps_its_rows() -> None:
    kept = {row_filter: [row.a or row.b for row in ROWS if shows(row, row_filter)]
            for row_filter in FILTERS}
    assert kept == {"all": ["a1", "a2", "a3", "a4", "a5", "b6"],
                    "doubtful": ["a3"],
                    "alone": ["a2", "b6"],
                    "fixed": ["a5", "b6"],
                    "unreviewed": ["a1", "a3"]}


def test_sorts_put_the_rows_in_order() -> None:
    def ids(rows: list[MatchRow]) -> list[str]:
        return [row.a or row.b or "" for row in rows]

    assert ids(sorted_rows(ROWS, "confidence")) == ["a3", "a4", "a5", "a1", "a2", "b6"]
    # the unmatched curves, which have no confidence, stay last either way
    assert ids(sorted_rows(ROWS, "confidence", descending=True)) == [
        "a1", "a5", "a4", "a3", "a2", "b6"]
    assert ids(sorted_rows(ROWS, "state")) == ["a3", "a2", "b6", "a1", "a4", "a5"]
    assert ids(sorted_rows(ROWS, "id", descending=True)) == ["b6", "a5", "a4", "a3", "a2",
                                                             "a1"]
    assert ids(sorted_rows(ROWS, "drawing")) == ids(ROWS)


@given(st.lists(st.tuples(st.floats(0.0, 1.0), st.booleans(), st.booleans(), st.booleans()),
                max_size=12))
def test_state_sort_follows_the_state_order(specs: list[tuple[float, bool, bool, bool]]
                                            ) -> None:
    rows = [MatchRow(f"a{k}", None) if alone else
            MatchRow(f"a{k}", f"b{k}", Match(f"a{k}", f"b{k}", 1.0, confidence,
                                             source="forced" if forced else "auto"),
                     reviewed=reviewed)
            for k, (confidence, forced, reviewed, alone) in enumerate(specs)]
    ranks = [STATE_ORDER.index(row.state) for row in sorted_rows(rows, "state")]
    assert ranks == sorted(ranks)
    for row in rows:
        assert (row.state == "doubtful") == (
            row.match is not None and row.match.source == "auto" and not row.reviewed
            and row.match.confidence < DOUBTFUL_CONFIDENCE)


async def test_sort_keys_order_the_table_and_keep_the_cursor(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        screen.select_layer(HEAD)
        await settle(pilot)
        table = screen.match_table
        await press(pilot, "j", "j", "j")
        chosen = table.selected
        assert chosen is not None
        assert "drawing order · all 21" in str(table.border_subtitle)
        await press(pilot, "s")
        confidences = [row.match.confidence for row in table.visible_rows if row.match]
        assert confidences == sorted(confidences)
        assert table.selected == chosen
        assert "confidence ↑" in str(table.border_subtitle)
        await press(pilot, "S")
        confidences = [row.match.confidence for row in table.visible_rows if row.match]
        assert confidences == sorted(confidences, reverse=True)
        assert table.selected == chosen and "confidence ↓" in str(table.border_subtitle)
        await press(pilot, "s", "s")
        assert table.sort_key == "id" and not table.descending
        ids = [row.a for row in table.visible_rows]
        assert ids == sorted(ids, key=lambda curve_id: (curve_id or "").casefold())
        assert table.selected == chosen
        # the order holds across pairs and layers
        await press(pilot, "right_square_bracket")
        ids = [row.a for row in table.visible_rows]
        assert ids == sorted(ids, key=lambda curve_id: (curve_id or "").casefold())
        assert "id ↑" in str(table.border_subtitle)


async def test_filter_keys_show_only_their_rows(session: Session,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        screen.select_layer(HEAD)
        await settle(pilot)
        table = screen.match_table
        result = session.layer_correspondence(0, HEAD)
        # this layer's matches are all confident: the doubtful cut is raised to just above
        # its three least confident ones, so that the filter has rows to show and to hide
        cut = sorted(match.confidence for match in result.matches)[2] + 1e-9
        monkeypatch.setattr(match_table_module, "DOUBTFUL_CONFIDENCE", cut)
        doubtful = {match.a for match in result.matches if match.confidence < cut}
        assert 3 <= len(doubtful) < len(result.matches)
        # the cursor's row is hidden by "doubtful": the cursor goes to the next one shown
        await press(pilot, "v")
        assert table.row_filter == "doubtful"
        assert {row.a for row in table.visible_rows} == doubtful
        assert table.row_count == len(doubtful)
        assert f"doubtful {len(doubtful)} of 21" in str(table.border_subtitle)
        selected = table.selected
        assert selected is not None and selected.a in doubtful
        # a reviewed match leaves "not reviewed"; the cursor stays where it was
        await press(pilot, "v", "v", "v")
        assert table.row_filter == "unreviewed" and len(table.visible_rows) == 21
        table.move_cursor(row=4)
        await settle(pilot)
        marked = table.selected
        assert marked is not None
        await press(pilot, "r")
        assert [row.a for row in table.visible_rows].count(marked.a) == 0
        assert table.cursor_row == 4
        # nothing alone in this layer: the table says so instead of a row
        await press(pilot, "V", "V")
        assert table.row_filter == "alone" and table.selected is None
        assert "no alone row here (21 hidden)" in str(table.get_row_at(0)[0])
        await press(pilot, "m")
        assert screen.picker is None
        await press(pilot, "V", "V")
        assert table.row_filter == "all" and len(table.visible_rows) == 21


async def test_next_doubtful_works_whatever_the_sort_and_filter(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        table = screen.match_table
        ranked = session.doubtful(include_forced=False)
        # sorted by id, reversed, showing the fixes only: n still goes lowest confidence
        # first, and shows its row
        await press(pilot, "s", "s", "s", "S", "v", "v", "v")
        assert (table.sort_key, table.descending, table.row_filter) == ("id", True, "fixed")
        for expected in ranked[:3]:
            await press(pilot, "n")
            row = table.selected
            assert (screen.pair_index, screen.layer_path) == (expected.pair_index,
                                                              expected.layer)
            assert row is not None and (row.a, row.b) == (expected.match.a, expected.match.b)
        assert table.row_filter == "all" and table.sort_key == "id" and table.descending


def line_text(table: MatchTable, y: int) -> str:
    """What line ``y`` of the table shows, as plain text."""
    return "".join(segment.text for segment in table.render_line(y))


def count_drawn_lines(table: MatchTable, monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The lines the screen asks the table for from now on, in order."""
    return record_calls(table, "render_line", monkeypatch)


async def until_quiet(pilot: Pilot[Any], drawn: list[int]) -> None:
    """Wait until the table is not drawn for a while, then forget what was drawn."""
    for _ in range(200):
        drawn.clear()
        await pilot.pause(0.05)
        if not drawn:
            return
    raise AssertionError("the table never stopped being drawn")


async def drawn_after(pilot: Pilot[Any], drawn: list[int], *keys: str) -> list[int]:
    """The lines drawn after pressing ``keys`` once the screen is quiet again."""
    await until_quiet(pilot, drawn)
    await press(pilot, *keys)
    for _ in range(200):
        if drawn:
            break
        await pilot.pause(0.05)
    lines = list(drawn)
    await until_quiet(pilot, drawn)
    return sorted(set(lines))


async def test_a_cursor_move_repaints_only_the_rows_it_leaves_and_reaches(
        session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        screen.select_layer(HEAD)
        await settle(pilot)
        table = screen.match_table
        drawn = count_drawn_lines(table, monkeypatch)
        # the header is line 0: rows 0 and 1 are lines 1 and 2
        assert await drawn_after(pilot, drawn, "j") == [1, 2]
        assert table.cursor_row == 1
        selected = table.selected
        assert selected is not None and selected.a is not None
        assert short_id(selected.a, table.id_width()) in line_text(table, 2)

        # marking the row reviewed changes its state column: only its line is drawn again
        assert await drawn_after(pilot, drawn, "r") == [2]
        assert table.selected is not None and table.selected.reviewed
        assert " ok" in line_text(table, 2)


async def test_the_cursor_scrolls_into_view_under_the_header(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot)
        screen = review_screen(app)
        screen.select_layer(HEAD)
        await settle(pilot)
        table = screen.match_table
        rows = table.visible_rows
        assert len(rows) > table.size.height  # more rows than lines: the table scrolls
        for _ in range(len(rows) + 2):
            await press(pilot, "j")
        assert table.cursor_row == len(rows) - 1 and table.scroll_y > 0
        last = rows[-1].a or rows[-1].b or ""
        assert "key" in line_text(table, 0)  # the header stays on top
        assert short_id(last, table.id_width()) in line_text(table, table.size.height - 1)
        await press(pilot, "ctrl+home")
        assert table.cursor_row == 0 and table.scroll_y == 0
        first = rows[0].a or rows[0].b or ""
        assert short_id(first, table.id_width()) in line_text(table, 1)


async def test_next_doubtful_ranks_the_shot_again_only_after_an_edit(
        session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    rankings: list[int] = []
    rank = session.doubtful

    def counted(include_forced: bool = True, include_reviewed: bool = True) -> list[DoubtfulMatch]:
        rankings.append(1)
        return rank(include_forced, include_reviewed)

    monkeypatch.setattr(session, "doubtful", counted)
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        table = screen.match_table
        ranked = rank(include_forced=False, include_reviewed=False)
        shown = []
        for _ in range(3):
            await press(pilot, "n")
            row = table.selected
            assert row is not None and row.match is not None
            shown.append((screen.pair_index, screen.layer_path, row.a, row.b))
            # the header line names the match found
            assert (f"n: {row.a} → {row.b} {row.match.confidence:.2f}"
                    in str(screen.query_one("#pair-bar", Static).render()))
        assert shown == [(item.pair_index, item.layer, item.match.a, item.match.b)
                         for item in ranked[:3]]
        # moving between pairs and layers (saved as where to reopen) keeps the order
        await press(pilot, "right_square_bracket", "left_square_bracket")
        await pilot.pause(0.6)
        await press(pilot, "n")
        assert len(rankings) == 1
        # marking the match reviewed is an edit: the next n ranks again, without it
        await press(pilot, "r")
        await press(pilot, "n")
        assert len(rankings) == 2
        row = table.selected
        assert row is not None and (row.a, row.b) != shown[-1][2:]
