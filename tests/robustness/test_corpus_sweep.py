"""Import sweep over resvg's regression corpus (../shared/corpora/resvg-tests beside the
project): every SVG either loads or is refused with a one-line InputError, within a time limit
per file; a summary of the refusals, grouped by message, is printed.

The corpus is required: without it the test fails, unless DILIGHT_NO_CORPUS=1 is set, which
skips it with a visible reason.
"""

from __future__ import annotations

import os
import re
import signal
import time
from collections import defaultdict
from pathlib import Path
from types import FrameType

import pytest

from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene

REPO_ROOT = Path(__file__).resolve().parents[2]
CORPUS = REPO_ROOT.parent / "shared" / "corpora" / "resvg-tests"
PER_FILE_SECONDS = 10
SWEEP_SECONDS = 120
MIN_LOADED_SHARE = 0.95
"""The corpus is mostly valid SVG: refusing more than this share means the importer regressed."""


class _TooSlow(BaseException):
    """Raised by the alarm; a BaseException so that no ``except Exception`` can swallow it."""


def _alarm(signum: int, frame: FrameType | None) -> None:
    raise _TooSlow


def corpus_files() -> list[Path]:
    if not CORPUS.is_dir():
        reason = (f"the resvg test corpus is missing: expected it at {CORPUS} (shared/ beside "
                  "the project folder)")
        if os.environ.get("DILIGHT_NO_CORPUS") == "1":
            pytest.skip(f"{reason}; skipped because DILIGHT_NO_CORPUS=1")
        pytest.fail(f"{reason}; set DILIGHT_NO_CORPUS=1 to skip this sweep", pytrace=False)
    files = sorted(CORPUS.rglob("*.svg"))
    if not files:
        pytest.fail(f"no .svg files under {CORPUS}", pytrace=False)
    return files


def message_group(problem: str) -> str:
    """A refusal message with its particulars (values, names, numbers) masked, for grouping."""
    problem = re.sub(r'"[^"]*"', '"…"', problem)
    problem = re.sub(r"\([^)]*\)", "(…)", problem)
    problem = re.sub(r"\b[\w.-]*\d[\w.-]*\b", "N", problem)
    return re.sub(r"[\w-]+#[\w.~-]+", "ELEMENT", problem)


def test_every_corpus_file_loads_or_is_refused_cleanly(capsys: pytest.CaptureFixture[str]):
    files = corpus_files()
    loaded = 0
    refusals: dict[str, list[str]] = defaultdict(list)
    failures: list[str] = []
    slowest = (0.0, "")
    use_alarm = hasattr(signal, "setitimer") and hasattr(signal, "SIGALRM")
    previous = signal.signal(signal.SIGALRM, _alarm) if use_alarm else None
    started = time.perf_counter()
    try:
        for path in files:
            name = str(path.relative_to(CORPUS))
            file_started = time.perf_counter()
            try:
                if use_alarm:
                    signal.setitimer(signal.ITIMER_REAL, PER_FILE_SECONDS)
                load_scene([path])
                loaded += 1
            except InputError as error:
                message = str(error)
                if "\n" in message or not message.startswith(str(path)):
                    failures.append(f"{name}: malformed message {message!r}")
                refusals[message_group(error.problem)].append(name)
            except _TooSlow:
                failures.append(f"{name}: took more than {PER_FILE_SECONDS} s")
            except Exception as error:
                failures.append(f"{name}: {type(error).__name__}: {error}")
            finally:
                if use_alarm:
                    signal.setitimer(signal.ITIMER_REAL, 0)
            slowest = max(slowest, (time.perf_counter() - file_started, name))
    finally:
        if use_alarm:
            signal.signal(signal.SIGALRM, previous)
    elapsed = time.perf_counter() - started

    refused = sum(len(names) for names in refusals.values())
    lines = [f"resvg corpus sweep: {len(files)} files, {loaded} loaded, {refused} refused, "
             f"{len(failures)} failed, {elapsed:.1f} s (slowest {slowest[1]}: "
             f"{slowest[0]:.2f} s)"]
    for group, names in sorted(refusals.items(), key=lambda item: (-len(item[1]), item[0])):
        lines.append(f"  {len(names):4d} × {group}")
        lines.extend(f"         {name}" for name in names[:3])
        if len(names) > 3:
            lines.append(f"         … and {len(names) - 3} more")
    with capsys.disabled():
        print("\n" + "\n".join(lines))

    assert not failures, "\n".join(failures)
    assert loaded >= MIN_LOADED_SHARE * len(files), "\n".join(lines)
    assert elapsed < SWEEP_SECONDS, f"the sweep took {elapsed:.0f} s"


def test_corpus_refusals_and_loads_mean_what_they_say():
    corpus_files()
    entity_file = CORPUS / "tests" / "structure" / "svg" / "elements-via-ENTITY-reference-1.svg"
    with pytest.raises(InputError, match="entity"):
        load_scene([entity_file])
    legacy = load_scene([CORPUS / "tests" / "structure" / "svg" / "not-UTF-8-encoding.svg"])
    assert (legacy.width, legacy.height) == (200.0, 200.0)
    assert [curve.id for curve in legacy.keys[0].layer("drawing").curves] == ["frame"]
    styled = load_scene([CORPUS / "tests" / "structure" / "style" / "class-selector.svg"])
    assert any(curve.stroke is None for key in styled.keys
               for layer_key in key.layers.values() for curve in layer_key.curves)
