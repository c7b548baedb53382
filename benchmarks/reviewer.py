"""Figures for the reviewer: launch to the first full screen, and a threshold key press to
the updated table and preview, measured with Textual's pilot on the largest bundled sample;
then, through a real pseudo-terminal at 120×36 (``--terminal``), the bytes each action
writes to the terminal and the time from a key press to a settled screen.

Run from the repository root::

    python -m benchmarks.reviewer [--size 160x48] [--presses 10]
    python -m benchmarks.reviewer --terminal [--terminal-size 120x36] [--presses 10]

In the terminal run, ``dilight review`` runs on a pseudo-terminal; a reader thread stamps
every chunk the reviewer writes. After a key press the screen is settled once nothing has
been written for ``SETTLE_SECONDS``; the latency is the time from the key to the last byte
before that quiet, and the bytes are all the bytes in between. Playback is measured as
bytes per frame shown over a few seconds (the frames counted by the frame numbers the
reviewer writes under the preview); idle as bytes written while nothing is pressed. Each
figure comes with the reviewer's CPU time over the same span (all its threads, from
``/proc``), which, unlike the latency, does not grow when other programs share the cores;
the load average before and after is printed with them.

"The first full screen" is the moment the layer tree, the match table and the light table
all show the first pair's correspondence (not "matching…"). A press is timed from the key
event to the moment the table shows the new threshold's matches and the preview has been
redrawn from them. The clock includes everything a user waits for: reading the key files,
matching in the worker thread, warping the light table and laying out the screen.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import fcntl
import itertools
import os
import pty
import re
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import termios
import threading
import time
from pathlib import Path

from dilight_review.scene.io import load_scene
from dilight_review.session import Session
from dilight_review.tui.app import ReviewApp, make_app
from dilight_review.tui.screens.review import ReviewScreen
from dilight_review.workspace import sample_folders, sample_key_files

#: How often the pilot looks at the screen while waiting (seconds).
POLL_SECONDS = 0.002
#: Give up on a measurement after this long (seconds).
TIMEOUT_SECONDS = 120.0


def largest_sample() -> tuple[str, int]:
    """The bundled sample with the most curves and guidelines over all keys."""
    best = ("", -1)
    for folder in sample_folders():
        scene = load_scene(sample_key_files(folder.name))
        count = sum(len(key.layer(layer.path).curves) + len(key.layer(layer.path).guides)
                    for key in scene.keys for layer in scene.layers)
        if count > best[1]:
            best = (folder.name, count)
    return best


def full_screen(app: ReviewApp) -> bool:
    """Whether the review screen shows the current pair completely."""
    screen = app.screen_stack[0] if app.screen_stack else None
    if not isinstance(screen, ReviewScreen) or not screen.is_mounted:
        return False
    session = screen.session
    pair = session.cached_correspondence(screen.pair_index)
    if pair is None or session.cached_warped_curves(screen.pair_index,
                                                    screen.layer_path) is None:
        return False
    return bool(screen.preview.picture.strokes) and screen.match_table.rows_by_key != {}


def copied_sample(sample: str, folder: Path) -> list[Path]:
    """The key files of bundled ``sample`` copied into ``folder``, in name order."""
    copies = []
    for path in sample_key_files(sample):
        copy = folder / path.name
        shutil.copy2(path, copy)
        copies.append(copy)
    return copies


async def measure(sample: str, size: tuple[int, int], presses: int) -> tuple[float, list[float]]:
    """Seconds to the first full screen, and seconds per threshold press."""
    with tempfile.TemporaryDirectory() as folder:
        copies = copied_sample(sample, Path(folder))
        started = time.perf_counter()
        session = Session.open(copies, create_project=True)
        session.messages.clear()
        app = make_app(session, read_user_keymap=False)
        async with app.run_test(size=size) as pilot:
            while not full_screen(app):
                await pilot.pause(POLL_SECONDS)
                if time.perf_counter() - started > TIMEOUT_SECONDS:
                    raise TimeoutError("the first screen never completed")
            first_screen = time.perf_counter() - started
            screen = app.screen_stack[0]
            assert isinstance(screen, ReviewScreen)
            press_times = []
            for index in range(presses):
                key = "minus" if index % 2 == 0 else "plus"
                picture = screen.preview.picture
                before = session.project
                pressed = time.perf_counter()
                await pilot.press(key)
                while True:
                    # the cache answers for the current project only: a result is the new one
                    result = session.cached_layer_correspondence(screen.pair_index,
                                                                 screen.layer_path)
                    redrawn = screen.preview.picture is not picture
                    if (session.project is not before and result is not None and redrawn
                            and full_screen(app)):
                        break
                    await pilot.pause(POLL_SECONDS)
                    if time.perf_counter() - pressed > TIMEOUT_SECONDS:
                        raise TimeoutError("a threshold press never showed")
                press_times.append(time.perf_counter() - pressed)
        return first_screen, press_times


#: A screen is settled when nothing was written for this long (seconds).
SETTLE_SECONDS = 0.25
#: Seconds of playback measured, and of idle time watched.
PLAYBACK_SECONDS, IDLE_SECONDS = 3.0, 3.0
#: What the reviewer writes under the preview for each frame of playback it shows.
FRAME_COUNTER = re.compile(rb"frame -?\d+ \(\d+/\d+\)")
#: Keys as the terminal sends them.
KEYS = {"plus": b"+", "minus": b"-", "next_pair": b"]", "previous_pair": b"[",
        "next_doubtful": b"n", "tab": b"\t", "right": b"\x1b[C", "left": b"\x1b[D",
        "space": b" ", "escape": b"\x1b", "quit": b"q"}


class Terminal:
    """``dilight review`` on a pseudo-terminal, with every chunk of its output time-stamped."""

    def __init__(self, arguments: list[str], size: tuple[int, int], folder: Path) -> None:
        width, height = size
        leader, follower = pty.openpty()
        fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", height, width, 0, 0))
        environment = {**os.environ, "TERM": "xterm-256color", "COLUMNS": str(width),
                       "LINES": str(height)}
        self.process = subprocess.Popen(
            [sys.executable, "-m", "dilight_review.cli", "review", *arguments], cwd=folder,
            stdin=follower, stdout=follower, stderr=follower, env=environment,
            start_new_session=True)
        os.close(follower)
        self.leader = leader
        self.chunks: list[tuple[float, int]] = []
        self.output: list[tuple[float, bytes]] = []
        self.text = bytearray()
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while True:
            try:
                data = os.read(self.leader, 65536)
            except OSError:
                return
            if not data:
                return
            with self._lock:
                stamp = time.perf_counter()
                self.chunks.append((stamp, len(data)))
                self.output.append((stamp, data))
                self.text += data
                del self.text[:-65536]

    def cpu_seconds(self) -> float:
        """CPU seconds the reviewer has used so far, all its threads (ended ones too)."""
        try:
            fields = Path(f"/proc/{self.process.pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            return float("nan")
        # utime and stime, fields 14 and 15 of proc(5), in clock ticks
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def send(self, key: bytes) -> float:
        """Type a key; returns when it was sent."""
        sent = time.perf_counter()
        os.write(self.leader, key)
        return sent

    def settle(self, since: float, timeout: float = TIMEOUT_SECONDS) -> tuple[float, int]:
        """Wait for a quiet screen; returns (seconds from ``since`` to the last byte, bytes
        written since ``since``)."""
        while True:
            time.sleep(SETTLE_SECONDS / 5)
            now = time.perf_counter()
            with self._lock:
                after = [(stamp, size) for stamp, size in self.chunks if stamp >= since]
            last = after[-1][0] if after else since
            if now - last >= SETTLE_SECONDS and (after or now - since > 1.0):
                return last - since, sum(size for _, size in after)
            if now - since > timeout:
                raise TimeoutError("the screen never settled")

    def written_between(self, start: float, end: float) -> int:
        """Bytes written between two moments."""
        with self._lock:
            return sum(size for stamp, size in self.chunks if start <= stamp < end)

    def saw(self, text: bytes) -> bool:
        """Whether the recent output holds ``text``."""
        with self._lock:
            return text in self.text

    def close(self) -> None:
        """Quit the reviewer (or kill it)."""
        with contextlib.suppress(OSError):
            os.write(self.leader, KEYS["quit"])
        try:
            self.process.wait(10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        os.close(self.leader)


def measure_terminal(sample: str, size: tuple[int, int],
                     presses: int) -> dict[str, list[tuple[float, int, float]]]:
    """(latency seconds, bytes, CPU seconds) per press of each action, through a real
    pseudo-terminal; ``"playback frame"`` holds (seconds per frame, bytes per frame, CPU
    seconds per frame) and ``"idle"`` (seconds watched, bytes, CPU seconds).

    The CPU seconds are the reviewer's (every thread) from the key to the settled screen:
    unlike the latency they do not grow when other programs share the machine's cores.
    """
    figures: dict[str, list[tuple[float, int, float]]] = {}
    with tempfile.TemporaryDirectory() as folder:
        names = []
        for path in sample_key_files(sample):
            shutil.copy2(path, Path(folder) / path.name)
            names.append(path.name)
        terminal = Terminal(names, size, Path(folder))
        try:
            started = time.perf_counter()
            while not (terminal.saw(b"light table") and terminal.saw(b"conf")):
                time.sleep(0.05)
                if time.perf_counter() - started > TIMEOUT_SECONDS:
                    raise TimeoutError("the reviewer never showed its first screen")
            terminal.settle(started)
            # notifications from opening the shot time out before anything is measured
            time.sleep(9.0)
            terminal.settle(time.perf_counter())

            def timed(name: str, keys: list[str]) -> None:
                for key in keys:
                    cpu = terminal.cpu_seconds()
                    latency, written = terminal.settle(terminal.send(KEYS[key]))
                    figures.setdefault(name, []).append(
                        (latency, written, terminal.cpu_seconds() - cpu))

            idle_start, idle_cpu = time.perf_counter(), terminal.cpu_seconds()
            time.sleep(IDLE_SECONDS)
            figures["idle"] = [(IDLE_SECONDS,
                                terminal.written_between(idle_start, time.perf_counter()),
                                terminal.cpu_seconds() - idle_cpu)]
            timed("+ / - (threshold)", ["plus" if k % 2 == 0 else "minus"
                                        for k in range(presses)])
            timed("] / [ (pair)", ["next_pair" if k % 2 == 0 else "previous_pair"
                                   for k in range(presses)])
            timed("n (next doubtful)", ["next_doubtful"] * presses)
            terminal.settle(terminal.send(KEYS["tab"]))  # the preview takes the arrows
            timed("pivot nudge", ["right" if k % 2 == 0 else "left" for k in range(presses)])
            # playback: frames advance on a timer; count the repaints over a few seconds
            # playback loops over the span and never goes quiet: give it a moment to start
            terminal.send(KEYS["space"])
            time.sleep(1.0)
            play_start, play_cpu = time.perf_counter(), terminal.cpu_seconds()
            time.sleep(PLAYBACK_SECONDS)
            play_end, play_cpu = time.perf_counter(), terminal.cpu_seconds() - play_cpu
            with terminal._lock:
                stamps = [stamp for stamp, _ in terminal.chunks
                          if play_start <= stamp < play_end]
                shown = b"".join(data for stamp, data in terminal.output
                                 if play_start <= stamp < play_end)
            # each frame shown writes its number under the preview (a frame whose other
            # lines change may write it twice in a row: one frame still); without them (a
            # screen that does not say), a burst of output after a quiet moment is a frame
            counters = FRAME_COUNTER.findall(shown)
            repaints = sum(1 for k, counter in enumerate(counters)
                           if k == 0 or counter != counters[k - 1]) or 1 + sum(
                1 for first, second in itertools.pairwise(stamps) if second - first > 0.02)
            written = terminal.written_between(play_start, play_end)
            figures["playback frame"] = [(PLAYBACK_SECONDS / repaints, written // repaints,
                                          play_cpu / repaints)]
            terminal.send(KEYS["space"])
        finally:
            terminal.close()
    return figures


def load_average() -> str:
    """The machine's load averages over 1, 5 and 15 minutes (``?`` where unknown)."""
    try:
        return " ".join(f"{value:.2f}" for value in os.getloadavg())
    except OSError:
        return "?"


