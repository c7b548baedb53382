"""SVG import under random input: random path data and random bytes either load into valid
curves or are refused with an InputError; nothing else escapes."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scene_svg_helpers import SVG_OPEN

from dilight_review.errors import InputError
from dilight_review.scene.svg import MAX_COORDINATE, parse_svg

ARGUMENT_COUNTS = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7, "Z": 0}

numbers = st.one_of(
    st.floats(min_value=-1e4, max_value=1e4, allow_nan=False, allow_infinity=False),
    st.integers(min_value=-1000, max_value=1000),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0, 0.0, 1e-300, -0.0, 5e5, 1e308, -1e308, 5e-324]),
)


@st.composite
def path_data(draw: st.DrawFn) -> str:
    """Path data built from every command, absolute and relative, with sometimes wrong
    argument counts and arc flags."""
    parts = []
    for _ in range(draw(st.integers(min_value=0, max_value=12))):
        letter = draw(st.sampled_from(sorted(ARGUMENT_COUNTS)))
        command = letter.lower() if draw(st.booleans()) else letter
        count = ARGUMENT_COUNTS[letter] + draw(st.sampled_from([0, 0, 0, 0, -1, 1]))
        arguments = [repr(float(draw(numbers))) for _ in range(max(0, count))]
        if draw(st.integers(min_value=0, max_value=20)) == 0:
            arguments.append(draw(st.sampled_from(["1e400", "-1e999", "nan", "inf", "1e", "."])))
        if letter == "A" and len(arguments) >= 5:
            arguments[3] = draw(st.sampled_from(["0", "1"]))
            arguments[4] = draw(st.sampled_from(["0", "1"]))
        separator = draw(st.sampled_from([" ", ",", "  ", "\n"]))
        parts.append(command + separator.join(arguments))
    start = draw(st.sampled_from(["M 1 2 ", "m -3,4 ", "M", ""]))
    return start + " ".join(parts)


def check_drawing(data: bytes) -> None:
    try:
        key = parse_svg(data, "fuzz.svg")
    except InputError as error:
        assert "\n" not in str(error)
        assert str(error).startswith("fuzz.svg")
        return
    for layer_key in key.layer_keys.values():
        for curve in (*layer_key.curves, *layer_key.guides):
            points = curve.points
            assert points.dtype == np.float64 and points.ndim == 2 and points.shape[1] == 2
            assert points.shape[0] >= 4 and (points.shape[0] - 1) % 3 == 0
            assert np.all(np.isfinite(points))
            assert np.max(np.abs(points)) <= MAX_COORDINATE
            assert np.isfinite(curve.stroke_width) and 0.0 <= curve.opacity <= 1.0
        curve_ids = {curve.id for curve in layer_key.curves}
        for region in layer_key.regions:
            assert set(region.contour) <= curve_ids


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path_data(), st.sampled_from(["", 'transform="rotate(33) scale(1e-3 7)"',
                                     'transform="skewX(80)"', 'fill="none"']))
def test_random_path_data_loads_into_valid_curves_or_is_refused(d: str, attributes: str):
    text = f'{SVG_OPEN}width="100" height="100"><path d="{d}" stroke="#000" {attributes}/></svg>'
    check_drawing(text.encode("utf-8"))


@st.composite
def shape_element(draw: st.DrawFn) -> str:
    """A basic shape with random (sometimes huge or odd) attribute values and transform."""

    def value() -> str:
        return draw(st.one_of(numbers.map(lambda number: repr(float(number))),
                              st.sampled_from(["1e400", "-5", "50%", "3mm", "auto", "", "x"])))

    tag, names = draw(st.sampled_from([
        ("rect", ("x", "y", "width", "height", "rx", "ry")), ("circle", ("cx", "cy", "r")),
        ("ellipse", ("cx", "cy", "rx", "ry")), ("line", ("x1", "y1", "x2", "y2")),
    ]))
    attributes = " ".join(f'{name}="{value()}"' for name in names)
    function = draw(st.sampled_from(["rotate", "scale", "skewX", "skewY", "translate",
                                     "matrix"]))
    arguments = " ".join(value() for _ in range(6 if function == "matrix" else 2))
    return f'<{tag} {attributes} transform="{function}({arguments})" stroke="#000"/>'


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(shape_element(), st.sampled_from(['viewBox="0 0 10 10"', 'width="1e-3mm" height="5"',
                                         'width="50%"', ""]))
def test_random_shapes_and_transforms_load_or_are_refused(element: str, size: str):
    check_drawing(f"{SVG_OPEN}{size}>{element}</svg>".encode())


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_random_bytes_are_refused_cleanly(junk: bytes):
    check_drawing(junk)


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet='<>/="\' svgpathdMLZ0123456789.-e&;![]{}#:', max_size=300))
def test_random_markup_is_refused_or_loaded(text: str):
    check_drawing(f"{SVG_OPEN}>{text}</svg>".encode())
