"""Reading one key-frame SVG file into the scene model (DESIGN.md §3; docs/format.md).

The XML is parsed by expat with guards first (no entity declarations, no external entities, no
XInclude, size, nesting and element-count limits), so a hostile file is refused before any work
is done on it. The document is then walked here rather than by ``svgelements.SVG.parse``: the
walk must see hidden subtrees (hidden layers are kept and flagged), multiply group opacities,
tell layers, guide groups and pivots apart, and bound the work a ``<use>`` chain can cause.
svgelements does the SVG grammar: path data (``Path.parse``), transform lists (``Matrix``),
elliptical arcs (centre parametrisation of ``Arc``) and colours (``Color``).

Every problem is an :class:`~dilight_review.errors.InputError` whose message names the file,
the element (``path#stroke-3`` for an element with an id, ``path[12]`` for the twelfth
``<path>`` of the file otherwise) and what is wrong.

Geometry comes out in canvas units: CSS pixels of the root viewport (96 per inch), with the root
``viewBox`` mapped onto it. Curves are float64 arrays of shape ``(3n+1, 2)``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.parsers import expat

import numpy as np
import numpy.typing as npt
import svgelements

from dilight_review.errors import InputError
from dilight_review.scene.model import Curve, FillRule, Layer, LayerKey, Region

FloatArray = npt.NDArray[np.float64]
Affine = tuple[float, float, float, float, float, float]
"""An affine map ``(a, b, c, d, e, f)``: ``x' = a·x + c·y + e``, ``y' = b·x + d·y + f``."""

MAX_SVG_BYTES = 64 * 1024 * 1024
"""Largest key-frame file read, in bytes (a key frame is a drawing, not an archive)."""
MAX_NESTING_DEPTH = 256
"""Deepest element nesting accepted, counting ``<use>`` references as a level each."""
MAX_ELEMENTS = 200_000
"""Most elements a file may contain."""
MAX_DRAWN_ELEMENTS = 100_000
"""Most elements visited once ``<use>`` references are expanded (bounds "use bombs")."""
MAX_SEGMENTS = 1_000_000
"""Most cubic segments a file may produce, all curves together."""
MAX_PATH_DATA_CHARS = 2 * 1024 * 1024
"""Longest ``d`` or ``points`` attribute read, in characters."""
MAX_TRANSFORM_CHARS = 4096
"""Longest ``transform`` value read, in characters."""
MAX_COORDINATE = 1e9
"""Largest absolute coordinate, stroke width or canvas size accepted, in canvas units."""
DEFAULT_CANVAS_SIZE = 100.0
"""Canvas width or height when the root gives neither a size nor a ``viewBox`` (as resvg)."""
IMPLICIT_LAYER_NAME = "drawing"
"""Name of the layer that holds what no layer group holds (or the whole file)."""
LAYER_PATH_SEPARATOR = "/"
SEPARATOR_REPLACEMENT = "\u2215"
"""A ``/`` inside a layer's own name becomes U+2215 DIVISION SLASH, which looks the same."""

SVG_NS = "http://www.w3.org/2000/svg"
XLINK_NS = "http://www.w3.org/1999/xlink"
INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"
KRITA_NS = "http://krita.org/namespaces/svg/krita"
XINCLUDE_NS = "http://www.w3.org/2001/XInclude"
_INKSCAPE_LABEL = f"{{{INKSCAPE_NS}}}label"
_INKSCAPE_GROUPMODE = f"{{{INKSCAPE_NS}}}groupmode"
_KRITA_LABEL = f"{{{KRITA_NS}}}label"
_XLINK_HREF = f"{{{XLINK_NS}}}href"

ROLE_ATTRIBUTE = "data-dilight-role"
Z_ATTRIBUTE = "data-dilight-z"
ROLES = ("guide", "pivot")

_CIRCLE_ARC_PIECES_PER_TURN = 4
"""Arcs are cut into pieces of at most 90° before each piece becomes one cubic."""
_QUARTER_ARC_HANDLE = 4.0 / 3.0 * math.tan(math.pi / 8.0)
"""Handle length, relative to the radius, of the cubic closest to a quarter circle."""

_SHAPE_TAGS = frozenset({"path", "rect", "circle", "ellipse", "line", "polyline", "polygon"})
_FILLABLE_TAGS = _SHAPE_TAGS - {"line"}
_CONTAINER_TAGS = frozenset({"g", "a", "switch", "svg"})

