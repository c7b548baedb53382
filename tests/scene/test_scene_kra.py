"""Krita documents (.kra) read directly: layer names, nesting, visibility and stack order from
maindoc.xml, each vector layer's content.svg at the document's pixel size.

The archives are built here as Krita 5 writes them (plugins/impex/libkra: KisKraSaver::saveXML
for the IMAGE element and its x-res/y-res in pixels per inch, KisSaveXmlVisitor for the layer
elements listed from the top of the stack down with filename="layerN", KisKraSaveVisitor for
IMAGE_NAME/layers/FILENAME.shapelayer/content.svg, and KisShapeLayer::saveShapesToStore with
SvgWriter::save for the SVG in points: width="Wpt" height="Hpt" viewBox="0 0 W H" where W is
the pixel width divided by x-res/72), with the uncompressed mimetype entry first.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene
from dilight_review.scene.kra import read_kra

MAINDOC = """<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE DOC PUBLIC '-//KDE//DTD krita 2.0//EN' 'http://www.calligra.org/DTD/krita-2.0.dtd'>
<DOC xmlns="http://www.calligra.org/DTD/krita" kritaVersion="5.2.2" syntaxVersion="2.0"
    editor="Krita">
 <IMAGE width="{width}" height="{height}" mime="application/x-kra" name="Unnamed" x-res="{res}"
     y-res="{res}" colorspacename="RGBA" profile="sRGB-elle-V2-srgbtrc.icc" description="">
  <layers>
   <layer channelflags="" collapsed="0" colorlabel="0" compositeop="normal" filename="layer2"
       intimeline="1" locked="0" name="arm" nodetype="grouplayer" opacity="255" passthrough="0"
       uuid="{{a1}}" visible="1" x="0" y="0">
    <layers>
     <layer channelflags="" collapsed="0" colorlabel="0" compositeop="normal" filename="layer3"
         intimeline="1" locked="0" name="forearm" nodetype="shapelayer" opacity="255"
         uuid="{{a2}}" visible="1" x="0" y="0"/>
     <layer channelflags="" collapsed="0" colorlabel="0" compositeop="normal" filename="layer4"
         intimeline="1" locked="0" name="upper/arm" nodetype="shapelayer" opacity="255"
         uuid="{{a3}}" visible="0" x="0" y="0"/>
    </layers>
   </layer>
   <layer channellockflags="" channelflags="" collapsed="0" colorlabel="0" colorspacename="RGBA"
       compositeop="normal" filename="layer5" intimeline="0" locked="0" name="Background"
       nodetype="paintlayer" onionskin="0" opacity="255" uuid="{{a4}}" visible="1" x="0" y="0"/>
  </layers>
  <ProjectionBackgroundColor ColorData="AAAAAA=="/>
  <animation><framerate type="value" value="24"/><range type="timerange" from="0"
      to="100"/></animation>
 </IMAGE>
</DOC>
"""


def content_svg(width_pt: float, height_pt: float, body: str) -> str:
    return ('<?xml version="1.0" standalone="no"?>\n'
            '<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 20010904//EN" '
            '"http://www.w3.org/TR/2001/REC-SVG-20010904/DTD/svg10.dtd">\n'
            "<!-- Created using Krita: http://krita.org -->\n"
            '<svg xmlns="http://www.w3.org/2000/svg" \n'
            '    xmlns:xlink="http://www.w3.org/1999/xlink"\n'
            '    xmlns:krita="http://krita.org/namespaces/svg/krita"\n'
            '    xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"\n'
            f'    width="{width_pt:g}pt"\n    height="{height_pt:g}pt"\n'
            f'    viewBox="0 0 {width_pt:g} {height_pt:g}">\n{body}\n</svg>\n')


FOREARM = """<g id="guides">
 <path id="bone" fill="none" stroke="#ff0000" stroke-width="1" d="M0 0L460.8 259.2"/>
