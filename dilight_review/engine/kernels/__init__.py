"""The engine's compiled loops (numba): a leaf package, importing only numpy, numba and the
standard library, never the engine's own modules (``docs/architecture.md`` says which loop
implements which equation of the paper).

Importing it makes numba cache the loops under a stamp of all their sources (:mod:`.cache`),
before any of them is defined.
"""

from dilight_review.engine.kernels import cache

cache.install()
