"""Helpers for the scene tests: SVG documents written inline, and Bézier evaluation."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dilight_review.scene.svg import SvgDrawing, parse_svg

SVG_OPEN = (
    '<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
    'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
    'xmlns:krita="http://krita.org/namespaces/svg/krita" '
)


def svg(body: str, size: str = 'width="200" height="100"') -> str:
    """A whole SVG document around ``body``."""
    return f"{SVG_OPEN}{size}>{body}</svg>"


def drawing(body: str, size: str = 'width="200" height="100"') -> SvgDrawing:
    """``body`` read as a key-frame drawing."""
    return parse_svg(svg(body, size).encode("utf-8"), "test.svg")


def evaluate(points: npt.ArrayLike, t: npt.ArrayLike) -> np.ndarray:
    """Points of a piecewise cubic (``(3n+1, 2)`` control points) at global parameters ``t`` in
    [0, n] (segment ``floor(t)``), shape ``(len(t), 2)``."""
    control = np.asarray(points, dtype=np.float64)
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    segments = (control.shape[0] - 1) // 3
    index = np.minimum(np.floor(t).astype(int), segments - 1)
    local = (t - index)[:, None]
    p0, p1, p2, p3 = (control[3 * index + k] for k in range(4))
    return ((1 - local) ** 3 * p0 + 3 * (1 - local) ** 2 * local * p1
            + 3 * (1 - local) * local**2 * p2 + local**3 * p3)
