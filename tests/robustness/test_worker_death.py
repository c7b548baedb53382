"""Export workers die with the export: when only the main process of ``dilight export
--jobs 2`` is killed (SIGKILL, nothing can clean up), its workers, the fork server and the
resource tracker go too, and no frame is written after the kill."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLE = sorted((REPO / "dilight_review" / "samples" / "limb-swing").glob("arm.*.svg"))

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="process groups and prctl as on Linux")


def group_alive(group: int) -> bool:
    try:
        os.killpg(group, 0)
    except ProcessLookupError:
        return False
    return True


def frames(folder: Path) -> set[str]:
    return {path.name for path in folder.glob("*.png")} if folder.is_dir() else set()


def test_killing_the_main_process_stops_every_worker_and_every_write(tmp_path: Path) -> None:
    for key in SAMPLE:
        shutil.copy2(key, tmp_path / key.name)
    out = tmp_path / "out"
    environment = {**os.environ, "PYTHONPATH": str(REPO)}
    command = [sys.executable, "-m", "dilight_review.cli", "export",
               *(str(tmp_path / key.name) for key in SAMPLE), "--png",
               str(out / "f.####.png"), "--jobs", "2", "--scale", "2"]
    main = subprocess.Popen(command, cwd=tmp_path, env=environment, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    group = main.pid
    try:
        deadline = time.monotonic() + 600
        while len(frames(out)) < 2 and main.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert main.poll() is None, "the export finished before it could be killed"
        assert len(frames(out)) >= 2, "the export wrote no frame"
        os.kill(main.pid, signal.SIGKILL)
        main.wait()
        at_kill = frames(out)
        deadline = time.monotonic() + 60
        while group_alive(group) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not group_alive(group), "a worker, the fork server or the resource tracker " \
                                       "outlived the main process"
        assert frames(out) == at_kill, f"written after the kill: {frames(out) - at_kill}"
        assert len(at_kill) < 25, "the export finished before it could be killed"
    finally:
        if group_alive(group):
            os.killpg(group, signal.SIGKILL)
