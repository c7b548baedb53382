"""Timing of a span (the paper's section 5.1): which α each frame between two keys gets.

A span between keys at frames ``f_a < f_b`` has ``f_b − f_a − 1`` inbetweens (timing by
exposure). Frame ``f`` sits at ``x = (f − f_a)/(f_b − f_a)`` and is drawn at ``α = C(x)``, where
``C`` is a cubic Bézier from (0, 0) to (1, 1) read as ``y`` of ``x``. That is exactly CSS
``cubic-bezier(x1, y1, x2, y2)``, so easings are written in that notation, with the CSS presets
``linear``, ``ease``, ``ease-in``, ``ease-out`` and ``ease-in-out``.

``x1`` and ``x2`` must lie in [0, 1] (then ``x(t)`` is monotone and ``y`` is a function of
``x``); ``y1`` and ``y2`` may be any finite number, as in CSS, which lets a span overshoot
(α outside [0, 1]). ``C(0) = 0`` and ``C(1) = 1`` exactly, so key frames never move.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

#: The CSS named easings (CSS Easing Functions Level 1, §2.2), as cubic-bezier control points.
PRESETS: dict[str, tuple[float, float, float, float]] = {
    "linear": (0.0, 0.0, 1.0, 1.0),
    "ease": (0.25, 0.1, 0.25, 1.0),
    "ease-in": (0.42, 0.0, 1.0, 1.0),
    "ease-out": (0.0, 0.0, 0.58, 1.0),
    "ease-in-out": (0.42, 0.0, 0.58, 1.0),
}

#: How far in ``t`` the root of ``x(t) = x`` is pinned down. ``|dy/dt| ≤ 3·max|y_k|`` so the
#: error in ``y`` stays below 1e-9 for control values up to ~1e3.
PARAMETER_TOLERANCE = 1e-13

#: Residual ``|x(t) − x|`` below which a Newton iterate is accepted (when, besides, the
#: residual over the slope puts ``t`` within :data:`PARAMETER_TOLERANCE`).
RESIDUAL_TOLERANCE = 1e-15

#: Iteration cap; bisection alone halves the bracket each time, so 60 steps reach 1e-18.
MAX_ITERATIONS = 80

_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_CUBIC_BEZIER = re.compile(
    rf"cubic-bezier\(\s*({_NUMBER})\s*,\s*({_NUMBER})\s*,\s*({_NUMBER})\s*,\s*({_NUMBER})\s*\)"
)
_HELP = ("use linear, ease, ease-in, ease-out, ease-in-out or cubic-bezier(x1, y1, x2, y2) "
         "with x1 and x2 in [0, 1]")


@dataclass(frozen=True)
class Easing:
    """A CSS ``cubic-bezier(x1, y1, x2, y2)`` timing curve.

    Attributes:
        x1: x of the first inner control point, in [0, 1].
        y1: y of the first inner control point (any finite number).
        x2: x of the second inner control point, in [0, 1].
        y2: y of the second inner control point (any finite number).
    """

    x1: float
    y1: float
    x2: float
    y2: float

    def __post_init__(self) -> None:
        values = (self.x1, self.y1, self.x2, self.y2)
        if not all(math.isfinite(value) for value in values):
            raise ValueError(f"cubic-bezier values must be finite numbers, got {values}")
        if not (0.0 <= self.x1 <= 1.0 and 0.0 <= self.x2 <= 1.0):
            raise ValueError(
                f"cubic-bezier x1 and x2 must be in [0, 1], got x1={self.x1}, x2={self.x2}")

    @property
    def css(self) -> str:
        """The easing in CSS notation, ``cubic-bezier(x1, y1, x2, y2)``."""
        return f"cubic-bezier({self.x1:g}, {self.y1:g}, {self.x2:g}, {self.y2:g})"

    @property
    def is_linear(self) -> bool:
        """True when the curve is the identity ``y = x``."""
        return self.x1 == self.y1 and self.x2 == self.y2

    def parameter_at(self, x: npt.ArrayLike) -> FloatArray:
        """The Bézier parameter ``t`` with ``x(t) = x``, same shape as ``x`` (clipped to [0, 1]).

        Safeguarded Newton iteration (:func:`_solve_parameter`). For ``x > 0.5`` the mirrored
        curve is solved (``1 − x(1 − s)`` for ``1 − x``, both exact in floating point), so
        that near ``x = 1``, where floats are coarse, ``t`` is as well resolved as near 0.
        """
        target = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
        upper = target > 0.5
        t = _solve_parameter(self.x1, self.x2, np.where(upper, 0.0, target))
        if bool(upper.any()):
            mirrored = _solve_parameter(1.0 - self.x2, 1.0 - self.x1,
                                        np.where(upper, 1.0 - target, 0.0))
            t = np.where(upper, 1.0 - mirrored, t)
        return t

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        """``y`` at ``x`` for ``x`` of any shape (values outside [0, 1] are clipped).

        ``y(0) = 0`` and ``y(1) = 1`` exactly.
        """
        target = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
        if self.is_linear:
            return target.copy()
        y = _coordinate(self.y1, self.y2, self.parameter_at(target))
        y = np.where(target == 0.0, 0.0, y)
        return np.where(target == 1.0, 1.0, y)

    def at(self, x: float) -> float:
        """``y`` at one ``x``."""
        return float(self(np.array([x]))[0])


def _solve_parameter(c1: float, c2: float, target: FloatArray) -> FloatArray:
    """``t`` in [0, 1] with ``_coordinate(c1, c2, t) = target`` (``c1``, ``c2`` in [0, 1]).

    Safeguarded Newton iteration: each step keeps a bracket ``[lo, hi]`` around the root
    and falls back to bisection when the Newton step leaves it or the slope vanishes.
    """
    low = np.zeros_like(target)
    high = np.ones_like(target)
    t = target.copy()
    for _ in range(MAX_ITERATIONS):
        residual = _coordinate(c1, c2, t) - target
        slope = _slope(c1, c2, t)
        # a small residual only pins t down where x(t) is not flat: near an end with
        # c1 = 0 the residual is tiny over a wide range of t
        close = ((np.abs(residual) <= RESIDUAL_TOLERANCE)
                 & (np.abs(residual) <= PARAMETER_TOLERANCE * np.abs(slope)))
        done = close | (high - low <= PARAMETER_TOLERANCE)
        if bool(np.all(done)):
            break
        low = np.where(residual < 0.0, t, low)
        high = np.where(residual > 0.0, t, high)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = t - residual / slope
        inside = (slope > 0.0) & (newton > low) & (newton < high)
        step = np.where(inside, newton, 0.5 * (low + high))
        t = np.where(done, t, step)
    return t


def _coordinate(c1: float, c2: float, t: FloatArray) -> FloatArray:
    """One coordinate of the Bézier (0, c1, c2, 1) at ``t``."""
    s = 1.0 - t
    return 3.0 * s * s * t * c1 + 3.0 * s * t * t * c2 + t * t * t


def _slope(c1: float, c2: float, t: FloatArray) -> FloatArray:
    """Derivative in ``t`` of :func:`_coordinate`."""
    s = 1.0 - t
    return 3.0 * s * s * c1 + 6.0 * s * t * (c2 - c1) + 3.0 * t * t * (1.0 - c2)


LINEAR = Easing(*PRESETS["linear"])


def parse_easing(text: str) -> Easing:
    """Read an easing written as a CSS preset name or ``cubic-bezier(x1, y1, x2, y2)``.

    Case-insensitive; spaces are allowed around the name, the parentheses and the commas.

    Raises:
        ValueError: naming the text and what would be accepted.
    """
    if not isinstance(text, str):
        raise ValueError(f"an easing is text, got {type(text).__name__}; {_HELP}")
    cleaned = text.strip().lower()
    if cleaned in PRESETS:
        return Easing(*PRESETS[cleaned])
    match = _CUBIC_BEZIER.fullmatch(cleaned)
    if match is None:
        raise ValueError(f"unknown easing {text!r}: {_HELP}")
    x1, y1, x2, y2 = (float(group) for group in match.groups())
    try:
        return Easing(x1, y1, x2, y2)
    except ValueError as error:
        raise ValueError(f"easing {text!r}: {error}") from None


def inbetween_count(from_frame: int, to_frame: int) -> int:
    """Inbetweens between keys at ``from_frame`` and ``to_frame``: ``to − from − 1``.

    Raises:
        ValueError: when ``to_frame`` does not come after ``from_frame``.
    """
    if to_frame <= from_frame:
        raise ValueError(f"a span needs increasing frames, got {from_frame} and {to_frame}")
    return to_frame - from_frame - 1


def span_alphas(from_frame: int, to_frame: int,
                easing: Easing = LINEAR) -> tuple[list[int], FloatArray]:
    """Frame numbers ``from_frame … to_frame`` (both keys included) and their α.

    Returns:
        the frame numbers, and α of shape ``(to − from + 1,)``: 0 at the first key, 1 at the
        second, ``easing((f − from)/(to − from))`` between.
    """
    count = inbetween_count(from_frame, to_frame) + 2
    frames = list(range(from_frame, to_frame + 1))
    x = np.arange(count, dtype=np.float64) / (count - 1)
    return frames, easing(x)
