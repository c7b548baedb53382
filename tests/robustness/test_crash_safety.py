"""A process killed at any moment (SIGKILL: no handler runs, no buffer is flushed) never
leaves a broken file under a final name.

* the project file: a process saving it over and over is killed at random moments; each time
  the file on disk is the last version saved or the one being saved, and reads back;
* an export (``dilight export``, PNG and SVG): killed again and again mid-run, it leaves only
  whole frames, and a rerun finishes the set exactly as one uninterrupted run writes it;
* the reviewer's autosave: every edit a session reported saved is in the project file after
  the session's process is killed.
"""

from __future__ import annotations

import contextlib
import os
import random
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest
from PIL import Image

from dilight_review.scene.project import (
    PROJECT_SUFFIX,
    project_to_dict,
    read_project,
    save_project,
)
from dilight_review.workspace import is_project_path

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "dilight_review" / "samples" / "bouncing-ball"
SEED = 20240611

#: The project versions the saving process writes: version n has 3n fixes and a keymap entry
#: of 40n characters, so every save is larger than the one before.
VERSIONS = '''
from dilight_review.scene.project import Fix, KeyFile, Project

def version(n):
    keys = tuple(KeyFile(f"shot.{k:04d}.svg", format(k, "064x"), k) for k in (1, 5, 9))
    fixes = tuple(Fix("body/arm", 1, 5, "forbid" if k % 2 else "force", f"a{k}", f"b{k}")
                  for k in range(3 * n))
    return Project(keys=keys, fixes=fixes, keymap={"note": "x" * (40 * n)},
                   spans={(1, 5): "ease-in-out"}, fps=12.0 + n % 7)
'''

SAVER = VERSIONS + '''
import sys
from pathlib import Path
from dilight_review.scene.project import save_project

path, n = Path(sys.argv[1]), int(sys.argv[2])
print("ready", flush=True)
while True:
    n += 1
    save_project(version(n), path)
    print(n, flush=True)
'''

EDITOR = '''
import sys
from pathlib import Path
from dilight_review.session import Session

session = Session.open([Path(sys.argv[1])])
layer, n = sys.argv[2], int(sys.argv[3])
print("ready", flush=True)
while True:
    n += 1
    session.set_z(0, layer, float(n))
    print(n, flush=True)
'''

#: Runs ``dilight`` on a slow disk: every binary write goes out in two halves 10 ms apart, so
#: that kills land in the middle of writing a file (a writer that wrote in place would leave
#: half a file under the final name).
SLOW_DISK = '''
import builtins, os, runpy, sys, time

class SlowFile:
    def __init__(self, handle):
        self._handle = handle
    def write(self, data):
        half = len(data) // 2
        written = self._handle.write(data[:half])
        self._handle.flush()
        time.sleep(0.01)
        return written + self._handle.write(data[half:])
    def __getattr__(self, name):
        return getattr(self._handle, name)
    def __enter__(self):
        self._handle.__enter__()
        return self
    def __exit__(self, *details):
        return self._handle.__exit__(*details)

def slowed(opener):
    def opened(*args, **kwargs):
        handle = opener(*args, **kwargs)
        mode = args[1] if len(args) > 1 else kwargs.get("mode", "r")
        return SlowFile(handle) if "b" in mode and ("w" in mode or "a" in mode) else handle
    return opened

builtins.open = slowed(builtins.open)
os.fdopen = slowed(os.fdopen)
sys.argv = ["dilight", *sys.argv[1:]]
runpy.run_module("dilight_review.cli", run_name="__main__", alter_sys=True)
'''


def _version(n: int):
    namespace: dict[str, object] = {}
    exec(VERSIONS, namespace)
    return namespace["version"](n)  # type: ignore[operator]


def child_env() -> dict[str, str]:
    """The environment of a child process: this checkout first on the import path."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        part for part in (str(REPO), env.get("PYTHONPATH", "")) if part)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, *args], cwd=cwd, env=child_env(), text=True,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)


def kill(process: subprocess.Popen[str]) -> tuple[str, str]:
    """SIGKILL the process and everything it started; return what it had printed."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGKILL)
    # read through the text streams: lines a readline() has already buffered count too
    # (communicate() would read past them, from the pipes themselves)
    out = process.stdout.read() if process.stdout is not None else ""
    err = process.stderr.read() if process.stderr is not None else ""
    process.wait(timeout=60)
    return out, err


