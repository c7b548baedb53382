"""SVG files shaped as Illustrator, Affinity Designer and OpenToonz write them: sub-layers from
named groups with their own guides or pivot, layer names from the root id and ``serif:id``,
pivots found by the word ``pivot`` (docs/format.md, "Layers" and "Pivot")."""

from __future__ import annotations

import pytest
from scene_svg_helpers import drawing

from dilight_review.scene.svg import parse_svg

# Illustrator "Save As SVG" (SVG 1.1, "Layer_1" on the root when the document has one layer,
# sub-layers and named groups as <g id>, names escaped as _xHH_ and _1_ suffixes), in the
# shape of the files in public repositories marked "Generator: Adobe Illustrator 27.2.0, SVG
# Export Plug-In . SVG Version: 6.00 Build 0)".
ILLUSTRATOR_ONE_LAYER = """<?xml version="1.0" encoding="utf-8"?>
<!-- Generator: Adobe Illustrator 27.2.0, SVG Export Plug-In . SVG Version: 6.00 Build 0)  -->
<svg version="1.1" id="Character" xmlns="http://www.w3.org/2000/svg"
\t xmlns:xlink="http://www.w3.org/1999/xlink" x="0px" y="0px" viewBox="0 0 400 300"
\t style="enable-background:new 0 0 400 300;" xml:space="preserve">
<style type="text/css">
\t.st0{fill:none;stroke:#000000;stroke-width:2;stroke-miterlimit:10;}
\t.st1{fill:none;stroke:#FF0000;stroke-miterlimit:10;}
\t.st2{fill:#FF0000;}
</style>
<g id="torso">
\t<g id="guides_1_">
\t\t<line class="st1" x1="200" y1="50" x2="200" y2="200"/>
\t</g>
\t<circle id="torso-pivot" class="st2" cx="200" cy="120" r="3"/>
\t<path class="st0" d="M170,60c20-10,40-10,60,0v120h-60V60z"/>
\t<g id="arm_x28_L_x29_">
\t\t<g id="Guides">
\t\t\t<line class="st1" x1="230" y1="70" x2="300" y2="120"/>
\t\t</g>
\t\t<path id="pivot_2_" class="st2" d="M233,70c0,1.7-1.3,3-3,3s-3-1.3-3-3s1.3-3,3-3
\t\t\tS233,68.3,233,70z"/>
\t\t<path class="st0" d="M230,70l70,50"/>
\t</g>
</g>
<g id="head">
\t<g>
\t\t<path class="st0" d="M180,40c0-11,9-20,20-20s20,9,20,20"/>
\t</g>
\t<circle class="pivot st2" cx="200" cy="55" r="2"/>
</g>
<g>
\t<path class="st0" d="M10,290h380"/>
</g>
</svg>
"""


def test_illustrator_one_layer_document_is_named_by_the_root_id_with_sub_layers():
    key = parse_svg(ILLUSTRATOR_ONE_LAYER.encode(), "walk.0001.svg")
    assert [layer.path for layer in key.layers] == [
        "Character", "Character/torso", "Character/torso/arm(L)", "Character/head"]
    root = key.layer_keys["Character"]
    assert [curve.id for curve in root.curves] == ["path5"]  # the unnamed group's ground line
    torso = key.layer_keys["Character/torso"]
    assert torso.pivot == (200.0, 120.0)
    assert len(torso.guides) == 1 and len(torso.curves) == 1
    arm = key.layer_keys["Character/torso/arm(L)"]
    assert len(arm.guides) == 1
    assert [curve.id for curve in arm.curves] == ["path3"]  # the pivot path is no art
    assert arm.pivot == pytest.approx((230.0, 70.0))
    head = key.layer_keys["Character/head"]
    assert head.pivot == (200.0, 55.0)  # found by its class
    assert any("pivot_2_" in warning and "closed path" in warning for warning in key.warnings)


def test_guides_of_sub_layers_stay_apart():
    key = parse_svg(ILLUSTRATOR_ONE_LAYER.encode(), "walk.0001.svg")
    guide_ends = {path: [tuple(curve.points[-1]) for curve in content.guides]
                  for path, content in key.layer_keys.items()}
    assert guide_ends["Character/torso"] == [(200.0, 200.0)]
    assert guide_ends["Character/torso/arm(L)"] == [(300.0, 120.0)]


@pytest.mark.parametrize("name", ["torso-pivot", "Pivot", "pivot_1_", "armPivot", "PIVOT",
                                  "pivot3"])
def test_pivot_word_in_a_name(name):
    key = drawing(f'<g id="arm"><circle id="{name}" cx="5" cy="6" r="1"/>'
                  '<path id="a" d="M0 0 L 10 0" stroke="black"/></g>')
    assert key.layer_keys["arm"].pivot == (5.0, 6.0)
    assert [curve.id for curve in key.layer_keys["arm"].curves] == ["a"]


@pytest.mark.parametrize("name", ["pivots", "pivoting", "spivot"])
def test_words_that_only_contain_pivot_are_art(name):
    key = drawing(f'<g id="arm"><circle id="{name}" cx="5" cy="6" r="1" stroke="black"/></g>')
    assert key.layer_keys["arm"].pivot is None
    assert [curve.id for curve in key.layer_keys["arm"].curves] == [name]


