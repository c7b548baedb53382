"""SVG export: valid, namespaced XML with Inkscape layers nested as the scene's hierarchy,
the frame's paint order kept, source ids on every path, exact key geometry, and pixels that
match the PNG export."""

from __future__ import annotations

import io
import re
import xml.etree.ElementTree as ET

import numpy as np
import resvg_py
from export_helpers import line, line_art_frame, make_scene, rectangle
from PIL import Image

from benchmarks.export import mean_abs_error
from dilight_review.engine.types import Drawable, Frame
from dilight_review.export.png import encode_png
from dilight_review.export.render import render_frame
from dilight_review.export.svg import INKSCAPE_NAMESPACE, SVG_NAMESPACE, frame_to_svg
from dilight_review.scene.model import Key, Layer, Scene

SVG = f"{{{SVG_NAMESPACE}}}"
INKSCAPE = f"{{{INKSCAPE_NAMESPACE}}}"
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def layer_groups(element: ET.Element) -> list[ET.Element]:
    return [child for child in element if child.tag == f"{SVG}g"
            and child.get(f"{INKSCAPE}groupmode") == "layer"]


def outline(element: ET.Element, depth: int = 0) -> list[str]:
    """The layer tree as ``label`` lines indented by depth, paths as ``-``."""
    lines = []
    for child in element:
        if child.tag == f"{SVG}g":
            lines.append("  " * depth + child.get(f"{INKSCAPE}label", "?"))
            lines.extend(outline(child, depth + 1))
        elif child.tag == f"{SVG}path":
            lines.append("  " * depth + "-" + child.get("data-dilight-from", ""))
    return lines


def control_points(d: str) -> list[np.ndarray]:
    """The control points of each subpath of ``M … C … [Z]`` path data."""
    loops = []
    for part in re.split(r"(?=M)", d):
        if part.strip():
            numbers = [float(text) for text in NUMBER.findall(part)]
            loops.append(np.array(numbers).reshape(-1, 2))
    return loops


def hierarchy_scene() -> Scene:
    layers = (Layer("body", "body"), Layer("body/arm", "arm", "body"),
              Layer("body/arm/hand", "hand", "body/arm"), Layer("head", "head"),
              Layer("props", "props", hidden=True))
    return Scene(200, 100, 24.0, layers, (Key(1), Key(5)))


def stroke(layer: str, name: str, z: float, y: float = 10.0) -> Drawable:
    return Drawable(layer, "stroke", (line((10, y), (190, y)),), "#000000", stroke_width=2.0,
                    source_a=name, source_b=name + "'", z=z)


def test_document_is_namespaced_xml_of_the_canvas_size():
    scene = make_scene(width=640, height=360)
    text = frame_to_svg(line_art_frame(1), scene)
    assert text.startswith('<?xml version="1.0" encoding="UTF-8"?>')
    root = ET.fromstring(text.encode("utf-8"))
    assert root.tag == f"{SVG}svg"
    assert root.get("width") == "640" and root.get("height") == "360"
    assert root.get("viewBox") == "0 0 640 360"
    assert 'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"' in text
    labels = [group.get(f"{INKSCAPE}label") for group in layer_groups(root)]
    assert labels == ["layer0", "layer1", "layer2"]


def test_every_path_names_its_sources_and_layer():
    frame = line_art_frame(2)
    root = ET.fromstring(frame_to_svg(frame, make_scene()))
    paths = list(root.iter(f"{SVG}path"))
    assert len(paths) == len(frame.drawables)
    for element, drawable in zip(paths, frame.drawables, strict=True):
        assert element.get("data-dilight-from") == (drawable.source_a or "")
        assert element.get("data-dilight-to") == (drawable.source_b or "")
        assert element.get("data-dilight-layer") == drawable.layer
        if drawable.kind == "stroke":
            assert element.get("fill") == "none"
            assert element.get("stroke-linecap") == "round"
            assert element.get("stroke-linejoin") == "round"
            assert float(element.get("stroke-width", "nan")) == drawable.stroke_width
            opacity = element.get("stroke-opacity")
        else:
            assert element.get("fill-rule") == drawable.fill_rule
            assert element.get("stroke") == "none"
            opacity = element.get("fill-opacity")
        assert float(opacity or 1.0) == drawable.opacity


