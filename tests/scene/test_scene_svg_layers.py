"""SVG import: layers, sub-layers, guides, pivots, hidden state, names and curve ids
(docs/format.md, "SVG conventions")."""

from __future__ import annotations

import pytest
from scene_svg_helpers import drawing

from dilight_review.errors import InputError

INKSCAPE_KEY = """
<style>.off { display: none }</style>
<g inkscape:groupmode="layer" inkscape:label="body" id="layer1">
  <g inkscape:groupmode="layer" inkscape:label="Guides" id="layer2">
    <path id="spine" d="M 10 10 L 10 90" stroke="red" fill="none"/>
    <path id="hip" d="M 0 50 L 20 50" stroke="red" fill="none" style="display:none"/>
  </g>
  <path id="torso" d="M 0 0 C 10 0 20 10 20 20" stroke="#000" fill="none"/>
  <circle id="pivot" cx="10" cy="50" r="2" fill="red"/>
  <g inkscape:groupmode="layer" inkscape:label="arm" transform="translate(100, 0) scale(2)">
    <circle inkscape:label="Pivot" id="c9" cx="5" cy="5" r="1"/>
    <path id="upper" d="M 0 0 L 10 0" stroke="black" fill="none"/>
    <path id="ghost" d="M 0 0 L 10 0" stroke="black" fill="none" display="none"/>
    <g inkscape:groupmode="layer" inkscape:label="hand" style="display:none">
      <path id="palm" d="M 0 0 L 1 1" stroke="black" fill="none"/>
    </g>
  </g>
</g>
<g inkscape:groupmode="layer" inkscape:label="legs" visibility="hidden">
  <path id="leg" d="M 0 0 L 1 1" stroke="black" fill="none"/>
</g>
<g inkscape:groupmode="layer" inkscape:label="tail" class="off">
  <path id="tail-tip" d="M 0 0 L 1 1" stroke="black" fill="none"/>
</g>
<g inkscape:groupmode="layer" inkscape:label="head" data-dilight-z="7">
  <path id="skull" d="M 0 0 L 1 1" stroke="black" fill="none"/>
</g>
"""


def test_inkscape_layers_sub_layers_and_order():
    key = drawing(INKSCAPE_KEY)
    assert [layer.path for layer in key.layers] == [
        "body", "body/arm", "body/arm/hand", "legs", "tail", "head"]
    assert [layer.parent for layer in key.layers] == [
        None, "body", "body/arm", None, None, None]
    assert [layer.name for layer in key.layers] == ["body", "arm", "hand", "legs", "tail", "head"]
    assert list(key.layer_keys) == [layer.path for layer in key.layers]


def test_inkscape_guides_sub_layer_belongs_to_its_parent():
    body = drawing(INKSCAPE_KEY).layer_keys["body"]
    assert [curve.id for curve in body.guides] == ["spine", "hip"]  # hidden guides still read
    assert [curve.id for curve in body.curves] == ["torso"]
    assert body.regions == ()


def test_pivots_are_centres_after_ancestor_transforms():
    key = drawing(INKSCAPE_KEY)
    assert key.layer_keys["body"].pivot == (10.0, 50.0)
    assert key.layer_keys["body/arm"].pivot == (110.0, 10.0)
    assert all(curve.id not in ("pivot", "c9")
               for layer_key in key.layer_keys.values() for curve in layer_key.curves)
    assert key.layer_keys["legs"].pivot is None


def test_hidden_layers_by_style_attribute_and_css_class_are_kept_and_flagged():
    key = drawing(INKSCAPE_KEY)
    hidden = {layer.path: layer.hidden for layer in key.layers}
    assert hidden == {"body": False, "body/arm": False, "body/arm/hand": True, "legs": True,
                      "tail": True, "head": False}
    assert {path: layer_key.hidden for path, layer_key in key.layer_keys.items()} == hidden
    # the content of a hidden layer is read
    assert [curve.id for curve in key.layer_keys["body/arm/hand"].curves] == ["palm"]
    assert [curve.id for curve in key.layer_keys["legs"].curves] == ["leg"]
    assert [curve.id for curve in key.layer_keys["tail"].curves] == ["tail-tip"]


def test_hidden_elements_inside_a_visible_layer_are_dropped():
    arm = drawing(INKSCAPE_KEY).layer_keys["body/arm"]
    assert [curve.id for curve in arm.curves] == ["upper"]


def test_z_from_attribute_else_sibling_order():
    key = drawing(INKSCAPE_KEY)
    z = {path: layer_key.z for path, layer_key in key.layer_keys.items()}
    assert z == {"body": 0.0, "body/arm": 0.0, "body/arm/hand": 0.0, "legs": 1.0, "tail": 2.0,
                 "head": 7.0}


def test_sub_layer_of_a_hidden_layer_is_hidden():
    key = drawing("""
      <g inkscape:groupmode="layer" inkscape:label="a" style="display:none">
        <g inkscape:groupmode="layer" inkscape:label="b"><path d="M0 0 L1 1" stroke="#000"/></g>
      </g>""")
    assert [(layer.path, layer.hidden) for layer in key.layers] == [("a", True), ("a/b", True)]
    assert len(key.layer_keys["a/b"].curves) == 1


