"""Outputs go where the user named them, and nowhere else.

* ``dilight export ... --png out/x.####.png`` writes under ``out/`` only;
* a symlink at a final output name is replaced by a regular file, never followed;
* paths read from files (a project's key paths, absolute or with ``..``; a JSON scene's
  ``source`` fields) are read, never written: every command leaves the folders they point
  into exactly as they were;
* no command writes over a file it reads (a key the project lists, the project itself);
* output patterns that come from files are confined to their folder (``resolve_output(...,
  confine=True)``): ``..``, absolute names and symlinked folders leading out are refused;
* files are written with the permissions the user's umask gives, and a file rewritten in
  place keeps its permissions.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner, Result
from PIL import Image

from dilight_review.cli import cli
from dilight_review.errors import InputError
from dilight_review.export.patterns import resolve_output
from dilight_review.export.sequence import ExportOptions, export_sequence
from dilight_review.scene.io import load_scene
from dilight_review.scene.project import read_project, save_project
from dilight_review.session import Session

REPO = Path(__file__).resolve().parents[2]
SAMPLE_KEYS = [REPO / "dilight_review" / "samples" / "bouncing-ball" / name
               for name in ("ball.0001.svg", "ball.0005.svg", "ball.0009.svg")]
FRAMES = [f"{n:04d}" for n in range(1, 10)]

Snapshot = dict[str, tuple[str, int, str]]


def snapshot(root: Path) -> Snapshot:
    """Every entry under ``root``: kind, mtime (ns) and content hash (link target for a
    symlink), by path relative to ``root``."""
    found: Snapshot = {}
    for folder, folders, files in os.walk(root):
        for name in [*folders, *files]:
            path = Path(folder) / name
            info = os.lstat(path)
            relative = path.relative_to(root).as_posix()
            if stat.S_ISLNK(info.st_mode):
                found[relative] = ("link", info.st_mtime_ns, os.readlink(path))
            elif stat.S_ISDIR(info.st_mode):
                found[relative] = ("dir", 0, "")
            else:
                digest = hashlib.sha256(path.read_bytes()).hexdigest()
                found[relative] = ("file", info.st_mtime_ns, digest)
    return found


def changes(before: Snapshot, after: Snapshot) -> list[str]:
    """Paths added, removed or changed between two snapshots."""
    return sorted(path for path in set(before) | set(after)
                  if before.get(path) != after.get(path))


def run(*args: object) -> Result:
    return CliRunner().invoke(cli, [str(arg) for arg in args], catch_exceptions=True)


def succeeded(result: Result) -> Result:
    assert result.exit_code == 0, (result.output, result.exception)
    return result


def refused(result: Result) -> Result:
    assert result.exit_code == 2, (result.output, result.exception)
    assert "dilight: " in result.output
    return result


@pytest.fixture
def shot(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """``tmp_path`` as the current folder, with ``keys/`` (three key files) and ``other/`` (a
    folder of someone else's files) in it."""
    (tmp_path / "keys").mkdir()
    for key in SAMPLE_KEYS:
        shutil.copy2(key, tmp_path / "keys" / key.name)
    other = tmp_path / "other"
    other.mkdir()
    (other / "victim.png").write_bytes(b"someone else's picture")
    (other / "notes.txt").write_text("do not touch\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def keys(root: Path) -> list[Path]:
    return sorted((root / "keys").glob("*.svg"))


def png_frames(folder: Path, stem: str = "x") -> Iterator[Path]:
    return (folder / f"{stem}.{number}.png" for number in FRAMES)


def assert_png(path: Path) -> None:
    assert stat.S_ISREG(os.lstat(path).st_mode), f"{path} is not a regular file"
    with Image.open(path) as image:
        image.verify()


# Only where the user named ------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["png", "svg"])
def test_export_writes_under_the_named_folder_only(shot: Path, kind: str):
    before = snapshot(shot)
    extra = ["--width", "160"] if kind == "png" else []
    succeeded(run("export", *keys(shot), f"--{kind}", f"out/x.####.{kind}", *extra))
    changed = changes(before, snapshot(shot))
    assert changed, "the export wrote something"
    outside = [path for path in changed if path != "out" and not path.startswith("out/")]
    assert not outside, f"written outside out/: {outside}"
    assert sorted(p.name for p in (shot / "out").iterdir()) == [
        f"x.{number}.{kind}" for number in FRAMES] + ["x.dilight-export.json"]  # the manifest


def test_export_extras_go_where_named_too(shot: Path):
    (shot / "sheets").mkdir()
    before = snapshot(shot)
    succeeded(run("export", *keys(shot), "--png", "out/x.####.png", "--width", "160",
                  "--xdts", "sheets/x.xdts", "--contact-sheet", "sheets/contact.png",
                  "--preview", "sheets/preview.gif"))
    changed = changes(before, snapshot(shot))
    allowed = {"out", "sheets", "sheets/x.xdts", "sheets/contact.png", "sheets/preview.gif"}
    allowed |= {f"out/x.{number}.png" for number in FRAMES} | {"out/x.dilight-export.json"}
    assert set(changed) - {"sheets"} <= allowed, sorted(set(changed) - allowed)


@pytest.mark.parametrize("command", ["convert", "init", "lighttable", "xdts"])
@pytest.mark.parametrize("parent", ["missing", "a file"])
def test_an_output_in_a_folder_that_cannot_be_made_is_a_one_line_error(shot: Path,
                                                                      command: str,
                                                                      parent: str):
    """An output whose folder is missing is written there (the folder made) or refused in
    one line; one whose "folder" is a regular file is refused in one line. Never a
    traceback."""
    (shot / "plain.txt").write_text("a file, not a folder\n", encoding="utf-8")
    folder = "new/deeper" if parent == "missing" else "plain.txt"
    name = {"convert": "s.json", "init": "s.dilight.json", "lighttable": "l.svg",
            "xdts": "x.xdts"}[command]
    target = f"{folder}/{name}"
    args = {
        "convert": ["convert", *keys(shot), "-o", target],
        "init": ["init", *keys(shot), "-o", target],
        "lighttable": ["lighttable", *keys(shot)[:2], "-o", target],
        "xdts": ["export", *keys(shot), "--svg", "out/f.####.svg", "--frames", "1-2",
                 "--xdts", target],
    }[command]
    before = (shot / "plain.txt").read_bytes()
    result = run(*args)
    assert result.exit_code in (0, 2), (result.output, repr(result.exception))
    if result.exit_code == 0:
        assert parent == "missing" and (shot / target).is_file()
    else:
        message = [line for line in result.output.splitlines() if line.startswith("dilight: ")]
        assert message and folder.split("/")[0] in message[-1], result.output
        assert "Traceback" not in result.output
    assert (shot / "plain.txt").read_bytes() == before


# Symlinks at output names -------------------------------------------------------------------


@pytest.mark.parametrize("overwrite", [False, True])
def test_a_symlink_at_a_frame_name_is_replaced_not_followed(shot: Path, overwrite: bool):
    out = shot / "out"
    out.mkdir()
    (out / "x.0003.png").symlink_to(shot / "other" / "victim.png")
    (out / "x.0004.png").symlink_to(Path("..") / "other" / "missing.png")  # dangling
    (out / "x.0005.png").symlink_to(shot / "other")  # to a folder
    other_before = snapshot(shot / "other")
    flags = ["--overwrite"] if overwrite else []
    succeeded(run("export", *keys(shot), "--png", "out/x.####.png", "--width", "160", *flags))
    assert changes(other_before, snapshot(shot / "other")) == []
    assert not (shot / "other" / "missing.png").exists()
    for path in png_frames(out):
        assert_png(path)


def test_a_symlink_at_an_svg_frame_name_is_replaced_not_followed(shot: Path):
    out = shot / "out"
    out.mkdir()
    (out / "x.0002.svg").symlink_to(shot / "other" / "notes.txt")
    other_before = snapshot(shot / "other")
    succeeded(run("export", *keys(shot), "--svg", "out/x.####.svg"))
    assert changes(other_before, snapshot(shot / "other")) == []
    assert not (out / "x.0002.svg").is_symlink()
    assert (out / "x.0002.svg").read_bytes().lstrip().startswith(b"<")


def test_symlinks_at_the_extra_outputs_are_replaced_not_followed(shot: Path):
    sheets = shot / "sheets"
    sheets.mkdir()
    for name in ("x.xdts", "contact.png", "preview.gif"):
        (sheets / name).symlink_to(shot / "other" / "victim.png")
    (shot / "light.svg").symlink_to(shot / "other" / "notes.txt")
    other_before = snapshot(shot / "other")
    succeeded(run("export", *keys(shot), "--png", "out/x.####.png", "--width", "160",
                  "--frames", "1-3", "--xdts", sheets / "x.xdts",
                  "--contact-sheet", sheets / "contact.png",
                  "--preview", sheets / "preview.gif"))
    succeeded(run("lighttable", *keys(shot)[:2], "-o", "light.svg"))
    assert changes(other_before, snapshot(shot / "other")) == []
    for path in (*sheets.iterdir(), shot / "light.svg"):
        assert not path.is_symlink(), path


def test_an_edit_through_a_symlinked_project_keeps_it_openable(shot: Path):
    """A project opened through a symlink is read relative to the file the link names; the
    edit is saved so that the project still opens from the path the user gave."""
    succeeded(run("init", *keys(shot), "-o", "other/real.dilight.json"))
    (shot / "shot.dilight.json").symlink_to(shot / "other" / "real.dilight.json")
    session = Session.open([shot / "shot.dilight.json"])
    layer = session.scene.layers[0].path
    assert session.set_z(0, layer, 4.0)
    reopened = Session.open([shot / "shot.dilight.json"])
    assert reopened.project.key_layer_settings(1, layer).z == 4.0
    assert len(reopened.scene.keys) == 3


# Paths taken from files are read, never written ---------------------------------------------


def project_with_outside_keys(shot: Path) -> Path:
    """``proj/shot.dilight.json`` naming its keys ``../keys/...`` and by absolute path."""
    proj = shot / "proj"
    proj.mkdir()
    path = proj / "shot.dilight.json"
    succeeded(run("init", *keys(shot), "-o", path))
    document = json.loads(path.read_text(encoding="utf-8"))
    paths = [entry["path"] for entry in document["keys"]]
    assert all(entry.startswith("../keys/") for entry in paths), paths
    document["keys"][1]["path"] = str((shot / "keys" / SAMPLE_KEYS[1].name).resolve())
    path.write_text(json.dumps(document, indent=2), encoding="utf-8")
    return path


def test_a_project_with_outside_key_paths_is_read_and_nothing_is_written_through_them(
        shot: Path, monkeypatch: pytest.MonkeyPatch):
    project = project_with_outside_keys(shot)
    proj = project.parent
    monkeypatch.chdir(proj)
    keys_before, other_before = snapshot(shot / "keys"), snapshot(shot / "other")
    info = succeeded(run("info", "--format", "json", project.name))
    assert len(json.loads(info.stdout)["keys"]) == 3
    succeeded(run("match", "--format", "json", project.name))
    succeeded(run("convert", project.name, "-o", "scene.json"))
    succeeded(run("export", project.name, "--svg", "out/f.####.svg", "--frames", "1-3"))
    succeeded(run("export", project.name, "--png", "out/f.####.png", "--width", "96",
                  "--frames", "4-5", "--xdts", "f.xdts"))
    succeeded(run("lighttable", project.name, "--pair", "1", "-o", "light.svg"))
    session = Session.open([project])
    layer = session.scene.layers[0].path
    assert session.set_z(1, layer, 2.0) and session.set_easing(0, "ease-in")
    assert session.undo() is not None and session.redo() is not None
    session.frames([2, 6])
    assert changes(keys_before, snapshot(shot / "keys")) == []
    assert changes(other_before, snapshot(shot / "other")) == []
    # ... and the project still loads read-only from where it is
    assert read_project(project).key_layers


def test_a_json_scene_whose_sources_name_other_files_writes_nothing_there(shot: Path):
    succeeded(run("convert", *keys(shot), "-o", "scene.json"))
    document = json.loads((shot / "scene.json").read_text(encoding="utf-8"))
    sources = [str(shot / "other" / "victim.png"), "../other/notes.txt", "/dev/null"]
    for key, source in zip(document["keys"], sources, strict=True):
        key["source"] = source
    (shot / "scene.json").write_text(json.dumps(document), encoding="utf-8")
    other_before, keys_before = snapshot(shot / "other"), snapshot(shot / "keys")
    succeeded(run("info", "scene.json"))
    succeeded(run("match", "scene.json"))
    succeeded(run("convert", "scene.json", "-o", "again.json"))
    succeeded(run("export", "scene.json", "--svg", "out/f.####.svg", "--frames", "1-2"))
    succeeded(run("init", "scene.json", "-o", "scene.dilight.json"))
    assert changes(other_before, snapshot(shot / "other")) == []
    assert changes(keys_before, snapshot(shot / "keys")) == []


# No command writes over its own inputs ------------------------------------------------------


def test_convert_does_not_overwrite_a_key_the_project_reads(shot: Path,
                                                            monkeypatch: pytest.MonkeyPatch):
    project = project_with_outside_keys(shot)
    monkeypatch.chdir(project.parent)
    keys_before = snapshot(shot / "keys")
    refused(run("convert", project.name, "-o", "../keys/ball.0001.svg"))
    assert changes(keys_before, snapshot(shot / "keys")) == []


@pytest.mark.parametrize("option", ["--xdts", "--contact-sheet", "--preview"])
@pytest.mark.parametrize("target", ["key", "project"])
def test_export_extras_do_not_overwrite_an_input(shot: Path, monkeypatch: pytest.MonkeyPatch,
                                                 option: str, target: str):
    project = project_with_outside_keys(shot)
    monkeypatch.chdir(project.parent)
    victim = "../keys/ball.0005.svg" if target == "key" else project.name
    before = snapshot(shot)
    refused(run("export", project.name, "--png", "out/f.####.png", "--width", "96",
                "--frames", "1-2", option, victim))
    changed = [path for path in changes(before, snapshot(shot)) if path.startswith(
        ("keys", "proj/shot.dilight.json"))]
    assert changed == [], f"{option} {victim} overwrote {changed}"


def test_lighttable_does_not_overwrite_the_project(shot: Path,
                                                   monkeypatch: pytest.MonkeyPatch):
    project = project_with_outside_keys(shot)
    monkeypatch.chdir(project.parent)
    text = project.read_bytes()
    refused(run("lighttable", project.name, "--pair", "1", "-o", project.name))
    assert project.read_bytes() == text


def test_export_frames_do_not_overwrite_a_key_or_the_project(shot: Path,
                                                             monkeypatch: pytest.MonkeyPatch):
    project = project_with_outside_keys(shot)
    monkeypatch.chdir(project.parent)
    before = snapshot(shot)
    refused(run("export", project.name, "--svg", "../keys/ball.####.svg", "--overwrite"))
    refused(run("export", project.name, "--svg", "shot.dilight.json", "--frames", "1"))
    assert changes(before, snapshot(shot)) == []


# Confinement of patterns read from files ----------------------------------------------------


@pytest.mark.parametrize("pattern", [
    "../x.####.png", "a/../../x.####.png", "sub/../x.####.png", "..\\x.####.png",
    "/tmp/x.####.png", "\\\\server\\share\\x.####.png", "{frame}/../../x.png",
])
def test_confined_patterns_refuse_to_leave_the_folder(tmp_path: Path, pattern: str):
    with pytest.raises(InputError) as caught:
        resolve_output(pattern, 7, tmp_path / "base", confine=True)
    message = caught.value.one_line()
    assert "\n" not in message and pattern in message
    assert any(word in message for word in ("absolute", "..", "symbolic link"))


def test_confined_patterns_refuse_a_symlinked_folder_leading_out(tmp_path: Path):
    base = tmp_path / "base"
    base.mkdir()
    (tmp_path / "elsewhere").mkdir()
    (base / "renders").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(InputError, match="symbolic link"):
        resolve_output("renders/x.####.png", 1, base, confine=True)


def test_confined_patterns_inside_the_folder_are_fine(tmp_path: Path):
    base = tmp_path / "base"
    assert resolve_output("sub/x.####.png", 7, base, confine=True) == base / "sub" / "x.0007.png"
    assert resolve_output("x.%03d.png", 12, base, confine=True) == base / "x.012.png"


@pytest.mark.parametrize("pattern", ["../escaped.####.svg", "ABSOLUTE/escaped.####.svg",
                                     "link/escaped.####.svg"])
def test_a_confined_export_writes_nothing_when_refused(tmp_path: Path, pattern: str):
    scene = load_scene(SAMPLE_KEYS)
    base = tmp_path / "base"
    base.mkdir()
    (tmp_path / "outside").mkdir()
    (base / "link").symlink_to(tmp_path / "outside")
    pattern = pattern.replace("ABSOLUTE", str(tmp_path / "outside"))
    before = snapshot(tmp_path)
    called = []

    def provider(numbers: list[int]) -> list:
        called.append(numbers)
        return []

    with pytest.raises(InputError):
        export_sequence(scene, provider, ExportOptions("svg", pattern, base_dir=base,
                                                       confine=True))
    assert called == []
    assert changes(before, snapshot(tmp_path)) == []


# Permissions --------------------------------------------------------------------------------


def current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_new_files_get_the_permissions_of_the_umask(shot: Path):
    wanted = 0o666 & ~current_umask()
    succeeded(run("export", *keys(shot), "--png", "out/x.####.png", "--width", "96",
                  "--frames", "1-2"))
    succeeded(run("init", *keys(shot), "-o", "shot.dilight.json"))
    modes = {path.name: stat.S_IMODE(path.stat().st_mode)
             for path in [*(shot / "out").iterdir(), shot / "shot.dilight.json"]}
    assert all(mode == wanted for mode in modes.values()), (oct(wanted), modes)


def test_a_rewritten_project_keeps_its_permissions(tmp_path: Path):
    path = tmp_path / "shot.dilight.json"
    project = read_project_copy(tmp_path)
    save_project(project, path)
    os.chmod(path, 0o664)
    save_project(project.with_easing(1, 5, "ease-in"), path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o664


def read_project_copy(folder: Path):
    from dilight_review.scene.project import project_for_keys

    for key in SAMPLE_KEYS:
        shutil.copy2(key, folder / key.name)
    return project_for_keys([folder / key.name for key in SAMPLE_KEYS],
                            folder / "shot.dilight.json")
