"""Pausing Python's cyclic garbage collector around the engine's allocation-heavy work."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def collector_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector for the block.

    Corresponding a key pair and building frames make tens of thousands of small objects
    that form no reference cycles (matches, similarities, drawables and their tuples); with
    the collector running, its young-generation passes over everything allocated so far
    cost a tenth of the work or more. Reference counting frees them as usual, so pausing
    frees no less memory. The collector is restored as it was found (a call made while it
    is already paused leaves it paused).
    """
    was_enabled = gc.isenabled()
    if was_enabled:
        gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