_PROPERTIES = frozenset({
    "fill", "fill-opacity", "fill-rule", "stroke", "stroke-opacity", "stroke-width", "opacity",
    "display", "visibility", "color", "vector-effect", "transform", "stop-color", "stop-opacity",
})
_LENGTH_UNITS = {
    "": 1.0, "px": 1.0, "pt": 96.0 / 72.0, "pc": 16.0, "in": 96.0, "cm": 96.0 / 2.54,
    "mm": 96.0 / 25.4, "q": 96.0 / 101.6, "em": 16.0, "ex": 8.0,
}
_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_LENGTH_RE = re.compile(rf"\s*({_NUMBER})\s*([a-zA-Z]*|%)\s*")
_NUMBER_RE = re.compile(_NUMBER)
_FRACTION_RE = re.compile(rf"\s*({_NUMBER})\s*(%?)\s*")
_ILLUSTRATOR_ESCAPE_RE = re.compile(r"_x([0-9A-Fa-f]{2,6})_")
_ILLUSTRATOR_DUPLICATE_RE = re.compile(r"(?:_\d+_)+$")
_PIVOT_NAME_RE = re.compile(r"pivot(?:[-_ ]?\d+)?")
_SELECTOR_RE = re.compile(r"(\*|[A-Za-z_][\w-]*)?((?:[.#][\w-]+)*)")
_SELECTOR_PART_RE = re.compile(r"([.#])([\w-]+)")
_BRACE_RE = re.compile(r"[{}]")


@dataclass(frozen=True)
class SvgDrawing:
    """One key-frame SVG file in the scene model's terms.

    Attributes:
        width: canvas width in canvas units (CSS pixels of the root viewport).
        height: canvas height in canvas units.
        layers: the file's layers, parents before children, in document order; ``hidden`` is
            whether the layer is hidden in this file.
        layer_keys: what each layer draws, by layer path, in the same order.
    """

    width: float
    height: float
    layers: tuple[Layer, ...]
    layer_keys: Mapping[str, LayerKey]


def read_svg(path: Path) -> SvgDrawing:
    """Read a key-frame SVG file (at most :data:`MAX_SVG_BYTES`).

    Raises:
        InputError: when the file cannot be read or is not a drawing this program accepts.
    """
    return parse_svg(read_limited(path, MAX_SVG_BYTES), str(path))


def read_limited(path: Path, limit: int) -> bytes:
    """The bytes of ``path``, refusing files larger than ``limit`` bytes without reading them.

    Raises:
        InputError: when the file is missing, unreadable or too large.
    """
    try:
        size = path.stat().st_size
        if size > limit:
            raise InputError(path, "", f"the file is {size:,} bytes; the limit is {limit:,}")
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except OSError as error:
        raise InputError(path, "", f"cannot read the file: {error.strerror or error}") from None
    if len(data) > limit:
        raise InputError(path, "", f"the file is larger than the limit of {limit:,} bytes")
    return data


def parse_svg(data: bytes, source: str = "") -> SvgDrawing:
    """Read a key-frame drawing from the bytes of an SVG file.

    Args:
        data: the file's bytes (any encoding its XML declaration names; UTF-8 by default).
        source: the file name, for messages.

    Raises:
        InputError: for anything that is not a well-formed, safe SVG drawing within the limits.
    """
    document = _parse_xml(data, source)
    return _Reader(document, source).read()


# --------------------------------------------------------------------------------------------
# XML with guards


class _Node:
    """An element of the parsed document (a light tree with parent links)."""

    __slots__ = ("attrib", "children", "index", "namespace", "parent", "tag", "text")

    def __init__(self, namespace: str, tag: str, attrib: dict[str, str], parent: _Node | None,
                 index: int) -> None:
        self.namespace = namespace
        self.tag = tag
        self.attrib = attrib
        self.parent = parent
        self.index = index
        self.children: list[_Node] = []
        self.text: list[str] = []

    @property
    def is_svg(self) -> bool:
        return self.namespace in (SVG_NS, "")

    def name(self) -> str:
        """The element as messages name it: ``tag#id``, or ``tag[n]`` for the n-th such tag."""
        element_id = self.attrib.get("id")
        if element_id:
            return f"{self.tag}#{_one_line(element_id)[:80]}"
        return f"{self.tag}[{self.index}]"


@dataclass
class _Document:
    root: _Node
    by_id: dict[str, _Node]
    stylesheet: str


class _Refused(Exception):
    """Raised inside expat handlers to stop parsing with a message."""

    def __init__(self, where: str, problem: str) -> None:
        super().__init__(problem)
        self.where = where
        self.problem = problem


