"""Reading one key-frame SVG file into the scene model (docs/format.md).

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
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt
import svgelements

from dilight_review.errors import InputError
from dilight_review.scene.model import (
    Curve,
    FillRule,
    Layer,
    LayerKey,
    LineCap,
    LineJoin,
    Region,
)
from dilight_review.scene.svg_css import (
    MAX_CSS_RULES,
    PROPERTIES,
    StyleSheet,
    parse_declarations,
    parse_stylesheet,
)
from dilight_review.scene.svg_geometry import (
    Subpath,
    SubpathBuilder,
    add_arc,
    add_ellipse,
    add_rounded_rectangle,
    point_xy,
)
from dilight_review.scene.svg_xml import (
    MAX_NESTING_DEPTH,
    MAX_PATH_DATA_CHARS,
    MAX_SEGMENTS,
    NUMBER,
    NUMBER_RE,
    Document,
    Node,
    iter_tree,
    one_line,
    parse_document,
)

FloatArray = npt.NDArray[np.float64]
Affine = tuple[float, float, float, float, float, float]
"""An affine map ``(a, b, c, d, e, f)``: ``x' = a·x + c·y + e``, ``y' = b·x + d·y + f``."""

#: A curve or a region: what a group composites.
_Scoped = TypeVar("_Scoped", Curve, Region)

MAX_DRAWN_ELEMENTS = 100_000
"""Most elements visited once ``<use>`` references are expanded (bounds "use bombs")."""
MAX_LABEL_CHARS = 1024
"""Longest label kept of an element's name (the scene format's limit)."""
MAX_TRANSFORM_CHARS = 4096
"""Longest ``transform`` value read, in characters."""
MAX_CSS_WORK = 5_000_000
"""Most rule-against-element checks the stylesheet may cost in a file."""
MAX_COORDINATE = 1e9
"""Largest absolute coordinate, stroke width or canvas size accepted, in canvas units."""
DEFAULT_CANVAS_SIZE = 100.0
"""Canvas width or height when the root gives neither a size nor a ``viewBox`` (as resvg)."""
IMPLICIT_LAYER_NAME = "drawing"
"""Name of the layer that holds what no layer group holds (or the whole file)."""
LAYER_PATH_SEPARATOR = "/"
SEPARATOR_REPLACEMENT = "\u2215"
"""A ``/`` inside a layer's own name becomes U+2215 DIVISION SLASH, which looks the same."""

XLINK_NS = "http://www.w3.org/1999/xlink"
INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"
KRITA_NS = "http://krita.org/namespaces/svg/krita"
SERIF_NS = "http://www.serif.com/"
_INKSCAPE_LABEL = f"{{{INKSCAPE_NS}}}label"
_INKSCAPE_GROUPMODE = f"{{{INKSCAPE_NS}}}groupmode"
_KRITA_LABEL = f"{{{KRITA_NS}}}label"
_SERIF_ID = f"{{{SERIF_NS}}}id"
_XLINK_HREF = f"{{{XLINK_NS}}}href"

ROLE_ATTRIBUTE = "data-dilight-role"
Z_ATTRIBUTE = "data-dilight-z"
ROLES = ("guide", "pivot")


_SHAPE_TAGS = frozenset({"path", "rect", "circle", "ellipse", "line", "polyline", "polygon"})
_FILLABLE_TAGS = _SHAPE_TAGS - {"line"}
_CONTAINER_TAGS = frozenset({"g", "a", "switch", "svg"})

_LINEJOIN_READ: dict[str, LineJoin] = {
    "miter": "miter", "round": "round", "bevel": "bevel",
    # SVG 2's joins that fall back to a miter where they are not drawn (as resvg does)
    "miter-clip": "miter", "arcs": "miter",
}
_LENGTH_UNITS = {
    "": 1.0, "px": 1.0, "pt": 96.0 / 72.0, "pc": 16.0, "in": 96.0, "cm": 96.0 / 2.54,
    "mm": 96.0 / 25.4, "q": 96.0 / 101.6, "em": 16.0, "rem": 16.0, "ex": 8.0, "ch": 8.0,
}
"""Canvas units per unit; font-relative units assume the 16 px default font."""
_VIEWPORT_UNITS = ("vw", "vh", "vmin", "vmax")
_LENGTH_RE = re.compile(rf"\s*({NUMBER})\s*([a-zA-Z]*|%)\s*")
_TRANSFORM_FUNCTION_RE = re.compile(r"([A-Za-z]+)\s*\(([^()]*)\)")
_TRANSFORM_ARGUMENT_RE = re.compile(rf"{NUMBER}(?:[a-zA-Z]+|%)?")
_FRACTION_RE = re.compile(rf"\s*({NUMBER})\s*(%?)\s*")
_ILLUSTRATOR_ESCAPE_RE = re.compile(r"_x([0-9A-Fa-f]{2,6})_")
_ILLUSTRATOR_DUPLICATE_RE = re.compile(r"(?:_\d+_)+$")
_NAME_WORD_RE = re.compile(r"[A-Z]?[a-z]+|[A-Z]+(?![a-z])")
_GENERATED_ROOT_ID_RE = re.compile(r"svg(?:root)?\d*", re.IGNORECASE)
_PHYSICAL_UNITS = frozenset({"pt", "pc", "mm", "cm", "in", "q"})


@dataclass(frozen=True)
class SvgDrawing:
    """One key-frame SVG file in the scene model's terms.

    Attributes:
        width: canvas width in canvas units (CSS pixels of the root viewport).
        height: canvas height in canvas units.
        layers: the file's layers, parents before children, in document order; ``hidden`` is
            whether the layer is hidden in this file.
        layer_keys: what each layer draws, by layer path, in the same order.
        canvas_given: whether the root gives a size or a ``viewBox``; without either the canvas
            is the 100 × 100 default and the caller may choose another (OpenToonz writes no
            size).
        bounds: ``(x_min, y_min, x_max, y_max)`` of every curve's and guideline's control
            points in canvas units, ``None`` for a drawing without curves.
        warnings: one line each (element first, without the file name) for what was guessed:
            a pivot read from a path, a canvas size that depends on a resolution.
    """

    width: float
    height: float
    layers: tuple[Layer, ...]
    layer_keys: Mapping[str, LayerKey]
    canvas_given: bool = True
    bounds: tuple[float, float, float, float] | None = None
    warnings: tuple[str, ...] = ()


