"""Hostile and broken key-frame files: each is refused with a one-line InputError, quickly,
without reading other files, and nothing else escapes load_scene."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from dilight_review.errors import InputError
from dilight_review.scene import svg_css, svg_xml
from dilight_review.scene.io import load_scene

SVG = 'xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink"'
FAST = 10.0  # seconds: hostile input must be refused before a user would call it a hang


def refused(tmp_path: Path, name: str, data: bytes | str) -> InputError:
    """Load ``data`` as file ``name``; return the InputError, failing on anything else."""
    path = tmp_path / name
    path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    started = time.perf_counter()
    with pytest.raises(InputError) as caught:
        load_scene([path])
    assert time.perf_counter() - started < FAST
    message = str(caught.value)
    assert message.startswith(str(path)) and "\n" not in message
    return caught.value


def test_billion_laughs_is_refused(tmp_path: Path):
    entities = "".join(f'<!ENTITY lol{i} "{f"&lol{i - 1};" * 10}">' for i in range(1, 10))
    text = (f'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY lol0 "lol">{entities}]>'
            f'<svg {SVG}><text>&lol9;</text></svg>')
    error = refused(tmp_path, "laughs.svg", text)
    assert "entity" in error.problem


def test_external_entity_is_refused_without_reading_the_file(tmp_path: Path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT", encoding="utf-8")
    text = (f'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY xxe SYSTEM "{secret.as_uri()}">]>'
            f'<svg {SVG}><path id="&xxe;" d="M0 0 L1 1" stroke="#000"/></svg>')
    error = refused(tmp_path, "xxe.svg", text)
    assert "TOP-SECRET-CONTENT" not in str(error)
    assert "entity" in error.problem


def test_parameter_entity_and_external_dtd_subset_are_refused(tmp_path: Path):
    dtd = tmp_path / "evil.dtd"
    dtd.write_text('<!ENTITY leak "LEAKED">', encoding="utf-8")
    text = (f'<!DOCTYPE svg [<!ENTITY % remote SYSTEM "{dtd.as_uri()}"> %remote;]>'
            f"<svg {SVG}><text>&leak;</text></svg>")
    error = refused(tmp_path, "param.svg", text)
    assert "LEAKED" not in str(error)


def test_doctype_without_entities_is_accepted(tmp_path: Path):
    path = tmp_path / "doctype.svg"
    path.write_text('<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" '
                    '"http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd">'
                    f'<svg {SVG}><path d="M0 0 L1 1" stroke="#000"/></svg>', encoding="utf-8")
    assert len(load_scene([path]).keys[0].layer("drawing").curves) == 1


def test_xinclude_is_refused(tmp_path: Path):
    secret = tmp_path / "other.svg"
    secret.write_text("INCLUDED", encoding="utf-8")
    text = (f'<svg {SVG} xmlns:xi="http://www.w3.org/2001/XInclude">'
            f'<xi:include href="{secret.as_uri()}" parse="text"/></svg>')
    error = refused(tmp_path, "xinclude.svg", text)
    assert "XInclude" in error.problem and "INCLUDED" not in str(error)


def test_ten_thousand_nested_groups_give_a_clear_error(tmp_path: Path):
    depth = 10_000
    text = f"<svg {SVG}>" + "<g>" * depth + '<path d="M0 0 L1 1"/>' + "</g>" * depth + "</svg>"
    error = refused(tmp_path, "deep.svg", text)
    assert f"deeper than {svg_xml.MAX_NESTING_DEPTH} levels" in error.problem


def test_use_chains_deeper_than_the_limit_are_refused(tmp_path: Path):
    links = "".join(f'<g id="g{i}"><use href="#g{i - 1}"/></g>' for i in range(1, 400))
    text = f'<svg {SVG}><defs><g id="g0"><path d="M0 0 L1 1"/></g>{links}</defs>' \
           f'<use href="#g399"/></svg>'
    error = refused(tmp_path, "chain.svg", text)
    assert "once <use> references are expanded" in error.problem


def test_exponential_use_expansion_is_refused(tmp_path: Path):
    levels = ['<path id="l0" d="M0 0 L1 1" stroke="#000"/>']
    for level in range(1, 12):
        uses = "".join(f'<use xlink:href="#l{level - 1}"/>' for _ in range(10))
        levels.append(f'<g id="l{level}">{uses}</g>')
    text = f"<svg {SVG}><defs>{''.join(levels)}</defs><use href=\"#l11\"/></svg>"
    error = refused(tmp_path, "bomb.svg", text)
    assert "elements once <use> references are expanded" in error.problem


def test_use_cycle_is_refused(tmp_path: Path):
    text = f'<svg {SVG}><g id="a"><use href="#b"/></g><g id="b"><use href="#a"/></g></svg>'
    error = refused(tmp_path, "cycle.svg", text)
    assert "reference cycle" in error.problem


@pytest.mark.parametrize("element", [
    '<path id="bad" d="M 0 0 L 1e400 3" stroke="#000"/>',
    '<path id="bad" d="M 0 0 L 5e9 3" stroke="#000"/>',
    '<circle id="bad" cx="NaN" r="3"/>',
    '<circle id="bad" cx="inf" r="3"/>',
    '<rect id="bad" width="1e400" height="3"/>',
    '<path id="bad" d="M 0 0 L 1 1" transform="scale(1e300)" stroke="#000"/>',
    '<path id="bad" d="M 0 0 L 1 1" transform="matrix(1 0 0 1 1e400 0)" stroke="#000"/>',
    '<path id="bad" d="M 0 0 L 1 1" stroke-width="1e400" stroke="#000"/>',
    '<g id="bad" transform="scale(1e200)"><path d="M 0 0 L 1 1e200" stroke="#000"/></g>',
])
def test_non_finite_and_huge_numbers_name_the_element(tmp_path: Path, element: str):
    error = refused(tmp_path, "numbers.svg", f"<svg {SVG}>{element}</svg>")
    assert "#bad" in error.where or error.where.startswith("path[")


def test_file_over_the_size_limit_is_refused_before_reading(tmp_path: Path):
    path = tmp_path / "huge.svg"
    with open(path, "wb") as handle:  # sparse: no time or disk spent
        handle.truncate(svg_xml.MAX_SVG_BYTES + 1)
    started = time.perf_counter()
    with pytest.raises(InputError, match="the limit is"):
        load_scene([path])
    assert time.perf_counter() - started < 1.0


def test_path_data_over_its_limit_is_refused(tmp_path: Path):
    data = "M0 0" + " L1 1" * (svg_xml.MAX_PATH_DATA_CHARS // 5 + 1)
    error = refused(tmp_path, "long.svg", f'<svg {SVG}><path id="p" d="{data}"/></svg>')
    assert error.where == "path#p" and "longer than" in error.problem


@pytest.mark.parametrize(("data", "problem"), [
    (b"", "empty"),
    (b"  \n\t ", "empty"),
    (f'<svg {SVG}><path d="M0 0 L1 1"'.encode(), "not well-formed XML"),
    (f"<svg {SVG}><g><path/></g>".encode(), "not well-formed XML"),
    (b"\x00\x01\x02\xff\xfe binary \x89PNG\r\n\x1a\n", "not well-formed XML"),
    (f"<svg {SVG}><title>caf\xe9</title></svg>".encode("latin-1"), "not well-formed XML"),
    (b'<?xml version="1.0" encoding="no-such-encoding"?><svg/>', "unknown encoding"),
    (b"<html><body/></html>", "not an SVG drawing: the root element is <html>"),
    (f"<svg {SVG}>&undefined;</svg>".encode(), "undefined entity"),
    (b"<svg xmlns='http://www.w3.org/2000/svg'><x:y/></svg>", "unbound prefix"),
])
def test_broken_files_are_refused(tmp_path: Path, data: bytes, problem: str):
    error = refused(tmp_path, "broken.svg", data)
    assert problem in error.problem


def test_declared_legacy_encoding_is_read(tmp_path: Path):
    path = tmp_path / "cp1251.svg"
    path.write_bytes(f'<?xml version="1.0" encoding="windows-1251"?><svg {SVG}>'
                     '<g id="\u0440\u0443\u043a\u0430"><path d="M0 0 L1 1" stroke="#000"/></g>'
                     "</svg>".encode("cp1251"))
    assert [layer.path for layer in load_scene([path]).layers] == ["\u0440\u0443\u043a\u0430"]


@pytest.mark.parametrize("style", [
    "a{" * 50_000,
    "a" * 200_000 + "{}",
    "." + "x" * 100_000 + "{fill:red",
    "@media screen {" * 20_000,
    "/*" + "*" * 100_000,
])
def test_pathological_stylesheets_are_read_in_linear_time(tmp_path: Path, style: str):
    path = tmp_path / "css.svg"
    path.write_text(f'<svg {SVG}><style>{style}</style><path d="M0 0 L1 1" stroke="#000"/>'
                    "</svg>", encoding="utf-8")
    started = time.perf_counter()
    scene = load_scene([path])
    assert time.perf_counter() - started < FAST
    assert len(scene.keys[0].layer("drawing").curves) == 1


def test_too_many_css_rules_are_refused(tmp_path: Path):
    rules = "".join(f".c{i}{{fill:red}}" for i in range(svg_css.MAX_CSS_RULES + 1))
    error = refused(tmp_path, "rules.svg", f"<svg {SVG}><style>{rules}</style></svg>")
    assert "rules" in error.problem


@pytest.mark.parametrize(("transform", "problem"), [
    ("translate(" * 300 + "1" + ")" * 300, "unbalanced parentheses"),
    ("translate(1" + " 1" * 5000 + ")", "longer than"),
])
def test_transforms_that_would_cost_quadratic_time_are_refused(tmp_path: Path, transform: str,
                                                               problem: str):
    error = refused(tmp_path, "transform.svg",
                    f'<svg {SVG}><path id="t" d="M0 0 L1 1" transform="{transform}"/></svg>')
    assert error.where == "path#t" and problem in error.problem


@pytest.mark.parametrize(("document", "where"), [
    ({"format": "dilight-scene", "version": 99}, "version"),
    ({"format": "dilight-scene", "version": 1, "canvas": {"width": 1, "height": 1},
      "layers": [], "keys": [{"frame": 1}]}, "keys[0]"),
    ({"format": "dilight-scene", "version": 1, "canvas": {"width": 1, "height": 1},
      "layers": [{"path": 7}], "keys": []}, "layers[0].path"),
])
def test_hostile_json_scenes_name_the_field(tmp_path: Path, document: dict, where: str):
    error = refused(tmp_path, "scene.json", json.dumps(document))
    assert error.where == where


def test_deeply_nested_json_is_refused(tmp_path: Path):
    error = refused(tmp_path, "deep.json", "[" * 100_000 + "]" * 100_000)
    assert "JSON" in error.problem
