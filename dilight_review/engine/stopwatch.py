"""Optional per-stage timing of the engine, for benchmarks and profiling: a stopwatch adding
the seconds of a block to a dict of stage names."""

from __future__ import annotations

import time
from types import TracebackType

#: Seconds spent per stage name, accumulated across calls.
Timings = dict[str, float]

#: Stage names of the correspondence's timings: guideline matching (A; for a layer without
#: guidelines, the search over its longest strokes), the warp (M, with its refinement
#: rounds; for a layer without guidelines, the alternation of matching and fitting) and the
#: final-art stage (carrying the art, its distances and the matching).
STAGE_GUIDES = "guides"
STAGE_WARP = "warp"
STAGE_ART = "art"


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