def parse_svg(data: bytes, source: str = "", layer_name: str | None = None) -> SvgDrawing:
    """Read a key-frame drawing from the bytes of an SVG file.

    Args:
        data: the file's bytes (any encoding its XML declaration names; UTF-8 by default).
        source: the file name, for messages.
        layer_name: read the whole file as one layer of this name (its groups with their
            own guides or pivot as its sub-layers), as for a Krita vector layer; its canvas
            is then the enclosing document's business (no warning about its units).

    Raises:
        InputError: for anything that is not a well-formed, safe SVG drawing within the limits.
    """
    document = parse_document(data, source)
    return _Reader(document, source, layer_name).read()


# --------------------------------------------------------------------------------------------
# Values


def _length_unit(value: str) -> str:
    """The unit of a length as written (``"pt"`` for ``"460.8pt"``), lower case; ``""`` when
    none or unreadable."""
    match = _LENGTH_RE.fullmatch(value) if value else None
    return match.group(2).lower() if match else ""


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
    with np.errstate(all="ignore"):  # overflow gives inf or NaN, which callers refuse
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
    return one_line(text).replace(LAYER_PATH_SEPARATOR, SEPARATOR_REPLACEMENT)


def _names(node: Node) -> list[str]:
    """The names a drawing program may have given an element, most specific first."""
    attrib = node.attrib
    names = [attrib.get(_INKSCAPE_LABEL), attrib.get(_KRITA_LABEL), attrib.get(_SERIF_ID),
             attrib.get("data-name")]
    element_id = attrib.get("id")
    if element_id:
        names.append(decode_illustrator_id(element_id))
    return [name for name in (_clean_name(name) for name in names) if name]


def _label(node: Node) -> str:
    """The name a drawing program gave an element (:func:`_names`' first) when it says more
    than the element's id; ``""`` otherwise."""
    names = _names(node)
    element_id = _clean_name(node.attrib.get("id"))
    return names[0][:MAX_LABEL_CHARS] if names and names[0] != element_id else ""


def _has_word(text: str, word: str) -> bool:
    """Whether ``text`` holds ``word`` as a word of its own, in any case: words are split at
    anything that is not a letter and at lower-to-upper case changes (``torso-pivot``,
    ``pivot_1_``, ``armPivot`` and ``PIVOT`` hold ``pivot``; ``pivots`` does not)."""
    return any(part.lower() == word for part in _NAME_WORD_RE.findall(text))


def _is_pivot_named(node: Node) -> bool:
    """Whether the element's name, id or one of its classes contains the word ``pivot``."""
    candidates = _names(node) + node.attrib.get("class", "").split()
    return any(_has_word(name, "pivot") for name in candidates)


def _is_guide_group(node: Node) -> bool:
    """A ``<g>`` named as a guide group (label, ``data-name`` or id containing ``guide``)."""
    return node.tag == "g" and any("guide" in name.lower() for name in _names(node))


@dataclass(frozen=True)
class _Inherited:
    """Inherited properties, as specified strings (resolved where they are used)."""

    fill: str = "black"
    fill_opacity: str = "1"
    fill_rule: str = "nonzero"
    stroke: str = "none"
    stroke_opacity: str = "1"
    stroke_width: str = "1"
    stroke_linecap: str = "butt"
    stroke_linejoin: str = "miter"
    stroke_miterlimit: str = "4"
    visibility: str = "visible"
    color: str = "black"


