"""End to end: ``dilight review`` in a real terminal (a detached tmux session, 100×30), keys
sent as a user types them, the screen read back, and the project file checked on disk."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from tui_helpers import copy_sample

TMUX = shutil.which("tmux")
REPO = Path(__file__).resolve().parents[2]
#: Generous: a cold interpreter imports numpy, scipy and textual before the first screen.
STARTUP_SECONDS = 60.0
STEP_SECONDS = 30.0

pytestmark = pytest.mark.skipif(TMUX is None, reason="tmux is not installed (CI installs it)")


class Terminal:
    """A detached tmux session on its own server socket."""

    def __init__(self, socket: str, name: str) -> None:
        self.socket = socket
        self.name = name

    def tmux(self, *args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
        assert TMUX is not None
        return subprocess.run([TMUX, "-L", self.socket, *args], capture_output=True,
                              text=True, timeout=30, check=check)

    def screen(self) -> str:
        """The visible screen as text."""
        return self.tmux("capture-pane", "-p", "-t", self.name).stdout

    def send(self, key: str) -> None:
        """Type one key (tmux key name or a literal character)."""
        self.tmux("send-keys", "-t", self.name, key)

    def alive(self) -> bool:
        return self.tmux("has-session", "-t", self.name, check=False).returncode == 0


def wait_for(condition: Callable[[], bool], seconds: float, what: str,
             terminal: Terminal) -> None:
    """Poll until ``condition`` holds, failing with the screen when it never does."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.2)
    screen = terminal.screen() if terminal.alive() else "(the session ended)"
    raise AssertionError(f"timed out waiting for {what}; the screen:\n{screen}")


@pytest.fixture
def terminal(tmp_path: Path) -> Iterator[Callable[[str], Terminal]]:
    sockets: list[Terminal] = []

    def start(command: str) -> Terminal:
        session = Terminal(f"dilight-test-{uuid.uuid4().hex[:8]}", "review")
        session.tmux("new-session", "-d", "-s", session.name, "-x", "100", "-y", "30",
                     command)
        sockets.append(session)
        return session

    yield start
    for session in sockets:
        session.tmux("kill-server", check=False)


def project_file(folder: Path) -> dict[str, Any]:
    path = folder / "arm.dilight.json"
    if not path.exists():
        return {}
    try:
        document: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError:
        return {}
    return document


def test_review_in_a_real_terminal(tmp_path: Path,
                                   terminal: Callable[[str], Terminal]) -> None:
    files = copy_sample(tmp_path / "shot")
    folder = files[0].parent
    environment = {
        "PYTHONPATH": os.pathsep.join(filter(None, (str(REPO),
                                                    os.environ.get("PYTHONPATH")))),
        "XDG_CONFIG_HOME": str(tmp_path / "config"),
        "XDG_DATA_HOME": str(tmp_path / "data"),
        "TERM": "xterm-256color",
    }
    exports = " ".join(f"{name}={shlex.quote(value)}" for name, value in environment.items())
    command = (f"cd {shlex.quote(str(folder))} && env {exports} "
               f"{shlex.quote(sys.executable)} -m dilight_review.cli review "
               + " ".join(shlex.quote(path.name) for path in files))
    session = terminal(command)

    wait_for(lambda: "keys 1 → 13 (pair 1/2)" in session.screen()
             and "matching…" not in session.screen(), STARTUP_SECONDS, "the first screen",
             session)
    screen = session.screen()
    assert "layers" in screen and "matches" in screen and "light table" in screen

    session.send("+")
    wait_for(lambda: any(entry.get("threshold") is not None
                         for entry in project_file(folder).get("pair_thresholds", [])),
             STEP_SECONDS, "the threshold in the project file", session)
    wait_for(lambda: "✓ threshold" in session.screen(), STEP_SECONDS,
             "the saved threshold on screen", session)

    session.send("x")
    wait_for(lambda: [fix["kind"] for fix in project_file(folder).get("fixes", [])]
             == ["forbid"], STEP_SECONDS, "the forbid fix in the project file", session)
    wait_for(lambda: "alone" in session.screen(), STEP_SECONDS,
             "the unmatched curves in the table", session)

    session.send("q")
    wait_for(lambda: not session.alive(), STEP_SECONDS, "the reviewer to quit", session)
    document = project_file(folder)
    assert [fix["kind"] for fix in document["fixes"]] == ["forbid"]
    assert any(entry["threshold"] is not None for entry in document["pair_thresholds"])
