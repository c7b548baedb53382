"""The compiled loops' cache: one stamp for all kernel modules, used by every kernel."""

from __future__ import annotations

import importlib
import shutil
from pathlib import Path

from numba.core.registry import CPUDispatcher

from dilight_review.engine import _kernel_cache


def test_every_compiled_loop_of_the_engine_is_cached_under_the_shared_stamp() -> None:
    kernels = 0
    for path in sorted(_kernel_cache.ENGINE_FOLDER.glob("*.py")):
        module = importlib.import_module(f"dilight_review.engine.{path.stem}")
        for value in vars(module).values():
            if isinstance(value, CPUDispatcher) and value.__module__ == module.__name__:
                kernels += 1
                assert path.name.endswith("_kernels.py"), f"{value.__name__} in {path.name}"
                locator = value._cache._impl._locator
                assert isinstance(locator, _kernel_cache._EngineStamp), value.__name__
                assert locator.get_source_stamp()[1] == _kernel_cache.kernel_sources_digest()
    assert kernels > 10


def test_changing_any_kernel_module_changes_the_stamp(tmp_path: Path) -> None:
    for path in _kernel_cache.ENGINE_FOLDER.glob("_*_kernels.py"):
        shutil.copy2(path, tmp_path / path.name)
    before = _kernel_cache.kernel_sources_digest(tmp_path)
    assert before == _kernel_cache.kernel_sources_digest()
    changed = tmp_path / "_curve_kernels.py"
    changed.write_text(changed.read_text() + "\n# edited\n")
    assert _kernel_cache.kernel_sources_digest(tmp_path) != before
