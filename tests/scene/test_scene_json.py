"""The JSON scene format: lossless round trip from SVG, defaults, and refusals that name the
field path (docs/format.md, "JSON scene format")."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest
from scene_svg_helpers import svg

from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene, read_scene_json, write_scene_json
from dilight_review.scene.json_format import (
    SCENE_FORMAT,
    SCENE_VERSION,
    dumps_scene,
    loads_scene,
    scene_from_document,
    scene_to_document,
)
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Region, Scene
from dilight_review.scene.validation import validate_document

DOCS = Path(__file__).resolve().parents[2] / "docs" / "format.md"

KEY_BODY = """
<g inkscape:groupmode="layer" inkscape:label="body" transform="rotate(17.3) scale(1.1)">
  <g inkscape:groupmode="layer" inkscape:label="guides">
    <path id="spine" d="M 10.1 10.7 Q 33.3 1e-3 10 90.123456789" stroke="red" fill="none"/>
  </g>
  <ellipse id="pivot" cx="10.3" cy="50.9" rx="2" ry="1"/>
  <path id="torso" inkscape:label="Torso (front)"
        d="M 0 0 C 10 0 20 10 20 20 A 7 3 11 0 1 40 41 Z M 5 5 L 6 6"
        stroke="#123456" stroke-width="0.7" stroke-opacity="0.3" fill="#fedcba"
        fill-rule="evenodd"/>
  <g inkscape:groupmode="layer" inkscape:label="arm" style="display:none">
    <circle cx="1" cy="2" r="3" fill="blue" opacity="0.37"/>
  </g>
