"""The whole farm job run locally by the OpenJD command line (``openjd run``): its frames are
byte for byte those of one ``dilight export``, and a task rerun alone redoes only what is
missing."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

from farm_helpers import dilight

ROOT = Path(__file__).resolve().parents[2]
#: A few inbetweens on both sides of the middle key, so both key pairs' matches are used.
FRAMES = "11-16"


def _openjd(*arguments: str | Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``openjd ARGUMENTS`` with this checkout's dilight importable by the job's commands."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, "-m", "openjd", *map(str, arguments)], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=900, check=False)


def test_openjd_run_renders_the_frames_of_one_export(project: Path, tmp_path: Path) -> None:
    folder = project.parent
    command = shlex.join([sys.executable, "-m", "dilight_review.cli"])
    made = dilight("farm-job", project, "--png", folder / "farm" / "arm.####.png",
                   "--frames", FRAMES, "--chunk", "3", "--width", "96",
                   "--xdts", folder / "farm" / "arm.xdts", "-o", folder / "job.yaml",
                   "--dilight-command", command)
    assert made.exit_code == 0, made.output

    run = _openjd("run", folder / "job.yaml", cwd=tmp_path)
    assert run.returncode == 0, (run.stdout + run.stderr)[-4000:]
    single = dilight("export", project, "--png", folder / "single" / "arm.####.png",
                     "--frames", FRAMES, "--width", "96")
    assert single.exit_code == 0, single.output
    rendered = sorted(path.name for path in (folder / "farm").glob("*.png"))
    assert rendered == [f"arm.{frame:04d}.png" for frame in range(11, 17)]
    for name in rendered:
        assert (folder / "farm" / name).read_bytes() == (folder / "single" / name).read_bytes()
    assert json.loads((folder / "arm.matches.json").read_text())["format"] == (
        "dilight-frozen-matches")
    assert (folder / "farm" / "arm.xdts").is_file()

    # one task rerun alone, after its frame 15 was lost: it writes that frame only
    (folder / "farm" / "arm.0015.png").unlink()
    again = _openjd("run", folder / "job.yaml", "--step", "Render", "--tasks",
                    json.dumps([{"Frame": "14-16"}]), cwd=tmp_path)
    assert again.returncode == 0, (again.stdout + again.stderr)[-4000:]
    assert "wrote 1 PNG frame, skipped 2 already there (14,16;" in again.stdout
    assert "Running step 'Match'" not in again.stdout
    assert (folder / "farm" / "arm.0015.png").read_bytes() == (
        folder / "single" / "arm.0015.png").read_bytes()
