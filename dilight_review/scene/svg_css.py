"""A small, linear-time reader for the stylesheets drawing programs write (part of the SVG
reader, ``scene.svg``): rules of type, class and id selectors, and declarations."""

from __future__ import annotations

import re
from dataclasses import dataclass

from dilight_review.scene.svg_xml import Node

MAX_CSS_RULES = 10_000
"""Most stylesheet rules read (drawing programs write a few hundred at most)."""
PROPERTIES = frozenset({
    "fill", "fill-opacity", "fill-rule", "stroke", "stroke-opacity", "stroke-width", "opacity",
    "display", "visibility", "color", "vector-effect", "transform", "stop-color", "stop-opacity",
    "stroke-linecap", "stroke-linejoin", "stroke-miterlimit",
})
_SELECTOR_RE = re.compile(r"(\*|[A-Za-z_][\w-]*)?((?:[.#][\w-]+)*)")
_SELECTOR_PART_RE = re.compile(r"([.#])([\w-]+)")
_BRACE_RE = re.compile(r"[{}]")
_CSS_GAP_RE = re.compile(r"[\s;}]*")


@dataclass(frozen=True)
class Rule:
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


def parse_declarations(text: str) -> list[tuple[str, str, bool]]:
    """``property: value [!important]`` pairs of the properties this reader uses."""
    declarations = []
    for item in _strip_css_comments(text).split(";"):
        name, colon, value = item.partition(":")
        if not colon:
            continue
        name = name.strip().lower()
        if name not in PROPERTIES:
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


def parse_stylesheet(text: str, limit: int = MAX_CSS_RULES) -> list[Rule]:
    """Rules with simple selectors (``*``, ``tag``, ``.class``, ``#id`` and their compounds).

    Other selectors never match; at-rules (``@media`` …) are skipped; an unclosed last rule
    is ignored. Reading stops after ``limit + 1`` rules.
    """
    text = _strip_css_comments(text)
    rules: list[Rule] = []
    position = 0
    length = len(text)
    while position < length:
        gap = _CSS_GAP_RE.match(text, position)
        position = gap.end() if gap else position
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
        declarations = tuple(parse_declarations(body))
        for selector in text[position:brace].split(","):
            match = _SELECTOR_RE.fullmatch(selector.strip())
            if not declarations or match is None or not selector.strip():
                continue
            tag = match.group(1)
            parts = _SELECTOR_PART_RE.findall(match.group(2))
            ids = tuple(name for kind, name in parts if kind == "#")
            classes = tuple(name for kind, name in parts if kind == ".")
            specificity = (len(ids), len(classes), 1 if tag and tag != "*" else 0)
            rules.append(Rule(None if tag in (None, "*") else tag, ids, classes, specificity,
                               len(rules), declarations))
        if len(rules) > limit:
            break
        position = close + 1
    return rules


class StyleSheet:
    """The document's rules, indexed for matching."""

    def __init__(self, rules: list[Rule]) -> None:
        self._by_id: dict[str, list[Rule]] = {}
        self._by_class: dict[str, list[Rule]] = {}
        self._by_tag: dict[str, list[Rule]] = {}
        self._universal: list[Rule] = []
        for rule in rules:
            if rule.ids:
                self._by_id.setdefault(rule.ids[0], []).append(rule)
            elif rule.classes:
                self._by_class.setdefault(rule.classes[0], []).append(rule)
            elif rule.tag:
                self._by_tag.setdefault(rule.tag, []).append(rule)
            else:
                self._universal.append(rule)

    def candidates(self, node: Node) -> list[Rule]:
        """The rules that may match ``node`` (a superset of the matching ones)."""
        element_id = node.attrib.get("id", "")
        candidates = list(self._universal)
        candidates += self._by_tag.get(node.tag, [])
        if element_id:
            candidates += self._by_id.get(element_id, [])
        for name in set(node.attrib.get("class", "").split()):
            candidates += self._by_class.get(name, [])
        return candidates

    @staticmethod
    def matching(node: Node, candidates: list[Rule]) -> list[Rule]:
        element_id = node.attrib.get("id", "")
        classes = set(node.attrib.get("class", "").split())
        return [
            rule for rule in candidates
            if (rule.tag is None or rule.tag == node.tag)
            and all(name == element_id for name in rule.ids)
            and all(name in classes for name in rule.classes)
        ]
