"""Optional per-stage timing of the engine, for benchmarks and profiling."""

from __future__ import annotations

import time
from types import TracebackType

#: Seconds spent per stage name, accumulated across calls.
Timings = dict[str, float]


class timed:
    """Add the seconds spent in the block to ``timings[stage]`` (when timings are asked)."""

    __slots__ = ("_stage", "_start", "_timings")

    def __init__(self, timings: Timings | None, stage: str) -> None:
        self._timings, self._stage = timings, stage
        self._start = 0.0

    def __enter__(self) -> None:
        if self._timings is not None:
            self._start = time.perf_counter()

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        if self._timings is not None:
            elapsed = time.perf_counter() - self._start
            self._timings[self._stage] = self._timings.get(self._stage, 0.0) + elapsed