def _split_name(name: str) -> tuple[str, str]:
    namespace, separator, local = name.rpartition("}")
    return (namespace, local) if separator else ("", name)


def _parse_xml(data: bytes, source: str) -> _Document:
    if len(data) > MAX_SVG_BYTES:
        raise InputError(source, "", f"the file is larger than the limit of {MAX_SVG_BYTES:,} bytes")
    if not data.strip():
        raise InputError(source, "", "the file is empty")

    parser = expat.ParserCreate(namespace_separator="}")
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack: list[_Node] = []
    roots: list[_Node] = []
    counts: dict[str, int] = {}
    total = 0

    def start(name: str, attributes: dict[str, str]) -> None:
        nonlocal total
        namespace, tag = _split_name(name)
        counts[tag] = counts.get(tag, 0) + 1
        total += 1
        attrib = {}
        for key, value in attributes.items():
            key_namespace, key_local = _split_name(key)
            attrib[f"{{{key_namespace}}}{key_local}" if key_namespace else key_local] = value
        parent = stack[-1] if stack else None
        node = _Node(namespace, tag, attrib, parent, counts[tag])
        if namespace == XINCLUDE_NS:
            raise _Refused(node.name(), "XInclude is refused (the file would pull in others)")
        if len(stack) >= MAX_NESTING_DEPTH:
            raise _Refused(node.name(), f"elements nest deeper than {MAX_NESTING_DEPTH} levels")
        if total > MAX_ELEMENTS:
            raise _Refused("", f"the file has more than {MAX_ELEMENTS:,} elements")
        if parent is None:
            roots.append(node)
        else:
            parent.children.append(node)
        stack.append(node)

    def end(name: str) -> None:
        stack.pop()

    def characters(text: str) -> None:
        if stack and stack[-1].tag == "style":
            stack[-1].text.append(text)

    def entity_declaration(name: str, is_parameter: bool, *rest: object) -> None:
        kind = "parameter entity" if is_parameter else "entity"
        raise _Refused("DOCTYPE", f"the file declares an XML {kind} ({name}); entity "
                                  "declarations are refused (they can expand without bound or "
                                  "read other files)")

    def external_entity(*args: object) -> int:
        raise _Refused("DOCTYPE", "the file refers to an external entity, which is refused")

    def skipped_entity(name: str, is_parameter: bool) -> None:
        raise _Refused("", f"the file uses the undefined entity &{name};")

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = characters
    parser.EntityDeclHandler = entity_declaration
    parser.UnparsedEntityDeclHandler = lambda *args: entity_declaration(str(args[0]), False)
    parser.ExternalEntityRefHandler = external_entity
    parser.SkippedEntityHandler = skipped_entity
    parser.buffer_text = True
    try:
        parser.Parse(data, True)
    except _Refused as refusal:
        raise InputError(source, refusal.where, refusal.problem) from None
    except expat.ExpatError as error:
        problem = expat.ErrorString(error.code) if error.code else str(error)
        where = f"line {error.lineno}, column {error.offset + 1}"
        if problem == "no element found":
            problem = "the XML ends before the document does (truncated or not XML)"
        raise InputError(source, where, f"not well-formed XML: {problem}") from None
    except (ValueError, LookupError) as error:  # unknown or inconsistent declared encoding
        raise InputError(source, "", f"cannot decode the file: {error}") from None
    if not roots:
        raise InputError(source, "", "the file has no root element")
    root = roots[0]
    if root.tag != "svg" or not root.is_svg:
        raise InputError(source, root.name(), "not an SVG drawing: the root element is "
                                              f"<{root.tag}>, not <svg>")
    by_id: dict[str, _Node] = {}
    sheets: list[str] = []
    for node in _iter_tree(root):
        element_id = node.attrib.get("id")
        if element_id and element_id not in by_id:
            by_id[element_id] = node
        if node.tag == "style" and node.is_svg:
            style_type = node.attrib.get("type", "text/css").strip().lower()
            if style_type in ("", "text/css"):
                sheets.append("".join(node.text))
    return _Document(root, by_id, "\n".join(sheets))


def _iter_tree(root: _Node) -> Iterator[_Node]:
    """Every element under ``root`` (inclusive) in document order, without recursion."""
    pending = [root]
    while pending:
        node = pending.pop()
        yield node
        pending.extend(reversed(node.children))


# --------------------------------------------------------------------------------------------
# CSS: a small, linear-time reader for the stylesheets drawing programs write


