"""The review session: every edit is saved at once, undo and redo, caches that an edit
invalidates only where it must, and fixes that survive reopening the project."""

from __future__ import annotations

import json
import shutil
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from dilight_review.engine import correspond
from dilight_review.errors import InputError
from dilight_review.scene.project import Fix
from dilight_review.session import Session, next_threshold
from dilight_review.workspace import open_shot, sample_key_files

SAMPLE = "limb-swing"


@pytest.fixture
def session(tmp_path: Path) -> Session:
    """A session over a copy of the limb-swing sample, its project file created."""
    folder = tmp_path / SAMPLE
    folder.mkdir()
    files = []
    for path in sample_key_files(SAMPLE):
        shutil.copy2(path, folder / path.name)
        files.append(folder / path.name)
    return Session.open(files, create_project=True)


def on_disk(session: Session) -> dict[str, Any]:
    assert session.project_path is not None
    document: dict[str, Any] = json.loads(session.project_path.read_text(encoding="utf-8"))
    return document


def first_match(session: Session, layer: str) -> tuple[str, str]:
    match = session.layer_correspondence(0, layer).matches[0]
    return match.a, match.b


def top_layer(session: Session) -> str:
    return next(layer.path for layer in session.scene.layers
                if layer.parent is None and session.scene.children(layer.path))


EDITS: dict[str, Callable[[Session], bool]] = {
    "threshold": lambda s: s.set_threshold(top_layer(s), 30.0),
    "threshold step": lambda s: s.step_threshold(0, top_layer(s), -1),
    "pair threshold": lambda s: s.set_pair_threshold(1, top_layer(s), 20.0),
    "force": lambda s: s.force(0, top_layer(s), *first_match(s, top_layer(s))),
    "forbid": lambda s: s.forbid(0, top_layer(s), *first_match(s, top_layer(s))),
    "lock": lambda s: s.lock(0, top_layer(s), *first_match(s, top_layer(s))),
    "pivot": lambda s: s.set_pivot(1, top_layer(s), (10.0, 20.0)),
    "pivot nudge": lambda s: s.nudge_pivot(1, top_layer(s), 1.0, -1.0),
    "z": lambda s: s.set_z(1, top_layer(s), 3.0),
    "z step": lambda s: s.step_z(0, top_layer(s), 1.0),
    "pivot and z": lambda s: s.set_key_settings(0, top_layer(s), (1.0, 2.0), -1.0),
    "easing": lambda s: s.set_easing(0, "ease-in-out"),
    "unmatched": lambda s: s.set_unmatched(top_layer(s), "drop"),
    "unmatched toggle": lambda s: s.toggle_unmatched(top_layer(s)),
}


@pytest.mark.parametrize("name", sorted(EDITS))
def test_every_edit_is_saved_at_once_and_undone(session: Session, name: str) -> None:
    before = on_disk(session)
    assert EDITS[name](session)
    after = on_disk(session)
    assert after != before
    assert session.can_undo and not session.can_redo
    edit = session.undo()
    assert edit is not None and edit.description
    assert on_disk(session) == before
    assert session.redo() is edit
    assert on_disk(session) == after
    assert session.undo() is edit and session.undo() is None


def test_clear_fixes_is_an_edit(session: Session) -> None:
    layer = top_layer(session)
    a, b = first_match(session, layer)
    session.forbid(0, layer, a, b)
    assert not session.clear_fixes(0, layer, a="no-such-curve")
    assert session.clear_fixes(0, layer, a=a)
    assert on_disk(session)["fixes"] == []
    session.undo()
    assert len(on_disk(session)["fixes"]) == 1


def test_an_unchanged_project_is_no_edit(session: Session) -> None:
    layer = top_layer(session)
    assert session.set_threshold(layer, 40.0)
    assert not session.set_threshold(layer, 40.0)
    assert len(session.history) == 1


def test_a_new_edit_drops_the_redo_stack(session: Session) -> None:
    layer = top_layer(session)
    session.set_threshold(layer, 40.0)
    session.undo()
    session.set_threshold(layer, 20.0)
    assert not session.can_redo and session.redo() is None


def test_bad_values_leave_the_project_unchanged(session: Session) -> None:
    layer = top_layer(session)
    before = on_disk(session)
    with pytest.raises(InputError, match="easing"):
        session.set_easing(0, "cubic-bezier(2, 0, 0, 1)")
    with pytest.raises(InputError, match="easing"):
        session.set_easing(0, "bouncy")
    with pytest.raises(InputError):
        session.set_threshold(layer, 120.0)
    with pytest.raises(InputError):
        session.set_unmatched(layer, "keep")  # type: ignore[arg-type]
    with pytest.raises(InputError):
        session.force(0, layer, "no-such-curve", first_match(session, layer)[1])
    with pytest.raises(InputError):
        session.set_z(0, layer, float("nan"))
    with pytest.raises(InputError):
        session.set_threshold("no-such-layer", 10.0)
    a, b = first_match(session, layer)
    session.forbid(0, layer, a, b)
    with pytest.raises(InputError, match="not a match"):
        session.lock(0, layer, a, b)
    session.undo()
    assert on_disk(session) == before


