"""The layer tree: the shot's layer hierarchy with each layer's state for the current pair."""

from __future__ import annotations

from collections.abc import Hashable, Mapping
from dataclasses import dataclass
from typing import ClassVar

from rich.text import Text
from textual.binding import BindingType
from textual.strip import Strip
from textual.widgets import Tree
from textual.widgets.tree import TreeNode

from dilight_review.scene.model import Scene
from dilight_review.terminal_text import printable
from dilight_review.tui import keymap

#: Mark shown after a layer that needs review (doubtful matches or unmatched curves).
REVIEW_MARK = "!"
#: Mark shown after the threshold of a layer that has its own threshold in this pair.
OWN_THRESHOLD_MARK = "pair"
#: Lines of the tree kept drawn (per label, cursor, hover and focus).
LINE_CACHE_SIZE = 512


@dataclass(frozen=True)
class LayerSummary:
    """What the tree shows about one layer in the current pair.

    Attributes:
        matched: number of matched curve pairs.
        unmatched: curves left unmatched, both keys together.
        threshold: the threshold in use, percent.
        automatic: whether the threshold is the automatic one.
        needs_review: whether something needs a look (the review mark).
        own_threshold: whether the pair has its own threshold (else the layer's shot-wide
            one applies).
    """

    matched: int
    unmatched: int
    threshold: float
    automatic: bool
    needs_review: bool
    own_threshold: bool = False


def layer_label(name: str, hidden: bool, summary: LayerSummary | None) -> Text:
    """A tree label: ``arm  4↔ 1∅  35% auto !``, ``arm  4↔ 1∅  40% pair`` when the pair has
    its own threshold (``…`` while the layer is being matched)."""
    label = Text(printable(name), style="dim" if hidden else "")
    if hidden:
        label.append(" (hidden)", style="dim italic")
    if summary is None:
        label.append("  …", style="dim")
        return label
    label.append(f"  {summary.matched}↔", style="green")
    label.append(f" {summary.unmatched}∅", style="red" if summary.unmatched else "dim")
    threshold = f"{summary.threshold:.3g}%"
    label.append(f"  {threshold} auto" if summary.automatic else f"  {threshold}",
                 style="dim" if summary.automatic else "bold")
    if summary.own_threshold:
        label.append(f" {OWN_THRESHOLD_MARK}", style="italic")
    if summary.needs_review:
        label.append(f" {REVIEW_MARK}", style="bold red")
    return label


class LayerTree(Tree[str]):
    """The layers of a scene; each node's data is the layer's path."""

    BINDINGS: ClassVar[list[BindingType]] = keymap.bindings(keymap.LIST_KEYS)

    DEFAULT_CSS = """
    LayerTree {
        height: 1fr;
    }
    """

    def __init__(self, scene: Scene, *, id: str | None = None) -> None:
        super().__init__("layers", id=id)
        self.scene = scene
        self.nodes_by_path: dict[str, TreeNode[str]] = {}
        self._summaries: dict[str, LayerSummary | None] = {}
        self._lines: dict[Hashable, Strip] = {}
        self._add_layers()
        self.show_root = False
        self.guide_depth = 2

    def _add_layers(self) -> None:
        for layer in self.scene.layers:
            parent = (self.nodes_by_path.get(layer.parent, self.root)
                      if layer.parent is not None else self.root)
            node = parent.add(layer_label(layer.name, layer.hidden, None), data=layer.path,
                              expand=True, allow_expand=bool(self.scene.children(layer.path)))
            self.nodes_by_path[layer.path] = node

    def show_summaries(self, summaries: Mapping[str, LayerSummary | None]) -> None:
        """Relabel every layer from its summary (``None``: still being matched); labels that
        did not change are left alone (no repaint)."""
        for layer in self.scene.layers:
            summary = summaries.get(layer.path)
            if layer.path in self._summaries and self._summaries[layer.path] == summary:
                continue
            self._summaries[layer.path] = summary
            node = self.nodes_by_path[layer.path]
            node.set_label(layer_label(layer.name, layer.hidden, summary))

    def render_line(self, y: int) -> Strip:
        # each pair relabels the layers, and the tree draws a relabelled line afresh: lines
        # are kept by what they show, so that the labels of a pair seen before (``]`` then
        # ``[``) are not drawn again
        offset = self.scroll_offset
        node = self.get_node_at_line(y + offset.y)
        layer = node.data if node is not None else None
        key = (y, offset, self.size.width, self.virtual_size.width, layer,
               self._summaries.get(layer) if layer is not None else None, self.cursor_line,
               self.hover_line, self.get_pseudo_class_state(), self.app.current_theme.name,
               tuple(node.is_expanded for node in self.nodes_by_path.values()))
        strip = self._lines.get(key)
        if strip is None:
            if len(self._lines) > LINE_CACHE_SIZE:
                self._lines.clear()
            strip = self._lines[key] = super().render_line(y)
        return strip

    def notify_style_update(self) -> None:
        super().notify_style_update()
        self._lines.clear()

    def select_layer(self, path: str) -> None:
        """Move the cursor to a layer."""
        node = self.nodes_by_path.get(path)
        if node is not None and self.cursor_node is not node:
            self.move_cursor(node)

    @property
    def selected_layer(self) -> str | None:
        """The layer under the cursor."""
        node = self.cursor_node
        return node.data if node is not None else None