@dataclass(frozen=True)
class _Rule:
    tag: str | None
    ids: tuple[str, ...]
    classes: tuple[str, ...]
    specificity: tuple[int, int, int]
    order: int
    declarations: tuple[tuple[str, str, bool], ...]


def _strip_css_comments(text: str) -> str:
    parts = []
    position = 0
    while True:
        start = text.find("/*", position)
        if start < 0:
            parts.append(text[position:])
            break
        parts.append(text[position:start])
        end = text.find("*/", start + 2)
        if end < 0:
            break
        position = end + 2
    return "".join(parts)


def _parse_declarations(text: str) -> list[tuple[str, str, bool]]:
    """``property: value [!important]`` pairs of the properties this reader uses."""
    declarations = []
    for item in _strip_css_comments(text).split(";"):
        name, colon, value = item.partition(":")
        if not colon:
            continue
        name = name.strip().lower()
        if name not in _PROPERTIES:
            continue
        value = value.strip()
        important = False
        if value.lower().endswith("!important"):
            value = value[: -len("!important")].rstrip()
            important = True
        if value:
            declarations.append((name, value, important))
    return declarations


def _block_end(text: str, brace: int) -> int:
    """Index after the ``}`` that closes the block opened at ``brace`` (``len(text)`` if none)."""
    depth = 0
    for match in _BRACE_RE.finditer(text, brace):
        depth += 1 if match.group() == "{" else -1
        if depth == 0:
            return match.end()
    return len(text)


def _parse_stylesheet(text: str) -> list[_Rule]:
    """Rules with simple selectors (``*``, ``tag``, ``.class``, ``#id`` and their compounds).

    Other selectors never match; at-rules (``@media`` …) are skipped; an unclosed last rule
    is ignored.
    """
    text = _strip_css_comments(text)
    rules: list[_Rule] = []
    position = 0
    length = len(text)
    while position < length:
        while position < length and (text[position].isspace() or text[position] in ";}"):
            position += 1
        if position >= length:
            break
        brace = text.find("{", position)
        if text[position] == "@":
            semicolon = text.find(";", position)
            if brace < 0 or 0 <= semicolon < brace:
                position = length if semicolon < 0 else semicolon + 1
            else:
                position = _block_end(text, brace)
            continue
        if brace < 0:
            break
        close = text.find("}", brace)
        if close < 0:
            break
        body = text[brace + 1 : close]
        if "{" in body:
            position = _block_end(text, brace)
            continue
        declarations = tuple(_parse_declarations(body))
        for selector in text[position:brace].split(","):
            match = _SELECTOR_RE.fullmatch(selector.strip())
            if not declarations or match is None or not selector.strip():
                continue
            tag = match.group(1)
            parts = _SELECTOR_PART_RE.findall(match.group(2))
            ids = tuple(name for kind, name in parts if kind == "#")
            classes = tuple(name for kind, name in parts if kind == ".")
            specificity = (len(ids), len(classes), 1 if tag and tag != "*" else 0)
            rules.append(_Rule(None if tag in (None, "*") else tag, ids, classes, specificity,
                               len(rules), declarations))
        position = close + 1
    return rules


class _StyleSheet:
    """The document's rules, indexed for matching."""

    def __init__(self, rules: list[_Rule]) -> None:
        self._by_id: dict[str, list[_Rule]] = {}
        self._by_class: dict[str, list[_Rule]] = {}
        self._by_tag: dict[str, list[_Rule]] = {}
        self._universal: list[_Rule] = []
        for rule in rules:
            if rule.ids:
                self._by_id.setdefault(rule.ids[0], []).append(rule)
            elif rule.classes:
                self._by_class.setdefault(rule.classes[0], []).append(rule)
            elif rule.tag:
                self._by_tag.setdefault(rule.tag, []).append(rule)
            else:
                self._universal.append(rule)

    def matching(self, node: _Node) -> list[_Rule]:
        element_id = node.attrib.get("id", "")
        classes = set(node.attrib.get("class", "").split())
        candidates = list(self._universal)
        candidates += self._by_tag.get(node.tag, [])
        if element_id:
            candidates += self._by_id.get(element_id, [])
        for name in classes:
            candidates += self._by_class.get(name, [])
        return [
            rule for rule in candidates
            if (rule.tag is None or rule.tag == node.tag)
            and all(name == element_id for name in rule.ids)
            and all(name in classes for name in rule.classes)
        ]