def test_visibility_can_be_overridden_by_a_child():
    key = drawing("""
      <g id="ink"><g visibility="hidden">
        <path id="shown" d="M0 0 L1 1" stroke="#000" visibility="visible"/>
        <path id="inherits" d="M0 0 L1 1" stroke="#000"/>
      </g></g>""")
    assert [curve.id for curve in key.layer_keys["ink"].curves] == ["shown"]
    assert not key.layer_keys["ink"].hidden


def test_css_rules_hide_by_id_tag_and_compound_selectors_with_cascade():
    key = drawing("""
      <style>
        #gone { display: none }
        path.faint { visibility: hidden }
        .back { display: inline }
        rect { display: none !important }
      </style>
      <path id="gone" d="M0 0 L1 1" stroke="#000"/>
      <path id="faint" class="faint big" d="M0 0 L1 1" stroke="#000"/>
      <path id="kept" class="back" style="display:none; display:inline" d="M0 0 L1 1"
            stroke="#000"/>
      <rect id="box" width="2" height="2" style="display:inline"/>
      <circle id="dot" class="faint" r="2"/>""")
    assert [curve.id for curve in key.layer_keys["drawing"].curves] == ["kept", "dot"]


def test_stylesheet_after_use_still_applies():
    key = drawing("""
      <path id="p" class="st0" d="M0 0 L1 1"/>
      <style><![CDATA[ .st0 { fill: none; stroke: #FF0000; stroke-width: 2 } ]]></style>""")
    (curve,) = key.layer_keys["drawing"].curves
    assert (curve.stroke, curve.stroke_width) == ("#ff0000", 2.0)
    assert key.layer_keys["drawing"].regions == ()


def test_illustrator_ids_are_decoded_and_duplicates_told_apart():
    key = drawing("""
      <style type="text/css">.st0{fill:none;stroke:#000000;}</style>
      <g id="arm_x28_L_x29_"><path class="st0" d="M0 0 L 10 10"/></g>
      <g id="arm_x28_L_x29__1_"><path class="st0" d="M0 0 L 10 10"/></g>
      <g id="Layer_x20_2_2_">
        <g id="Guides_1_"><path class="st0" d="M0 0 L 5 5"/></g>
        <path class="st0" d="M0 0 L 1 1"/>
      </g>""", 'viewBox="0 0 100 100"')
    assert [layer.path for layer in key.layers] == ["arm(L)", "arm(L) (2)", "Layer 2"]
    assert len(key.layer_keys["Layer 2"].guides) == 1
    assert len(key.layer_keys["Layer 2"].curves) == 1


def test_krita_label_and_data_name_name_top_level_groups():
    key = drawing("""
      <g id="shape0" krita:label="Ink"><path d="M0 0 L1 1" stroke="#000"/></g>
      <g id="Layer_1" data-name="Line art"><path d="M0 0 L1 1" stroke="#000"/></g>
      <g><path d="M0 0 L1 1" stroke="#000"/></g>""")
    assert [layer.path for layer in key.layers] == ["Ink", "Line art", "layer 3"]


def test_file_without_groups_is_one_layer_named_drawing():
    key = drawing('<path d="M0 0 L1 1" stroke="#000" fill="none"/><rect width="3" height="4"/>')
    assert [layer.path for layer in key.layers] == ["drawing"]
    assert len(key.layer_keys["drawing"].curves) == 2
    assert len(key.layer_keys["drawing"].regions) == 1


def test_loose_content_beside_inkscape_layers_goes_to_the_implicit_layer():
    key = drawing("""
      <path id="loose" d="M0 0 L1 1" stroke="#000"/>
      <g inkscape:groupmode="layer" inkscape:label="drawing"><path d="M0 0 L1 1" stroke="#000"/></g>
      <g inkscape:groupmode="layer" inkscape:label="ink"><path d="M0 0 L1 1" stroke="#000"/></g>""")
    assert [(layer.path, key.layer_keys[layer.path].z) for layer in key.layers] == [
        ("drawing", 0.0), ("drawing (2)", 1.0), ("ink", 2.0)]
    assert [curve.id for curve in key.layer_keys["drawing"].curves] == ["loose"]


def test_top_level_guide_group_holds_the_implicit_layers_guidelines():
    key = drawing("""
      <g id="guides"><path d="M0 0 L1 1" stroke="#f00"/></g>
      <path id="art" d="M0 0 L2 2" stroke="#000"/>""")
    assert [layer.path for layer in key.layers] == ["drawing"]
    assert len(key.layer_keys["drawing"].guides) == 1
    assert [curve.id for curve in key.layer_keys["drawing"].curves] == ["art"]


