"""Pausing Python's cyclic garbage collector around the engine's allocation-heavy work."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def collector_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector for the block, then file what it made as old.

    Corresponding a key pair and building frames make tens of thousands of small objects
    that form no reference cycles (matches, similarities, drawables and their tuples); with
    the collector running, its young-generation passes over everything allocated so far
    cost a tenth of the work or more. Reference counting frees them as usual, so pausing
    frees no less memory.

    What the block leaves alive is the caller's result, kept for a while (a shot's frames,
    a layer's matches). Re-enabled as it stood, the collector would scan all of it once more
    as young objects at the next allocation; instead every tracked object is moved to the
    oldest generation first (``gc.freeze`` then ``gc.unfreeze``: two list splices), where
    only full collections look. Cycles among those objects are still found, by the next
    full collection.

    The collector is restored as it was found (a call made while it is already paused
    leaves it paused, and moves nothing).
    """
    was_enabled = gc.isenabled()
    if was_enabled:
        gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.freeze()
            gc.unfreeze()
            gc.enable()
