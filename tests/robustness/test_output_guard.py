"""No writer can replace an input of the shot, through any door.

``WRITE_SITES`` lists every function of the package that writes a file. A test reads the
package's source and fails when a function writes without being listed, so a new writer
must be added here, and aimed at every input below, to pass. Each writer is then aimed at
each input of a shot (a key drawing, the project file, a JSON scene named on the command
line), by its own name, through a symbolic link and through a hard link, from the command
line and from the reviewer's export dialog; every attempt must be refused in one line and
leave every input exactly as it was.
"""

from __future__ import annotations

import ast
import hashlib
import os
import shutil
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner, Result

from dilight_review.cli import cli
from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene, write_scene_json
from dilight_review.scene.project import KeyFile, read_project, save_project
from dilight_review.session import Session

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "dilight_review"
SAMPLE = sorted((REPO / "dilight_review" / "samples" / "limb-swing").glob("arm.*.svg"))

#: Every function that writes a file (through the atomic writers), and the tests below that
#: aim it at the shot's inputs.
WRITE_SITES = {
    "export/sequence.py:_write_frame": "export --png/--svg, the reviewer's export dialog",
    "export/preview.py:write_contact_sheet": "export --contact-sheet",
    "export/preview.py:write_preview_gif": "export --preview",
    "commands/export.py:_write_timesheet": "export --xdts",
    "export/manifest.py:write_manifest": "export (the manifest beside the frames: guarded as "
                                         "the frames are)",
    "export/frozen.py:write_frozen": "freeze -o",
    "commands/farm.py:_farm_job": "farm-job -o",
    "commands/review.py:sample_working_copy": "review with no file: a copy of a bundled "
                                              "sample in the user's data folder, no shot's input",
    "commands/match.py:lighttable_command": "lighttable -o",
    "scene/io.py:write_scene_json": "convert -o, write_scene_json",
    "scene/project.py:save_project": "init -o, review edits (project saves)",
}
#: The primitives every writer goes through.
WRITE_PRIMITIVES = {"atomic_write_bytes", "atomic_write_text"}


def write_sites() -> set[str]:
    """``module:function`` of each function in the package that calls a write primitive."""
    found = set()
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE).as_posix()
        if relative == "fsutil.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for function in ast.walk(tree):
            if not isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for call in ast.walk(function):
                if (isinstance(call, ast.Call) and isinstance(call.func, ast.Name)
                        and call.func.id in WRITE_PRIMITIVES):
                    found.add(f"{relative}:{function.name}")
    return found


def test_every_writer_of_the_package_is_listed_and_aimed_at_the_inputs() -> None:
    assert write_sites() == set(WRITE_SITES)


def fingerprint(paths: list[Path]) -> dict[str, tuple[int, str]]:
    """Inode and content hash of each file."""
    return {str(path): (os.stat(path).st_ino, hashlib.sha256(path.read_bytes()).hexdigest())
            for path in paths}