</g>
<circle id="pivot" cx="72" cy="36" r="2" fill="#ff0000"/>
<path id="shape0" transform="translate(72, 36)" fill="none" stroke="#000000" stroke-opacity="1"
    stroke-width="2.4" stroke-linecap="square" stroke-linejoin="bevel" d="M0 0L72 0"/>"""
UPPER = """<path id="shape0" fill="none" stroke="#000000" stroke-width="1" d="M10 10L20 20"/>"""


def write_kra(path: Path, width: int = 1920, height: int = 1080, res: float = 300.0) -> Path:
    points = 72.0 / res
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr(zipfile.ZipInfo("mimetype"), "application/x-kra",
                         compress_type=zipfile.ZIP_STORED)
        archive.writestr("maindoc.xml", MAINDOC.format(width=width, height=height, res=res),
                         compress_type=zipfile.ZIP_DEFLATED)
        archive.writestr("documentinfo.xml", "<document-info/>")
        archive.writestr("Unnamed/layers/layer3.shapelayer/content.svg",
                         content_svg(width * points, height * points, FOREARM))
        archive.writestr("Unnamed/layers/layer4.shapelayer/content.svg",
                         content_svg(width * points, height * points, UPPER))
        archive.writestr("Unnamed/layers/layer5", b"VERSION 2\nTILEWIDTH 64\n")
        archive.writestr("mergedimage.png", b"\x89PNG\r\n\x1a\n")
    return path


def test_a_1920_by_1080_document_at_300_ppi_is_1920_by_1080(tmp_path):
    drawing = read_kra(write_kra(tmp_path / "walk.0001.kra"))
    assert (drawing.width, drawing.height) == (1920.0, 1080.0)
    bone = drawing.layer_keys["arm/forearm"].guides[0]
    assert tuple(bone.points[-1]) == pytest.approx((1920.0, 1080.0))
    (line,) = drawing.layer_keys["arm/forearm"].curves
    assert tuple(line.points[0]) == pytest.approx((300.0, 150.0))  # 72 pt at 300 ppi
    assert line.stroke_width == pytest.approx(10.0)  # 2.4 pt
    assert drawing.layer_keys["arm/forearm"].pivot == pytest.approx((300.0, 150.0))


@pytest.mark.parametrize("res", [72.0, 96.0, 150.0, 600.0])
def test_the_canvas_is_the_documents_pixels_at_any_resolution(tmp_path, res):
    drawing = read_kra(write_kra(tmp_path / "k.kra", 1280, 720, res))
    assert (drawing.width, drawing.height) == (1280.0, 720.0)
    (line,) = drawing.layer_keys["arm/forearm"].curves
    assert tuple(line.points[0]) == pytest.approx((res, res / 2))  # (72 pt, 36 pt)


def test_layer_names_nesting_visibility_and_stack_order(tmp_path):
    drawing = read_kra(write_kra(tmp_path / "k.kra"))
    assert [(layer.path, layer.parent, layer.hidden) for layer in drawing.layers] == [
        ("arm", None, False), ("arm/forearm", "arm", False),
        ("arm/upper∕arm", "arm", True)]
    keys = drawing.layer_keys
    # Krita lists the top of the stack first: the forearm paints over the upper arm
    assert keys["arm/forearm"].z > keys["arm/upper∕arm"].z
    assert any("Background" in warning and "raster" in warning for warning in drawing.warnings)
    assert not any(" pt " in warning for warning in drawing.warnings), "the units are resolved"


def test_kra_keys_load_with_frames_from_their_names(tmp_path):
    paths = [write_kra(tmp_path / "walk.0001.kra"), write_kra(tmp_path / "walk.0007.kra")]
    scene = load_scene(paths)
    assert [key.frame for key in scene.keys] == [1, 7]
    assert (scene.width, scene.height) == (1920.0, 1080.0)
    assert [layer.path for layer in scene.layers][:2] == ["arm", "arm/forearm"]


def test_what_is_no_krita_document_is_refused(tmp_path):
    text = tmp_path / "a.kra"
    text.write_text("not a zip")
    with pytest.raises(InputError, match="not a zip archive"):
        read_kra(text)
    other = tmp_path / "b.kra"
    with zipfile.ZipFile(other, "w") as archive:
        archive.writestr("mimetype", "application/vnd.oasis.opendocument.text")
    with pytest.raises(InputError, match="not a Krita document"):
        read_kra(other)