def test_guide_role_on_elements_and_groups():
    key = drawing("""
      <g id="arm">
        <path id="a" d="M0 0 L1 1" stroke="#000" data-dilight-role="guide"/>
        <g data-dilight-role="guide"><path id="b" d="M0 0 L1 1"/><rect id="c" width="1"
            height="1" fill="red"/></g>
        <path id="d" d="M0 0 L1 1" stroke="#000" fill="none"/>
      </g>""")
    arm = key.layer_keys["arm"]
    assert [curve.id for curve in arm.guides] == ["a", "b", "c"]
    assert [curve.id for curve in arm.curves] == ["d"]
    assert arm.regions == ()  # guides never make regions


def test_slash_in_label_and_duplicate_sibling_names():
    key = drawing("""
      <g inkscape:groupmode="layer" inkscape:label="L/R arm">
        <g inkscape:groupmode="layer" inkscape:label="  fore
             arm "/>
        <g inkscape:groupmode="layer" inkscape:label="fore arm"/>
        <g inkscape:groupmode="layer" inkscape:label="fore arm (2)"/>
      </g>""")
    assert [layer.path for layer in key.layers] == [
        "L\u2215R arm", "L\u2215R arm/fore arm", "L\u2215R arm/fore arm (2)",
        "L\u2215R arm/fore arm (2) (2)"]
    assert all(layer.name == layer.path.split("/")[-1] for layer in key.layers)


def test_pivot_by_role_by_numbered_name_first_one_wins_and_hidden_still_counts():
    key = drawing("""
      <g id="a"><ellipse data-dilight-role="pivot" cx="3" cy="4" rx="1" ry="2"/></g>
      <g id="b" transform="rotate(90)">
        <circle id="pivot-2" cx="10" cy="0" r="1" style="display:none"/>
        <circle id="pivot_1_" cx="50" cy="50" r="1"/>
      </g>""")
    assert key.layer_keys["a"].pivot == (3.0, 4.0)
    assert key.layer_keys["b"].pivot == pytest.approx((0.0, 10.0))
    assert key.layer_keys["b"].curves == ()


def test_pivot_role_on_a_path_and_unknown_roles_are_refused():
    with pytest.raises(InputError, match=r'test.svg: path#p: data-dilight-role="pivot" needs'):
        drawing('<path id="p" d="M0 0 L1 1" data-dilight-role="pivot"/>')
    with pytest.raises(InputError, match=r"data-dilight-role=\"art\" is not one of guide, pivot"):
        drawing('<path id="p" d="M0 0 L1 1" data-dilight-role="art"/>')


def test_bad_z_attribute_is_refused_naming_the_layer():
    with pytest.raises(InputError, match=r"g#arm: data-dilight-z=\"high\" is not a number"):
        drawing('<g id="arm" data-dilight-z="high"><path d="M0 0 L1 1" stroke="#000"/></g>')


def test_groups_reached_through_use_are_not_layers():
    key = drawing("""
      <defs><g id="stamp" inkscape:groupmode="layer" inkscape:label="stamp">
        <path id="s" d="M0 0 L1 1" stroke="#000"/></g></defs>
      <g inkscape:groupmode="layer" inkscape:label="ink">
        <use href="#stamp" x="10"/><use xlink:href="#stamp" x="20"/>
      </g>""")
    assert [layer.path for layer in key.layers] == ["ink"]
    curves = key.layer_keys["ink"].curves
    assert [curve.id for curve in curves] == ["s", "s~2"]
    assert [curve.points[0, 0] for curve in curves] == [10.0, 20.0]


def test_curve_ids_element_subpaths_and_generated():
    key = drawing("""
      <g id="ink" fill="none">
        <path id="one" d="M0 0 L1 1" stroke="#000"/>
        <path id="two" d="M0 0 L1 1 M5 5 L6 6 M 9 9 M7 7 L8 8" stroke="#000" fill="#0f0"/>
        <path d="M0 0 L1 1" stroke="#000"/>
        <path id="path4" d="M0 0 L1 1" stroke="#000"/>
        <path d="M0 0 L1 1" stroke="#000"/>
        <line x2="3" stroke="#000"/>
      </g>""")
    layer_key = key.layer_keys["ink"]
    ids = [curve.id for curve in layer_key.curves]
    # the third <path> has no id: path3; the fifth would be path5 (free); ids stay unique
    assert ids == ["one", "two.0", "two.1", "two.2", "path3", "path4", "path5", "line1"]
    assert [region.id for region in layer_key.regions] == ["two"]
    assert layer_key.regions[0].contour == ("two.0", "two.1", "two.2")


def test_generated_ids_never_collide_with_ids_in_the_file():
    key = drawing("""
      <path d="M0 0 L1 1" stroke="#000"/>
      <path id="path1" d="M0 0 L1 1" stroke="#000"/>""")
    ids = [curve.id for curve in key.layer_keys["drawing"].curves]
    assert ids == ["path1~2", "path1"]


def test_ids_are_deterministic():
    body = ('<path d="M0 0 L1 1 M2 2 L3 3" stroke="#000"/><use href="#x"/>'
            '<path id="x" d="M0 0 L1 1"/>')
    first = drawing(body)
    second = drawing(body)
    assert [c.id for c in first.layer_keys["drawing"].curves] == \
        [c.id for c in second.layer_keys["drawing"].curves] == ["path1.0", "path1.1", "x", "x~2"]