def wait_ready(process: subprocess.Popen[str]) -> None:
    assert process.stdout is not None
    line = process.stdout.readline()
    if line.strip() != "ready":
        _, err = kill(process)
        pytest.fail(f"the child did not start: {line!r} {err}")


def leftovers(folder: Path, finals: set[str]) -> list[str]:
    """Names in ``folder`` that are not final files."""
    return sorted(path.name for path in folder.iterdir() if path.name not in finals)


def assert_temporary(names: list[str], final_name_glob: str, folder: Path) -> None:
    """Whatever a kill left besides the final files is a hidden temporary that nothing
    takes for a final file."""
    for name in names:
        assert name.startswith(".") and name.endswith(".tmp"), f"stray file {name}"
        assert not (folder / name).match(final_name_glob), name


# The project file ---------------------------------------------------------------------------


def test_project_file_survives_kills_at_random_moments(tmp_path: Path):
    rng = random.Random(SEED)
    path = tmp_path / f"shot{PROJECT_SUFFIX}"
    save_project(_version(1), path)
    expected_bytes = {}

    def expected(n: int) -> dict:
        if n not in expected_bytes:
            expected_bytes[n] = project_to_dict(_version(n))
        return expected_bytes[n]

    on_disk, kills = 1, 0
    started = time.monotonic()
    while kills < 40 and time.monotonic() - started < 35:
        process = start(["-c", SAVER, str(path), str(on_disk)], tmp_path)
        wait_ready(process)
        time.sleep(rng.uniform(0.0, 0.12))
        out, err = kill(process)
        kills += 1
        assert process.returncode == -signal.SIGKILL, err
        reported = [int(line) for line in out.split()]
        last_saved = reported[-1] if reported else on_disk
        project = read_project(path)  # whole and valid, whatever the moment
        document = project_to_dict(project)
        n = len(project.fixes) // 3
        assert n in (last_saved, last_saved + 1), (
            f"kill {kills}: the file holds version {n}; version {last_saved} was saved")
        assert document == expected(n), f"kill {kills}: version {n} is not whole"
        on_disk = n
        names = leftovers(tmp_path, {path.name})
        assert_temporary(names, f"*{PROJECT_SUFFIX}", tmp_path)
        assert not any(is_project_path(tmp_path / name) for name in names)
        assert sorted(p.name for p in tmp_path.glob(f"*{PROJECT_SUFFIX}")
                      if not p.name.startswith(".")) == [path.name]
    assert kills >= 30, f"only {kills} kills in the time allowed"
    assert on_disk > 30, "the saver made progress between kills"


# Export -------------------------------------------------------------------------------------


def export_args(kind: str, pattern: str, disk: str = "plain") -> list[str]:
    keys = [str(path) for path in sorted(SAMPLE.glob("*.svg"))]
    command = ["-m", "dilight_review.cli"] if disk == "plain" else ["-c", SLOW_DISK]
    args = [*command, "export", *keys, f"--{kind}", pattern]
    return [*args, "--width", "320"] if kind == "png" else args


def check_whole(path: Path, kind: str) -> None:
    if kind == "png":
        with Image.open(path) as image:
            image.verify()
        with Image.open(path) as image:
            image.load()  # every row decodes
            assert image.size == (320, 180), path
    else:
        root = ElementTree.fromstring(path.read_bytes())
        assert root.tag.endswith("svg"), path


def clean_export(kind: str, folder: Path) -> dict[str, bytes]:
    folder.mkdir()
    result = subprocess.run([sys.executable, *export_args(kind, f"out/f.####.{kind}")],
                            cwd=folder, env=child_env(), capture_output=True, text=True,
                            timeout=300, stdin=subprocess.DEVNULL)
    assert result.returncode == 0, result.stderr
    return {path.name: path.read_bytes() for path in (folder / "out").glob(f"f.*.{kind}")}


