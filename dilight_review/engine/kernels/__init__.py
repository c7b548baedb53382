"""The engine's compiled loops (numba): a leaf package, importing only numpy, numba and the
standard library, never the engine's own modules (``docs/architecture.md`` says which loop
implements which equation of the paper).

Importing it sets the optimisation level they are compiled at (:mod:`.optimisation`) and
makes numba cache them under a stamp of all their sources and that level (:mod:`.cache`),
before any of them is defined.
"""

from dilight_review.engine.kernels import cache, optimisation

optimisation.install()
cache.install()