def test_key_frame_geometry_is_reproduced_exactly():
    rng = np.random.default_rng(11)
    points = np.cumsum(rng.normal(0, 7.3, (10, 2)), axis=0) + 100.0  # awkward float64s
    hole = rectangle(1 / 3, 2 / 7, 50.1, 60.0000001)
    drawables = (
        Drawable("layer0", "fill", (rectangle(0.1, 0.2, 99.9, 80.05), hole), "#123456",
                 fill_rule="evenodd", source_a="skin", z=0.0),
        Drawable("layer0", "stroke", (points,), "#000000", stroke_width=1.75,
                 source_a="lid", z=0.0),
    )
    frame = Frame(1, (0, 1), 0.0, 0, drawables, (("layer0", 0.0),))
    root = ET.fromstring(frame_to_svg(frame, make_scene()))
    fill, curve = list(root.iter(f"{SVG}path"))
    loops = control_points(fill.get("d", ""))
    assert len(loops) == 2
    assert np.array_equal(loops[0], drawables[0].paths[0])
    assert np.array_equal(loops[1], hole)
    (read_back,) = control_points(curve.get("d", ""))
    assert np.array_equal(read_back, points)
    # At a key frame each path carries the key's id, so it reads back as the same curve.
    assert curve.get("id") == "lid" and fill.get("id") == "skin"


def test_nested_layers_in_z_order():
    scene = hierarchy_scene()
    drawables = (stroke("body", "torso", 0.0), stroke("body/arm", "upper", 1.0),
                 stroke("body/arm/hand", "palm", 2.0), stroke("head", "skull", 3.0))
    frame = Frame(2, (0, 1), 0.25, None, drawables,
                  (("body", 0.0), ("body/arm", 1.0), ("body/arm/hand", 2.0), ("head", 3.0)))
    root = ET.fromstring(frame_to_svg(frame, scene))
    assert outline(root) == [
        "body", "  -torso", "  arm", "    -upper", "    hand", "      -palm",
        "head", "  -skull", "props",
    ]
    props = [g for g in root.iter(f"{SVG}g") if g.get("data-dilight-layer") == "props"]
    assert props[0].get("style") == "display:none"


def test_z_order_against_the_hierarchy_keeps_paint_order():
    # The arm's interpolated z puts it above the head, its parent's sibling: the body is
    # written as two groups so that nothing is painted in another order than the PNG.
    scene = hierarchy_scene()
    drawables = (stroke("body", "torso", 0.0), stroke("head", "skull", 1.0),
                 stroke("body/arm", "upper", 2.0))
    frame = Frame(2, (0, 1), 0.5, None, drawables,
                  (("body", 0.0), ("head", 1.0), ("body/arm", 2.0)))
    text = frame_to_svg(frame, scene)
    root = ET.fromstring(text)
    assert outline(root)[:6] == ["body", "  -torso", "head", "  -skull", "body", "  arm"]
    order = [path.get("data-dilight-from") for path in root.iter(f"{SVG}path")]
    assert order == ["torso", "skull", "upper"]
    ids = [g.get("id") for g in root.iter(f"{SVG}g")]
    assert len(ids) == len(set(ids)), "group ids are unique"
    assert "layer-body" in ids and "layer-body-2" in ids


def test_guides_and_background():
    guide = Drawable("layer0", "stroke", (line((0, 5), (50, 5)),), "#4fa3ff",
                     stroke_width=1.0, guide=True)
    art = stroke("layer0", "art", 0.0)
    frame = Frame(1, (0, 1), 0.0, None, (guide, art))
    without = ET.fromstring(frame_to_svg(frame, make_scene()))
    assert [p.get("data-dilight-from") for p in without.iter(f"{SVG}path")] == ["art"]
    with_guides = ET.fromstring(frame_to_svg(frame, make_scene(), guides=True,
                                             background=(255, 255, 255, 255)))
    roles = [p.get("data-dilight-role") for p in with_guides.iter(f"{SVG}path")]
    assert roles == ["guide", None]
    rect = with_guides.find(f"{SVG}rect")
    assert rect is not None and rect.get("fill") == "#ffffff"


def _resvg_pixels(text: str) -> np.ndarray:
    encoded = bytes(resvg_py.svg_to_bytes(svg_string=text))
    with Image.open(io.BytesIO(encoded)) as image:
        return np.asarray(image.convert("RGBA"))


def test_png_export_matches_the_svg_export_rendered_by_resvg():
    scene = make_scene()
    for seed in (7, 8):
        frame = line_art_frame(seed)
        for background in (None, (250, 245, 235, 255)):
            png = encode_png(render_frame(frame, (scene.width, scene.height), 640, 360,
                                          background=background, renderer="skia"))
            with Image.open(io.BytesIO(png)) as image:
                from_png = np.asarray(image.convert("RGBA"))
            from_svg = _resvg_pixels(frame_to_svg(frame, scene, background=background))
            assert from_png.shape == from_svg.shape == (360, 640, 4)
            error = mean_abs_error(from_png, from_svg)
            assert error.max() <= 1.0, f"seed {seed}: {error}"
