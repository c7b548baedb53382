"""Strokes as drawn: caps, joins and miter limits read from key files and scene JSON, and an
element's opacity kept apart from its fill and stroke opacities."""

from __future__ import annotations

import pytest
from scene_svg_helpers import drawing

from dilight_review.errors import InputError
from dilight_review.scene.json_format import dumps_scene, loads_scene, scene_from_document
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Region, Scene


def curves_by_id(body: str) -> dict[str, Curve]:
    result = drawing(body)
    return {curve.id: curve for layer in result.layer_keys.values() for curve in layer.curves}


def test_caps_joins_and_miter_limits_are_read_and_inherited():
    curves = curves_by_id(
        '<g stroke-linejoin="bevel" style="stroke-linecap: square">'
        '  <path id="inherits" d="M0,0 L10,10 L20,0" stroke="black" fill="none"/>'
        '  <path id="own" d="M0,0 L10,10 L20,0" stroke="black" fill="none"'
        '        style="stroke-linecap:butt;stroke-linejoin:miter;stroke-miterlimit:7.5"/>'
        '</g>'
        '<path id="plain" d="M0,0 L10,10" stroke="black" fill="none"/>'
        '<path id="clip" d="M0,0 L10,10" stroke="black" stroke-linejoin="miter-clip"/>')
    assert (curves["inherits"].linecap, curves["inherits"].linejoin) == ("square", "bevel")
    own = curves["own"]
    assert (own.linecap, own.linejoin, own.miterlimit) == ("butt", "miter", 7.5)
    # SVG's initial values where the file says nothing
    plain = curves["plain"]
    assert (plain.linecap, plain.linejoin, plain.miterlimit) == ("butt", "miter", 4.0)
    assert curves["clip"].linejoin == "miter"


def test_values_svg_ignores_fall_back_to_the_initial_ones():
    curves = curves_by_id(
        '<path id="p" d="M0,0 L10,10" stroke="black" stroke-linecap="miter"'
        ' stroke-linejoin="sharp" stroke-miterlimit="0.5"/>')
    assert (curves["p"].linecap, curves["p"].linejoin, curves["p"].miterlimit) == (
        "butt", "miter", 4.0)


def test_element_opacity_is_kept_for_the_fill_and_strokes_together():
    result = drawing(
        '<g opacity="0.5"><path id="blob" d="M0,0 L10,0 L10,10 Z M20,0 L30,0 L30,10 Z"'
        ' fill="red" fill-opacity="0.5" stroke="black" opacity="0.8"/></g>')
    layer = next(iter(result.layer_keys.values()))
    region = layer.regions[0]
    assert region.element_opacity == pytest.approx(0.4)
    assert region.opacity == pytest.approx(0.2)  # still the whole opacity of the fill
    assert [curve.element_id for curve in layer.curves] == ["blob", "blob"]
    assert all(curve.element_opacity == pytest.approx(0.4) for curve in layer.curves)
    assert all(curve.opacity == pytest.approx(0.4) for curve in layer.curves)


def old_document() -> dict:
    """A scene file written before strokes had caps and joins."""
    return {
        "format": "dilight-scene", "version": 1, "canvas": {"width": 10, "height": 20},
        "layers": [{"path": "a"}],
        "keys": [{"frame": 1, "layers": [{"path": "a", "curves": [
            {"id": "c", "points": [[0, 0], [1, 1], [2, 2], [3, 3]], "stroke": "#000000",
             "stroke_width": 2, "opacity": 0.5, "closed": False}],
            "regions": [{"id": "r", "contour": ["c"], "fill": "#ff0000", "opacity": 0.5}]}]}],
    }


def test_an_old_scene_file_loads_with_round_caps_and_joins():
    scene = scene_from_document(old_document(), "old.json")
    layer = scene.keys[0].layer("a")
    curve, region = layer.curves[0], layer.regions[0]
    assert (curve.linecap, curve.linejoin, curve.miterlimit) == ("round", "round", 4.0)
    assert (curve.element_id, curve.element_opacity, region.element_opacity) == ("c", 1.0, 1.0)
    assert curve.opacity == 0.5 and region.opacity == 0.5


def test_stroke_styles_survive_a_scene_file_and_old_scenes_write_as_before():
    curve = Curve("c", [[0, 0], [1, 1], [2, 2], [3, 3]], linecap="square", linejoin="miter",
                  miterlimit=9.0, element="shape", element_opacity=0.25, opacity=0.25)
    region = Region("shape", ("c",), "#ff0000", 0.25, element_opacity=0.25)
    scene = Scene(10, 20, layers=(Layer("a", "a"),),
                  keys=(Key(1, layers={"a": LayerKey(curves=(curve,), regions=(region,))}),))
    assert loads_scene(dumps_scene(scene), "new.json") == scene
    old = scene_from_document(old_document(), "old.json")
    assert "linecap" not in dumps_scene(old) and "element" not in dumps_scene(old)


def test_a_bad_cap_in_a_scene_file_names_the_field():
    document = old_document()
    document["keys"][0]["layers"][0]["curves"][0]["linecap"] = "pointy"
    with pytest.raises(InputError) as caught:
        scene_from_document(document, "bad.json")
    assert "bad.json" in str(caught.value) and "linecap" in str(caught.value)