</g>
"""


def sample_scene(tmp_path: Path) -> Scene:
    for frame, shift in ((1, 0.0), (7, 3.7)):
        body = KEY_BODY.replace('cx="10.3"', f'cx="{10.3 + shift!r}"')
        (tmp_path / f"walk.{frame:04d}.svg").write_text(
            svg(body, 'width="210mm" height="297mm" viewBox="0 0 210 297"'), encoding="utf-8")
    return load_scene([tmp_path / "walk.0001.svg", tmp_path / "walk.0007.svg"], fps=12.5)


def assert_bit_identical(left: Scene, right: Scene) -> None:
    assert left == right
    for key_a, key_b in zip(left.keys, right.keys, strict=True):
        for path, layer_a in key_a.layers.items():
            layer_b = key_b.layers[path]
            for curve_a, curve_b in zip((*layer_a.guides, *layer_a.curves),
                                        (*layer_b.guides, *layer_b.curves), strict=True):
                assert curve_a.points.tobytes() == curve_b.points.tobytes()
                assert curve_a.stroke_width == curve_b.stroke_width
                assert curve_a.opacity == curve_b.opacity


def test_svg_to_json_to_scene_is_lossless(tmp_path: Path):
    scene = sample_scene(tmp_path)
    assert [key.frame for key in scene.keys] == [1, 7]
    assert scene.keys[0].layer("body").pivot != scene.keys[1].layer("body").pivot
    target = tmp_path / "shot.json"
    write_scene_json(scene, target)
    back = read_scene_json(target)
    assert_bit_identical(scene, back)
    assert {curve.label for curve in back.keys[0].layer("body").curves} == {"Torso (front)"}
    assert back.layer("body/arm").hidden
    assert load_scene([target]) == scene


def test_written_json_is_valid_readable_text(tmp_path: Path):
    scene = sample_scene(tmp_path)
    text = dumps_scene(scene)
    document = json.loads(text)
    assert document["format"] == SCENE_FORMAT and document["version"] == SCENE_VERSION
    assert document == scene_to_document(scene)
    assert text.endswith("\n") and "NaN" not in text
    # points stay on one line each curve: the file grows with the curves, not their numbers
    curves = sum(len(content.curves) + len(content.guides) for key in scene.keys
                 for content in key.layers.values())
    point_lines = [line for line in text.splitlines() if '"points"' in line]
    assert len(point_lines) == curves
    assert all(line.rstrip().endswith("]],") or line.rstrip().endswith("]]")
               for line in point_lines)


def test_write_is_atomic_and_replaces_the_file(tmp_path: Path):
    scene = sample_scene(tmp_path)
    target = tmp_path / "shot.json"
    target.write_text("old", encoding="utf-8")
    write_scene_json(scene, target)
    assert read_scene_json(target) == scene
    assert sorted(path.name for path in tmp_path.iterdir() if path.name.startswith(".")) == []


def test_documented_example_is_a_valid_scene():
    text = DOCS.read_text(encoding="utf-8")
    block = re.search(r"```json\n(.*?)```", text, re.DOTALL)
    assert block is not None
    scene = loads_scene(block.group(1), "format.md")
    assert [key.frame for key in scene.keys] == [1, 9]
    first = scene.keys[0].layer("arm")
    assert first.pivot == (100.0, 100.0) and first.regions[0].contour == ("box",)
    second = scene.keys[1].layer("arm").curves[0]
    assert (second.stroke, second.stroke_width, second.opacity) == ("#000000", 1.0, 1.0)
    assert scene.keys[1].source == "format.md"


def minimal() -> dict:
    return {
        "format": "dilight-scene", "version": 1, "canvas": {"width": 10, "height": 20},
        "layers": [{"path": "a"}, {"path": "a/b"}],
        "keys": [
            {"frame": 5, "layers": [{"path": "a/b", "curves": [
                {"id": "c", "points": [[0, 0], [1, 1], [2, 2], [3, 3]]}]}]},
            {"frame": 2, "layers": [{"path": "a", "regions": [], "z": 3}]},
        ],
    }


def test_defaults_and_frame_order():
    scene = scene_from_document(minimal(), "min.json")
    assert scene.fps == 24.0 and (scene.width, scene.height) == (10.0, 20.0)
    assert scene.layers == (Layer("a", "a", None, False), Layer("a/b", "b", "a", False))
    assert [key.frame for key in scene.keys] == [2, 5]
    assert scene.keys[0].layer("a").z == 3.0
    curve = scene.keys[1].layer("a/b").curves[0]
    assert curve == Curve("c", np.array([[0, 0], [1, 1], [2, 2], [3, 3]], dtype=float))


def broken(change) -> dict:
    document = minimal()
    change(document)
    return document


@pytest.mark.parametrize(("change", "where", "problem"), [
    (lambda d: d.update(version=2), "version", "version 2 is not supported"),
    (lambda d: d.update(format="svg"), "format", "not a DiLight scene"),
    (lambda d: d.pop("canvas"), "(document)", "'canvas' is a required property"),
    (lambda d: d["keys"][0].pop("frame"), "keys[0]", "'frame' is a required property"),
    (lambda d: d["keys"][0]["layers"][0]["curves"][0].update(points="0 0 1 1"),
     "keys[0].layers[0].curves[0].points", "expected a non-empty array of [x, y] points"),
    (lambda d: d["keys"][0]["layers"][0]["curves"][0]["points"][1].__setitem__(0, True),
     "keys[0].layers[0].curves[0].points[1]", "is not a point [x, y] of two numbers"),
    (lambda d: d["keys"][0]["layers"][0]["curves"][0]["points"][2].append(5),
     "keys[0].layers[0].curves[0].points[2]", "is not a point [x, y] of two numbers"),
    (lambda d: d["keys"][0]["layers"][0]["curves"][0]["points"][3].__setitem__(0, 10**400),
     "keys[0].layers[0].curves[0].points[3][0]", "is beyond ±1e+09"),
    (lambda d: d["keys"][0]["layers"][0]["curves"][0]["points"][3].__setitem__(1, -2e9),
     "keys[0].layers[0].curves[0].points[3][1]", "is beyond ±1e+09"),
    (lambda d: d["keys"][0]["layers"][0]["curves"][0].pop("id"),
     "keys[0].layers[0].curves[0]", "'id' is a required property"),
    (lambda d: d["keys"][0]["layers"][0]["curves"][0].update(stroke="red"),
     "keys[0].layers[0].curves[0].stroke", "is not valid"),
    (lambda d: d["keys"][1].update(frame="2"), "keys[1].frame", "is not of type 'integer'"),
    (lambda d: d["canvas"].update(width=0), "canvas.width", "less than or equal to the minimum"),
    (lambda d: d["keys"][0]["layers"][0]["curves"][0]["points"].pop(),
     "keys[0].layers[0].curves[0].points", "a curve needs 3n+1 control points, got 3"),
    (lambda d: d["keys"][1].update(frame=5), "keys[1].frame", "frame 5 is also the frame of "
                                                              "keys[0]"),
    (lambda d: d["keys"][1]["layers"][0].update(path="zz"), "keys[1].layers[0].path",
     "no layer 'zz'"),
    (lambda d: d["keys"][1]["layers"][0].update(regions=[{"id": "r", "contour": ["nope"]}]),
     "keys[1].layers[0].regions[0].contour[0]", "no curve of this layer and key"),
    (lambda d: d["layers"].reverse(), "layers[0].path", "parent layer 'a' must be listed before"),
    (lambda d: d["layers"][1].update(name="c"), "layers[1].name", "not the last part"),
    (lambda d: d["layers"][1].update(parent=None), "layers[1].parent", "the parent of 'a/b'"),
    (lambda d: d["layers"].append({"path": "a"}), "layers[2].path", "listed twice"),
    (lambda d: d["keys"][0]["layers"][0]["curves"].append(
        copy.deepcopy(d["keys"][0]["layers"][0]["curves"][0])),
     "keys[0].layers[0].curves[1].id", "used twice"),
    (lambda d: d["layers"].append({"path": "x//y"}), "layers[2].path", "does not match"),
    (lambda d: d.update(extra=1), "(document)", "Additional properties"),
])
def test_invalid_documents_name_the_field(change, where, problem):
    with pytest.raises(InputError) as caught:
        scene_from_document(broken(change), "bad.json")
    error = caught.value
    assert (error.source, error.where) == ("bad.json", where)
    assert problem in error.problem
    assert str(error).count("\n") == 0


@pytest.mark.parametrize(("text", "problem"), [
    ("", "the file is empty"),
    ("[1, 2", "not valid JSON"),
    ('{"format": NaN}', "NaN is not a number JSON allows"),
    ("[]", "a scene is a JSON object"),
    (b'{"format": "dilight-scene", "\xff": 1}', "not UTF-8"),
])
def test_text_that_is_not_a_scene_is_refused(text, problem):
    with pytest.raises(InputError, match=re.escape(problem)):
        loads_scene(text, "bad.json")


@pytest.mark.parametrize("points", [
    "0 0 1 1", [], [[0, True]], [[0, "1"]], [[0, 0, 0]], [[0, 2e9]], [[0, None]],
])
def test_the_schema_itself_refuses_what_the_fast_point_check_refuses(points):
    document = minimal()
    document["keys"][0]["layers"][0]["curves"][0]["points"] = points
    with pytest.raises(InputError) as caught:
        validate_document(document, "scene.schema.json", "bad.json")
    assert caught.value.where.startswith("keys[0].layers[0].curves[0].points")
    with pytest.raises(InputError) as fast:
        scene_from_document(document, "bad.json")
    assert fast.value.where.startswith("keys[0].layers[0].curves[0].points")


def test_huge_number_is_refused_by_range():
    document = minimal()
    text = json.dumps(document).replace('[3, 3]', '[3, 1e400]')
    with pytest.raises(InputError) as caught:
        loads_scene(text, "bad.json")
    assert caught.value.where == "keys[0].layers[0].curves[0].points[3][1]"


def test_scene_with_all_model_fields_round_trips_through_the_document():
    curve = Curve("k", np.array([[0.1, 0.2]] * 4), None, 0.0, 0.0, True)
    scene = Scene(640.0, 480.0, 30.0, (Layer("x", "x", None, True),), (
        Key(3, "a.svg", {"x": LayerKey((curve,), (curve,), (Region("k", ("k",), "#0a0b0c", 0.5,
                                                                       "evenodd"),),
                                      (1.5, -2.5), -4.0, True)}),))
    assert loads_scene(dumps_scene(scene)) == scene
