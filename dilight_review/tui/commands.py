"""The command palette (ctrl+p): every reviewer action by name, namespaced ``pair: …``,
``layer: …``, ``match: …``, ``view: …``, ``export: …`` and ``edit: …``, plus one command per
key pair and per layer to jump straight to it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

from textual.command import DiscoveryHit, Hit, Hits, Provider
from textual.content import Content

from dilight_review.terminal_text import markup_safe, printable
from dilight_review.tui import keymap


@dataclass(frozen=True)
class Command:
    """One palette entry.

    Attributes:
        name: what the user types and reads (``"match: unmatch"``).
        run: called when chosen.
        help: one line under the name (with the key, when the command has one).
    """

    name: str
    run: Callable[[], Any]
    help: str


#: Palette names of bound actions, by binding id.
NAMES: dict[str, str] = {
    "pair.previous": "pair: previous key pair",
    "pair.next": "pair: next key pair",
    "pair.easing": "pair: easing of the span…",
    "match.assign": "match: choose the partner of the selected curve…",
    "match.unmatch": "match: unmatch the selected pair",
    "match.lock": "match: lock the selected automatic match",
    "match.clear": "match: clear the fixes of the selected curve",
    "match.clear-layer": "match: clear every fix of the layer in this span",
    "match.next-doubtful": "match: next doubtful match",
    "match.fixes": "match: list every fix, the stale ones flagged…",
    "match.search": "match: find a stroke by id or label…",
    "match.reviewed": "match: mark the selected match reviewed, or not",
    "match.accept-above": "match: accept every match above a confidence…",
    "table.sort": "match: sort the table by the next key",
    "table.sort-reverse": "match: reverse the table's order",
    "table.filter": "match: show the next filter's rows",
    "table.filter-back": "match: show the previous filter's rows",
    "layer.threshold-up": "layer: threshold up in this pair",
    "layer.threshold-down": "layer: threshold down in this pair",
    "layer.threshold-auto": "layer: automatic threshold in this pair",
    "layer.threshold-set": "layer: type the threshold (this pair, every pair)…",
    "layer.unmatched-policy": "layer: unmatched curves carry / grow / drop",
    "layer.z-down": "layer: z index down in this key",
    "layer.z-up": "layer: z index up in this key",
    "layer.key-settings": "layer: pivot and z in this key…",
    "view.guides": "view: show or hide guidelines",
    "view.key": "view: preview key i or key j",
    "view.fit": "view: fit to the layer or the canvas",
    "view.maximise": "view: maximise the preview or show the sidebar",
    "view.sidebar-narrower": "view: narrower sidebar",
    "view.sidebar-wider": "view: wider sidebar",
    "view.play": "view: play or pause",
    "view.step-back": "view: previous frame",
    "view.step-forward": "view: next frame",
    "view.light-table": "view: back to the light table",
    "export.dialog": "export: PNG sequence…",
    "edit.undo": "edit: undo",
    "edit.redo": "edit: redo",
}


class ReviewCommands(Provider):
    """Commands of the review screen for the command palette."""

    def commands(self) -> list[Command]:
        """Every command available on the screen the palette was opened from."""
        from dilight_review.tui.screens.review import ReviewScreen

        screen = self.screen
        if not isinstance(screen, ReviewScreen):
            return []
        keys = getattr(self.app, "keymap_in_force", {})
        found = []
        for spec in keymap.MAIN_KEYS:
            name = NAMES.get(spec.id)
            if name is None:
                continue
            shown = keymap.display_keys(keymap.keys_of(spec, keys))
            found.append(Command(name, partial(screen.run_action, spec.action),
                                 f"{spec.description} ({shown})"))
        found.append(Command("export: SVG frames…", partial(screen.action_export, "svg"),
                             "Export the span's frames as SVG files"))
        found.append(Command("view: help", partial(self.app.run_action, "help"),
                             "Every key, grouped"))
        session = screen.session
        for index in range(session.pair_count):
            frame_i, frame_j = session.pair_frames(index)
            found.append(Command(f"pair: go to keys {frame_i} → {frame_j}",
                                 partial(screen.go_to_pair, index),
                                 f"pair {index + 1} of {session.pair_count}"))
        for layer in session.scene.layers:
            found.append(Command(f"layer: select {layer.path}",
                                 partial(screen.select_layer, layer.path),
                                 "hidden layer" if layer.hidden else "show its matches"))
        return found

    async def discover(self) -> Hits:
        """Every command, before anything is typed."""
        for command in self.commands():
            yield DiscoveryHit(Content(printable(command.name)), command.run,
                               text=command.name, help=markup_safe(command.help))

    async def search(self, query: str) -> Hits:
        """Commands whose name matches what was typed, best first."""
        matcher = self.matcher(query)
        for command in self.commands():
            name = printable(command.name)
            score, offsets = matcher.fuzzy_search.match(matcher.query, name)
            if score > 0:
                shown = Content(name)
                for offset in offsets:
                    shown = shown.stylize(matcher.match_style, offset, offset + 1)
                yield Hit(score, shown, command.run, text=command.name,
                          help=markup_safe(command.help))
