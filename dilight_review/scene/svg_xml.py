"""The XML of a key-frame file, parsed with guards (part of the SVG reader, ``scene.svg``).

expat parses the document with no entity declarations, no external entities and no XInclude,
within size, nesting and element-count limits, and with a bound on the path segments the file
can draw counted before any path is parsed, so that a hostile file is refused before any work
is done on it. The result is a light tree of :class:`Node` with parent links.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from xml.parsers import expat

from dilight_review.errors import InputError

MAX_SVG_BYTES = 64 * 1024 * 1024
"""Largest key-frame file read, in bytes (a key frame is a drawing, not an archive)."""
MAX_NESTING_DEPTH = 256
"""Deepest element nesting accepted, counting ``<use>`` references as a level each."""
MAX_ELEMENTS = 200_000
"""Most elements a file may contain."""
MAX_SEGMENTS = 1_000_000
"""Most cubic segments a file may produce, all curves together."""
MAX_PATH_DATA_CHARS = 2 * 1024 * 1024
"""Longest ``d`` or ``points`` attribute read, in characters."""
SVG_NS = "http://www.w3.org/2000/svg"
XINCLUDE_NS = "http://www.w3.org/2001/XInclude"
NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
NUMBER_RE = re.compile(NUMBER)
PATH_COMMAND_RE = re.compile(r"([MmZzLlHhVvCcSsQqTtAa])")
PATH_DATA_CHARACTERS_RE = re.compile(r"[MmZzLlHhVvCcSsQqTtAa0-9eE.+\-\s,]*")
#: Numbers each drawing command takes per segment it draws (arcs may draw none, so they do
#: not count; a move-to's pairs after the first are lines).
PATH_ARITY = {"m": 2, "l": 2, "h": 1, "v": 1, "c": 6, "s": 4, "q": 4, "t": 2}


def one_line(text: str) -> str:
    """``text`` with every run of white space (newlines too) as one space."""
    return " ".join(text.split())


class Node:
    """An element of the parsed document (a light tree with parent links)."""

    __slots__ = ("attrib", "children", "index", "namespace", "parent", "tag", "text")

    def __init__(self, namespace: str, tag: str, attrib: dict[str, str], parent: Node | None,
                 index: int) -> None:
        self.namespace = namespace
        self.tag = tag
        self.attrib = attrib
        self.parent = parent
        self.index = index
        self.children: list[Node] = []
        self.text: list[str] = []

    @property
    def is_svg(self) -> bool:
        return self.namespace in (SVG_NS, "")

    def name(self) -> str:
        """The element as messages name it: ``tag#id``, or ``tag[n]`` for the n-th such tag."""
        element_id = self.attrib.get("id")
        if element_id:
            return f"{self.tag}#{one_line(element_id)[:80]}"
        return f"{self.tag}[{self.index}]"


@dataclass
class Document:
    root: Node
    by_id: dict[str, Node]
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


def parse_guarded_xml(data: bytes, source: str) -> Node:
    """The root element of an XML document, parsed with this module's guards (no entity
    declarations, no external entities, no XInclude, nesting and element-count limits).

    Raises:
        InputError: for anything that is not well-formed, safe XML within the limits.
    """
    if len(data) > MAX_SVG_BYTES:
        raise InputError(source, "", f"the file is larger than the limit of {MAX_SVG_BYTES:,} "
                                     "bytes")
    if not data.strip():
        raise InputError(source, "", "the file is empty")

    parser = expat.ParserCreate(namespace_separator="}")
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack: list[Node] = []
    roots: list[Node] = []
    counts: dict[str, int] = {}
    total = 0
    segments = 0  # a lower bound of the file's path segments, known before any is parsed

    def start(name: str, attributes: dict[str, str]) -> None:
        nonlocal total, segments
        namespace, tag = _split_name(name)
        counts[tag] = counts.get(tag, 0) + 1
        total += 1
        attrib = {}
        for key, value in attributes.items():
            key_namespace, key_local = _split_name(key)
            attrib[f"{{{key_namespace}}}{key_local}" if key_namespace else key_local] = value
        parent = stack[-1] if stack else None
        node = Node(namespace, tag, attrib, parent, counts[tag])
        if namespace == XINCLUDE_NS:
            raise _Refused(node.name(), "XInclude is refused (the file would pull in others)")
        if len(stack) >= MAX_NESTING_DEPTH:
            raise _Refused(node.name(), f"elements nest deeper than {MAX_NESTING_DEPTH} levels")
        if total > MAX_ELEMENTS:
            raise _Refused("", f"the file has more than {MAX_ELEMENTS:,} elements")
        if tag == "path" and "d" in attrib:
            if len(attrib["d"]) > MAX_PATH_DATA_CHARS:
                raise _Refused(node.name(), f"the path data is longer than "
                                            f"{MAX_PATH_DATA_CHARS:,} characters")
            segments += least_segments(attrib["d"])
            if segments > MAX_SEGMENTS:
                raise _Refused(node.name(), f"the file has more than {MAX_SEGMENTS:,} curve "
                                            "segments")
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
    return roots[0]


def parse_document(data: bytes, source: str) -> Document:
    root = parse_guarded_xml(data, source)
    if root.tag != "svg" or not root.is_svg:
        raise InputError(source, root.name(), "not an SVG drawing: the root element is "
                                              f"<{root.tag}>, not <svg>")
    by_id: dict[str, Node] = {}
    sheets: list[str] = []
    for node in iter_tree(root):
        element_id = node.attrib.get("id")
        if element_id and element_id not in by_id:
            by_id[element_id] = node
        if node.tag == "style" and node.is_svg:
            style_type = node.attrib.get("type", "text/css").strip().lower()
            if style_type in ("", "text/css"):
                sheets.append("".join(node.text))
    return Document(root, by_id, "\n".join(sheets))


def iter_tree(root: Node) -> Iterator[Node]:
    """Every element under ``root`` (inclusive) in document order, without recursion."""
    pending = [root]
    while pending:
        node = pending.pop()
        yield node
        pending.extend(reversed(node.children))



def least_segments(data: str) -> int:
    """A lower bound of the cubic segments path data draws, counted without parsing it (a
    fast pass over the text, so that a file past :data:`MAX_SEGMENTS` is refused in
    moments). 0 for data with characters path data cannot have (SVG draws it up to the
    first error; the parser finds where that is)."""
    if not PATH_DATA_CHARACTERS_RE.fullmatch(data):
        return 0
    pieces = PATH_COMMAND_RE.split(data)
    total = 0
    for command, numbers in zip(pieces[1::2], pieces[2::2], strict=True):
        arity = PATH_ARITY.get(command.lower())
        if arity is None:
            continue
        count = len(NUMBER_RE.findall(numbers)) // arity
        total += max(count - 1, 0) if command in "Mm" else count
    return total