def test_a_failed_save_changes_nothing(session: Session,
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    import dilight_review.session as session_module

    def full_disk(project: object, path: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(session_module, "save_project", full_disk)
    with pytest.raises(OSError):
        session.set_threshold(top_layer(session), 10.0)
    assert session.project.layers == {} and not session.can_undo


def test_fixes_survive_reopening(session: Session) -> None:
    layer = top_layer(session)
    a, b = first_match(session, layer)
    session.forbid(0, layer, a, b)
    others = [match for match in session.layer_correspondence(0, layer).matches
              if match.a != a]
    forced_a, forced_b = others[0].a, others[1].b
    session.force(0, layer, forced_a, forced_b)
    assert session.project_path is not None
    shot = open_shot([session.project_path])
    assert shot.project == session.project
    reopened = Session(shot.scene, shot.project, shot.project_path)
    result = reopened.layer_correspondence(0, layer)
    assert all((match.a, match.b) != (a, b) for match in result.matches)
    assert any((match.a, match.b, match.source) == (forced_a, forced_b, "forced")
               for match in result.matches)


def test_an_edit_resolves_only_the_layers_it_touches(session: Session,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    for index in range(session.pair_count):
        session.correspondence(index)
    solved: list[tuple[str, int]] = []
    prepared: list[str] = []
    solve, prepare = correspond.solve_layer, correspond.prepare_layer

    def counting_solve(layer: Any, *args: Any, **kwargs: Any) -> Any:
        solved.append((layer.layer, layer.key_i))
        return solve(layer, *args, **kwargs)

    def counting_prepare(scene: Any, layer: str, *args: Any, **kwargs: Any) -> Any:
        prepared.append(layer)
        return prepare(scene, layer, *args, **kwargs)

    monkeypatch.setattr(correspond, "solve_layer", counting_solve)
    monkeypatch.setattr(correspond, "prepare_layer", counting_prepare)
    parent = top_layer(session)
    children = {layer.path for layer in session.scene.layers if layer.parent == parent}
    session.set_threshold(parent, 10.0)
    for index in range(session.pair_count):
        session.correspondence(index)
    assert {layer for layer, _ in solved} == {parent, *children}
    assert len(solved) == session.pair_count * (1 + len(children))
    assert prepared == []
    solved.clear()
    a, b = first_match(session, parent)
    session.forbid(0, parent, a, b)
    session.correspondence(0)
    session.correspondence(1)
    assert {(layer, key_i) for layer, key_i in solved} == {(parent, 0)} | {
        (child, 0) for child in children}
    solved.clear()
    session.undo()
    session.undo()
    for index in range(session.pair_count):
        session.correspondence(index)
    assert solved == []


def test_the_light_table_and_span_frames_are_cached(session: Session) -> None:
    layer = top_layer(session)
    assert session.cached_warped_curves(0, layer) is None
    warped = session.warped_curves(0, layer)
    key_i, _ = session.pair_keys(0)
    assert [curve.id for curve in warped] == [
        curve.id for curve in session.layer_curves(key_i, layer)]
    assert session.cached_warped_curves(0, layer) is warped
    frames = session.span_frames(0)
    frame_i, frame_j = session.pair_frames(0)
    assert [frame.number for frame in frames] == list(range(frame_i, frame_j + 1))
    assert session.cached_span_frames(0) is frames
    session.set_easing(0, "ease-in")
    assert session.cached_span_frames(0) is None
    assert session.cached_warped_curves(0, layer) is warped


def test_frames_by_number_follow_the_spans(session: Session) -> None:
    numbers = list(range(session.scene.first_frame, session.scene.last_frame + 1))
    frames = session.frames(numbers)
    assert [frame.number for frame in frames] == numbers
    boundary = session.pair_frames(0)[1]
    assert frames[numbers.index(boundary)].span == session.pair_keys(0)
    with pytest.raises(InputError, match="outside"):
        session.frames([session.scene.last_frame + 1])


def test_doubtful_lists_every_match_lowest_confidence_first(session: Session) -> None:
    found = session.doubtful()
    total = sum(len(result.matches) for index in range(session.pair_count)
                for result in session.correspondence(index).layers.values())
    assert len(found) == total
    confidences = [item.match.confidence for item in found]
    assert confidences == sorted(confidences)
    lowest = found[0]
    session.lock(lowest.pair_index, lowest.layer, lowest.match.a, lowest.match.b)
    assert len(session.doubtful(include_forced=False)) == total - 1


def test_workers_and_edits_can_overlap(session: Session) -> None:
    layer = top_layer(session)
    errors: list[BaseException] = []

    def compute() -> None:
        try:
            for index in range(session.pair_count):
                session.correspondence(index)
                session.warped_curves(index, layer)
        except BaseException as error:
            errors.append(error)

    threads = [threading.Thread(target=compute) for _ in range(3)]
    for thread in threads:
        thread.start()
    for value in (20.0, 30.0, 40.0):
        session.set_threshold(layer, value)
    for thread in threads:
        thread.join()
    assert errors == []
    assert session.correspondence(0).layers[layer].threshold == 40.0


def test_threshold_steps() -> None:
    assert next_threshold(37.3, up=True) == 40.0
    assert next_threshold(37.3, up=False) == 35.0
    assert next_threshold(10.0, up=False) == 9.0
    assert next_threshold(1.26, up=False) == 1.0
    assert next_threshold(1.0, up=False) == 0.9
    assert next_threshold(0.1, up=False) == 0.1
    assert next_threshold(100.0, up=True) == 100.0


def test_a_pair_threshold_changes_that_pair_only(session: Session) -> None:
    layer = top_layer(session)
    automatic = [session.layer_correspondence(index, layer).threshold
                 for index in range(session.pair_count)]
    assert session.set_pair_threshold(0, layer, 12.5)
    assert session.layer_correspondence(0, layer).threshold == 12.5
    assert [session.layer_correspondence(index, layer).threshold
            for index in range(1, session.pair_count)] == automatic[1:]
    saved_thresholds = on_disk(session)["pair_thresholds"]
    frame_i, frame_j = session.pair_frames(0)
    assert saved_thresholds == [{"layer": layer, "from_frame": frame_i, "to_frame": frame_j,
                                 "threshold": 12.5}]
    # the shot-wide threshold reaches every pair without its own
    assert session.set_threshold(layer, 44.0)
    assert session.pairs_following_layer(layer) == list(range(1, session.pair_count))
    assert session.layer_correspondence(0, layer).threshold == 12.5
    assert all(session.layer_correspondence(index, layer).threshold == 44.0
               for index in range(1, session.pair_count))
    # automatic in one pair, whatever the layer says
    assert session.set_pair_threshold(1, layer, None)
    assert session.layer_correspondence(1, layer).threshold == automatic[1]
    assert session.follow_layer_threshold(1, layer)
    assert session.layer_correspondence(1, layer).threshold == 44.0


def test_a_step_back_returns_to_the_threshold_before(session: Session) -> None:
    layer = top_layer(session)
    automatic = session.layer_correspondence(0, layer).threshold
    assert session.step_threshold(0, layer, 1)
    raised = session.effective_threshold(0, layer)
    assert raised > automatic and raised == next_threshold(automatic, up=True)
    assert session.step_threshold(0, layer, 1)
    assert session.step_threshold(0, layer, -1)
    assert session.effective_threshold(0, layer) == raised
    assert session.step_threshold(0, layer, -1)
    assert not session.has_own_threshold(0, layer)
    assert session.layer_correspondence(0, layer).threshold == automatic
    # once the way back is used up, steps follow the grid again
    assert session.step_threshold(0, layer, -1)
    assert session.effective_threshold(0, layer) == next_threshold(automatic, up=False)
    # another edit in between starts afresh
    session.set_threshold(layer, 50.0)
    assert session.step_threshold(0, layer, 1)
    assert session.effective_threshold(0, layer) == next_threshold(
        next_threshold(automatic, up=False), up=True)


def test_match_changes_count_what_appears_and_goes(session: Session) -> None:
    layer = top_layer(session)
    before = session.project
    matched = len(session.layer_correspondence(0, layer).matches)
    assert session.set_pair_threshold(0, layer, 0.1)
    after = session.project
    remaining = len(session.layer_correspondence(0, layer).matches)
    assert remaining < matched
    changes = session.match_changes(before, after, layer, [0, 1])
    assert [(change.pair_index, change.gone) for change in changes] == [
        (0, matched - remaining), (1, 0)]
    assert changes[1].appeared == 0


def test_reviewed_matches_leave_the_doubtful_ones_and_are_saved(session: Session) -> None:
    layer = top_layer(session)
    a, b = first_match(session, layer)
    assert session.set_reviewed(0, layer, a, b)
    assert session.is_reviewed(0, layer, a, b)
    frame_i, frame_j = session.pair_frames(0)
    assert on_disk(session)["reviewed"] == [
        {"layer": layer, "from_frame": frame_i, "to_frame": frame_j, "a": a, "b": b}]
    remaining = session.doubtful(include_forced=False, include_reviewed=False)
    assert all((item.pair_index, item.layer, item.match.a) != (0, layer, a)
               for item in remaining)
    assert len(remaining) == len(session.doubtful()) - 1
    assert session.set_reviewed(0, layer, a, b, reviewed=False)
    assert not session.is_reviewed(0, layer, a, b)
    with pytest.raises(InputError, match="not a match"):
        session.set_reviewed(0, layer, a, "no-such-curve")


def test_accept_above_marks_every_confident_automatic_match(session: Session) -> None:
    everything = session.doubtful(include_forced=False)
    threshold = sorted(item.match.confidence for item in everything)[len(everything) // 2]
    confident = [item for item in everything if item.match.confidence >= threshold]
    assert session.accept_above(threshold) == len(confident)
    assert all(session.is_reviewed(item.pair_index, item.layer, item.match.a, item.match.b)
               for item in confident)
    left = session.doubtful(include_forced=False, include_reviewed=False)
    assert left and all(item.match.confidence < threshold for item in left)
    assert session.accept_above(threshold) == 0
    session.undo()
    assert not session.project.reviewed
    with pytest.raises(InputError):
        session.accept_above(1.5)


def test_the_last_view_is_saved_without_an_undo_entry(session: Session) -> None:
    layer = top_layer(session)
    assert session.last_view() is None
    session.set_threshold(layer, 30.0)
    session.remember_view(1, layer)
    assert len(session.history) == 1
    frame_i, frame_j = session.pair_frames(1)
    assert on_disk(session)["last_view"] == {"from_frame": frame_i, "to_frame": frame_j,
                                             "layer": layer}
    session.undo()
    assert session.last_view() == (1, layer)
    assert session.project_path is not None
    reopened = Session.open([session.project_path])
    assert reopened.last_view() == (1, layer)


def test_fixes_that_no_longer_fit_the_drawing_are_flagged(session: Session) -> None:
    layer = top_layer(session)
    a, b = first_match(session, layer)
    session.forbid(0, layer, a, b)
    frame_i, frame_j = session.pair_frames(0)
    session.edit(session.project.with_fix(Fix(layer, frame_i, frame_j, "force", "erased", b)),
                 "a fix whose curve was erased from the drawing")
    session.edit(session.project.with_fix(Fix(layer, frame_i, 999, "force", a, b)),
                 "a fix of a span the shot no longer has")
    states = session.fix_states()
    assert [(state.pair_index, bool(state.problem)) for state in states] == [
        (0, False), (0, True), (None, True)]
    assert "erased" in states[1].problem and "999" in states[2].problem


def test_strokes_are_found_by_label_as_by_id(tmp_path: Path) -> None:
    body = ('<path id="path1" inkscape:label="Left Brow" d="M 0 0 L 40 10" stroke="black"/>'
            '<path id="path2" d="M 0 30 L 40 40" stroke="black"/>')
    files = []
    for frame, shift in ((1, 0), (5, 4)):
        target = tmp_path / f"face.{frame:04d}.svg"
        target.write_text(
            '<svg xmlns="http://www.w3.org/2000/svg" '
            'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" width="100" '
            f'height="60"><g transform="translate({shift} 0)">{body}</g></svg>',
            encoding="utf-8")
        files.append(target)
    session = Session.open(files, create_project=False)
    hits = session.find_strokes("left brow")
    assert [(hit.pair_index, hit.side, hit.curve_id) for hit in hits] == [
        (0, "a", "path1"), (0, "b", "path1")]
    assert [hit.curve_id for hit in session.find_strokes("PATH2")] == ["path2", "path2"]
    assert session.find_strokes("eyebrow") == []
    layer = session.scene.layers[0].path
    partners = {candidate.curve_id: candidate.label
                for candidate in session.candidates(0, layer, "b", "path2")}
    assert partners == {"path1": "Left Brow", "path2": ""}


def test_the_info_note_names_a_layers_moving_parts(tmp_path: Path) -> None:
    from dilight_review.scene.io import write_scene_json
    from tests.engine.articulated_figure import posed, scene_of

    figure = tmp_path / "figure.json"
    write_scene_json(scene_of(posed(0.0, 0.0), posed(35.0, -30.0)), figure)
    session = Session.open([figure])
    assert session.groups_note(0, "figure") == ""  # nothing computed yet: nothing said
    session.layer_correspondence(0, "figure")
    assert session.groups_note(0, "figure") == "2 moving parts: 4+4 strokes"
