"""The next screens are ready before their key is pressed: the pairs either side of the one
on screen and the next doubtful match are matched and warped in the background, so that
``]``, ``[`` and ``n`` draw the table and the light table at once, without waiting for a
worker; and the match table keeps a scroll bar right when its rows change without the
screen being laid out."""

from __future__ import annotations

from typing import Any

import pytest
from tui_helpers import press, record_calls, reviewing, settle

from dilight_review.session import Session
from dilight_review.tui.screens.review import ReviewScreen, ViewRequest
from dilight_review.tui.widgets.canvas import Ink

SIZE = (120, 36)


def record_view_requests(screen: ReviewScreen,
                         monkeypatch: pytest.MonkeyPatch) -> list[ViewRequest]:
    """Make the screen's view worker record what it is asked for (and compute it)."""
    return record_calls(screen, "compute_view", monkeypatch)


def drawn_selection(screen: ReviewScreen) -> list[Any]:
    """The key-j strokes the light table draws as selected."""
    return [stroke.points for stroke in screen.preview.picture.strokes
            if stroke.ink == Ink.SELECTED]


async def test_the_pairs_either_side_are_ready_before_their_key(
        session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        layer = screen.layer_path
        assert session.cached_warped_curves(1, layer) is not None
        requests = record_view_requests(screen, monkeypatch)
        await pilot.press("right_square_bracket")
        # the new pair's rows and drawing are on screen with the key, no worker asked
        assert screen.pair_index == 1 and requests == []
        result = session.cached_layer_correspondence(1, layer)
        assert result is not None
        assert screen.match_table.row_count == (len(result.matches) + len(result.unmatched_a)
                                                + len(result.unmatched_b))
        selected = screen.match_table.selected
        assert selected is not None
        key_j = session.pair_keys(1)[1]
        [partner] = [curve.points for curve in session.layer_curves(key_j, layer)
                     if curve.id == selected.b]
        assert [points is partner for points in drawn_selection(screen)] == [True]
        await settle(pilot)
        await pilot.press("left_square_bracket")
        assert screen.pair_index == 0 and requests == []


async def test_the_next_doubtful_match_is_ready_before_n(
        session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        await press(pilot, "n")
        shown = []
        requests = record_view_requests(screen, monkeypatch)
        for _ in range(4):
            await pilot.press("n")
            found = screen._doubt_found
            assert found is not None
            shown.append((found.pair_index, found.layer, found.match.a))
            assert (screen.pair_index, screen.layer_path) == (found.pair_index, found.layer)
            selected = screen.match_table.selected
            assert selected is not None and selected.a == found.match.a
            key_j = session.pair_keys(found.pair_index)[1]
            [partner] = [curve.points for curve in session.layer_curves(key_j, found.layer)
                         if curve.id == found.match.b]
            assert [points is partner for points in drawn_selection(screen)] == [True]
            await settle(pilot)
        assert len(set(shown)) == 4
        assert requests == []


async def test_the_table_shows_a_scroll_bar_only_while_its_rows_do_not_fit(
        session: Session) -> None:
    async with reviewing(session, (80, 24)) as (_app, pilot, screen):
        table = screen.match_table
        counts = {}
        for layer in session.scene.layers:
            screen.select_layer(layer.path)
            await settle(pilot)
            counts[layer.path] = table.row_count
        body = table.scrollable_content_region.height - 1
        long = max(counts, key=lambda path: counts[path])
        short = min(counts, key=lambda path: counts[path])
        assert counts[long] > body >= counts[short]
        for layer in (long, short, long):
            screen.select_layer(layer)
            await settle(pilot)
            assert table.show_vertical_scrollbar == (counts[layer] > body)
            # the last row can be reached and is drawn
            await press(pilot, "ctrl+end")
            last = table.visible_rows[-1]
            y = table.cursor_row + 1 - round(table.scroll_y)
            assert 1 <= y < table.size.height
            line = "".join(segment.text for segment in table.render_line(y))
            assert (last.a or last.b or "")[:4] in line
