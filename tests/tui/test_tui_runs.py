"""Strokes that split or merge between keys, in the reviewer: each member of a run has a row
that says so, selecting one highlights the whole run in the light table and names it under
the preview, and fixing one of its strokes (another partner, a forbidden pair) is saved and
kept when the reviewer opens the shot again."""

from __future__ import annotations

from pathlib import Path

from textual.widgets import Static
from tui_helpers import press, reviewing, saved, settle

from dilight_review.engine.types import LayerCorrespondence, Match, RunMatch
from dilight_review.scene.json_format import dumps_scene
from dilight_review.session import Session
from dilight_review.tui.screens.review import ReviewScreen
from dilight_review.tui.widgets.canvas import Ink
from dilight_review.tui.widgets.match_table import MatchRow, rows_of
from tests.engine.test_stroke_runs import split_scene

SIZE = (120, 36)
LAYER = "art"


def split_shot(folder: Path) -> tuple[Path, list[str]]:
    """A generated two-key shot whose stroke ``s0`` of key i is drawn as two strokes in key
    j (the second turned round), written as a scene file; returns it and the two strokes'
    ids in order along ``s0``."""
    scene, _, names = split_scene(5, [0.5], [False, True], [1, 0])
    path = folder / "shot.json"
    path.write_text(dumps_scene(scene), encoding="utf-8")
    return path, names


def open_shot(path: Path) -> Session:
    """The reviewer's session over the shot, its project file beside it (made or reused)."""
    session = Session.open([path], create_project=True)
    session.messages.clear()
    return session


def run_rows(screen: ReviewScreen) -> list[MatchRow]:
    """The table's rows that are members of a run, in the table's order."""
    return [row for row in screen.match_table.visible_rows if row.run is not None]


def row_text(screen: ReviewScreen, row: MatchRow) -> str:
    """The cells of a row as the table shows them."""
    index = screen.match_table.visible_rows.index(row)
    return " ".join(cell.plain for cell in screen.match_table.get_row_at(index))


def select(screen: ReviewScreen, row: MatchRow) -> None:
    """Put the table's cursor on a row (as the arrow keys or a click do)."""
    screen.match_table.move_cursor(row=screen.match_table.visible_rows.index(row))


async def test_each_stroke_of_a_split_has_a_row_that_names_the_run(tmp_path: Path) -> None:
    path, names = split_shot(tmp_path)
    session = open_shot(path)
    assert [run.b for run in session.layer_correspondence(0, LAYER).runs] == [tuple(names)]
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        rows = run_rows(screen)
        # one row per piece, together, in order along s0, each saying "split"
        assert [(row.a, row.b) for row in rows] == [("s0", name) for name in names]
        visible = screen.match_table.visible_rows
        assert visible.index(rows[1]) == visible.index(rows[0]) + 1
        assert all("split" in row_text(screen, row) for row in rows)
        # the second piece runs the other way round
        assert "↺" in row_text(screen, rows[1]) and "↺" not in row_text(screen, rows[0])
        select(screen, rows[1])
        await settle(pilot)
        # the light table highlights the whole run: s0 warped and both pieces of key j
        picture = screen.preview.picture
        key_j = session.pair_keys(0)[1]
        pieces = [curve.points for curve in session.layer_curves(key_j, LAYER)
                  if curve.id in names]
        warped = session.cached_warped_curves(0, LAYER)
        assert warped is not None
        [single] = [curve.points for curve in warped if curve.id == "s0"]
        highlighted_j = [stroke.points for stroke in picture.strokes
                         if stroke.ink == Ink.SELECTED]
        highlighted_i = [stroke.points for stroke in picture.strokes
                         if stroke.ink == Ink.SELECTED_I]
        assert len(highlighted_j) == 2
        assert all(any(points is piece for piece in pieces) for points in highlighted_j)
        assert len(highlighted_i) == 1 and highlighted_i[0] is single
        # and the line under the preview says what the run is
        info = str(screen.query_one("#view-info", Static).render())
        assert f"split: s0 → {names[0]} + {names[1]} · piece 2 of 2" in info
        # a run is not a match to lock or mark reviewed
        await press(pilot, "l")
        assert saved(session)["fixes"] == []


def assert_split_undone(screen: ReviewScreen, piece: str) -> None:
    """No row says split, and s0 is not paired with ``piece``."""
    assert run_rows(screen) == []
    assert ("s0", piece) not in {(row.a, row.b) for row in screen.match_table.visible_rows}


async def test_forbidding_a_piece_of_a_split_is_saved_and_kept_after_a_restart(
        tmp_path: Path) -> None:
    path, names = split_shot(tmp_path)
    session = open_shot(path)
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        select(screen, run_rows(screen)[0])
        await press(pilot, "x")
        assert [(fix["layer"], fix["kind"], fix["a"], fix["b"])
                for fix in saved(session)["fixes"]] == [(LAYER, "forbid", "s0", names[0])]
        assert_split_undone(screen, names[0])
    again = open_shot(path)
    async with reviewing(again, SIZE) as (_app, _pilot, screen):
        assert again.project.fixes == session.project.fixes
        assert_split_undone(screen, names[0])


async def test_another_partner_for_a_split_stroke_is_saved_and_kept_after_a_restart(
        tmp_path: Path) -> None:
    path, names = split_shot(tmp_path)
    session = open_shot(path)
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        select(screen, run_rows(screen)[1])
        await press(pilot, "m")
        assert screen.picker is not None and screen.picker.curve_id == "s0"
        await press(pilot, *names[0].replace("-", " minus ").split(), "enter")
        assert screen.picker is None
        assert [(fix["kind"], fix["a"], fix["b"]) for fix in saved(session)["fixes"]] == [
            ("force", "s0", names[0])]
        fixed = [row for row in screen.match_table.visible_rows if row.a == "s0"]
        assert [(row.b, row.state) for row in fixed] == [(names[0], "fixed")]
        assert run_rows(screen) == []
        # the cursor stays on s0's row
        selected = screen.match_table.selected
        assert selected is not None and selected.a == "s0"
    again = open_shot(path)
    async with reviewing(again, SIZE) as (_app, _pilot, screen):
        fixed = [row for row in screen.match_table.visible_rows if row.a == "s0"]
        assert [(row.b, row.state) for row in fixed] == [(names[0], "fixed")]
        assert run_rows(screen) == []


def test_a_merge_has_a_row_per_stroke_of_key_i_where_the_first_is_drawn() -> None:
    merge = RunMatch("merge", ("m2", "m1"), ("whole",), 1.5, (0.4,), (False, True))
    result = LayerCorrespondence(
        LAYER, 0, 1, matches=(Match("first", "first", 2.0), Match("last", "last", 3.0)),
        runs=(merge,), unmatched_a=("m1-alone",))
    rows = rows_of(result, order_a=["first", "m1", "m1-alone", "m2", "last"])
    assert [(row.a, row.b, row.state) for row in rows] == [
        ("first", "first", "auto"), ("m2", "whole", "merge"), ("m1", "whole", "merge"),
        ("m1-alone", None, "alone"), ("last", "last", "auto")]
    # each row is known by its own stroke of key i; the whole run is highlighted
    assert [row.cursor for row in rows[1:3]] == [("a", "m2"), ("a", "m1")]
    assert rows[2].highlighted == (("m2", "m1"), ("whole",))
    assert [row.member for row in rows[1:3]] == [0, 1]