@pytest.mark.parametrize("disk", ["plain", "slow"])
@pytest.mark.parametrize("kind", ["png", "svg"])
def test_killed_export_leaves_whole_frames_and_a_rerun_completes_it(tmp_path: Path, kind: str,
                                                                   disk: str):
    reference = clean_export(kind, tmp_path / "clean")
    assert len(reference) == 19
    rng = random.Random(f"{SEED}-{kind}-{disk}")
    work = tmp_path / "killed"
    work.mkdir()
    out = work / "out"
    glob = f"f.*.{kind}"
    seen_partial = False
    kills = 0
    while kills < 5:
        done = len(list(out.glob(glob))) if out.exists() else 0
        if done >= len(reference) - 1:
            break
        # kill once a few more frames are out, a moment after the last one appeared
        target = rng.randint(done + 1, min(done + 3, len(reference) - 1))
        process = start(export_args(kind, f"out/f.####.{kind}", disk), work)
        deadline = time.monotonic() + 120
        while process.poll() is None and time.monotonic() < deadline:
            if out.exists() and len(list(out.glob(glob))) >= target:
                break
            time.sleep(0.002)
        time.sleep(rng.uniform(0.0, 0.004))  # an SVG frame takes a few milliseconds
        _, err = kill(process)
        if process.returncode == 0:
            break  # it finished before the kill
        assert process.returncode == -signal.SIGKILL, err
        kills += 1
        finals = {path.name for path in out.glob(glob)}
        seen_partial = seen_partial or 0 < len(finals) < len(reference)
        for name in finals:
            assert name in reference, f"kill {kills}: unexpected file {name}"
            check_whole(out / name, kind)
        assert_temporary(leftovers(out, finals), glob, out)
    assert seen_partial and kills >= 3, "the kills did not land in the middle of the export"

    rerun = subprocess.run([sys.executable, *export_args(kind, f"out/f.####.{kind}")],
                           cwd=work, env=child_env(), capture_output=True, text=True,
                           timeout=300, stdin=subprocess.DEVNULL)
    assert rerun.returncode == 0, rerun.stderr
    finals = {path.name: path.read_bytes() for path in out.glob(glob)}
    assert sorted(finals) == sorted(reference)
    different = [name for name in reference if finals[name] != reference[name]]
    assert not different, f"frames that differ from a clean run: {different}"
    for name in finals:
        check_whole(out / name, kind)


# The reviewer's autosave --------------------------------------------------------------------


def test_session_edits_reported_saved_survive_a_kill(tmp_path: Path):
    folder = tmp_path / "shot"
    folder.mkdir()
    keys = []
    for path in sorted(SAMPLE.glob("*.svg"))[:3]:
        shutil.copy2(path, folder / path.name)
        keys.append(folder / path.name)
    from dilight_review.session import Session

    session = Session.open(keys, create_project=True)
    project_path = session.project_path
    assert project_path is not None and project_path.is_file()
    layer = session.scene.layers[0].path
    frame = session.scene.keys[0].frame

    def z_on_disk() -> int:
        z = read_project(project_path).key_layer_settings(frame, layer).z
        return 0 if z is None else int(z)

    rng = random.Random(SEED + 1)
    on_disk = z_on_disk()
    for round_number in range(6):
        process = start(["-c", EDITOR, str(project_path), layer, str(on_disk)], folder)
        wait_ready(process)
        assert process.stdout is not None
        reported = on_disk
        wanted = rng.randint(1, 25)
        if round_number % 2:
            # kill the moment an edit is reported saved
            while reported - on_disk < wanted:
                line = process.stdout.readline()
                assert line, "the editor stopped"
                reported = int(line)
            out, _ = kill(process)
        else:
            time.sleep(rng.uniform(0.05, 0.5))  # kill at any moment
            out, _ = kill(process)
        reported = max([reported, *(int(line) for line in out.split())])
        reopened = Session.open([project_path])
        z = int(reopened.project.key_layer_settings(frame, layer).z or 0)
        assert z in (reported, reported + 1), (
            f"round {round_number}: edit {reported} was reported saved, the file has {z}")
        assert reopened.project.keys == session.project.keys
        assert_temporary(leftovers(folder, {p.name for p in keys} | {project_path.name}),
                         f"*{PROJECT_SUFFIX}", folder)
        on_disk = z
    assert on_disk > 6, "the editor made edits between kills"
