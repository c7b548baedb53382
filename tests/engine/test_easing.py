"""Timing curves: CSS cubic-bezier parsing, presets, and y(x) against independent references."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dilight_review.engine.easing import (
    LINEAR,
    PRESETS,
    Easing,
    inbetween_count,
    parse_easing,
    span_alphas,
)

# The CSS Easing Functions Level 1 definitions of the named easings.
CSS_PRESETS = {
    "linear": (0.0, 0.0, 1.0, 1.0),
    "ease": (0.25, 0.1, 0.25, 1.0),
    "ease-in": (0.42, 0.0, 1.0, 1.0),
    "ease-out": (0.0, 0.0, 0.58, 1.0),
    "ease-in-out": (0.42, 0.0, 0.58, 1.0),
}


def _bezier(c1: Fraction, c2: Fraction, t: Fraction) -> Fraction:
    return 3 * (1 - t) ** 2 * t * c1 + 3 * (1 - t) * t * t * c2 + t ** 3


def _parameter_by_bisection(easing: Easing, target: Fraction) -> Fraction:
    """The t with x(t) = target by bisection in exact rational arithmetic."""
    x1, x2 = Fraction(easing.x1), Fraction(easing.x2)
    low, high = Fraction(0), Fraction(1)
    for _ in range(64):
        middle = (low + high) / 2
        if _bezier(x1, x2, middle) < target:
            low = middle
        else:
            high = middle
        low, high = (Fraction(low.limit_denominator(2 ** 80)),
                     Fraction(high.limit_denominator(2 ** 80)))
    return (low + high) / 2


def bisection_reference(easing: Easing, x: float) -> float:
    """y at x by bisection on x(t) in exact rational arithmetic (no Newton, no rounding)."""
    t = _parameter_by_bisection(easing, Fraction(x))
    return float(_bezier(Fraction(easing.y1), Fraction(easing.y2), t))


def y_band(easing: Easing, x: float, ulps: int = 4) -> tuple[float, float]:
    """The exact range of y over the t whose x(t) lies within ``ulps`` units in the last place
    of ``x``: what a float method can be held to where x(t) is flat (a flat end, or an
    inflection with zero slope), where one rounding of x moves t by far more than 1e-9."""
    spacing = Fraction(np.spacing(max(x, 1e-300)))
    low_x = max(Fraction(0), Fraction(x) - ulps * spacing)
    high_x = min(Fraction(1), Fraction(x) + ulps * spacing)
    y1, y2 = Fraction(easing.y1), Fraction(easing.y2)
    ends = [_parameter_by_bisection(easing, low_x), _parameter_by_bisection(easing, high_x)]
    ts = [ends[0] + (ends[1] - ends[0]) * k / 8 for k in range(9)]
    values = [float(_bezier(y1, y2, t)) for t in ts]
    return min(values), max(values)


def dense_reference(easing: Easing, x: np.ndarray) -> np.ndarray:
    """y at x by interpolating a dense sampling of the curve (brute force)."""
    t = np.linspace(0.0, 1.0, 2_000_001)
    s = 1.0 - t
    xs = 3 * s * s * t * easing.x1 + 3 * s * t * t * easing.x2 + t ** 3
    ys = 3 * s * s * t * easing.y1 + 3 * s * t * t * easing.y2 + t ** 3
    return np.interp(x, xs, ys)


def test_presets_are_the_css_values() -> None:
    assert PRESETS == CSS_PRESETS
    for name, values in CSS_PRESETS.items():
        easing = parse_easing(name)
        assert (easing.x1, easing.y1, easing.x2, easing.y2) == values


@pytest.mark.parametrize("name", sorted(CSS_PRESETS))
def test_presets_match_a_dense_reference(name: str) -> None:
    easing = parse_easing(name)
    x = np.linspace(0.0, 1.0, 101)
    assert np.max(np.abs(easing(x) - dense_reference(easing, x))) < 1e-7
    for value in (0.1, 0.25, 0.5, 0.75, 0.9):
        assert abs(easing.at(value) - bisection_reference(easing, value)) < 1e-9


def test_preset_symmetries() -> None:
    x = np.linspace(0.0, 1.0, 41)
    ease_in, ease_out = parse_easing("ease-in"), parse_easing("ease-out")
    in_out = parse_easing("ease-in-out")
    assert np.allclose(ease_in(x), 1.0 - ease_out(1.0 - x), atol=1e-12)
    assert np.allclose(in_out(x), 1.0 - in_out(1.0 - x), atol=1e-12)
    assert abs(in_out.at(0.5) - 0.5) < 1e-12
    assert np.array_equal(parse_easing("linear")(x), x)


def test_known_value_of_ease() -> None:
    # the value browsers give for CSS `ease` at half time
    easing = parse_easing("ease")
    assert easing.at(0.5) == pytest.approx(0.8024033877399112, abs=1e-9)


@given(st.floats(0.0, 1.0), st.floats(-2.0, 3.0), st.floats(0.0, 1.0), st.floats(-2.0, 3.0),
       st.floats(0.0, 1.0))
@settings(max_examples=200, deadline=None)
def test_any_curve_matches_bisection(x1: float, y1: float, x2: float, y2: float,
                                     x: float) -> None:
    easing = Easing(x1, y1, x2, y2)
    low, high = y_band(easing, x)
    assert low - 1e-9 <= easing.at(x) <= high + 1e-9


@given(st.floats(0.0, 1.0), st.floats(-2.0, 3.0), st.floats(0.0, 1.0), st.floats(-2.0, 3.0))
@settings(max_examples=100, deadline=None)
def test_end_points_are_exact(x1: float, y1: float, x2: float, y2: float) -> None:
    easing = Easing(x1, y1, x2, y2)
    values = easing(np.array([0.0, 1.0]))
    assert values[0] == 0.0 and values[1] == 1.0


def test_vectorised_over_any_shape() -> None:
    easing = parse_easing("ease")
    grid = np.linspace(0.0, 1.0, 12).reshape(3, 4)
    values = easing(grid)
    assert values.shape == (3, 4)
    assert values[1, 2] == easing.at(float(grid[1, 2]))


@pytest.mark.parametrize("text", [
    "cubic-bezier(0.1, 0.2, 0.3, 0.4)",
    "CUBIC-BEZIER(0.1,0.2,0.3,0.4)",
    "  cubic-bezier( .1 , .2 ,  .3,.4 )  ",
    "Cubic-Bezier(1e-1, 2E-1, 0.3, +0.4)",
])
def test_parses_cubic_bezier_loosely(text: str) -> None:
    easing = parse_easing(text)
    assert (easing.x1, easing.y1, easing.x2, easing.y2) == pytest.approx((0.1, 0.2, 0.3, 0.4))


@pytest.mark.parametrize("text", ["EASE-IN", " Ease-Out ", "\tease-in-out\n", "Linear"])
def test_preset_names_are_case_and_space_tolerant(text: str) -> None:
    assert parse_easing(text) == Easing(*CSS_PRESETS[text.strip().lower()])


@pytest.mark.parametrize("text", [
    "ease_in", "easein", "steps(4)", "linear(0, 1)", "cubic-bezier(0.1, 0.2, 0.3)",
    "cubic-bezier(a, b, c, d)", "cubic-bezier(0.1 0.2 0.3 0.4)", "", "bounce",
])
def test_rejects_other_text_clearly(text: str) -> None:
    with pytest.raises(ValueError, match="cubic-bezier"):
        parse_easing(text)


@pytest.mark.parametrize("text", ["cubic-bezier(1.2, 0, 0.5, 1)", "cubic-bezier(0, 0, -0.1, 1)"])
def test_rejects_x_outside_the_unit_interval(text: str) -> None:
    with pytest.raises(ValueError, match=r"x1 and x2 must be in \[0, 1\]"):
        parse_easing(text)


def test_y_may_overshoot() -> None:
    easing = parse_easing("cubic-bezier(0.3, -0.5, 0.7, 1.5)")
    values = easing(np.linspace(0.0, 1.0, 101))
    assert values.min() < 0.0 and values.max() > 1.0


def test_inbetween_count_is_exposure_timing() -> None:
    assert inbetween_count(1, 9) == 7
    assert inbetween_count(4, 5) == 0
    with pytest.raises(ValueError):
        inbetween_count(5, 5)


def test_span_alphas() -> None:
    frames, alphas = span_alphas(1, 5, LINEAR)
    assert frames == [1, 2, 3, 4, 5]
    assert np.allclose(alphas, [0.0, 0.25, 0.5, 0.75, 1.0])
    frames, alphas = span_alphas(10, 14, parse_easing("ease-in"))
    assert alphas[0] == 0.0 and alphas[-1] == 1.0
    assert np.all(np.diff(alphas) > 0)
    assert alphas[2] < 0.5  # ease-in starts slowly
