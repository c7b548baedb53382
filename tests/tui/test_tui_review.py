"""Pilot tests of the review screen: every action changes the session and the saved project
file the way it says."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from textual.widgets import Input, OptionList, Static
from textual.widgets._toast import Toast
from tui_helpers import press, review_screen, reviewing, saved, settle

from dilight_review.scene.project import UNMATCHED_POLICIES, Fix, Project
from dilight_review.session import MatchChange, Session
from dilight_review.tui.app import make_app
from dilight_review.tui.screens.dialogs import EasingDialog, ValueDialog
from dilight_review.tui.screens.fixes import STALE_MARK, FixesScreen
from dilight_review.tui.screens.review import (
    DEFAULT_MAX_FPS,
    MAX_FPS_VARIABLE,
    ReviewScreen,
    describe_match_changes,
    playback_fps_cap,
)
from dilight_review.tui.widgets.picker import UNMATCH_OPTION, PartnerPicker
from dilight_review.workspace import open_shot

SIZE = (100, 30)


def fixes_on_disk(session: Session) -> list[tuple[str, str, str, str]]:
    """``(layer, kind, a, b)`` of every fix in the saved project."""
    return [(fix["layer"], fix["kind"], fix["a"], fix["b"]) for fix in saved(session)["fixes"]]


async def test_opens_on_the_first_pair_with_its_matches(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, _pilot, screen):
        frame_i, frame_j = session.pair_frames(0)
        bar = str(screen.query_one("#pair-bar").render())
        assert f"keys {frame_i} → {frame_j} (pair 1/{session.pair_count})" in bar
        result = session.cached_layer_correspondence(0, screen.layer_path)
        assert result is not None
        table = screen.match_table
        assert table.row_count == (len(result.matches) + len(result.unmatched_a)
                                   + len(result.unmatched_b))
        assert set(screen.layer_tree.nodes_by_path) == {layer.path
                                                        for layer in session.scene.layers}
        assert screen.preview.picture.strokes


async def test_pair_keys_step_through_pairs(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        await press(pilot, "left_square_bracket")
        assert screen.pair_index == 0
        await press(pilot, "right_square_bracket")
        assert screen.pair_index == 1
        frame_i, frame_j = session.pair_frames(1)
        assert f"keys {frame_i} → {frame_j}" in str(screen.query_one("#pair-bar").render())
        assert session.cached_correspondence(1) is not None
        await press(pilot, "right_square_bracket")
        assert screen.pair_index == session.pair_count - 1
        await press(pilot, "left_square_bracket")
        assert screen.pair_index == 0


def status_line(screen: ReviewScreen) -> str:
    """What the status line at the bottom shows, without the padding."""
    bar = screen.query_one("#key-bar", Static)
    return "".join(segment.text for segment in bar.render_line(0)).strip()


def pair_thresholds_on_disk(session: Session) -> dict[tuple[str, int, int], float | None]:
    """The saved thresholds of single key pairs, by ``(layer, from_frame, to_frame)``."""
    return {(entry["layer"], entry["from_frame"], entry["to_frame"]): entry["threshold"]
            for entry in saved(session).get("pair_thresholds", [])}


async def test_threshold_keys_rematch_this_pair_and_save(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE, notifications=True) as pilot:
        await settle(pilot)
        screen = review_screen(app)
        layer = screen.layer_path
        span = (layer, *session.pair_frames(0))
        automatic = session.layer_correspondence(0, layer).threshold
        await press(pilot, "minus")
        lowered = pair_thresholds_on_disk(session)[span]
        assert lowered is not None and lowered < automatic
        assert layer not in saved(session)["layers"]
        result = session.cached_layer_correspondence(0, layer)
        assert result is not None and result.threshold == lowered
        # the other pairs keep their automatic threshold
        assert session.project.threshold_for(layer, *session.pair_frames(1)) is None
        # the status line says what the step changed (a notice would lay the screen out)
        report = status_line(screen)
        assert f"keys {span[1]} → {span[2]}" in report
        assert "matches +" in report or "matches −" in report or "no match" in report
        assert not [toast for toast in app.screen.query(Toast)]
        # back up: the automatic threshold again, not a step of the grid
        await press(pilot, "plus")
        assert span not in pair_thresholds_on_disk(session)
        result = session.cached_layer_correspondence(0, layer)
        assert result is not None and result.threshold == automatic
        await press(pilot, "plus", "plus")
        assert pair_thresholds_on_disk(session)[span] > automatic
        await press(pilot, "0")
        assert pair_thresholds_on_disk(session).get(span) is None
        assert "threshold" in str(screen.query_one("#pair-bar").render())


async def test_threshold_notice_counts_the_matches_that_appear_and_go(
        session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE, notifications=True) as pilot:
        await settle(pilot)
        screen = review_screen(app)
        layer = screen.layer_path
        for key in ("minus", "minus", "plus", "plus", "plus"):
            before = {(match.a, match.b)
                      for match in session.layer_correspondence(0, layer).matches}
            await press(pilot, key)
            after = {(match.a, match.b)
                     for match in session.layer_correspondence(0, layer).matches}
            expected = describe_match_changes(
                session, session.history[-1].description,
                [MatchChange(0, len(after - before), len(before - after))])
            assert status_line(screen) == f"✓ {expected}"
        # the keys come back with the next key
        await press(pilot, "down")
        assert status_line(screen).startswith("[ ] pair")


async def test_typed_threshold_is_checked_before_saving(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        layer = review_screen(app).layer_path
        await press(pilot, "percent_sign")
        assert isinstance(app.screen, ValueDialog)
        every_pair = app.screen.query_one("#field-layer", Input)
        this_pair = app.screen.query_one("#field-pair", Input)
        every_pair.value = "150"
        await press(pilot, "enter")
        assert isinstance(app.screen, ValueDialog)
        assert "between 0 and 100" in str(app.screen.query_one("#dialog-error").render())
        assert layer not in saved(session)["layers"]
        every_pair.value = "42%"
        await press(pilot, "enter")
        assert not isinstance(app.screen, ValueDialog)
        assert saved(session)["layers"][layer]["threshold"] == 42.0
        assert session.layer_correspondence(1, layer).threshold == 42.0

        await press(pilot, "percent_sign")
        this_pair = app.screen.query_one("#field-pair", Input)
        assert this_pair.value == "layer"
        this_pair.value = "30"
        await press(pilot, "enter")
        assert pair_thresholds_on_disk(session) == {(layer, *session.pair_frames(0)): 30.0}
        assert session.layer_correspondence(0, layer).threshold == 30.0
        assert session.layer_correspondence(1, layer).threshold == 42.0


async def test_unmatch_forbids_the_selected_pair(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        row = screen.match_table.selected
        assert row is not None and row.match is not None
        await press(pilot, "x")
        assert (screen.layer_path, "forbid", row.a, row.b) in fixes_on_disk(session)
        result = session.cached_layer_correspondence(0, screen.layer_path)
        assert result is not None
        assert all((match.a, match.b) != (row.a, row.b) for match in result.matches)


async def test_lock_keeps_the_automatic_match(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        row = screen.match_table.selected
        assert row is not None and row.match is not None and row.match.source == "auto"
        await press(pilot, "l")
        assert (screen.layer_path, "force", row.a, row.b) in fixes_on_disk(session)
        selected = screen.match_table.selected
        assert selected is not None and selected.match is not None
        assert (selected.a, selected.match.source) == (row.a, "forced")


async def test_picker_lists_candidates_nearest_first_and_forces_the_choice(
        session: Session) -> None:
    async with reviewing(session, SIZE) as (app, pilot, screen):
        row = screen.match_table.selected
        assert row is not None and row.a is not None
        await press(pilot, "m")
        picker = screen.picker
        assert isinstance(picker, PartnerPicker)
        # beside the light table, not over it
        assert app.screen is screen and screen.preview.size.width > 0
        expected = session.candidates(0, screen.layer_path, "a", row.a)
        options = picker.query_one(OptionList)
        shown = [options.get_option_at_index(k).id for k in range(len(expected))]
        assert shown == [candidate.curve_id for candidate in expected]
        distances = [candidate.distance for candidate in expected]
        assert distances == sorted(distances)
        second = expected[1].curve_id
        await press(pilot, "down", "enter")
        assert screen.picker is None
        assert (screen.layer_path, "force", row.a, second) in fixes_on_disk(session)
        result = session.cached_layer_correspondence(0, screen.layer_path)
        assert result is not None
        assert any((match.a, match.b) == (row.a, second) for match in result.matches)


async def test_enter_on_a_row_opens_the_picker_and_escape_cancels(session: Session) -> None:
    async with reviewing(session, SIZE) as (app, pilot, screen):
        await press(pilot, "enter")
        assert isinstance(screen.picker, PartnerPicker)
        await press(pilot, "escape")
        assert screen.picker is None
        assert app.focused is screen.match_table
        assert saved(session)["fixes"] == []


async def test_picker_no_partner_unmatches(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        row = screen.match_table.selected
        assert row is not None and row.b is not None
        await press(pilot, "m")
        options = screen.query_one(PartnerPicker).query_one(OptionList)
        options.highlighted = options.get_option_index(UNMATCH_OPTION)
        await press(pilot, "enter")
        assert (screen.layer_path, "forbid", row.a, row.b) in fixes_on_disk(session)


async def test_clear_keys_remove_fixes(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "l", "down", "l")
        assert len(fixes_on_disk(session)) == 2
        await press(pilot, "c")
        assert len(fixes_on_disk(session)) == 1
        await press(pilot, "C")
        assert fixes_on_disk(session) == []


async def test_next_doubtful_goes_lowest_confidence_first(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        ranked = session.doubtful(include_forced=False)
        await press(pilot, "n")
        first = ranked[0]
        row = screen.match_table.selected
        assert (screen.pair_index, screen.layer_path) == (first.pair_index, first.layer)
        assert row is not None and (row.a, row.b) == (first.match.a, first.match.b)
        await press(pilot, "n")
        second = ranked[1]
        row = screen.match_table.selected
        assert (screen.pair_index, screen.layer_path) == (second.pair_index, second.layer)
        assert row is not None and (row.a, row.b) == (second.match.a, second.match.b)


async def test_unmatched_policy_toggles_and_saves(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        layer = review_screen(app).layer_path
        start = session.project.layer_settings(layer).unmatched
        order = UNMATCHED_POLICIES[UNMATCHED_POLICIES.index(start) + 1:] + \
            UNMATCHED_POLICIES[:UNMATCHED_POLICIES.index(start) + 1]
        assert set(order) == {"carry", "grow", "drop"}
        for policy in order:
            await press(pilot, "d")
            assert saved(session)["layers"][layer]["unmatched"] == policy


def key_layer_on_disk(session: Session, frame: int, layer: str) -> dict[str, object]:
    """The saved per-key settings of a layer, or ``{}``."""
    for entry in saved(session)["key_layers"]:
        if (entry["frame"], entry["layer"]) == (frame, layer):
            return dict(entry)
    return {}


async def test_z_keys_move_the_layer_in_the_edited_key(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        layer = screen.layer_path
        _, key_j = session.pair_keys(0)
        frame_j = session.scene.keys[key_j].frame
        drawn = session.scene.keys[key_j].layer(layer).z
        await press(pilot, "Z")
        assert key_layer_on_disk(session, frame_j, layer)["z"] == drawn + 1
        await press(pilot, "z", "z")
        assert key_layer_on_disk(session, frame_j, layer)["z"] == drawn - 1
        await press(pilot, "i", "Z")
        frame_i = session.scene.keys[session.pair_keys(0)[0]].frame
        assert key_layer_on_disk(session, frame_i, layer)["z"] == (
            session.scene.keys[0].layer(layer).z + 1)


async def test_arrow_keys_on_the_preview_move_the_pivot(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        layer = screen.layer_path
        key_j = session.pair_keys(0)[1]
        frame_j = session.scene.keys[key_j].frame
        x0, y0 = session.resolved_pivot(key_j, layer)
        screen.preview.focus()
        await settle(pilot)
        step = screen.preview.pivot_step()
        await press(pilot, "right")
        assert key_layer_on_disk(session, frame_j, layer)["pivot"] == pytest.approx(
            [x0 + step, y0])
        await press(pilot, "shift+up")
        assert key_layer_on_disk(session, frame_j, layer)["pivot"] == pytest.approx(
            [x0 + step, y0 - 10 * step])


async def test_typed_pivot_and_z(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        layer = review_screen(app).layer_path
        frame_j = session.pair_frames(0)[1]
        await press(pilot, "o")
        dialog = app.screen
        assert isinstance(dialog, ValueDialog)
        dialog.query_one("#field-x", Input).value = "12.5"
        dialog.query_one("#field-y", Input).value = ""
        await press(pilot, "enter")
        assert "both x and y" in str(dialog.query_one("#dialog-error").render())
        dialog.query_one("#field-y", Input).value = "-3"
        dialog.query_one("#field-z", Input).value = "4"
        await press(pilot, "enter")
        assert not isinstance(app.screen, ValueDialog)
        entry = key_layer_on_disk(session, frame_j, layer)
        assert entry["pivot"] == [12.5, -3.0] and entry["z"] == 4.0
        assert len(session.history) == 1


async def test_easing_dialog_presets_and_typed_curves(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        frame_i, frame_j = session.pair_frames(0)
        await press(pilot, "t")
        assert isinstance(app.screen, EasingDialog)
        await press(pilot, "down", "down", "enter")
        spans = saved(session)["spans"]
        assert spans == [{"from_frame": frame_i, "to_frame": frame_j, "easing": "ease-in"}]
        await press(pilot, "t")
        dialog = app.screen
        text = dialog.query_one("#easing-text", Input)
        text.focus()
        text.value = "cubic-bezier(1.5, 0, 0.5, 1)"
        await press(pilot, "enter")
        assert isinstance(app.screen, EasingDialog)
        assert "x1 and x2" in str(dialog.query_one("#dialog-error").render())
        assert saved(session)["spans"][0]["easing"] == "ease-in"
        text.value = "cubic-bezier(0.2, 0, 0.4, 1.2)"
        await press(pilot, "enter")
        assert not isinstance(app.screen, EasingDialog)
        assert saved(session)["spans"][0]["easing"] == "cubic-bezier(0.2, 0, 0.4, 1.2)"


async def test_view_toggles(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        plain = len(screen.preview.picture.strokes)
        await press(pilot, "g")
        assert screen.show_guides
        assert len(screen.preview.picture.strokes) > plain
        await press(pilot, "f")
        assert screen.fit_canvas
        scene = session.scene
        assert screen.preview.picture.bounds == (0.0, 0.0, scene.width, scene.height)
        await press(pilot, "i")
        assert screen.edit_side == "i"
        assert "as drawn" in str(screen.preview.border_title)
        await press(pilot, "i", "g", "f")
        assert (screen.edit_side, screen.show_guides, screen.fit_canvas) == ("j", False, False)
        assert saved(session)["fixes"] == [] and session.history == ()


async def test_stepping_and_playback(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        await press(pilot, "full_stop")
        assert screen.frame_position == 0
        await press(pilot, "full_stop", "full_stop")
        assert screen.frame_position == 2
        frames = session.cached_span_frames(0)
        assert frames is not None
        assert f"frame {frames[2].number} (3/{len(frames)})" in str(
            screen.query_one("#view-info", Static).render())
        await press(pilot, "comma")
        assert screen.frame_position == 1
        await press(pilot, "space")
        assert screen.playing
        assert screen._timer is not None
        assert screen._timer._interval == 1.0 / min(session.fps, DEFAULT_MAX_FPS)
        start = screen.frame_position
        await pilot.pause(3.0 / min(session.fps, DEFAULT_MAX_FPS))
        assert screen.frame_position != start
        await press(pilot, "space")
        assert not screen.playing
        await press(pilot, "escape")
        assert screen.frame_position is None
        assert screen.preview.border_title == "light table"


async def test_undo_and_redo_every_edit(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        layer = review_screen(app).layer_path
        span = (layer, *session.pair_frames(0))
        await press(pilot, "minus", "x")
        after = saved(session)
        assert after["fixes"] and pair_thresholds_on_disk(session).get(span) is not None
        await press(pilot, "u")
        assert saved(session)["fixes"] == []
        await press(pilot, "ctrl+z")
        assert span not in pair_thresholds_on_disk(session)
        await press(pilot, "ctrl+r")
        assert pair_thresholds_on_disk(session).get(span) is not None
        await press(pilot, "ctrl+y")
        assert saved(session) == after
        await press(pilot, "ctrl+y")
        assert saved(session) == after


async def test_help_lists_every_binding(session: Session) -> None:
    from rich.table import Table

    from dilight_review.tui import keymap
    from dilight_review.tui.screens.help import HelpScreen

    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=(120, 50)) as pilot:
        await settle(pilot)
        await press(pilot, "question_mark")
        assert isinstance(app.screen, HelpScreen)
        ids: set[str] = set()
        for static in app.screen.query(Static):
            content = static.content
            if isinstance(content, Table):
                ids.update(str(cell) for cell in content.columns[-1].cells)
        for spec in keymap.ALL_KEYS:
            if not spec.id.startswith("dialog."):
                assert spec.id in ids
        await press(pilot, "escape")
        assert not isinstance(app.screen, HelpScreen)


async def test_command_palette_runs_namespaced_commands(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        row = screen.match_table.selected
        assert row is not None
        await press(pilot, "ctrl+p")
        await pilot.press(*"match: unmatch")
        await settle(pilot)
        await pilot.pause(0.2)
        await press(pilot, "enter")
        await settle(pilot)
        assert (screen.layer_path, "forbid", row.a, row.b) in fixes_on_disk(session)


async def test_command_palette_selects_layers_and_pairs(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        target = session.scene.layers[-1].path
        screen.select_layer(target)
        await settle(pilot)
        assert screen.layer_path == target
        assert screen.layer_tree.selected_layer == target
        screen.go_to_pair(1)
        await settle(pilot)
        assert screen.pair_index == 1


async def test_quit_never_asks(session: Session) -> None:
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await press(pilot, "x")
        before = saved(session)
        await pilot.press("q")
        await pilot.pause()
    assert app.return_code == 0
    assert saved(session) == before


async def test_fixes_survive_a_restart(session: Session, tmp_path: Path) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        layer = screen.layer_path
        row = screen.match_table.selected
        assert row is not None
        await press(pilot, "x", "q")
    assert session.project_path is not None
    reopened = Session.open([session.project_path])
    result = reopened.layer_correspondence(0, layer)
    assert all((match.a, match.b) != (row.a, row.b) for match in result.matches)
    again = make_app([session.project_path], read_user_keymap=False)
    async with again.run_test(size=SIZE) as pilot:
        await settle(pilot)
        rows = review_screen(again).match_table.rows_by_key.values()
        assert any(shown.a == row.a and shown.b is None for shown in rows)
    assert open_shot([session.project_path]).project.fixes == reopened.project.fixes


async def test_a_failing_worker_is_reported_not_fatal(session: Session,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(pair_index: int) -> None:
        raise RuntimeError("the matcher broke")

    monkeypatch.setattr(session, "correspondence", broken)
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        notices = [(note.message, note.severity) for note in app._notifications]
        assert any("the matcher broke" in message and severity == "error"
                   for message, severity in notices)
        table = review_screen(app).match_table
        assert "the matcher broke" in str(table.get_row_at(0)[0])
        await press(pilot, "right_square_bracket")
        assert app.is_running


async def test_edit_that_cannot_be_saved_is_reported(session: Session,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import dilight_review.session as session_module

    def full_disk(project: object, path: object) -> None:
        raise OSError(28, "No space left on device")

    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        monkeypatch.setattr(session_module, "save_project", full_disk)
        await press(pilot, "x")
        assert session.project.fixes == ()
        assert any(note.severity == "error" and "No space" in note.message
                   for note in app._notifications)


async def test_edits_are_written_by_a_worker_and_a_failed_write_takes_them_back(
        session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    import dilight_review.session as session_module

    write = session_module.save_project
    writers: list[str] = []
    full = False

    def recorded(project: Project, path: Path) -> None:
        writers.append(threading.current_thread().name)
        if full:
            raise OSError(28, "No space left on device")
        write(project, path)

    monkeypatch.setattr(session_module, "save_project", recorded)
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        writers.clear()
        await press(pilot, "x")
        # on disk once the key's work is done, written off the interface thread
        assert len(session.project.fixes) == 1
        assert fixes_on_disk(session) == [(fix.layer, fix.kind, fix.a, fix.b)
                                          for fix in session.project.fixes]
        assert writers and threading.main_thread().name not in writers
        kept = session.project
        full = True
        await press(pilot, "j", "x")
        # the second fix could not be written: the reviewer goes back to the first
        assert session.project is kept and len(fixes_on_disk(session)) == 1
        assert any(note.severity == "error" and "No space" in note.message
                   for note in app._notifications)
        full = False
        await press(pilot, "x")
        assert len(session.project.fixes) == 2 and len(fixes_on_disk(session)) == 2


async def test_j_and_k_move_in_the_table_and_the_tree(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        table = screen.match_table
        assert table.cursor_row == 0
        await press(pilot, "j", "j")
        assert table.cursor_row == 2
        await press(pilot, "k")
        assert table.cursor_row == 1
        first_layer = screen.layer_path
        screen.layer_tree.focus()
        await press(pilot, "j")
        assert screen.layer_path != first_layer
        await press(pilot, "k")
        assert screen.layer_path == first_layer
        # i (not k) switches the preview between key i and key j
        await press(pilot, "i")
        assert screen.edit_side == "i"


def test_playback_rate_is_capped_unless_configured() -> None:
    assert playback_fps_cap({}) == DEFAULT_MAX_FPS == 12.0
    assert playback_fps_cap({MAX_FPS_VARIABLE: "30"}) == 30.0
    for bad in ("fast", "0", "-5", "nan", "inf"):
        assert playback_fps_cap({MAX_FPS_VARIABLE: bad}) == DEFAULT_MAX_FPS


async def test_reopens_at_the_last_pair_and_layer(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        await press(pilot, "right_square_bracket")
        layer = session.scene.layers[-1].path
        screen.select_layer(layer)
        await settle(pilot)
    assert session.project_path is not None
    again = make_app([session.project_path], read_user_keymap=False)
    async with again.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = review_screen(again)
        assert (screen.pair_index, screen.layer_path) == (1, layer)
        assert screen.layer_tree.selected_layer == layer


async def test_reviewed_mark_and_accept_above(session: Session) -> None:
    async with reviewing(session, SIZE) as (app, pilot, screen):
        row = screen.match_table.selected
        assert row is not None and row.a is not None and row.b is not None
        await press(pilot, "r")
        assert session.is_reviewed(0, screen.layer_path, row.a, row.b)
        selected = screen.match_table.selected
        assert selected is not None and selected.reviewed and selected.a == row.a
        await press(pilot, "r")
        assert not session.is_reviewed(0, screen.layer_path, row.a, row.b)

        await press(pilot, "A")
        assert isinstance(app.screen, ValueDialog)
        app.screen.query_one("#field-confidence", Input).value = "0.95"
        await press(pilot, "enter")
        await settle(pilot)
        accepted = [item for item in session.doubtful(include_forced=False)
                    if item.match.confidence >= 0.95]
        assert accepted and len(saved(session)["reviewed"]) == len(accepted)
        # n now only visits what was not accepted
        await press(pilot, "n")
        selected = screen.match_table.selected
        assert selected is not None and selected.match is not None
        assert selected.match.confidence < 0.95 and not selected.reviewed


async def test_slash_finds_strokes_across_the_shot(session: Session) -> None:
    async with reviewing(session, SIZE) as (app, pilot, screen):
        target = next(layer.path for layer in session.scene.layers
                      if layer.path != screen.layer_path
                      and session.layer_curves(1, layer.path))
        wanted = session.layer_curves(1, target)[-1].id
        hits = session.find_strokes(wanted.upper())
        assert hits and all(wanted.casefold() in hit.curve_id.casefold() for hit in hits)
        await press(pilot, "slash")
        assert isinstance(app.screen, ValueDialog)
        app.screen.query_one("#field-id", Input).value = wanted.upper()
        await press(pilot, "enter")
        await settle(pilot)
        first = hits[0]
        assert (screen.pair_index, screen.layer_path) == (first.pair_index, first.layer)
        selected = screen.match_table.selected
        assert selected is not None and selected.names(first.side, first.curve_id)
        if len(hits) > 1:
            await press(pilot, "slash", "enter")
            await settle(pilot)
            assert (screen.pair_index, screen.layer_path) == (hits[1].pair_index,
                                                              hits[1].layer)
        await press(pilot, "slash")
        app.screen.query_one("#field-id", Input).value = "no-stroke-has-this-id"
        await press(pilot, "enter")
        assert isinstance(app.screen, ValueDialog)
        error = str(app.screen.query_one("#dialog-error").render())
        assert "no stroke id or label contains" in error


async def test_fix_list_flags_stale_fixes_and_goes_to_one(session: Session) -> None:
    layer = session.scene.layers[-1].path
    curves_i = session.layer_curves(session.pair_keys(1)[0], layer)
    curves_j = session.layer_curves(session.pair_keys(1)[1], layer)
    session.force(1, layer, curves_i[0].id, curves_j[-1].id)
    frame_i, frame_j = session.pair_frames(0)
    session.edit(session.project.with_fix(Fix(layer, frame_i, frame_j, "forbid", "erased",
                                               curves_j[0].id)), "stale")
    async with reviewing(session, SIZE) as (app, pilot, screen):
        await press(pilot, "F")
        fixes = app.screen
        assert isinstance(fixes, FixesScreen)
        options = fixes.query_one(OptionList)
        prompts = [str(options.get_option_at_index(k).prompt) for k in range(2)]
        assert not prompts[0].startswith(STALE_MARK) and prompts[1].startswith(STALE_MARK)
        assert "erased" in prompts[1]
        await press(pilot, "enter")
        assert not isinstance(app.screen, FixesScreen)
        assert (screen.pair_index, screen.layer_path) == (1, layer)
        selected = screen.match_table.selected
        assert selected is not None and selected.a == curves_i[0].id
