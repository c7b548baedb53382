"""Every input surface under a fuzzer: command-line options (numbers at the limits, huge
strings), project and scene JSON built from valid documents and the schemas' field names
(deep, wide, wrong types, lone surrogates, huge numbers), and SVG attributes (transforms and
path data with NaN, infinities and huge numbers).

Whatever the input: no traceback, exit status 0 or 2, and on error one line naming the file
or option and the field.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner, Result
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dilight_review.cli import cli
from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene, write_scene_json
from dilight_review.scene.svg import parse_svg

FUZZ = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

#: A tiny shot (10 × 10 canvas, two strokes): options that pass go through quickly.
KEY = ('<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10">'
       '<path id="a" d="M1 1 C2 2 3 3 {x} 4" stroke="#000"/>'
       '<path id="b" d="M5 1 L5 9" stroke="#000"/></svg>')


@pytest.fixture(scope="module")
def shot(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``k.0001.svg``, ``k.0005.svg``, ``k.dilight.json`` and ``k.json`` in a folder."""
    folder = tmp_path_factory.mktemp("fuzz")
    for frame, x in ((1, 4), (5, 6)):
        (folder / f"k.{frame:04d}.svg").write_text(KEY.format(x=x), encoding="utf-8")
    keys = [str(folder / "k.0001.svg"), str(folder / "k.0005.svg")]
    assert run(["init", *keys, "-o", str(folder / "k.dilight.json")]).exit_code == 0
    write_scene_json(load_scene([Path(key) for key in keys]), folder / "k.json")
    return folder


def run(arguments: list[str]) -> Result:
    return CliRunner().invoke(cli, arguments, catch_exceptions=True)


def assert_clean(result: Result, names: tuple[str, ...] = ()) -> None:
    """Exit 0 or 2, no traceback; a refusal is one line naming one of ``names``."""
    exception = result.exception
    assert exception is None or isinstance(exception, SystemExit), repr(exception)
    assert result.exit_code in (0, 2), (result.exit_code, result.output[-2000:])
    assert "Traceback" not in result.output
    if result.exit_code == 2:
        errors = [line for line in result.output.splitlines() if line.startswith("dilight: ")]
        assert len(errors) == 1, result.output[-2000:]
        if names:
            assert any(name in errors[0] for name in names), errors[0]


# Command-line options -----------------------------------------------------------------------

#: Numbers at the limits, written as a user might type them.
LIMIT_NUMBERS = st.one_of(
    st.sampled_from(["0", "-0", "1", "-1", "1e308", "-1e308", "1e309", "inf", "-inf",
                     "Infinity", "nan", "NaN", "1e-320", "0x10", "1_000", "", " ", "16384",
                     "16385", "2147483648", "9" * 4300, "9" * 4301, "9" * 10_000]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10 ** 40), max_value=10 ** 40).map(str),
    st.integers(min_value=1, max_value=20_000).map(lambda n: "9" * n),
)
HUGE_TEXT = st.one_of(st.text(max_size=40),
                      st.integers(min_value=1, max_value=200_000).map(lambda n: "x" * n))
FRAME_SPECS = st.one_of(
    LIMIT_NUMBERS,
    st.lists(st.one_of(LIMIT_NUMBERS, st.tuples(LIMIT_NUMBERS, LIMIT_NUMBERS).map("-".join)),
             min_size=1, max_size=4).map(",".join),
)


@FUZZ
@given(option=st.sampled_from(["--scale", "--width", "--jobs", "--max-frames", "--frames",
                               "--background", "--depth"]),
       value=st.one_of(LIMIT_NUMBERS, FRAME_SPECS, HUGE_TEXT))
def test_export_options(shot: Path, option: str, value: str) -> None:
    """Aimed at the key file itself, a valid option set ends in the guard's refusal before
    any frame is drawn; an invalid one is refused in one line naming the option."""
    result = run(["export", str(shot / "k.dilight.json"), "--png", str(shot / "k.0001.svg"),
                  "--frames", "1", option, value])
    assert_clean(result, (option, "input of the shot", "--frames"))
    assert result.exit_code == 2


@FUZZ
@given(threshold=LIMIT_NUMBERS, layer=st.one_of(st.none(), HUGE_TEXT))
def test_match_options(shot: Path, threshold: str, layer: str | None) -> None:
    arguments = ["match", str(shot / "k.dilight.json"), "--threshold", threshold]
    if layer is not None:
        arguments += ["--layer", layer]
    assert_clean(run(arguments), ("--threshold", "--layer"))


@FUZZ
@given(pair=LIMIT_NUMBERS, pattern=HUGE_TEXT)
def test_lighttable_and_pattern_options(shot: Path, pair: str, pattern: str) -> None:
    assert_clean(run(["lighttable", str(shot / "k.dilight.json"), "--pair", pair, "-o",
                      str(shot / "k.0005.svg")]), ("--pair", "input of the shot"))
    assert_clean(run(["export", str(shot / "k.dilight.json"), "--svg", pattern or " ",
                      "--frames", "1-2", "--max-frames", "1"]),
                 ("pattern", "--frames", "--max-frames", "frame number", "brace", "%"))


# Project and scene JSON ---------------------------------------------------------------------

#: Any JSON value: wrong types, huge and tiny numbers, strings with lone surrogates and
#: controls, wide lists and objects.
JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(min_value=-(10 ** 30), max_value=10 ** 30),
              st.floats(allow_nan=False, allow_infinity=False),
              st.text(max_size=20),
              st.sampled_from(["\ud800", "\udfff\ud800", "\x1b[2J", "[/]", "x" * 5000])),
    lambda inner: st.one_of(st.lists(inner, max_size=6),
                            st.dictionaries(st.text(max_size=8), inner, max_size=6)),
    max_leaves=30,
)


