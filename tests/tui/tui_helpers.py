"""Helpers for the reviewer's tests: a copied sample shot, waiting for background work,
reading the saved project."""

from __future__ import annotations

import contextlib
import json
import shutil
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import pytest
from textual.app import App
from textual.pilot import Pilot

from dilight_review.session import Session
from dilight_review.tui.app import ReviewApp, make_app
from dilight_review.tui.screens.review import ReviewScreen
from dilight_review.workspace import sample_key_files

#: The sample the tests review: a torso with a head, an upper arm and a forearm (sub-layers).
SAMPLE = "limb-swing"
#: A frozen copy of that sample for the snapshots, so that redrawing the bundled sample does
#: not change what the snapshots show.
FROZEN_SAMPLE = Path(__file__).resolve().parent / "data" / SAMPLE


def copy_sample(folder: Path, name: str = SAMPLE, frozen: bool = False) -> list[Path]:
    """Copy a bundled sample's key files (or the frozen copy) into ``folder/name``; returns
    them in order."""
    target = folder / name
    target.mkdir(parents=True, exist_ok=True)
    copies = []
    sources = sorted(FROZEN_SAMPLE.glob("*.svg")) if frozen else sample_key_files(name)
    for path in sources:
        copy = target / path.name
        shutil.copy2(path, copy)
        copies.append(copy)
    return copies


def open_session(folder: Path, name: str = SAMPLE, frozen: bool = False) -> Session:
    """A session over a copied sample with a fresh project file beside it (no messages, so
    that nothing with a temporary path shows on screen)."""
    session = Session.open(copy_sample(folder, name, frozen), create_project=True)
    session.messages.clear()
    return session


def build_app(folder: Path, frozen: bool = True) -> ReviewApp:
    """The reviewer over a copy of the (frozen) sample, ignoring the user's keymap file."""
    return make_app(open_session(folder, SAMPLE, frozen), read_user_keymap=False)


async def settle(pilot: Pilot[Any]) -> None:
    """Wait until no worker runs and every message they posted was handled."""
    app = pilot.app
    for _ in range(50):
        await pilot.pause()
        running = [worker for worker in app.workers if not worker.is_finished]
        if not running:
            await pilot.pause()
            if not [worker for worker in app.workers if not worker.is_finished]:
                return
        await app.workers.wait_for_complete()
    raise AssertionError("background work did not finish")


async def press(pilot: Pilot[Any], *keys: str) -> None:
    """Press keys, letting the work each one starts finish before the next."""
    for key in keys:
        await pilot.press(key)
        await settle(pilot)


def review_screen(app: App[Any]) -> ReviewScreen:
    """The review screen (the bottom of the screen stack)."""
    screen = app.screen_stack[0]
    assert isinstance(screen, ReviewScreen)
    return screen


def saved(session: Session) -> dict[str, Any]:
    """The project file as it is on disk."""
    assert session.project_path is not None
    document: dict[str, Any] = json.loads(session.project_path.read_text(encoding="utf-8"))
    return document


@contextlib.asynccontextmanager
async def reviewing(session: Session, size: tuple[int, int],
                    ) -> AsyncIterator[tuple[ReviewApp, Pilot[Any], ReviewScreen]]:
    """The reviewer on ``session`` under the pilot at ``size``, its first screen settled:
    the app, the pilot and the review screen."""
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=size) as pilot:
        await settle(pilot)
        yield app, pilot, review_screen(app)


def record_calls(target: object, method: str, monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """Make ``target.method`` record the first argument of every call from now on (and still
    do its work); the list of those arguments, in order."""
    calls: list[Any] = []
    original = getattr(target, method)

    def recorded(argument: Any, *rest: Any, **named: Any) -> Any:
        calls.append(argument)
        return original(argument, *rest, **named)

    monkeypatch.setattr(target, method, recorded)
    return calls