# --------------------------------------------------------------------------------------------
# Values


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _affine_compose(outer: Affine, inner: Affine) -> Affine:
    """The map that applies ``inner`` first, then ``outer``."""
    a1, b1, c1, d1, e1, f1 = outer
    a2, b2, c2, d2, e2, f2 = inner
    return (a1 * a2 + c1 * b2, b1 * a2 + d1 * b2, a1 * c2 + c1 * d2, b1 * c2 + d1 * d2,
            a1 * e2 + c1 * f2 + e1, b1 * e2 + d1 * f2 + f1)


IDENTITY: Affine = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)


def _translation(x: float, y: float) -> Affine:
    return (1.0, 0.0, 0.0, 1.0, x, y)


def apply_affine(matrix: Affine, points: FloatArray) -> FloatArray:
    """``points`` (shape ``(m, 2)``) mapped by ``matrix``; a new array of the same shape."""
    a, b, c, d, e, f = matrix
    return points @ np.array([[a, b], [c, d]]) + np.array([e, f])


def decode_illustrator_id(text: str) -> str:
    """An Illustrator id as the layer name it encodes.

    ``_xHH_`` escapes become the character (``arm_x28_L_x29_`` → ``arm(L)``, ``_x20_`` → a
    space) and a trailing duplicate suffix ``_1_``, ``_2_`` … is dropped.
    """
    text = _ILLUSTRATOR_DUPLICATE_RE.sub("", text)

    def character(match: re.Match[str]) -> str:
        code = int(match.group(1), 16)
        if code > 0x10FFFF or 0xD800 <= code <= 0xDFFF:
            return match.group(0)
        return chr(code)

    return _ILLUSTRATOR_ESCAPE_RE.sub(character, text)


def _clean_name(text: str | None) -> str:
    if not text:
        return ""
    return _one_line(text).replace(LAYER_PATH_SEPARATOR, SEPARATOR_REPLACEMENT)


def _names(node: _Node) -> list[str]:
    """The names a drawing program may have given an element, most specific first."""
    attrib = node.attrib
    names = [attrib.get(_INKSCAPE_LABEL), attrib.get(_KRITA_LABEL), attrib.get("data-name")]
    element_id = attrib.get("id")
    if element_id:
        names.append(decode_illustrator_id(element_id))
    return [name for name in (_clean_name(name) for name in names) if name]


@dataclass(frozen=True)
class _Inherited:
    """Inherited properties, as specified strings (resolved where they are used)."""

    fill: str = "black"
    fill_opacity: str = "1"
    fill_rule: str = "nonzero"
    stroke: str = "none"
    stroke_opacity: str = "1"
    stroke_width: str = "1"
    visibility: str = "visible"
    color: str = "black"


_INHERITED_FIELDS = {
    "fill": "fill", "fill-opacity": "fill_opacity", "fill-rule": "fill_rule",
    "stroke": "stroke", "stroke-opacity": "stroke_opacity", "stroke-width": "stroke_width",
    "visibility": "visibility", "color": "color",
}


@dataclass
class _LayerState:
    path: str
    name: str
    parent: str | None
    hidden: bool
    z: float
    guides: list[Curve] = field(default_factory=list)
    curves: list[Curve] = field(default_factory=list)
    regions: list[Region] = field(default_factory=list)
    pivot: tuple[float, float] | None = None
    children: _Siblings | None = None


@dataclass
class _Siblings:
    """The names and count of the layers under one parent, for naming and z order."""

    names: set[str] = field(default_factory=set)
    count: int = 0

    def claim(self, name: str) -> str:
        unique = name
        number = 2
        while unique in self.names:
            unique = f"{name} ({number})"
            number += 1
        self.names.add(unique)
        self.count += 1
        return unique


@dataclass(frozen=True)
class _Context:
    """What a node inherits from where it is drawn."""

    ctm: Affine
    viewport: tuple[float, float]
    inherited: _Inherited
    opacity: float
    layer: _LayerState | None
    in_guides: bool
    suppressed: bool
    relative_visibility: str
    display_none_above: bool
    depth: int
    via_use: bool
    root_viewport_ctm: Affine


@dataclass(frozen=True)
class _Subpath:
    points: FloatArray
    closed: bool


