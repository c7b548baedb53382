"""The garbage collector is paused around the engine's work and restored as it was."""

from __future__ import annotations

import gc
import weakref

import pytest

from dilight_review.engine.collector import collector_paused


def test_the_collector_is_paused_inside_and_restored_after_even_on_error() -> None:
    assert gc.isenabled()
    with pytest.raises(RuntimeError), collector_paused():
        assert not gc.isenabled()
        raise RuntimeError("inside")
    assert gc.isenabled()


def test_a_collector_already_paused_stays_paused() -> None:
    gc.disable()
    try:
        with collector_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()


class _Node:
    """A tracked object that can take part in a cycle."""

    def __init__(self) -> None:
        self.other: _Node | None = None


def test_what_the_block_leaves_alive_is_filed_as_old_and_cycles_are_still_collected() -> None:
    with collector_paused():
        kept = [_Node() for _ in range(1000)]
        first, second = _Node(), _Node()
        first.other, second.other = second, first  # a cycle, then dropped
        cycle = weakref.ref(first)
        del first, second
    young = {id(item) for item in gc.get_objects(generation=0)}
    assert not any(id(node) in young for node in kept)
    oldest = {id(item) for item in gc.get_objects(generation=2)}
    assert all(id(node) in oldest for node in kept)
    assert gc.get_freeze_count() == 0
    gc.collect(generation=1)
    assert cycle() is not None  # young passes no longer scan it ...
    gc.collect()
    assert cycle() is None  # ... a full collection does