def deep(levels: int, kind: str) -> Any:
    """A value nested ``levels`` deep, built without recursion."""
    value: Any = 0
    for _ in range(levels):
        value = [value] if kind == "list" else {"a": value}
    return value


SHAPES = st.one_of(JSON_VALUES,
                   st.builds(deep, st.integers(min_value=1, max_value=5000),
                             st.sampled_from(["list", "dict"])),
                   st.integers(min_value=0, max_value=50_000).map(lambda n: [0] * n))


def schema_fields(name: str) -> list[str]:
    """The field names a schema knows, at any depth: the fuzzer writes into them."""
    text = resources.files("dilight_review.schemas").joinpath(name).read_text("utf-8")
    found: set[str] = set()
    stack: list[Any] = [json.loads(text)]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            found.update(node.get("properties", {}))
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    return sorted(found)


def containers(document: Any) -> list[Any]:
    """Every object and array in a document, outermost first."""
    found, stack = [], [document]
    while stack:
        node = stack.pop()
        if isinstance(node, (dict, list)):
            found.append(node)
            stack.extend(node.values() if isinstance(node, dict) else node)
    return found


def mutate(document: Any, where: int, field: str, value: Any) -> Any:
    """``document`` with one object's ``field`` (or one array's item) set to ``value``."""
    target = containers(document)[where % len(containers(document))]
    if isinstance(target, dict):
        target[field] = value
    elif target:
        target[where % len(target)] = value
    else:
        target.append(value)
    return document


def fuzz_file(shot: Path, name: str, schema: str) -> Callable[..., None]:
    fields = schema_fields(schema)
    base = (shot / name).read_text(encoding="utf-8")

    @FUZZ
    @given(where=st.integers(min_value=0, max_value=10_000), field=st.sampled_from(fields),
           value=SHAPES, data=st.data())
    def check(where: int, field: str, value: Any, data: st.DataObject) -> None:
        document = mutate(json.loads(base), where, field, value)
        target = shot / f"fuzzed-{name}"
        target.write_text(json.dumps(document), encoding="utf-8")
        command = data.draw(st.sampled_from(["info", "match"]))
        assert_clean(run([command, str(target)]), (target.name,))

    return check


def test_project_files(shot: Path) -> None:
    fuzz_file(shot, "k.dilight.json", "project.schema.json")()


def test_scene_files(shot: Path) -> None:
    fuzz_file(shot, "k.json", "scene.schema.json")()


# SVG attributes -----------------------------------------------------------------------------

SVG_NUMBERS = st.one_of(
    st.sampled_from(["NaN", "nan", "inf", "-inf", "Infinity", "1e999", "-1e999", "1e308",
                     "1e9", "1.0000001e9", "1e-400", "0", "-0", "+.5e-3", "9" * 400, ""]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)
TRANSFORMS = st.one_of(
    st.tuples(st.sampled_from(["matrix", "translate", "scale", "rotate", "skewX", "skewY",
                               "bogus"]),
              st.lists(SVG_NUMBERS, max_size=7)).map(lambda f: f"{f[0]}({' '.join(f[1])})"),
    st.text(alphabet="()0123456789.,-e naiNf", max_size=60),
)


#: Where each fuzzed attribute goes: on the root, or on a drawn element inside a
#: transformed group.
ELEMENTS = {
    "points": '<polyline id="p" points="{v}" stroke="#000"/>',
    "x1": '<line id="p" x1="{v}" y1="0" x2="5" y2="5" stroke="#000"/>',
    "cx": '<circle id="p" cx="{v}" cy="1" r="2" stroke="#000"/>',
    "r": '<circle id="p" cx="1" cy="1" r="{v}" stroke="#000"/>',
    "d": '<path id="p" d="M0 0 L{v}" stroke="#000"/>',
    "stroke-width": '<path id="p" d="M0 0 L1 1" stroke="#000" stroke-width="{v}"/>',
    "opacity": '<path id="p" d="M0 0 L1 1" stroke="#000" opacity="{v}"/>',
    "transform": '<path id="p" d="M0 0 L1 1" stroke="#000" transform="{v}"/>',
}
ROOT_ATTRIBUTES = ("width", "height", "viewBox")


def svg_document(attribute: str, value: str, transform: str) -> bytes:
    root = f' {attribute}="{value}"' if attribute in ROOT_ATTRIBUTES else ""
    element = ELEMENTS.get(attribute, ELEMENTS["d"].format(v="1 1")).format(v=value)
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"{root}>'
            f'<g id="g" transform="{transform}">{element}</g></svg>').encode()


@settings(max_examples=300, deadline=None, derandomize=True)
@given(attribute=st.sampled_from([*ELEMENTS, *ROOT_ATTRIBUTES]),
       numbers=st.lists(SVG_NUMBERS, min_size=1, max_size=6), transform=TRANSFORMS)
def test_svg_attributes(attribute: str, numbers: list[str], transform: str) -> None:
    value = " ".join(numbers)
    try:
        drawing = parse_svg(svg_document(attribute, value, transform), "k.svg")
    except InputError as error:
        line = error.one_line()
        assert "\n" not in line and line.startswith("k.svg")
        assert error.where or "canvas" in line or "width" in line or "height" in line, line
        return
    for layer in drawing.layer_keys.values():
        for curve in (*layer.curves, *layer.guides):
            assert abs(curve.points).max() <= 1e9
