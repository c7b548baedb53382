"""The partner picker beside the light table: the candidate under its cursor is drawn in the
preview, typing filters the candidates, and a click on a stroke selects its row (or picks
it while the picker is open)."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from textual.pilot import Pilot
from textual.widgets import Input, OptionList
from tui_helpers import press, review_screen, reviewing, saved, settle

from dilight_review.session import Session
from dilight_review.tui.app import make_app
from dilight_review.tui.hit_test import HIT_RADIUS_CELLS, nearest_stroke
from dilight_review.tui.screens.review import ReviewScreen
from dilight_review.tui.widgets.canvas import (
    DOTS_X,
    DOTS_Y,
    Ink,
    Viewport,
    sample_curves,
)
from dilight_review.tui.widgets.picker import UNMATCH_OPTION, PartnerPicker
from dilight_review.tui.widgets.preview import Preview

SIZE = (120, 36)
HEAD = "torso/head"


def listed(picker: PartnerPicker) -> list[str]:
    """The candidate ids the picker lists, in order."""
    options = picker.query_one(OptionList)
    ids = [options.get_option_at_index(k).id for k in range(options.option_count)]
    return [option_id for option_id in ids if option_id not in (None, UNMATCH_OPTION)]


def candidate_strokes(screen: ReviewScreen) -> list[np.ndarray]:
    """The points of the strokes the preview draws as the picker's candidate."""
    return [stroke.points for stroke in screen.preview.picture.strokes
            if stroke.ink == Ink.CANDIDATE]


