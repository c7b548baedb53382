"""Random strokes for the tests that compare the engine's compiled paths with its Python
ones."""

from __future__ import annotations

import numpy as np


def random_curve(rng: np.random.Generator, centre: np.ndarray, kind: str = "any",
                 step: float = 15.0) -> np.ndarray:
    """A stroke ``(3n+1, 2)`` near ``centre``: ``kind`` "point" (one point), "still" (several
    segments of zero length) or any (1–4 segments, control points a random walk of ``step``
    canvas units)."""
    if kind == "point":
        return centre[None, :].copy()
    if kind == "still":
        return np.repeat(centre[None, :], 3 * int(rng.integers(1, 3)) + 1, axis=0)
    segments = int(rng.integers(1, 5))
    steps = rng.normal(0.0, step, (3 * segments, 2))
    return centre + np.concatenate((np.zeros((1, 2)), np.cumsum(steps, axis=0)))
