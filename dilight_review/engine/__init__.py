"""The correspondence and inbetweening engine: headless, no terminal UI imports.

Importing it makes numba cache the engine's compiled loops under a stamp of all their
sources (``_kernel_cache``), before any of them is defined.
"""

from dilight_review.engine import _kernel_cache

_kernel_cache.install()