def drawn_cells(preview: Preview, points: np.ndarray) -> set[tuple[int, int]]:
    """The content cells a curve's dots fall in, by the transform the preview drew with."""
    viewport = preview.viewport
    assert viewport is not None
    dots = np.rint(sample_curves([viewport.to_dots(points)]))
    width, height = preview.content_size
    cells = {(int(x) // DOTS_X, int(y) // DOTS_Y) for x, y in dots}
    return {(x, y) for x, y in cells if 0 <= x < width and 0 <= y < height}


def lone_cell(preview: Preview, target: np.ndarray,
              others: Sequence[np.ndarray]) -> tuple[int, int] | None:
    """A cell the target curve is drawn in with no other curve drawn within two cells
    across or one cell down (both farther than a dot of the target from its centre)."""
    crowded: set[tuple[int, int]] = set()
    for points in others:
        for x, y in drawn_cells(preview, points):
            crowded.update((x + dx, y + dy) for dx in range(-2, 3) for dy in range(-1, 2))
    free = sorted(drawn_cells(preview, target) - crowded)
    return free[len(free) // 2] if free else None


async def click_cell(pilot: Pilot[Any], preview: Preview, cell: tuple[int, int]) -> None:
    """Click a content cell of the preview (its border is outside the content)."""
    gutter = preview.gutter
    await pilot.click(preview, offset=(cell[0] + gutter.left, cell[1] + gutter.top))
    await settle(pilot)


async def test_the_candidate_under_the_cursor_is_drawn_in_the_preview(
        session: Session) -> None:
    async with reviewing(session, SIZE) as (app, pilot, screen):
        row = screen.match_table.selected
        assert row is not None and row.a is not None
        await press(pilot, "m")
        picker = screen.picker
        assert picker is not None and app.screen is screen
        # beside the preview: both on screen, side by side
        assert screen.preview.size.width > 0
        assert picker.region.right <= screen.preview.region.x
        key_j = session.pair_keys(0)[1]
        curves = {curve.id: curve for curve in session.layer_curves(key_j, screen.layer_path)}
        ids = listed(picker)
        for index in range(3):
            highlighted = ids[index]
            assert picker.highlighted == highlighted
            [points] = candidate_strokes(screen)
            assert np.array_equal(points, curves[highlighted].points)
            await press(pilot, "down")
        # the candidate's cells are in reverse video: told apart without colour
        preview = screen.preview
        reversed_cells = [segment for y in range(preview.content_size.height)
                          for segment in preview.render_line(y)
                          if segment.style is not None and segment.style.reverse
                          and segment.text.strip()]
        assert reversed_cells
        assert "candidate" in str(screen.query_one("#legend").render())
        assert saved(session)["fixes"] == []


async def test_typing_filters_the_candidates_and_keys_stay_in_the_field(
        session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        screen.select_layer(HEAD)
        await settle(pilot)
        await press(pilot, "m")
        picker = screen.picker
        assert picker is not None
        before = listed(picker)
        assert any("ear" not in curve_id for curve_id in before)
        await press(pilot, "e", "a", "r")
        after = listed(picker)
        assert after and all("ear" in curve_id for curve_id in after)
        assert {curve_id for curve_id in before if "ear" in curve_id} <= set(after)
        # the drawing follows the filtered list's cursor
        [points] = candidate_strokes(screen)
        key_j = session.pair_keys(0)[1]
        first = next(curve for curve in session.layer_curves(key_j, HEAD)
                     if curve.id == after[0])
        assert np.array_equal(points, first.points)
        # letters and space are typed, not taken as the screen's keys (x unmatches,
        # space plays)
        await press(pilot, "x", "space", "backspace", "backspace")
        assert picker.query_one(Input).value == "ear"
        assert not screen.playing and saved(session)["fixes"] == []
        await press(pilot, "enter")
        assert screen.picker is None
        row = screen.match_table.selected
        assert row is not None
        assert (HEAD, "force", row.a, after[0]) in [
            (fix["layer"], fix["kind"], fix["a"], fix["b"]) for fix in saved(session)["fixes"]]


async def test_escape_closes_the_picker_and_restores_the_view(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot)
        screen = review_screen(app)
        sidebar = screen.query_one("#sidebar")
        await press(pilot, "i")
        assert "as drawn" in str(screen.preview.border_title)
        screen.match_table.focus()
        await press(pilot, "m")
        assert screen.picker is not None
        # at 80 columns the table gives way: the preview keeps its room beside the picker
        assert not sidebar.display and screen.preview.size.width >= 30
        assert screen.preview.border_title == "light table"
        assert candidate_strokes(screen)
        await press(pilot, "escape")
        assert screen.picker is None
        assert sidebar.display and app.focused is screen.match_table
        assert "as drawn" in str(screen.preview.border_title)
        assert not candidate_strokes(screen)
        assert saved(session)["fixes"] == []


async def test_a_click_on_a_stroke_selects_its_row(session: Session) -> None:
    async with reviewing(session, SIZE) as (app, pilot, screen):
        table = screen.match_table
        drawn = screen.drawn_curves()
        assert drawn is not None
        # key-j strokes with a cell of their own (their key-i partner aside)
        targets = []
        for row in table.visible_rows[1:]:
            curve = next(curve for side, curve in drawn if side == "b" and curve.id == row.b)
            cell = lone_cell(screen.preview, curve.points,
                             [other.points for side, other in drawn
                              if not row.names(side, other.id)])
            if cell is not None:
                targets.append((row, curve, cell))
        assert len(targets) >= 2
        for target_row, _, cell in targets[-2:]:
            assert table.selected != target_row
            await click_cell(pilot, screen.preview, cell)
            assert table.selected == target_row
            assert app.focused is table
        target = targets[-1][1]
        # the preview draws the clicked stroke's pair as the selected one
        inks = {stroke.ink for stroke in screen.preview.picture.strokes
                if stroke.points is target.points}
        assert inks == {Ink.SELECTED}


async def test_a_click_picks_the_partner_and_the_fix_survives_a_restart(
        session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        row = screen.match_table.selected
        assert row is not None and row.a is not None
        layer = screen.layer_path
        await press(pilot, "m")
        picker = screen.picker
        assert picker is not None
        key_j = session.pair_keys(0)[1]
        curves_j = {curve.id: curve for curve in session.layer_curves(key_j, layer)}
        # a candidate other than the current partner, with a cell no other key-j stroke is
        # near (the warped key-i strokes are not candidates)
        found = [(curve_id, lone_cell(screen.preview, curves_j[curve_id].points,
                                      [curve.points for other, curve in curves_j.items()
                                       if other != curve_id]))
                 for curve_id in listed(picker)[1:]]
        target_id, cell = next((curve_id, cell) for curve_id, cell in found
                               if cell is not None)
        target = curves_j[target_id]
        await click_cell(pilot, screen.preview, cell)
        assert screen.picker is None
        assert (layer, "force", row.a, target.id) in [
            (fix["layer"], fix["kind"], fix["a"], fix["b"]) for fix in saved(session)["fixes"]]
    assert session.project_path is not None
    again = make_app([session.project_path], read_user_keymap=False)
    async with again.run_test(size=SIZE) as pilot:
        await settle(pilot)
        shown = review_screen(again).match_table.rows_by_key.values()
        assert any((shown_row.a, shown_row.b, shown_row.state) == (row.a, target.id, "fixed")
                   for shown_row in shown)


async def test_a_click_beside_every_stroke_changes_nothing(session: Session) -> None:
    async with reviewing(session, SIZE) as (app, pilot, screen):
        table = screen.match_table
        before = table.selected
        drawn = screen.drawn_curves()
        assert drawn is not None
        preview = screen.preview
        busy = set().union(*(drawn_cells(preview, curve.points) for _, curve in drawn))
        width, height = preview.content_size
        margin = int(HIT_RADIUS_CELLS) + 1
        near = [(dx, dy) for dx in range(-2 * margin, 2 * margin + 1)
                for dy in range(-margin, margin + 1)]
        empty = next((x, y) for y in range(height) for x in range(width)
                     if not any((x + dx, y + dy) in busy for dx, dy in near))
        await click_cell(pilot, preview, empty)
        assert table.selected == before
        await press(pilot, "m")
        await click_cell(pilot, preview, empty)
        # a miss leaves the picker open, typing still going to its filter
        assert screen.picker is not None
        assert isinstance(app.focused, Input)
        assert saved(session)["fixes"] == []


@settings(max_examples=60, deadline=None)
@given(st.floats(0.1, 0.9), st.floats(-1.0, 1.0), st.floats(0.05, 5.0),
       st.floats(0.0, 2 * np.pi))
def test_a_click_takes_the_stroke_within_reach(t: float, offset_cells: float,
                                               units_per_dot: float, angle: float) -> None:
    """A point beside a straight stroke, ``offset_cells`` cell heights away across it, hits
    the stroke within the radius and misses it beyond."""
    direction = np.array([np.cos(angle), np.sin(angle)])
    normal = np.array([-direction[1], direction[0]])
    length = 200.0 * units_per_dot
    line = np.array([direction * length * k / 3 for k in range(4)])
    cell = DOTS_Y * units_per_dot
    distance = abs(offset_cells) * 2 * HIT_RADIUS_CELLS * cell
    point = line[0] + direction * length * t + normal * np.sign(offset_cells) * distance
    far = line + normal * 10 * HIT_RADIUS_CELLS * cell
    strokes: list[tuple[Hashable, np.ndarray]] = [("far", far), ("line", line)]
    found = nearest_stroke(strokes, (float(point[0]), float(point[1])), units_per_dot)
    reach = HIT_RADIUS_CELLS * cell
    if distance < 0.95 * reach:
        assert found == "line"
    elif distance > 1.05 * reach:
        assert found is None


@settings(max_examples=60, deadline=None)
@given(st.floats(0.01, 100.0), st.floats(-500, 500), st.floats(-500, 500),
       st.floats(-1e4, 1e4), st.floats(-1e4, 1e4))
def test_to_canvas_undoes_to_dots(scale: float, offset_x: float, offset_y: float, x: float,
                                  y: float) -> None:
    viewport = Viewport(scale, offset_x, offset_y, 100, 100)
    back = viewport.to_canvas(viewport.to_dots(np.array([x, y])))
    assert np.allclose(back, [x, y], atol=1e-6 * (1 + abs(x) + abs(y)))