def print_terminal_figures(sample: str, curves: int, size: tuple[int, int],
                           presses: int) -> None:
    """Measure through a pseudo-terminal and print bytes and latency per action."""
    load_before = load_average()
    figures = measure_terminal(sample, size, presses)
    print(f"sample: {sample} ({curves} curves and guidelines over all keys), "
          f"pseudo-terminal {size[0]}x{size[1]}")
    idle_seconds, idle_bytes, idle_cpu = figures.pop("idle")[0]
    print(f"idle: {idle_bytes} bytes and {idle_cpu * 1000:.0f} ms of CPU in "
          f"{idle_seconds:.0f} s")
    seconds, written, frame_cpu = figures.pop("playback frame")[0]
    print(f"playback: {written / 1024:.1f} KB per frame, a frame every "
          f"{seconds * 1000:.0f} ms ({1 / seconds:.1f} fps), {frame_cpu * 1000:.0f} ms of "
          "CPU per frame")
    for name, samples in figures.items():
        latencies = [latency for latency, _, _ in samples]
        sizes = [size for _, size, _ in samples]
        # the CPU clock counts whole ticks (10 ms): the mean over the presses says more
        cpu = statistics.fmean(seconds for _, _, seconds in samples)
        print(f"{name}: key to settled screen median {statistics.median(latencies) * 1000:.0f}"
              f" ms, worst {max(latencies) * 1000:.0f} ms; CPU {cpu * 1000:.0f} ms per press "
              f"(mean); written median {statistics.median(sizes) / 1024:.1f} KB, worst "
              f"{max(sizes) / 1024:.1f} KB over {len(samples)} presses")
    print(f"load average (1, 5, 15 min) before: {load_before}, after: {load_average()}")


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", default="160x48", help="terminal size, WxH")
    parser.add_argument("--presses", type=int, default=10, help="key presses to time")
    parser.add_argument("--terminal", action="store_true",
                        help="measure bytes and latency through a real pseudo-terminal")
    parser.add_argument("--terminal-size", default="120x36", help="its size, WxH")
    arguments = parser.parse_args()
    if arguments.terminal:
        sample, curves = largest_sample()
        columns, rows = (int(part) for part in arguments.terminal_size.lower().split("x"))
        print_terminal_figures(sample, curves, (columns, rows), arguments.presses)
        return
    width, height = (int(part) for part in arguments.size.lower().split("x"))
    sample, curves = largest_sample()
    first_screen, press_times = asyncio.run(measure(sample, (width, height),
                                                    arguments.presses))
    print(f"sample: {sample} ({curves} curves and guidelines over all keys), "
          f"terminal {width}x{height}")
    print(f"launch to first full screen: {first_screen * 1000:.0f} ms")
    print(f"threshold key to updated table and preview: median "
          f"{statistics.median(press_times) * 1000:.1f} ms, worst "
          f"{max(press_times) * 1000:.1f} ms over {len(press_times)} presses")


if __name__ == "__main__":
    main()
