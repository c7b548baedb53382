"""The LLVM optimisation level the compiled loops are built at.

numba optimises at level 3 unless ``NUMBA_OPT`` says otherwise, and it optimises each entry
loop's module again with every loop it calls linked in, so that on a machine's first run
most of the compiling is LLVM re-optimising the same callees for each caller. The kernels
are built at :data:`KERNEL_OPT_LEVEL` instead: ``benchmarks/README.md`` (start-up) gives
what that saves on the first run and what it costs the engine's speed. The results do not
depend on the level: without ``fastmath`` LLVM keeps every floating-point operation and its
order, at any level.

numba reads the level from the environment for the whole process, so it is set there
(children started by the process inherit it); a ``NUMBA_OPT`` the user set is left alone.
"""

from __future__ import annotations

import os

from numba.core import config

#: LLVM optimisation level (0–3) of the compiled loops, when ``NUMBA_OPT`` is not set.
KERNEL_OPT_LEVEL = 1


def install() -> None:
    """Make numba compile at :data:`KERNEL_OPT_LEVEL` unless ``NUMBA_OPT`` is set."""
    if "NUMBA_OPT" not in os.environ:
        os.environ["NUMBA_OPT"] = str(KERNEL_OPT_LEVEL)
        config.reload_config()


def current_level() -> int:
    """The optimisation level numba compiles at in this process."""
    level: int = config.OPT  # type: ignore[attr-defined]  # set from the environment
    return int(level)
