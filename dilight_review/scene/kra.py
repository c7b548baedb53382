"""Reading a Krita document (``.kra``) as one key frame: its vector layers, named and nested
as in Krita's layer stack, at the document's pixel size.

A ``.kra`` file is a zip archive (Krita's ``KoStore``): a ``mimetype`` entry holding
``application/x-kra``, ``maindoc.xml`` describing the image and its layer tree, and the layers'
data under ``IMAGE_NAME/layers/``. In ``maindoc.xml`` (written by ``KisKraSaver::saveXML`` and
``KisSaveXmlVisitor``)::

    <DOC xmlns="http://www.calligra.org/DTD/krita" syntaxVersion="2.0" ...>
     <IMAGE name="Unnamed" width="1920" height="1080" x-res="300" y-res="300" ...>
      <layers>
       <layer name="arm" nodetype="grouplayer" filename="layer2" visible="1" ...>
        <layers>
         <layer name="lines" nodetype="shapelayer" filename="layer3" visible="1" .../>
        </layers>
       </layer>
       <layer name="Background" nodetype="paintlayer" filename="layer4" .../>
      </layers>
     </IMAGE>
    </DOC>

Sibling layers are listed from the top of the stack down (the visitor walks the children in
reverse), so the last one paints first. A vector layer (``nodetype="shapelayer"``) keeps its
shapes in ``IMAGE_NAME/layers/FILENAME.shapelayer/content.svg``, written by Krita's
``SvgWriter`` in points: ``width="W pt"`` and ``viewBox="0 0 W H"`` with ``W`` the pixel width
divided by the resolution in pixels per point (``x-res / 72``). Read as SVG (96 per inch) a
1920 × 1080 document at 300 ppi would be 614.4 × 345.6; here every coordinate is scaled by
``x-res / 96`` (``y-res / 96``) so that the canvas is the document's 1920 × 1080 pixels.

Each vector layer's SVG is read as one layer named as in Krita (its groups with their own
guide group or pivot are its sub-layers, by the SVG rules of docs/format.md); group layers
are parents; raster layers and masks are not read (a warning names the raster layers).
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

from dilight_review.errors import InputError
from dilight_review.scene.model import Curve, Layer, LayerKey
from dilight_review.scene.svg import (
    LAYER_PATH_SEPARATOR,
    SEPARATOR_REPLACEMENT,
    SvgDrawing,
    parse_svg,
)
from dilight_review.scene.svg_xml import MAX_SVG_BYTES, parse_guarded_xml

KRA_MIMETYPE = "application/x-kra"
KRITA_DOC_NS = "http://www.calligra.org/DTD/krita"
MAX_KRA_BYTES = 512 * 1024 * 1024
"""Largest ``.kra`` read (raster layers make them large; only the vector parts are read)."""
MAX_MAINDOC_BYTES = 16 * 1024 * 1024
CSS_PIXELS_PER_INCH = 96.0


@dataclass
class _Stack:
    """Layers collected from the tree, parents first, with what each draws."""

    layers: list[Layer] = field(default_factory=list)
    contents: dict[str, LayerKey] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def read_kra(path: Path) -> SvgDrawing:
    """One key frame from a Krita document.

    Returns:
        The drawing in canvas units equal to the document's pixels: its vector layers by
        their Krita names (paths as nested in Krita's group layers), hidden where Krita hides
        them, painting in Krita's stack order.

    Raises:
        InputError: for a file that is not a readable Krita document or holds a bad SVG.
    """
    source = str(path)
    try:
        size = Path(path).stat().st_size
        if size > MAX_KRA_BYTES:
            raise InputError(source, "", f"the file is {size:,} bytes; the limit is "
                                         f"{MAX_KRA_BYTES:,}")
        with zipfile.ZipFile(path) as archive:
            return _read_archive(archive, source)
    except zipfile.BadZipFile:
        raise InputError(source, "", "not a Krita document: the file is not a zip archive"
                         ) from None
    except OSError as error:
        raise InputError(source, "", f"cannot read the file: {error.strerror or error}"
                         ) from None


def _member(archive: zipfile.ZipFile, name: str, source: str, limit: int) -> bytes | None:
    try:
        info = archive.getinfo(name)
    except KeyError:
        return None
    if info.file_size > limit:
        raise InputError(source, name, f"the entry is {info.file_size:,} bytes; the limit is "
                                       f"{limit:,}")
    with archive.open(info) as handle:
        data = handle.read(limit + 1)
    if len(data) > limit:
        raise InputError(source, name, f"the entry is larger than {limit:,} bytes")
    return data


def _read_archive(archive: zipfile.ZipFile, source: str) -> SvgDrawing:
    mimetype = _member(archive, "mimetype", source, 1024)
    if mimetype is None or mimetype.strip() != KRA_MIMETYPE.encode():
        raise InputError(source, "mimetype", f"not a Krita document (no {KRA_MIMETYPE} "
                                             "mimetype entry)")
    maindoc = _member(archive, "maindoc.xml", source, MAX_MAINDOC_BYTES)
    if maindoc is None:
        raise InputError(source, "maindoc.xml", "the Krita document has no maindoc.xml")
    where = f"{source}:maindoc.xml"
    root = parse_guarded_xml(maindoc, where)
    image = next((child for child in root.children if child.tag == "IMAGE"), None)
    if root.tag != "DOC" or image is None:
        raise InputError(where, root.name(), "not a Krita document: no <DOC> with an <IMAGE>")
    width = _positive(image.attrib.get("width"), where, "IMAGE width")
    height = _positive(image.attrib.get("height"), where, "IMAGE height")
    x_res = _positive(image.attrib.get("x-res", "72"), where, "IMAGE x-res")
    y_res = _positive(image.attrib.get("y-res", "72"), where, "IMAGE y-res")
    scale = (x_res / CSS_PIXELS_PER_INCH, y_res / CSS_PIXELS_PER_INCH)
    folder = image.attrib.get("name", "Unnamed")
    stack = _Stack()
    layers_element = next((child for child in image.children if child.tag == "layers"), None)
    if layers_element is not None:
        _read_layers(archive, source, folder, layers_element, None, False, scale, stack)
    return SvgDrawing(width, height, tuple(stack.layers), dict(stack.contents),
                      warnings=tuple(stack.warnings))


def _positive(value: str | None, where: str, name: str) -> float:
    try:
        number = float(value) if value is not None else math.nan
    except ValueError:
        number = math.nan
    if not (math.isfinite(number) and 0 < number <= 1e9):
        raise InputError(where, name, f"{value!r} is not a positive number")
    return number


def _children(element: object) -> Iterator[object]:
    yield from getattr(element, "children", [])


def _read_layers(archive: zipfile.ZipFile, source: str, folder: str, element: object,
                 parent: str | None, parent_hidden: bool, scale: tuple[float, float],
                 stack: _Stack) -> None:
    """The ``<layer>`` children of a ``<layers>`` element, top of the stack first in the file:
    z counts from the bottom (the last listed is 0)."""
    entries = [child for child in _children(element) if getattr(child, "tag", "") == "layer"]
    names: set[str] = set()
    for position, entry in enumerate(entries):
        attrib: dict[str, str] = entry.attrib  # type: ignore[attr-defined]
        kind = attrib.get("nodetype", "")
        name = " ".join(attrib.get("name", "").split()).replace(LAYER_PATH_SEPARATOR,
                                                                 SEPARATOR_REPLACEMENT)
        name = name or f"layer {position + 1}"
        unique, number = name, 2
        while unique in names:
            unique = f"{name} ({number})"
            number += 1
        names.add(unique)
        path = unique if parent is None else f"{parent}{LAYER_PATH_SEPARATOR}{unique}"
        hidden = parent_hidden or attrib.get("visible", "1").strip() == "0"
        z = float(len(entries) - 1 - position)
        if kind == "grouplayer":
            stack.layers.append(Layer(path, unique, parent, hidden))
            stack.contents[path] = LayerKey(z=z, hidden=hidden)
            inner = next((child for child in _children(entry)
                          if getattr(child, "tag", "") == "layers"), None)
            if inner is not None:
                _read_layers(archive, source, folder, inner, path, hidden, scale, stack)
        elif kind == "shapelayer":
            filename = attrib.get("filename", "")
            member = f"{folder}/layers/{filename}.shapelayer/content.svg"
            data = _member(archive, member, source, MAX_SVG_BYTES)
            if data is None:
                raise InputError(source, member, f"the vector layer {unique} has no content")
            drawing = parse_svg(data, f"{source}:{member}", layer_name=unique)
            offset = (_number(attrib.get("x")), _number(attrib.get("y")))
            _add_vector_layer(drawing, parent, hidden, z, scale, offset, stack)
            stack.warnings.extend(drawing.warnings)
        elif kind == "paintlayer":
            stack.warnings.append(f"maindoc.xml: layer {path} is a paint (raster) layer and "
                                  "is not read; draw key frames on vector layers")


def _number(value: str | None) -> float:
    try:
        number = float(value) if value else 0.0
    except ValueError:
        return 0.0
    return number if math.isfinite(number) else 0.0


def _add_vector_layer(drawing: SvgDrawing, parent: str | None, hidden: bool, z: float,
                      scale: tuple[float, float], offset: tuple[float, float],
                      stack: _Stack) -> None:
    """A vector layer's layers under ``parent``, points scaled from the SVG's 96-per-inch
    units to the document's pixels and moved by the layer's offset."""
    sx, sy = scale
    width_scale = math.sqrt(sx * sy)

    def moved(curve: Curve) -> Curve:
        points = curve.points * (sx, sy) + offset
        return replace(curve.with_points(points), stroke_width=curve.stroke_width * width_scale)

    for layer in drawing.layers:
        path = layer.path if parent is None else f"{parent}{LAYER_PATH_SEPARATOR}{layer.path}"
        own_parent = parent if layer.parent is None else (
            layer.parent if parent is None else f"{parent}{LAYER_PATH_SEPARATOR}{layer.parent}")
        content = drawing.layer_keys[layer.path]
        pivot = None if content.pivot is None else (content.pivot[0] * sx + offset[0],
                                                    content.pivot[1] * sy + offset[1])
        layer_hidden = hidden or layer.hidden
        stack.layers.append(Layer(path, layer.name, own_parent, layer_hidden))
        stack.contents[path] = LayerKey(
            tuple(moved(curve) for curve in content.guides),
            tuple(moved(curve) for curve in content.curves), content.regions, pivot,
            z if layer.parent is None else content.z, layer_hidden)
