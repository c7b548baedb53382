"""Suite-wide set-up: the engine's compiled kernels are built before the first test.

The kernels compile on first use and are cached on disk; a fresh checkout compiles them
once (tens of seconds). Doing that here, in every test process before any test starts,
keeps that one-off cost out of the tests with time limits (the terminal session and the
command-line tests start processes that then find the kernels in the cache).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from dilight_review import api

SAMPLES = Path(__file__).resolve().parents[1] / "dilight_review" / "samples"


@pytest.fixture(scope="session", autouse=True)
def compiled_engine() -> None:
    """Every bundled sample corresponded and inbetweened once."""
    for sample in ("limb-swing", "head-turn", "bouncing-ball"):
        shot = api.load(sorted((SAMPLES / sample).glob("*.svg")))
        pairs = api.correspond(shot.scene, shot.project)
        api.inbetween(shot.scene, shot.project, pairs)