@pytest.fixture
def shot(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """``keys/`` (three drawings), ``arm.dilight.json`` over them, ``shot.json`` (a JSON
    scene of the same keys), and ``links/`` with a symlink and a hard link to each."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "keys").mkdir()
    for key in SAMPLE:
        shutil.copy2(key, tmp_path / "keys" / key.name)
    keys = [f"keys/{key.name}" for key in SAMPLE]
    assert CliRunner().invoke(cli, ["init", *keys, "-o", "arm.dilight.json"]).exit_code == 0
    write_scene_json(load_scene([tmp_path / key for key in keys]), tmp_path / "shot.json")
    links = tmp_path / "links"
    links.mkdir()
    for name, target in (("key", "keys/arm.0001.svg"), ("project", "arm.dilight.json"),
                         ("scene", "shot.json")):
        (links / f"sym-{name}.dilight.json").symlink_to(tmp_path / target)
        os.link(tmp_path / target, links / f"hard-{name}.dilight.json")
    return tmp_path


def inputs(root: Path) -> list[Path]:
    return [*sorted((root / "keys").glob("*.svg")), root / "arm.dilight.json",
            root / "shot.json"]


#: How the shot is opened: by its key files, its project, or a JSON scene.
OPENED_AS = {
    "keys": ["keys/arm.0001.svg", "keys/arm.0013.svg", "keys/arm.0025.svg"],
    "project": ["arm.dilight.json"],
    "scene": ["shot.json"],
}
#: Which inputs each way of opening has.
TARGETS = {
    "keys": ["keys/arm.0001.svg", "links/sym-key.dilight.json", "links/hard-key.dilight.json"],
    "project": ["keys/arm.0013.svg", "arm.dilight.json", "links/sym-project.dilight.json",
                "links/hard-project.dilight.json", "links/hard-key.dilight.json"],
    "scene": ["shot.json", "links/sym-scene.dilight.json", "links/hard-scene.dilight.json"],
}
#: Each command-line writer, as arguments around the shot and the target.
CLI_WRITERS = {
    "export --svg": lambda shot, target: ["export", *shot, "--svg", target, "--frames", "1",
                                          "--overwrite"],
    "export --png": lambda shot, target: ["export", *shot, "--png", target, "--frames", "1",
                                          "--overwrite", "--width", "32"],
    "export --xdts": lambda shot, target: ["export", *shot, "--svg", "out/f.####.svg",
                                           "--frames", "1", "--xdts", target],
    "export --contact-sheet": lambda shot, target: ["export", *shot, "--svg", "out/f.####.svg",
                                                    "--frames", "1", "--contact-sheet", target],
    "export --preview": lambda shot, target: ["export", *shot, "--svg", "out/f.####.svg",
                                              "--frames", "1", "--preview", target],
    "lighttable -o": lambda shot, target: ["lighttable", *shot, "--pair", "1", "-o", target],
    "convert -o": lambda shot, target: ["convert", *shot, "-o", target],
    "init -o": lambda shot, target: ["init", *shot, "-o", target, "--force"],
    "freeze -o": lambda shot, target: ["freeze", *shot, "-o", target, "--force"],
}


def run(arguments: list[str]) -> Result:
    return CliRunner().invoke(cli, arguments, catch_exceptions=True)


@pytest.mark.parametrize("writer", sorted(CLI_WRITERS))
@pytest.mark.parametrize("opened_as", sorted(OPENED_AS))
def test_no_command_line_writer_replaces_an_input(shot: Path, writer: str,
                                                  opened_as: str) -> None:
    before = fingerprint(inputs(shot))
    for target in TARGETS[opened_as]:
        if writer == "init -o" and not target.endswith(".dilight.json"):
            continue  # init only writes NAME.dilight.json; the others are aimed at below
        result = run(CLI_WRITERS[writer](OPENED_AS[opened_as], target))
        assert result.exit_code == 2, (writer, target, result.output, result.exception)
        lines = result.output.strip().splitlines()
        assert lines[-1].startswith("dilight: ") and "input of the shot" in lines[-1], lines
        assert "Traceback" not in result.output
        assert fingerprint(inputs(shot)) == before, (writer, target)


def test_a_farm_job_never_replaces_an_input(shot: Path) -> None:
    before = fingerprint(inputs(shot))
    for target in [name for name in TARGETS["project"] if name.endswith(".json")]:
        result = run(["farm-job", "arm.dilight.json", "--svg", "out/f.####.svg", "-o", target])
        assert result.exit_code == 2, (target, result.output)
        assert "input of the shot" in result.output.strip().splitlines()[-1]
    assert fingerprint(inputs(shot)) == before


def test_init_over_its_own_project_is_refused_even_with_force(shot: Path) -> None:
    """``init arm.dilight.json -o arm.dilight.json --force`` once made a project listing
    itself as its only key."""
    result = run(["init", "arm.dilight.json", "-o", "arm.dilight.json", "--force"])
    assert result.exit_code == 2 and "input of the shot" in result.output
    assert len(read_project(shot / "arm.dilight.json").keys) == 3


def test_init_from_a_project_lists_that_projects_key_files(shot: Path) -> None:
    assert run(["init", "arm.dilight.json", "-o", "again.dilight.json"]).exit_code == 0
    copied = read_project(shot / "again.dilight.json")
    assert [key.path for key in copied.keys] == [f"keys/{key.name}" for key in SAMPLE]


def aliases(root: Path) -> list[Path]:
    """Other names, beside the project, of the project's first key file."""
    os.link(root / "keys" / "arm.0001.svg", root / "hard.dilight.json")
    (root / "sym.dilight.json").symlink_to(root / "keys" / "arm.0001.svg")
    return [root / "hard.dilight.json", root / "sym.dilight.json"]


def test_a_project_save_never_replaces_one_of_its_key_files(shot: Path) -> None:
    project = read_project(shot / "arm.dilight.json")
    before = fingerprint(inputs(shot))
    for target in aliases(shot):
        with pytest.raises(InputError, match="input of the shot"):
            save_project(project, target)
    listing_itself = replace(project, keys=(*project.keys, KeyFile("arm.dilight.json")))
    with pytest.raises(InputError, match="input of the shot"):
        save_project(listing_itself, shot / "arm.dilight.json")
    assert fingerprint(inputs(shot)) == before


def test_a_reviewer_edit_saved_under_another_name_of_a_key_is_refused(shot: Path) -> None:
    """A session whose project path is (another name of) one of its key files cannot save
    an edit there."""
    session = Session.open([shot / "arm.dilight.json"])
    before = fingerprint(inputs(shot))
    for target in aliases(shot):
        session.project_path = target
        with pytest.raises(InputError):
            session.set_easing(0, "ease-in")
    assert fingerprint(inputs(shot)) == before


def test_write_scene_json_never_replaces_a_key_of_the_scene(shot: Path) -> None:
    scene = load_scene(sorted((shot / "keys").glob("*.svg")))
    before = fingerprint(inputs(shot))
    with pytest.raises(InputError, match="input of the shot"):
        write_scene_json(scene, shot / "links" / "sym-key.dilight.json")
    assert fingerprint(inputs(shot)) == before


# The reviewer's export dialog ---------------------------------------------------------------


async def settle(pilot: Any) -> None:
    """Let the reviewer finish its background work and handle what it posted."""
    await pilot.pause()
    await pilot.app.workers.wait_for_complete()
    await pilot.pause()


async def press(pilot: Any, key: str) -> None:
    await pilot.press(key)
    await settle(pilot)


async def test_the_export_dialog_refuses_every_input_and_starts_without_overwrite(
        shot: Path) -> None:
    from textual.widgets import Checkbox, Input, RadioButton

    from dilight_review.tui.app import make_app
    from dilight_review.tui.screens.export import ExportDialog

    session = Session.open([shot / "arm.dilight.json"])
    session.messages.clear()
    app = make_app(session, read_user_keymap=False)
    before = fingerprint(inputs(shot))
    patterns = ["keys/arm.####.svg", "arm.dilight.json", str(shot / "keys" / "arm.0013.svg"),
                "links/hard-key.dilight.json", "links/sym-project.dilight.json"]
    async with app.run_test(size=(100, 30)) as pilot:
        await settle(pilot)
        for kind in ("png", "svg"):
            for pattern in patterns:
                await press(pilot, "e")
                dialog = app.screen
                assert isinstance(dialog, ExportDialog)
                assert dialog.query_one("#export-overwrite", Checkbox).value is False
                if kind == "svg":
                    dialog.query_one("#kind-svg", RadioButton).value = True
                    await settle(pilot)
                dialog.query_one("#export-overwrite", Checkbox).value = True
                dialog.query_one("#export-frames", Input).value = "1-13"
                dialog.query_one("#export-pattern", Input).value = pattern
                dialog.query_one("#export-pattern", Input).focus()
                await press(pilot, "enter")
                assert isinstance(app.screen, ExportDialog), (kind, pattern)
                assert "input of the shot" in str(dialog.query_one("#dialog-error").render())
                await press(pilot, "escape")
                await settle(pilot)
    project = shot / "arm.dilight.json"
    others = [path for path in inputs(shot) if path != project]
    assert fingerprint(others) == {name: value for name, value in before.items()
                                   if name != str(project)}
    # the reviewer saves its own view into the project; what it holds must still be the shot
    assert read_project(project).keys == session.project.keys