_INHERITED_FIELDS = {
    "fill": "fill", "fill-opacity": "fill_opacity", "fill-rule": "fill_rule",
    "stroke": "stroke", "stroke-opacity": "stroke_opacity", "stroke-width": "stroke_width",
    "stroke-linecap": "stroke_linecap", "stroke-linejoin": "stroke_linejoin",
    "stroke-miterlimit": "stroke_miterlimit", "visibility": "visibility", "color": "color",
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
    children: _Siblings = field(default_factory=lambda: _Siblings())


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
    scope: _Scope | None = None


#: ``(visit number, opacity)`` of each node on the way down from a scope's group to a node
_Way = tuple[tuple[int, float], ...]


@dataclass(frozen=True)
class _Scope:
    """The outermost group of a layer drawn with an opacity below 1 (the layer's own group when
    that is), whose fills and strokes are composited as a whole, and the way down from it to
    the node being read.

    Attributes:
        id: the group's id, unique in the file (``_Reader.group_id``).
        way: ``(visit number, opacity)`` of each node from the group down, ``opacity`` being
            the product of ``opacity`` over the node and its ancestors.
    """

    id: str
    way: _Way

    def down(self, visit: int, opacity: float) -> _Scope:
        """The scope as seen from a child node of the current one."""
        return _Scope(self.id, (*self.way, (visit, opacity)))


def composited_at(ways: list[tuple[_Way, str]]) -> tuple[str, float]:
    """What the elements of one scope are composited as, from each element's way down
    (``_Scope.way`` ending at the element) and id: the deepest node holding them all, with its
    opacity (nested layers, each with a single child, are one layer at the product of their
    opacities). That node is the element itself when the scope holds one element; its id is
    then the element's, else the scope's (``""``)."""
    first = ways[0][0]
    common = len(first)
    for way, _ in ways[1:]:
        shared = 0
        while shared < min(common, len(way)) and way[shared][0] == first[shared][0]:
            shared += 1
        common = shared
    element = ways[0][1] if len(ways) == 1 else ""
    return element, first[common - 1][1]


class _Reader:
    """Walks a parsed document and collects layers, curves, regions and pivots."""

    def __init__(self, document: Document, source: str,
                 layer_name: str | None = None) -> None:
        self.document = document
        self.source = source
        rules = parse_stylesheet(document.stylesheet)
        if len(rules) > MAX_CSS_RULES:
            raise InputError(source, "style", f"the stylesheet has more than {MAX_CSS_RULES:,} "
                                              "rules")
        self.stylesheet = StyleSheet(rules)
        self.css_work = 0
        self.inkscape_mode = any(
            node.tag == "g" and node.is_svg
            and node.attrib.get(_INKSCAPE_GROUPMODE, "").strip() == "layer"
            for node in iter_tree(document.root)
        )
        self.layers: list[_LayerState] = []
        self.top_level = _Siblings()
        self.implicit_layer: _LayerState | None = None
        self.warnings: list[str] = []
        self.canvas_given = True
        root_id = decode_illustrator_id(document.root.attrib.get("id", "").strip())
        self.root_layer_name = "" if (self.inkscape_mode or not root_id or
                                      _GENERATED_ROOT_ID_RE.fullmatch(root_id)) \
            else _clean_name(root_id)
        self.embedded = layer_name is not None
        """A layer inside another document (Krita's), whose canvas that document sets."""
        if layer_name is not None:
            self.inkscape_mode = False
            self.root_layer_name = _clean_name(layer_name) or IMPLICIT_LAYER_NAME
        """Illustrator writes a one-layer document with the layer's name as the root id and
        the layer's content directly under the root: the whole file is then that layer."""
        self.assigned_ids: set[str] = set()
        self.scoped: dict[str, list[tuple[_Way, str]]] = {}
        """The elements read in each scope by its id: their way down and id."""
        self.visited = 0
        self.segments = 0
        self.active: set[int] = set()
        self.canvas = (DEFAULT_CANVAS_SIZE, DEFAULT_CANVAS_SIZE)
        self._declared_cache: dict[int, dict[str, str]] = {}
        self._next_suffix: dict[str, int] = {}
        self._changes_cache: dict[int, dict[str, str]] = {}
        self._measures: dict[int, tuple[int, int]] = {}
        self._measuring: set[int] = set()
        self._local_cache: dict[tuple[int, tuple[float, float]], list[Subpath]] = {}

    # ---- errors and values

    def error(self, node: Node | None, problem: str) -> InputError:
        return InputError(self.source, node.name() if node is not None else "", problem)

    def declared(self, node: Node) -> dict[str, str]:
        """Specified values of the properties this reader uses, after the CSS cascade."""
        cached = self._declared_cache.get(id(node))
        if cached is not None:
            return cached
        ranked: list[tuple[tuple[int, int, int, int, int], str, str]] = []
        for name in PROPERTIES:
            value = node.attrib.get(name)
            if value is not None and value.strip():
                ranked.append(((0, 0, 0, 0, 0), name, value.strip()))
        candidates = self.stylesheet.candidates(node)
        self.css_work += len(candidates)
        if self.css_work > MAX_CSS_WORK:
            raise self.error(node, "the stylesheet costs too much to apply (more than "
                                   f"{MAX_CSS_WORK:,} rule checks)")
        for rule in self.stylesheet.matching(node, candidates):
            for name, value, important in rule.declarations:
                ranked.append(((3 if important else 1, *rule.specificity, rule.order), name, value))
        style = node.attrib.get("style")
        if style:
            for order, (name, value, important) in enumerate(parse_declarations(style)):
                ranked.append(((4 if important else 2, 0, 0, 0, order), name, value))
        ranked.sort(key=lambda item: item[0])
        declared = {name: value for _, name, value in ranked}
        self._declared_cache[id(node)] = declared
        return declared

    def length(self, node: Node, attribute: str, value: str | None, reference: float,
               default: float = 0.0) -> float:
        """A length in user units; percentages of ``reference``."""
        if value is None or not value.strip():
            return default
        match = _LENGTH_RE.fullmatch(value)
        unit = match.group(2).lower() if match else ""
        if match is None or not (unit == "%" or unit in _LENGTH_UNITS or unit in _VIEWPORT_UNITS):
            raise self.error(node, f'{attribute}="{one_line(value)[:40]}" is not a length')
        amount = float(match.group(1))
        if unit == "%":
            result = amount * reference / 100.0
        elif unit in _VIEWPORT_UNITS:
            width, height = self.canvas
            side = {"vw": width, "vh": height, "vmin": min(width, height),
                    "vmax": max(width, height)}[unit]
            result = amount * side / 100.0
        else:
            result = amount * _LENGTH_UNITS[unit]
        if not math.isfinite(result) or abs(result) > MAX_COORDINATE:
            raise self.error(node, f"{attribute}={one_line(value)[:40]} is out of range "
                                   f"(beyond ±{MAX_COORDINATE:g})")
        return result

    def fraction(self, node: Node, attribute: str, value: str | None) -> float:
        """An opacity-like number or percentage, clamped to [0, 1]."""
        if value is None:
            return 1.0
        amount = _fraction(value)
        if amount is None:
            raise self.error(node, f'{attribute}="{one_line(value)[:40]}" is not a number')
        return amount

    def transform(self, node: Node, value: str | None, viewport: tuple[float, float]) -> Affine:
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
        for function in _TRANSFORM_FUNCTION_RE.finditer(value):
            for argument in re.split(r"[\s,]+", function.group(2).strip()):
                if argument and not _TRANSFORM_ARGUMENT_RE.fullmatch(argument):
                    raise self.error(node, f"{function.group(1)}() has "
                                           f"{one_line(argument)[:40]!r} where a number "
                                           "should be")
        try:
            matrix = svgelements.Matrix(value, ppi=96.0, width=viewport[0], height=viewport[1])
            components: Affine = (float(matrix.a), float(matrix.b), float(matrix.c),
                                  float(matrix.d), float(matrix.e), float(matrix.f))
        except IndexError:
            raise self.error(node, "a transform function has too few numbers") from None
        except Exception as error:  # svgelements raises several types on odd input
            raise self.error(node, f"cannot read the transform: {error or type(error).__name__}"
                             ) from None
        if not all(math.isfinite(component) and abs(component) <= MAX_COORDINATE
                   for component in components):
            raise self.error(node, "the transform has a number that is not finite or is too large")
        return components

    def number(self, node: Node, attribute: str, value: str) -> float:
        """A plain finite number within ±:data:`MAX_COORDINATE`."""
        text = value.strip()
        if not NUMBER_RE.fullmatch(text):
            raise self.error(node, f'{attribute}="{one_line(value)[:40]}" is not a number')
        amount = float(text)
        if not math.isfinite(amount) or abs(amount) > MAX_COORDINATE:
            raise self.error(node, f"{attribute}={text[:40]} is out of range")
        return amount

    def viewbox(self, node: Node) -> tuple[float, float, float, float] | None:
        value = node.attrib.get("viewBox")
        if value is None or not value.strip():
            return None
        parts = value.replace(",", " ").split()
        if len(parts) != 4 or not all(NUMBER_RE.fullmatch(part) for part in parts):
            raise self.error(node, f'viewBox="{one_line(value)[:60]}" is not four numbers')
        x, y, width, height = (float(part) for part in parts)
        if not all(math.isfinite(number) and abs(number) <= MAX_COORDINATE
                   for number in (x, y, width, height)):
            raise self.error(node, "the viewBox has a number that is not finite or is too large")
        if width <= 0 or height <= 0:
            raise self.error(node, "the viewBox width and height must be positive")
        return x, y, width, height

    # ---- the walk

    def read(self) -> SvgDrawing:
        root = self.document.root
        viewbox = self.viewbox(root)
        width, height = self.canvas_size(root, viewbox)
        self.canvas = (width, height)
        viewport_ctm = IDENTITY
        if viewbox is not None:
            viewport_ctm = viewbox_transform(viewbox, root.attrib.get("preserveAspectRatio"),
                                             0.0, 0.0, width, height)
        context = _Context(
            ctm=IDENTITY, viewport=(width, height), inherited=_Inherited(), opacity=1.0,
            layer=None, in_guides=False, suppressed=False, relative_visibility="visible",
            display_none_above=False, depth=0, via_use=False, root_viewport_ctm=viewport_ctm,
        )
        self.measure(root)
        if self.root_layer_name:
            name = self.top_level.claim(self.root_layer_name)
            self.implicit_layer = _LayerState(name, name, None, False, 0.0)
            self.layers.append(self.implicit_layer)
            context = replace(context, layer=self.implicit_layer)
        self.visit(root, context)
        self.resolve_scopes()
        layers = tuple(Layer(state.path, state.name, state.parent, state.hidden)
                       for state in self.layers)
        layer_keys = {
            state.path: LayerKey(tuple(state.guides), tuple(state.curves), tuple(state.regions),
                                 state.pivot, state.z, state.hidden)
            for state in self.layers
        }
        return SvgDrawing(width, height, layers, layer_keys, self.canvas_given,
                          self.bounds(), tuple(self.warnings))

    def resolve_scopes(self) -> None:
        """Give the curves and regions read in a scope the id and opacity they are
        composited at (``composited_at``)."""
        if not self.scoped:
            return
        resolved = {scope: composited_at(ways) for scope, ways in self.scoped.items()}

        def composited(item: _Scoped) -> _Scoped:
            if item.element not in resolved:
                return item
            element, opacity = resolved[item.element]
            element = element or item.element
            return replace(item, element=element if element != item.id else "",
                           element_opacity=opacity)

        for state in self.layers:
            state.curves[:] = [composited(curve) for curve in state.curves]
            state.regions[:] = [composited(region) for region in state.regions]

    def bounds(self) -> tuple[float, float, float, float] | None:
        """The box around every curve's and guideline's control points (see SvgDrawing)."""
        arrays = [curve.points for state in self.layers for curve in (*state.curves,
                                                                       *state.guides)]
        if not arrays:
            return None
        stacked = np.concatenate(arrays)
        low, high = stacked.min(axis=0), stacked.max(axis=0)
        return float(low[0]), float(low[1]), float(high[0]), float(high[1])

    def canvas_size(self, root: Node,
                    viewbox: tuple[float, float, float, float] | None) -> tuple[float, float]:
        """The root viewport in CSS pixels: width/height, else the viewBox, else 100 × 100."""

        def given(name: str) -> float | None:
            value = root.attrib.get(name)
            if value is None or not value.strip() or value.strip().endswith("%"):
                return None
            return self.length(root, name, value, 0.0)

        width, height = given("width"), given("height")
        self.canvas_given = not (width is None and height is None and viewbox is None)
        units = sorted({_length_unit(root.attrib.get(name, "")) for name in ("width", "height")}
                       & _PHYSICAL_UNITS)
        if units and not self.embedded:
            self.warnings.append(
                f"{root.name()}: the canvas size is given in {' and '.join(units)} "
                f"({one_line(root.attrib.get('width', ''))} × "
                f"{one_line(root.attrib.get('height', ''))}), read at 96 per inch; the "
                "program that wrote it may have meant another resolution (Krita writes its "
                "own into these units), which gives another size in pixels")
        if viewbox is not None:
            aspect = viewbox[2] / viewbox[3]
            if width is None and height is None:
                width, height = viewbox[2], viewbox[3]
            elif width is None:
                width = (height or 0.0) * aspect
            elif height is None:
                height = width / aspect
        width = DEFAULT_CANVAS_SIZE if width is None else width
        height = DEFAULT_CANVAS_SIZE if height is None else height
        for name, size in (("width", width), ("height", height)):
            if not math.isfinite(size) or size <= 0:
                raise self.error(root, f"the canvas {name} must be positive, got {size:g}")
            if size > MAX_COORDINATE:
                raise self.error(root, f"the canvas {name} {size:g} is too large")
        return width, height

    def visit(self, node: Node, context: _Context,
              size_override: tuple[str | None, str | None] = (None, None),
              referenced: bool = False) -> None:
        """Read ``node`` (any element) drawn in ``context``; ``referenced`` when a ``<use>``
        draws it, whose ``width`` and ``height`` are ``size_override``."""
        if not node.is_svg:
            return
        tag = node.tag
        if not (tag in _CONTAINER_TAGS or tag in _SHAPE_TAGS or tag == "use"
                or (tag == "symbol" and referenced)):
            return
        if not referenced:
            size_override = (None, None)
        self.visited += 1
        visit = self.visited
        if self.visited > MAX_DRAWN_ELEMENTS:
            raise self.error(node, f"the drawing has more than {MAX_DRAWN_ELEMENTS:,} elements "
                                   "once <use> references are expanded")
        if context.depth >= MAX_NESTING_DEPTH:
            raise self.error(node, f"elements nest deeper than {MAX_NESTING_DEPTH} levels once "
                                   "<use> references are expanded")
        role = node.attrib.get(ROLE_ATTRIBUTE, "").strip().lower()
        if role and role not in ROLES:
            raise self.error(node, f'{ROLE_ATTRIBUTE}="{role[:40]}" is not one of '
                                   f"{', '.join(ROLES)}")
        declared = self.declared(node)
        changes = self._changes_cache.get(id(node))
        if changes is None:
            changes = self._changes_cache[id(node)] = _inherited_changes(declared)
        inherited = _inherit(context.inherited, changes)
        display_none = declared.get("display", "").strip().lower() == "none"
        own_visibility = declared.get("visibility", "").strip().lower()
        relative_visibility = (own_visibility if own_visibility in ("visible", "hidden", "collapse")
                               else context.relative_visibility)
        opacity = context.opacity * self.fraction(node, "opacity", declared.get("opacity"))
        ctm = _affine_compose(context.ctm,
                              self.transform(node, declared.get("transform"), context.viewport))

        if tag in _SHAPE_TAGS:
            drawn = not (context.suppressed or display_none
                         or relative_visibility in ("hidden", "collapse"))
            self.shape(node, context, ctm, inherited, declared, opacity, drawn, role, visit)
            return
        if role == "pivot":
            raise self.error(node, f'{ROLE_ATTRIBUTE}="pivot" needs a <circle> or <ellipse>')

        viewport = context.viewport
        if tag in ("svg", "symbol"):
            placed = self.viewport(node, context, size_override)
            if placed is None:
                return
            local, viewport = placed
            ctm = _affine_compose(ctm, local)
        elif tag == "use":
            ctm = _affine_compose(ctm, _translation(
                self.length(node, "x", node.attrib.get("x"), viewport[0]),
                self.length(node, "y", node.attrib.get("y"), viewport[1])))

        layer = context.layer
        in_guides = context.in_guides
        suppressed = context.suppressed or display_none
        display_none_above = context.display_none_above or display_none
        is_guide_group = not in_guides and (role == "guide" or _is_guide_group(node))
        scope = context.scope
        if is_guide_group:
            in_guides = True
        elif self.is_layer(node, context):
            hidden = display_none_above or inherited.visibility in ("hidden", "collapse")
            layer = self.new_layer(node, context.layer, hidden)
            suppressed = False
            relative_visibility = "visible"
            scope = None
        if scope is not None:
            scope = scope.down(visit, opacity)
        elif opacity < 1.0 and not in_guides:
            scope = _Scope(self.group_id(node), ((visit, opacity),))

        child_context = _Context(
            ctm=ctm, viewport=viewport, inherited=inherited, opacity=opacity, layer=layer,
            in_guides=in_guides, suppressed=suppressed, relative_visibility=relative_visibility,
            display_none_above=display_none_above, depth=context.depth + 1,
            via_use=context.via_use or tag == "use", root_viewport_ctm=context.root_viewport_ctm,
            scope=scope,
        )
        self.active.add(id(node))
        try:
            if tag == "use":
                self.use(node, child_context)
            else:
                for child in _drawn_children(node):
                    self.visit(child, child_context)
        finally:
            self.active.discard(id(node))

    def is_layer(self, node: Node, context: _Context) -> bool:
        if node.tag != "g" or context.via_use or context.in_guides:
            return False
        if self.inkscape_mode:
            return node.attrib.get(_INKSCAPE_GROUPMODE, "").strip() == "layer"
        if (not self.root_layer_name and node.parent is self.document.root
                and context.layer is None):
            return True
        return self.holds_own_guides_or_pivot(node)

    @staticmethod
    def holds_own_guides_or_pivot(node: Node) -> bool:
        """A group with a guide group, a guideline or a pivot among its children: a sub-layer
        as Illustrator and Affinity write them (named groups, no Inkscape layers)."""
        for child in node.children:
            if not child.is_svg:
                continue
            role = child.attrib.get(ROLE_ATTRIBUTE, "").strip().lower()
            if role in ROLES or _is_guide_group(child):
                return True
            if child.tag in _SHAPE_TAGS and _is_pivot_named(child):
                return True
        return False

    def viewport(self, node: Node, context: _Context,
                 size_override: tuple[str | None, str | None]
                 ) -> tuple[Affine, tuple[float, float]] | None:
        """The map from a ``<svg>``'s or ``<symbol>``'s content to its parent's user space and
        the content's viewport size; ``None`` when the viewport is empty (nothing is drawn)."""
        viewbox = self.viewbox(node)
        if node is self.document.root:
            width, height = context.viewport
            local = IDENTITY
        else:
            parent_width, parent_height = context.viewport
            x = 0.0 if node.tag == "symbol" else self.length(node, "x", node.attrib.get("x"),
                                                             parent_width)
            y = 0.0 if node.tag == "symbol" else self.length(node, "y", node.attrib.get("y"),
                                                             parent_height)
            width_value = size_override[0] or node.attrib.get("width") or "100%"
            height_value = size_override[1] or node.attrib.get("height") or "100%"
            width = self.length(node, "width", width_value, parent_width)
            height = self.length(node, "height", height_value, parent_height)
            if width <= 0 or height <= 0:
                return None
            local = _translation(x, y)
        if viewbox is None:
            return local, (width, height)
        mapping = viewbox_transform(viewbox, node.attrib.get("preserveAspectRatio"),
                                    0.0, 0.0, width, height)
        return _affine_compose(local, mapping), (viewbox[2], viewbox[3])

    def use_target(self, node: Node, active: set[int]) -> Node | None:
        """The element a ``<use>`` draws (``None`` for none), refusing reference cycles."""
        reference = (node.attrib.get("href") or node.attrib.get(_XLINK_HREF) or "").strip()
        if not reference.startswith("#"):
            return None  # other files are never read
        target = self.document.by_id.get(reference[1:])
        if target is not None and id(target) in active:
            raise self.error(node, f"the <use> refers to {target.name()}, which contains it "
                                   "(a reference cycle)")
        return target

    def use(self, node: Node, context: _Context) -> None:
        target = self.use_target(node, self.active)
        if target is not None:
            self.visit(target, context, (node.attrib.get("width"), node.attrib.get("height")),
                       referenced=True)

    def measure(self, node: Node, referenced: bool = False) -> tuple[int, int]:
        """How many elements drawing ``node`` visits and how deep it nests, ``<use>``
        expanded, computed once per element: a "use bomb" or a cycle is refused before any
        drawing work is done."""
        known = self._measures.get(id(node))
        if known is not None:
            return known
        tag = node.tag
        if not node.is_svg or not (tag in _CONTAINER_TAGS or tag in _SHAPE_TAGS or tag == "use"
                                   or (tag == "symbol" and referenced)):
            return 0, 0
        if len(self._measuring) >= MAX_NESTING_DEPTH:
            raise self.error(node, f"elements nest deeper than {MAX_NESTING_DEPTH} levels once "
                                   "<use> references are expanded")
        self._measuring.add(id(node))
        count, height = 1, 1
        if tag == "use":
            target = self.use_target(node, self._measuring)
            parts = [self.measure(target, referenced=True)] if target is not None else []
        elif tag in _SHAPE_TAGS:
            parts = []
        else:
            parts = [self.measure(child) for child in _drawn_children(node)]
        for child_count, child_height in parts:
            count += child_count
            height = max(height, child_height + 1)
        self._measuring.discard(id(node))
        if count > MAX_DRAWN_ELEMENTS:
            raise self.error(node, f"the drawing has more than {MAX_DRAWN_ELEMENTS:,} elements "
                                   "once <use> references are expanded")
        if height > MAX_NESTING_DEPTH:
            raise self.error(node, f"elements nest deeper than {MAX_NESTING_DEPTH} levels once "
                                   "<use> references are expanded")
        self._measures[id(node)] = (count, height)
        return count, height

    def new_layer(self, node: Node, parent: _LayerState | None, hidden: bool) -> _LayerState:
        siblings = parent.children if parent is not None else self.top_level
        names = _names(node)
        name = names[0] if names else f"layer {siblings.count + 1}"
        z_value = node.attrib.get(Z_ATTRIBUTE)
        z = float(siblings.count) if z_value is None else self.number(node, Z_ATTRIBUTE, z_value)
        unique = siblings.claim(name)
        path = unique if parent is None else f"{parent.path}{LAYER_PATH_SEPARATOR}{unique}"
        state = _LayerState(path, unique, parent.path if parent else None, hidden, z)
        self.layers.append(state)
        return state

    def layer_for(self, context: _Context) -> _LayerState:
        if context.layer is not None:
            return context.layer
        if self.implicit_layer is None:
            z = float(self.top_level.count)
            name = self.top_level.claim(IMPLICIT_LAYER_NAME)
            self.implicit_layer = _LayerState(name, name, None, False, z)
            self.layers.append(self.implicit_layer)
        return self.implicit_layer

    # ---- shapes

    def shape(self, node: Node, context: _Context, ctm: Affine, inherited: _Inherited,
              declared: dict[str, str], opacity: float, drawn: bool, role: str,
              visit: int) -> None:
        tag = node.tag
        pivot_named = role == "" and _is_pivot_named(node)
        if tag in ("circle", "ellipse") and (role == "pivot" or pivot_named):
            self.pivot(node, context, ctm)
            return
        if role == "pivot":
            raise self.error(node, f'{ROLE_ATTRIBUTE}="pivot" needs a <circle> or <ellipse>')
        if pivot_named and not context.in_guides and self.path_pivot(node, context, ctm):
            return
        as_guide = context.in_guides or role == "guide"
        if not (drawn or as_guide):
            return
        stroke, stroke_alpha = self.paint(node, inherited.stroke, inherited.color)
        fill, fill_alpha = self.paint(node, inherited.fill, inherited.color)
        if tag not in _FILLABLE_TAGS:
            fill = None
        if not as_guide and stroke is None and fill is None:
            return  # paints nothing
        subpaths = self.local_subpaths(node, context.viewport)
        if not subpaths:
            return
        layer = self.layer_for(context)
        width = self.stroke_width(node, context, ctm, inherited, declared)
        stroke_opacity = opacity * stroke_alpha * self.fraction(
            node, "stroke-opacity", inherited.stroke_opacity) if stroke is not None else opacity
        linecap, linejoin, miterlimit = self.stroke_ends(node, inherited)
        base, ids = self.curve_ids(node, len(subpaths))
        # composited with the fills and strokes of the rest of its group, else on its own
        element, element_opacity = base, opacity
        if context.scope is not None and not as_guide:
            element = context.scope.id
            self.scoped.setdefault(element, []).append(
                (context.scope.down(visit, opacity).way, base))
        label = _label(node)
        curves = []
        for curve_id, subpath in zip(ids, subpaths, strict=True):
            points = apply_affine(ctm, subpath.points)
            self.check_points(node, points)
            self.segments += (points.shape[0] - 1) // 3
            if self.segments > MAX_SEGMENTS:
                raise self.error(node, f"the drawing has more than {MAX_SEGMENTS:,} curve segments")
            curves.append(Curve(curve_id, points, stroke, width, stroke_opacity, subpath.closed,
                                linecap, linejoin, miterlimit,
                                element if element != curve_id else "", element_opacity,
                                label))
        if as_guide:
            layer.guides.extend(curves)
            return
        layer.curves.extend(curves)
        if fill is not None:
            fill_rule: FillRule = "evenodd" if inherited.fill_rule.strip().lower() == "evenodd" \
                else "nonzero"
            fill_opacity = opacity * fill_alpha * self.fraction(node, "fill-opacity",
                                                                inherited.fill_opacity)
            layer.regions.append(Region(base, tuple(ids), fill, fill_opacity, fill_rule,
                                        element_opacity, element if element != base else ""))

    def pivot(self, node: Node, context: _Context, ctm: Affine) -> None:
        width, height = context.viewport
        centre = np.array([[self.length(node, "cx", node.attrib.get("cx"), width),
                            self.length(node, "cy", node.attrib.get("cy"), height)]])
        point = apply_affine(ctm, centre)
        self.check_points(node, point)
        self.set_pivot(context, (float(point[0, 0]), float(point[0, 1])))

    def set_pivot(self, context: _Context, point: tuple[float, float]) -> None:
        layer = self.layer_for(context)
        if layer.pivot is None:
            layer.pivot = point

    def path_pivot(self, node: Node, context: _Context, ctm: Affine) -> bool:
        """A closed shape named pivot (a pivot circle turned into a path) gives the pivot: the
        centre of its box after all transforms, with a warning. False when it is open (it is
        then drawn as art, with a warning)."""
        subpaths = self.local_subpaths(node, context.viewport)
        if not subpaths:
            return False
        if not all(subpath.closed for subpath in subpaths):
            self.warnings.append(f"{node.name()}: named pivot but not closed, so it is drawn as "
                                 "art; a pivot is a circle, an ellipse or a closed path")
            return False
        points = apply_affine(ctm, np.concatenate([subpath.points for subpath in subpaths]))
        self.check_points(node, points)
        low, high = points.min(axis=0), points.max(axis=0)
        centre = (float((low[0] + high[0]) / 2.0), float((low[1] + high[1]) / 2.0))
        self.set_pivot(context, centre)
        self.warnings.append(f"{node.name()}: a closed path named pivot is read as the pivot, "
                             f"its centre ({centre[0]:.6g}, {centre[1]:.6g}); draw pivots as "
                             "circles to be exact")
        return True

    def check_points(self, node: Node, points: FloatArray) -> None:
        largest = float(np.max(np.abs(points))) if points.size else 0.0
        if not largest <= MAX_COORDINATE:  # also true for NaN
            if not np.all(np.isfinite(points)):
                raise self.error(node, "a coordinate is not a finite number (NaN, infinity, or "
                                       "beyond the range of a float)")
            raise self.error(node, f"a coordinate is beyond ±{MAX_COORDINATE:g} canvas units")

    def stroke_width(self, node: Node, context: _Context, ctm: Affine, inherited: _Inherited,
                     declared: dict[str, str]) -> float:
        width, height = context.viewport
        diagonal = math.sqrt((width * width + height * height) / 2.0)
        value = self.length(node, "stroke-width", inherited.stroke_width, diagonal, 1.0)
        if value < 0:
            raise self.error(node, "stroke-width is negative")
        non_scaling = "non-scaling-stroke" in declared.get("vector-effect", "").lower()
        a, b, c, d, _, _ = context.root_viewport_ctm if non_scaling else ctm
        scaled = value * math.sqrt(abs(a * d - b * c))
        if not math.isfinite(scaled) or scaled > MAX_COORDINATE:
            raise self.error(node, "the stroke width is not finite or is too large")
        return scaled

    def stroke_ends(self, node: Node,
                    inherited: _Inherited) -> tuple[LineCap, LineJoin, float]:
        """``stroke-linecap``, ``stroke-linejoin`` and ``stroke-miterlimit`` as drawn (SVG's
        initial values ``butt``, ``miter`` and 4 where the file gives none or a value SVG
        renderers ignore)."""
        cap_text = inherited.stroke_linecap.strip().lower()
        join = _LINEJOIN_READ.get(inherited.stroke_linejoin.strip().lower(), "miter")
        match = NUMBER_RE.fullmatch(inherited.stroke_miterlimit.strip())
        limit = float(match.group(0)) if match else 4.0
        if not (1.0 <= limit <= MAX_COORDINATE):
            limit = 4.0
        cap: LineCap = "round" if cap_text == "round" else (
            "square" if cap_text == "square" else "butt")
        return cap, join, limit

    def paint(self, node: Node, value: str, color: str,
              depth: int = 0) -> tuple[str | None, float]:
        """A paint as ``("#rrggbb", alpha)``, or ``(None, 0.0)`` for ``none``."""
        text = value.strip()
        lowered = text.lower()
        if lowered == "none" or not text:
            return None, 0.0
        if lowered.startswith("url("):
            close = text.find(")")
            fallback = text[close + 1 :].strip() if close > 0 else ""
            if fallback and depth == 0:
                return self.paint(node, fallback, color, depth + 1)
            reference = text[4:close].strip().strip("'\"") if close > 0 else ""
            return self.paint_server_colour(reference)
        if lowered == "currentcolor":
            text = "black" if color.strip().lower() == "currentcolor" or depth else color
            return self.paint(node, text, "black", depth + 1)
        return _colour(text)

    def paint_server_colour(self, reference: str) -> tuple[str | None, float]:
        """The first stop of a referenced gradient (following ``href``), else black."""
        target = self.document.by_id.get(reference[1:]) if reference.startswith("#") else None
        for _ in range(8):
            if target is None or target.tag not in ("linearGradient", "radialGradient"):
                break
            stops = [child for child in target.children if child.tag == "stop"]
            if stops:
                declared = self.declared(stops[0])
                colour, alpha = _colour(declared.get("stop-color", "black"))
                return colour, alpha * self.fraction(stops[0], "stop-opacity",
                                                     declared.get("stop-opacity"))
            href = (target.attrib.get("href") or target.attrib.get(_XLINK_HREF) or "").strip()
            target = self.document.by_id.get(href[1:]) if href.startswith("#") else None
        return "#000000", 1.0

    def group_id(self, node: Node) -> str:
        """The id of a group composited as a whole, unique in the file by the rule of curve
        ids (docs/format.md): a group drawn twice through ``<use>`` is two groups."""
        return self.curve_ids(node, 1)[0]

    def curve_ids(self, node: Node, count: int) -> tuple[str, list[str]]:
        """The element's id and its curves' ids, unique in the file (docs/format.md)."""
        element_id = node.attrib.get("id", "").strip()
        base = element_id or f"{node.tag}{node.index}"
        candidate = base
        while True:
            ids = [candidate] if count == 1 else [f"{candidate}.{k}" for k in range(count)]
            clash = candidate in self.assigned_ids or any(i in self.assigned_ids for i in ids)
            if candidate != element_id and candidate in self.document.by_id:
                clash = True
            if not clash:
                break
            number = self._next_suffix.get(base, 2)
            self._next_suffix[base] = number + 1
            candidate = f"{base}~{number}"
        self.assigned_ids.add(candidate)
        self.assigned_ids.update(ids)
        return candidate, ids

    def local_subpaths(self, node: Node, viewport: tuple[float, float]) -> list[Subpath]:
        """The element's subpaths in its own user space (before its transform)."""
        key = (id(node), viewport)
        cached = self._local_cache.get(key)
        if cached is None:
            cached = self._build_subpaths(node, viewport)
            self._local_cache[key] = cached
        return cached

    def _build_subpaths(self, node: Node, viewport: tuple[float, float]) -> list[Subpath]:
        tag = node.tag
        attrib = node.attrib
        width, height = viewport
        builder = SubpathBuilder()
        if tag == "path":
            self.path_data(node, attrib.get("d", ""), builder)
        elif tag == "rect":
            x = self.length(node, "x", attrib.get("x"), width)
            y = self.length(node, "y", attrib.get("y"), height)
            w = self.length(node, "width", attrib.get("width"), width)
            h = self.length(node, "height", attrib.get("height"), height)
            if w <= 0 or h <= 0:
                return []
            rx = self.optional_radius(node, "rx", attrib.get("rx"), width)
            ry = self.optional_radius(node, "ry", attrib.get("ry"), height)
            rx, ry = (rx if rx is not None else ry or 0.0), (ry if ry is not None else rx or 0.0)
            add_rounded_rectangle(builder, x, y, w, h, min(rx, w / 2.0), min(ry, h / 2.0))
        elif tag in ("circle", "ellipse"):
            cx = self.length(node, "cx", attrib.get("cx"), width)
            cy = self.length(node, "cy", attrib.get("cy"), height)
            if tag == "circle":
                diagonal = math.sqrt((width * width + height * height) / 2.0)
                rx = ry = self.length(node, "r", attrib.get("r"), diagonal)
            else:
                rx_value = self.optional_radius(node, "rx", attrib.get("rx"), width)
                ry_value = self.optional_radius(node, "ry", attrib.get("ry"), height)
                rx = rx_value if rx_value is not None else ry_value or 0.0
                ry = ry_value if ry_value is not None else rx_value or 0.0
            if rx <= 0 or ry <= 0:
                return []
            add_ellipse(builder, cx, cy, rx, ry)
        elif tag == "line":
            start = (self.length(node, "x1", attrib.get("x1"), width),
                     self.length(node, "y1", attrib.get("y1"), height))
            end = (self.length(node, "x2", attrib.get("x2"), width),
                   self.length(node, "y2", attrib.get("y2"), height))
            builder.move(start)
            builder.line(end)
        else:
            text = attrib.get("points", "")
            if len(text) > MAX_PATH_DATA_CHARS:
                raise self.error(node, f"points is longer than {MAX_PATH_DATA_CHARS:,} characters")
            numbers = [float(number) for number in NUMBER_RE.findall(text)]
            pairs = list(zip(numbers[0::2], numbers[1::2], strict=False))
            if pairs:
                builder.move(pairs[0])
                for pair in pairs[1:]:
                    builder.line(pair)
                if tag == "polygon":
                    builder.close()
        builder.finish()
        return builder.subpaths

    def optional_radius(self, node: Node, attribute: str, value: str | None,
                        reference: float) -> float | None:
        if value is None or not value.strip() or value.strip().lower() == "auto":
            return None
        radius = self.length(node, attribute, value, reference)
        return radius if radius >= 0 else None

    def path_data(self, node: Node, data: str, builder: SubpathBuilder) -> None:
        if len(data) > MAX_PATH_DATA_CHARS:
            raise self.error(node, f"the path data is longer than {MAX_PATH_DATA_CHARS:,} "
                                   "characters")
        if not data.lstrip().startswith(("M", "m")):
            return  # path data must begin with a move-to; SVG draws nothing otherwise
        path = svgelements.Path()
        try:
            path.parse(data)
        except ValueError:
            pass  # the part before the error is drawn, as SVG asks
        except Exception as error:  # svgelements raises other types on some odd input
            raise self.error(node, f"cannot read the path data: {error or type(error).__name__}"
                             ) from None
        for segment in path:
            try:
                self.path_segment(segment, builder)
            except (TypeError, ValueError, AttributeError):
                break  # an incomplete last command: what comes before it is drawn

    @staticmethod
    def path_segment(segment: Any, builder: SubpathBuilder) -> None:
        """Add one svgelements path segment to ``builder``.

        Raises:
            ValueError: when the segment lacks a coordinate (an incomplete command); nothing is
                added then.
        """
        end = point_xy(segment.end)
        if isinstance(segment, svgelements.Move):
            builder.move(end)
        elif isinstance(segment, svgelements.Close):
            builder.start_at(point_xy(segment.start))
            builder.close()
        else:
            start = point_xy(segment.start)
            if isinstance(segment, svgelements.QuadraticBezier):
                control = point_xy(segment.control)
                builder.start_at(start)
                builder.quadratic(control, end)
            elif isinstance(segment, svgelements.CubicBezier):
                control1, control2 = point_xy(segment.control1), point_xy(segment.control2)
                builder.start_at(start)
                builder.cubic(control1, control2, end)
            elif isinstance(segment, svgelements.Arc):
                builder.start_at(start)
                add_arc(builder, segment, end)
            elif isinstance(segment, svgelements.Line):
                builder.start_at(start)
                builder.line(end)


@lru_cache(maxsize=4096)
def _fraction(value: str) -> float | None:
    """``0.5`` or ``50%`` clamped to [0, 1]; 1 for the CSS-wide keywords; ``None`` when
    unreadable."""
    if value.strip().lower() in ("", "inherit", "initial", "unset"):
        return 1.0
    match = _FRACTION_RE.fullmatch(value)
    if match is None:
        return None
    amount = float(match.group(1)) / (100.0 if match.group(2) else 1.0)
    if math.isnan(amount):
        return None
    return min(1.0, max(0.0, amount))


@lru_cache(maxsize=4096)
def _colour(text: str) -> tuple[str | None, float]:
    """A colour as ``("#rrggbb", alpha)``; ``(None, 0.0)`` for ``none``; black when unreadable."""
    try:
        colour = svgelements.Color(text)
        if colour.value is None:
            return None, 0.0
        red, green, blue, alpha = int(colour.red), int(colour.green), int(colour.blue), \
            int(colour.alpha)
    except Exception:  # svgelements raises several types on odd colour strings
        return "#000000", 1.0
    return f"#{red:02x}{green:02x}{blue:02x}", alpha / 255.0


def _inherited_changes(declared: dict[str, str]) -> dict[str, str]:
    """The inherited properties an element sets itself, by ``_Inherited`` field."""
    changes = {}
    for name, attribute in _INHERITED_FIELDS.items():
        value = declared.get(name)
        if value is None:
            continue
        keyword = value.strip().lower()
        if keyword in ("inherit", "unset"):
            continue
        if keyword == "initial":
            changes[attribute] = getattr(_Inherited, attribute)
        elif name in ("visibility", "fill-rule", "stroke-linecap", "stroke-linejoin"):
            changes[attribute] = keyword
        else:
            changes[attribute] = value
    return changes


def _inherit(parent: _Inherited, changes: dict[str, str]) -> _Inherited:
    if not changes:
        return parent
    values = {attribute: getattr(parent, attribute) for attribute in _INHERITED_FIELDS.values()}
    values.update(changes)
    return _Inherited(**values)


def _drawn_children(node: Node) -> list[Node]:
    """The children a container draws: all of them, or for ``<switch>`` the first that needs
    no extension."""
    if node.tag != "switch":
        return node.children
    for child in node.children:
        if child.is_svg and "requiredExtensions" not in child.attrib and (
                child.tag in _CONTAINER_TAGS or child.tag in _SHAPE_TAGS
                or child.tag in ("use", "text", "image", "foreignObject")):
            return [child]
    return []


def viewbox_transform(viewbox: tuple[float, float, float, float], preserve: str | None,
                      x: float, y: float, width: float, height: float) -> Affine:
    """The map from a ``viewBox`` to the viewport ``(x, y, width, height)``, honouring
    ``preserveAspectRatio`` (SVG 2 §8.2)."""
    box_x, box_y, box_width, box_height = viewbox
    words = [word for word in (preserve or "").split() if word != "defer"]
    align = words[0].lower() if words else "xmidymid"
    aligns = {"none"} | {f"x{h}y{v}" for h in ("min", "mid", "max") for v in ("min", "mid", "max")}
    if align not in aligns:
        align = "xmidymid"
    slice_ = len(words) > 1 and words[1].lower() == "slice"
    scale_x = width / box_width
    scale_y = height / box_height
    if align != "none":
        scale_x = scale_y = max(scale_x, scale_y) if slice_ else min(scale_x, scale_y)
    translate_x = x - box_x * scale_x
    translate_y = y - box_y * scale_y
    if "xmid" in align:
        translate_x += (width - box_width * scale_x) / 2.0
    elif "xmax" in align:
        translate_x += width - box_width * scale_x
    if "ymid" in align:
        translate_y += (height - box_height * scale_y) / 2.0
    elif "ymax" in align:
        translate_y += height - box_height * scale_y
    return (scale_x, 0.0, 0.0, scale_y, translate_x, translate_y)


