"""Where the engine's compiled loops are cached, and when a cached copy is out of date.

numba caches each compiled function with a stamp of its own source file only, but the
engine's kernels call one another across modules (``_match_kernels`` calls
``_curve_kernels``, ``_warp_kernels`` calls both): a change to one module would leave the
others' cached machine code running the old version of what they call. The locators here
stamp every kernel with a digest of all the engine's kernel modules instead, so any change
to any of them recompiles them all. They are tried before numba's own, for the engine's
files only; every other library's functions are cached as numba always does.
"""

from __future__ import annotations

import hashlib
import inspect
from pathlib import Path
from typing import Any

from numba.core import caching

ENGINE_FOLDER = Path(__file__).resolve().parent


def kernel_sources_digest(folder: Path = ENGINE_FOLDER) -> str:
    """SHA-256 of the kernel modules (``_*_kernels.py``, in name order) in ``folder``."""
    digest = hashlib.sha256()
    for path in sorted(folder.glob("_*_kernels.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


_DIGEST = kernel_sources_digest()


def current_digest() -> str:
    """:func:`kernel_sources_digest` of the kernel modules as this process loaded them."""
    return _DIGEST


def _is_engine_file(py_file: str) -> bool:
    return Path(py_file).resolve().parent == ENGINE_FOLDER


class _EngineStamp:
    """Stamps an engine kernel with the digest of all kernel modules, and locates only the
    engine's kernels (before a numba locator class in the bases)."""

    _py_file: str

    def get_source_stamp(self) -> Any:
        return ("dilight-review kernels", _DIGEST)

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not _is_engine_file(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


class EngineUserProvidedLocator(_EngineStamp, caching.UserProvidedCacheLocator):
    """The folder ``NUMBA_CACHE_DIR`` names, when set."""


class EngineInTreeLocator(_EngineStamp, caching.InTreeCacheLocator):
    """``__pycache__`` beside the engine's sources, when writable."""


class EngineUserWideLocator(_EngineStamp, caching.UserWideCacheLocator):
    """The user's cache folder otherwise."""


def install() -> None:
    """Put the engine's locators first in numba's list (once)."""
    locators = caching.CacheImpl._locator_classes
    ours = [EngineUserProvidedLocator, EngineInTreeLocator, EngineUserWideLocator]
    if not any(inspect.isclass(cls) and issubclass(cls, _EngineStamp) for cls in locators):
        locators[:0] = ours