class _Reader:
    """Walks a parsed document and collects layers, curves, regions and pivots."""

    def __init__(self, document: _Document, source: str) -> None:
        self.document = document
        self.source = source
        self.stylesheet = _StyleSheet(_parse_stylesheet(document.stylesheet))
        self.inkscape_mode = any(
            node.tag == "g" and node.is_svg
            and node.attrib.get(_INKSCAPE_GROUPMODE, "").strip() == "layer"
            for node in _iter_tree(document.root)
        )
        self.layers: list[_LayerState] = []
        self.top_level = _Siblings()
        self.implicit_layer: _LayerState | None = None
        self.assigned_ids: set[str] = set()
        self.visited = 0
        self.segments = 0
        self.active: set[int] = set()
        self._declared_cache: dict[int, dict[str, str]] = {}
        self._local_cache: dict[tuple[int, tuple[float, float]], list[_Subpath]] = {}

    # ---- errors and values

    def error(self, node: _Node | None, problem: str) -> InputError:
        return InputError(self.source, node.name() if node is not None else "", problem)

    def declared(self, node: _Node) -> dict[str, str]:
        """Specified values of the properties this reader uses, after the CSS cascade."""
        cached = self._declared_cache.get(id(node))
        if cached is not None:
            return cached
        ranked: list[tuple[tuple[int, int, int, int, int], str, str]] = []
        for name in _PROPERTIES:
            value = node.attrib.get(name)
            if value is not None and value.strip():
                ranked.append(((0, 0, 0, 0, 0), name, value.strip()))
        for rule in self.stylesheet.matching(node):
            for name, value, important in rule.declarations:
                ranked.append(((3 if important else 1, *rule.specificity, rule.order), name, value))
        style = node.attrib.get("style")
        if style:
            for order, (name, value, important) in enumerate(_parse_declarations(style)):
                ranked.append(((4 if important else 2, 0, 0, 0, order), name, value))
        ranked.sort(key=lambda item: item[0])
        declared = {name: value for _, name, value in ranked}
        self._declared_cache[id(node)] = declared
        return declared

    def length(self, node: _Node, attribute: str, value: str | None, reference: float,
               default: float = 0.0) -> float:
        """A length in user units; percentages of ``reference``."""
        if value is None or not value.strip():
            return default
        match = _LENGTH_RE.fullmatch(value)
        unit = match.group(2).lower() if match else ""
        if match is None or (unit != "%" and unit not in _LENGTH_UNITS):
            raise self.error(node, f'{attribute}="{_one_line(value)[:40]}" is not a length')
        amount = float(match.group(1))
        result = amount * reference / 100.0 if unit == "%" else amount * _LENGTH_UNITS[unit]
        if not math.isfinite(result) or abs(result) > MAX_COORDINATE:
            raise self.error(node, f"{attribute}={_one_line(value)[:40]} is out of range "
                                   f"(beyond ±{MAX_COORDINATE:g})")
        return result

    def fraction(self, node: _Node, attribute: str, value: str | None) -> float:
        """An opacity-like number or percentage, clamped to [0, 1]."""
        if value is None or value.strip().lower() in ("", "inherit", "initial", "unset"):
            return 1.0
        match = _FRACTION_RE.fullmatch(value)
        if match is None:
            raise self.error(node, f'{attribute}="{_one_line(value)[:40]}" is not a number')
        amount = float(match.group(1)) / (100.0 if match.group(2) else 1.0)
        if math.isnan(amount):
            raise self.error(node, f"{attribute} is not a number")
        return min(1.0, max(0.0, amount))

    def transform(self, node: _Node, value: str | None, viewport: tuple[float, float]) -> Affine:
        if value is None or not value.strip() or value.strip().lower() == "none":
            return IDENTITY
        if len(value) > MAX_TRANSFORM_CHARS:
            raise self.error(node, f"the transform is longer than {MAX_TRANSFORM_CHARS} characters")
        depth = 0
        for character in value:
            if character == "(":
                depth += 1
            elif character == ")":
                depth -= 1
            if depth not in (0, 1):
                raise self.error(node, "the transform has unbalanced parentheses")
        if depth:
            raise self.error(node, "the transform has unbalanced parentheses")
        try:
            matrix = svgelements.Matrix(value, ppi=96.0, width=viewport[0], height=viewport[1])
            components: Affine = (float(matrix.a), float(matrix.b), float(matrix.c),
                                  float(matrix.d), float(matrix.e), float(matrix.f))
        except Exception as error:  # svgelements raises several types on odd input
            raise self.error(node, f"cannot read the transform: {error or type(error).__name__}"
                             ) from None
        if not all(math.isfinite(component) and abs(component) <= MAX_COORDINATE
                   for component in components):
            raise self.error(node, "the transform has a number that is not finite or is too large")
        return components
