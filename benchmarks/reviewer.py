"""Figures for the reviewer: launch to the first full screen, and a threshold key press to
the updated table and preview, measured with Textual's pilot on the largest bundled sample.

Run from the repository root::

    python -m benchmarks.reviewer [--size 160x48] [--presses 10]

"The first full screen" is the moment the layer tree, the match table and the light table
all show the first pair's correspondence (not "matching…"). A press is timed from the key
event to the moment the table shows the new threshold's matches and the preview has been
redrawn from them. The clock includes everything a user waits for: reading the key files,
matching in the worker thread, warping the light table and laying out the screen.
"""

from __future__ import annotations

import argparse
import asyncio
import shutil
import statistics
import tempfile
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


async def measure(sample: str, size: tuple[int, int], presses: int) -> tuple[float, list[float]]:
    """Seconds to the first full screen, and seconds per threshold press."""
    with tempfile.TemporaryDirectory() as folder:
        copies = []
        for path in sample_key_files(sample):
            copy = Path(folder) / path.name
            shutil.copy2(path, copy)
            copies.append(copy)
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
                    wanted = session.project.layer_settings(screen.layer_path).threshold
                    result = session.cached_layer_correspondence(screen.pair_index,
                                                                 screen.layer_path)
                    redrawn = screen.preview.picture is not picture
                    if (session.project is not before and result is not None
                            and result.threshold == wanted and redrawn
                            and full_screen(app)):
                        break
                    await pilot.pause(POLL_SECONDS)
                    if time.perf_counter() - pressed > TIMEOUT_SECONDS:
                        raise TimeoutError("a threshold press never showed")
                press_times.append(time.perf_counter() - pressed)
        return first_screen, press_times


def main() -> None:
    """Print the two figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", default="160x48", help="terminal size, WxH")
    parser.add_argument("--presses", type=int, default=10, help="threshold presses to time")
    arguments = parser.parse_args()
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