def test_an_open_path_named_pivot_is_art_with_a_warning():
    key = drawing('<g id="arm"><path id="pivot" d="M0 0 L 10 0" stroke="black"/></g>')
    assert key.layer_keys["arm"].pivot is None
    assert [curve.id for curve in key.layer_keys["arm"].curves] == ["pivot"]
    assert any("not closed" in warning for warning in key.warnings)


def test_ordinary_nested_groups_are_plain_groups():
    key = drawing('<g id="body"><g id="hand"><path id="p" d="M0 0 L 1 1" stroke="black"/></g>'
                  '</g>')
    assert [layer.path for layer in key.layers] == ["body"]


@pytest.mark.parametrize("root_id", ["svg8", "svg1", "SVGRoot", "svg"])
def test_generated_root_ids_do_not_name_a_layer(root_id):
    key = drawing('<g id="arm"><path d="M0 0 L 1 1" stroke="black"/></g>',
                  f'id="{root_id}" width="10" height="10"')
    assert [layer.path for layer in key.layers] == ["arm"]


# Affinity Designer export (xmlns:serif, width/height 100% and a viewBox, ids made from the
# layer names with serif:id keeping the name as written), as in the public files that begin
# '<svg width="100%" height="100%" viewBox="0 0 500 500" version="1.1" ... xmlns:serif=...'.
AFFINITY = """<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" "http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd">
<svg width="100%" height="100%" viewBox="0 0 500 400" version="1.1"
 xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink"
 xml:space="preserve" xmlns:serif="http://www.serif.com/"
 style="fill-rule:evenodd;clip-rule:evenodd;stroke-linecap:round;stroke-linejoin:round;">
    <g id="Arm-L" serif:id="Arm (L)">
        <g id="Guide-lines" serif:id="Guide lines">
            <path d="M100,100L200,100" style="fill:none;stroke:rgb(255,0,0);stroke-width:1px;"/>
        </g>
        <path d="M100,110L200,110" style="fill:none;stroke:black;stroke-width:3px;"/>
    </g>
    <g id="Layer-2" serif:id="Layer 2">
        <path d="M10,10L20,20" style="fill:none;stroke:black;stroke-width:3px;"/>
    </g>
</svg>
"""


def test_affinity_serif_id_names_layers():
    key = parse_svg(AFFINITY.encode(), "a.svg")
    assert [layer.name for layer in key.layers] == ["Arm (L)", "Layer 2"]
    assert (key.width, key.height) == (500.0, 400.0)
    assert len(key.layer_keys["Arm (L)"].guides) == 1


# OpenToonz's SVG writer (toonz/sources/image/svg/tiio_svg.cpp, TImageWriterSvg::save): no
# width, height or viewBox; the drawing moved into its own box by a translate on one group;
# centreline strokes as quadratics, stroke-width written with a trailing space.
OPENTOONZ = "\n".join([  # trailing spaces as the writer puts them
    '<?xml version="1.0"?>',
    '<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" '
    '"http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd">',
    '<svg xmlns="http://www.w3.org/2000/svg" version="1.1">',
    '<g transform="translate(-40.0,-30.0)" stroke-width="0" fill="none" >',
    "<path  ",
    'style="stroke:rgb(0,0,0)" stroke-width="2.0 "  ',
    'd="M 40.0 180.0',
    "Q 100.0,120.0,160.0,180.0",
    "Q 220.0,240.0,280.0,180.0",
    ' " /> ',
    "</g> ",
    "</svg> ",
    "",
])


def test_opentoonz_svg_has_no_canvas_of_its_own():
    key = parse_svg(OPENTOONZ.encode(), "ot.0001.svg")
    assert not key.canvas_given
    assert key.bounds == (0.0, 110.0, 240.0, 190.0)  # cubic control points
    (curve,) = key.layer_keys["layer 1"].curves  # the unnamed top-level group
    assert curve.stroke_width == 2.0
    assert curve.points.shape == (7, 2)


def test_physical_canvas_units_are_warned_about():
    key = drawing("", 'width="460.8pt" height="259.2pt" viewBox="0 0 460.8 259.2"')
    assert key.width == pytest.approx(614.4)
    assert len(key.warnings) == 1 and "pt" in key.warnings[0]
    assert drawing("", 'width="200" height="100"').warnings == ()


@pytest.mark.parametrize("attributes, label", [
    ('id="path812" inkscape:label="left eyebrow"', "left eyebrow"),
    ('id="path812" krita:label="brow"', "brow"),
    ('id="brow_x5F_L" data-name="brow L"', "brow L"),
    ('id="path812"', ""),
    ('id="brow" inkscape:label="brow"', ""),
])
def test_strokes_keep_the_name_their_program_gave_them(attributes, label):
    found = drawing(f'<path {attributes} d="M 0 0 L 10 10 M 20 0 L 30 5" stroke="black"/>')
    curves = [curve for content in found.layer_keys.values() for curve in content.curves]
    assert len(curves) == 2 and {curve.label for curve in curves} == {label}
