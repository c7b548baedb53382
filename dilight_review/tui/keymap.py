"""Every key binding of the reviewer, each with an id and a description, and the keymaps that
remap them.

Bindings are declared once here, grouped for the help screen, and turned into Textual
``Binding`` objects by the screens and widgets that own them. A binding's key can be changed
by id (Textual's keymap support, ``App.set_keymap``) from two places, the later winning:

1. the user's keymap file ``$XDG_CONFIG_HOME/dilight-review/keymap.json`` (default
   ``~/.config/dilight-review/keymap.json``): a JSON object of binding id → key;
2. the project's ``keymap`` (``Project.keymap``), for a shot that wants its own keys.

Keys use Textual's names (``ctrl+z``, ``left``, ``plus``) or a single character (``+``);
several keys for one binding are separated by commas (``"u,ctrl+z"``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from textual.binding import Binding, BindingType

#: Help-screen groups, in the order they are shown.
GROUPS = ("Key pairs", "Matches", "Match table", "Partner picker", "Layer settings",
          "Preview and playback", "Export", "Undo", "General")

KEYMAP_FILE_NAME = "keymap.json"
CONFIG_FOLDER_NAME = "dilight-review"


@dataclass(frozen=True)
class KeySpec:
    """One binding of the reviewer.

    Attributes:
        id: the binding id, stable, used by keymaps (``"match.unmatch"``).
        keys: the default key or keys, comma-separated.
        action: the Textual action it runs on the node that owns it.
        description: what it does, a few words (footer, help, palette).
        group: its group on the help screen (one of ``GROUPS``).
        show: whether the footer shows it.
        priority: whether it wins over the focused widget's own bindings.
        key_display: how the footer shows the key, when Textual's own display is unclear.
        short: the footer's label (a word or two); ``description`` when empty.
        footer_group: bindings sharing a footer group show as one entry (``[ ] pair``).
    """

    id: str
    keys: str
    action: str
    description: str
    group: str
    show: bool = False
    priority: bool = False
    key_display: str | None = None
    short: str = ""
    footer_group: str | None = None

    def binding(self) -> Binding:
        """The Textual binding."""
        group = (Binding.Group(self.footer_group, compact=True)
                 if self.footer_group is not None else None)
        return Binding(self.keys, self.action, self.short or self.description, show=self.show,
                       key_display=self.key_display, priority=self.priority,
                       tooltip=self.description, id=self.id, group=group)


#: Bindings of the main screen (active whatever widget of it has focus).
MAIN_KEYS: tuple[KeySpec, ...] = (
    KeySpec("pair.previous", "[", "previous_pair", "Previous key pair", "Key pairs",
            show=True, footer_group="pair"),
    KeySpec("pair.next", "]", "next_pair", "Next key pair", "Key pairs", show=True,
            footer_group="pair"),
    KeySpec("pair.easing", "t", "edit_easing", "Easing of the span…", "Key pairs"),
    KeySpec("match.assign", "m", "assign_partner", "Choose the partner…", "Matches",
            show=True, short="partner"),
    KeySpec("match.unmatch", "x", "unmatch", "Unmatch (forbid the pair)", "Matches",
            show=True, short="unmatch"),
    KeySpec("match.lock", "l", "lock_match", "Lock the automatic match", "Matches",
            show=True, short="lock"),
    KeySpec("match.clear", "c", "clear_curve_fixes", "Clear the fixes of the curve",
            "Matches"),
    KeySpec("match.clear-layer", "C", "clear_layer_fixes",
            "Clear every fix of the layer in the span", "Matches"),
    KeySpec("match.fixes", "F", "list_fixes", "List every fix, the stale ones flagged…",
            "Matches"),
    KeySpec("match.search", "slash", "search", "Find a stroke by id or label…", "Matches",
            key_display="/"),
    KeySpec("match.reviewed", "r", "toggle_reviewed", "Mark the match reviewed (or not)",
            "Matches", short="reviewed"),
    KeySpec("match.accept-above", "A", "accept_above",
            "Accept every match above a confidence…", "Matches"),
    KeySpec("match.next-doubtful", "n", "next_doubtful", "Next doubtful match", "Matches",
            show=True, short="doubtful"),
    KeySpec("table.sort", "s", "cycle_sort", "Sort by drawing order, confidence, state, id",
            "Match table", short="sort"),
    KeySpec("table.sort-reverse", "S", "reverse_sort", "Reverse the table's order",
            "Match table"),
    KeySpec("table.filter", "v", "cycle_filter(1)", "Show all, doubtful, alone, fixed, "
            "unreviewed", "Match table", short="show"),
    KeySpec("table.filter-back", "V", "cycle_filter(-1)", "Show the previous filter",
            "Match table"),
    KeySpec("layer.threshold-up", "+,=", "threshold_step(1)", "Threshold up a step in this pair",
            "Layer settings", show=True, key_display="+", footer_group="threshold"),
    KeySpec("layer.threshold-down", "-", "threshold_step(-1)", "Threshold down a step in this pair",
            "Layer settings", show=True, footer_group="threshold"),
    KeySpec("layer.threshold-auto", "0,a", "threshold_auto", "Automatic threshold in this pair",
            "Layer settings"),
    KeySpec("layer.threshold-set", "%", "edit_threshold",
            "Type the threshold (this pair, every pair)…", "Layer settings"),
    KeySpec("layer.unmatched-policy", "d", "toggle_unmatched",
            "Unmatched curves: carry, grow or drop", "Layer settings"),
    KeySpec("layer.z-down", "z", "z_step(-1)", "Z index down in this key", "Layer settings"),
    KeySpec("layer.z-up", "Z", "z_step(1)", "Z index up in this key", "Layer settings"),
    KeySpec("layer.key-settings", "o", "edit_key_settings", "Type pivot and z in this key…",
            "Layer settings"),
    KeySpec("view.guides", "g", "toggle_guides", "Show or hide guidelines",
            "Preview and playback"),
    KeySpec("view.key", "i", "toggle_key", "Preview and edit key i or key j",
            "Preview and playback"),
    KeySpec("view.fit", "f", "toggle_fit", "Fit the preview to the layer or the canvas",
            "Preview and playback"),
    KeySpec("view.maximise", "p", "toggle_maximise", "Maximise the preview or show the sidebar",
            "Preview and playback"),
    KeySpec("view.sidebar-narrower", "less_than_sign", "resize_sidebar(-1)",
            "Narrower sidebar", "Preview and playback", key_display="<"),
    KeySpec("view.sidebar-wider", "greater_than_sign", "resize_sidebar(1)", "Wider sidebar",
            "Preview and playback", key_display=">"),
    KeySpec("view.play", "space", "toggle_play", "Play or pause the span",
            "Preview and playback", show=True, priority=True, short="play"),
    KeySpec("view.step-back", "comma", "step_frame(-1)", "Previous frame of the span",
            "Preview and playback"),
    KeySpec("view.step-forward", "full_stop", "step_frame(1)", "Next frame of the span",
            "Preview and playback"),
    KeySpec("view.light-table", "escape", "light_table", "Back to the light table",
            "Preview and playback"),
    KeySpec("view.onion", "O", "toggle_onion",
            "Onion skin: the frames before and after, dimmed (playback)",
            "Preview and playback"),
    KeySpec("export.dialog", "e", "export", "Export frames…", "Export", show=True,
            short="export"),
    KeySpec("edit.undo", "u,ctrl+z", "undo", "Undo", "Undo", show=True, key_display="u",
            short="undo"),
    KeySpec("edit.redo", "ctrl+r,ctrl+y", "redo", "Redo", "Undo"),
)

#: Bindings of the preview (active when it has focus): pivot moves, zoom and pan. The zoom
#: keys are the threshold's elsewhere: with the preview focused they zoom, as in an image
#: viewer.
PREVIEW_KEYS: tuple[KeySpec, ...] = (
    KeySpec("view.zoom-in", "+,=", "zoom(1)", "Zoom in on the selected stroke (preview focused)",
            "Preview and playback", key_display="+"),
    KeySpec("view.zoom-out", "-", "zoom(-1)", "Zoom out (preview focused)",
            "Preview and playback"),
    KeySpec("view.zoom-fit", "0", "fit_view", "Fit the drawing again (preview focused)",
            "Preview and playback"),
    KeySpec("view.pan-left", "H,ctrl+left", "pan(-1, 0)", "Pan left (preview focused)",
            "Preview and playback"),
    KeySpec("view.pan-down", "J,ctrl+down", "pan(0, 1)", "Pan down (preview focused)",
            "Preview and playback"),
    KeySpec("view.pan-up", "K,ctrl+up", "pan(0, -1)", "Pan up (preview focused)",
            "Preview and playback"),
    KeySpec("view.pan-right", "L,ctrl+right", "pan(1, 0)", "Pan right (preview focused)",
            "Preview and playback"),
    KeySpec("pivot.left", "left", "nudge_pivot(-1, 0)", "Pivot left (preview focused)",
            "Layer settings"),
    KeySpec("pivot.right", "right", "nudge_pivot(1, 0)", "Pivot right (preview focused)",
            "Layer settings"),
    KeySpec("pivot.up", "up", "nudge_pivot(0, -1)", "Pivot up (preview focused)",
            "Layer settings"),
    KeySpec("pivot.down", "down", "nudge_pivot(0, 1)", "Pivot down (preview focused)",
            "Layer settings"),
    KeySpec("pivot.left-large", "shift+left", "nudge_pivot(-1, 0, True)",
            "Pivot left, large step", "Layer settings"),
    KeySpec("pivot.right-large", "shift+right", "nudge_pivot(1, 0, True)",
            "Pivot right, large step", "Layer settings"),
    KeySpec("pivot.up-large", "shift+up", "nudge_pivot(0, -1, True)",
            "Pivot up, large step", "Layer settings"),
    KeySpec("pivot.down-large", "shift+down", "nudge_pivot(0, 1, True)",
            "Pivot down, large step", "Layer settings"),
)

#: Bindings of the layer tree and the match table (active when one has focus), as in vim
#: and less; the arrow keys move too.
LIST_KEYS: tuple[KeySpec, ...] = (
    KeySpec("list.down", "j", "cursor_down", "Down a row (layer tree, match table)",
            "General"),
    KeySpec("list.up", "k", "cursor_up", "Up a row (layer tree, match table)", "General"),
)

#: Bindings of the partner picker (active while it has focus: its filter field).
PICKER_KEYS: tuple[KeySpec, ...] = (
    KeySpec("picker.down", "down", "move(1)", "Picker: next candidate", "Partner picker"),
    KeySpec("picker.up", "up", "move(-1)", "Picker: previous candidate", "Partner picker"),
    KeySpec("picker.page-down", "pagedown", "move(10)", "Picker: ten candidates down",
            "Partner picker"),
    KeySpec("picker.page-up", "pageup", "move(-10)", "Picker: ten candidates up",
            "Partner picker"),
    KeySpec("picker.pick", "enter", "pick", "Picker: make the candidate the partner",
            "Partner picker"),
    KeySpec("picker.close", "escape", "close", "Picker: close without changes",
            "Partner picker"),
)

#: Bindings of the whole application.
APP_KEYS: tuple[KeySpec, ...] = (
    KeySpec("app.help", "?", "help", "Help: every key", "General", show=True,
            short="help"),
    KeySpec("app.command-palette", "ctrl+p", "command_palette", "Command palette",
            "General", priority=True),
    KeySpec("app.quit", "q", "quit", "Quit (everything is saved)", "General",
            show=True, short="quit"),
)

#: Bindings of dialogs and the help screen.
DIALOG_KEYS: tuple[KeySpec, ...] = (
    KeySpec("dialog.close", "escape", "close", "Close without changes", "General"),
)

ALL_KEYS: tuple[KeySpec, ...] = (*MAIN_KEYS, *PREVIEW_KEYS, *LIST_KEYS, *PICKER_KEYS,
                                  *APP_KEYS, *DIALOG_KEYS)
KEY_IDS = frozenset(spec.id for spec in ALL_KEYS)


def bindings(specs: Iterable[KeySpec]) -> list[BindingType]:
    """Textual bindings for ``specs`` (for a ``BINDINGS`` class variable)."""
    return [spec.binding() for spec in specs]


def spec_by_id(binding_id: str) -> KeySpec:
    """The binding with this id.

    Raises:
        KeyError: when no binding has it.
    """
    for spec in ALL_KEYS:
        if spec.id == binding_id:
            return spec
    raise KeyError(binding_id)


def user_keymap_path(environ: Mapping[str, str] | None = None) -> Path:
    """Where the user's keymap file lives (``XDG_CONFIG_HOME`` respected)."""
    environ = os.environ if environ is None else environ
    base = environ.get("XDG_CONFIG_HOME") or ""
    folder = Path(base) if base and Path(base).is_absolute() else Path.home() / ".config"
    return folder / CONFIG_FOLDER_NAME / KEYMAP_FILE_NAME


def read_keymap_file(path: Path) -> tuple[dict[str, str], list[str]]:
    """Read a keymap file: a JSON object of binding id → key string.

    A missing file is an empty keymap. Problems never stop the reviewer: they come back as
    warnings, one line each, and the entries at fault are left out.

    Returns:
        The keymap and the warnings.
    """
    path = Path(path)
    if not path.is_file():
        return {}, []
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        return {}, [f"{path}: ignored, not a readable JSON keymap ({error})"]
    if not isinstance(document, dict):
        return {}, [f"{path}: ignored, a keymap is a JSON object of binding id to key"]
    return checked_keymap(document, str(path))


def checked_keymap(keymap: Mapping[Any, Any],
                   source: str) -> tuple[dict[str, str], list[str]]:
    """Keep the entries of a keymap that name a known binding with a key string.

    Returns:
        The valid entries and a warning for each entry left out.
    """
    valid: dict[str, str] = {}
    warnings = []
    for binding_id, keys in keymap.items():
        if not isinstance(binding_id, str) or binding_id not in KEY_IDS:
            warnings.append(f"{source}: keymap entry {binding_id!r} names no binding; "
                            "see the help screen (?) for the ids")
        elif not isinstance(keys, str) or not keys.strip() or any(
                not part.strip() for part in keys.split(",")):
            warnings.append(f"{source}: keymap entry {binding_id!r} needs a key such as "
                            "\"ctrl+k\"")
        else:
            valid[binding_id] = ",".join(part.strip() for part in keys.split(","))
    return valid, warnings


def effective_keymap(project_keymap: Mapping[str, str],
                     user_keymap: Mapping[str, str]) -> dict[str, str]:
    """The keymap in force: the user's file, then the project's on top."""
    return {**user_keymap, **project_keymap}


def keys_of(spec: KeySpec, keymap: Mapping[str, str]) -> str:
    """The key or keys that run a binding under a keymap, comma-separated."""
    return keymap.get(spec.id, spec.keys)


def display_keys(keys: str) -> str:
    """Keys as people read them: ``ctrl+z`` → ``ctrl+z``, ``left_square_bracket`` → ``[``."""
    from textual.keys import format_key

    shown = []
    for key in keys.split(","):
        key = key.strip()
        *modifiers, last = key.split("+") if len(key) > 1 else [key]
        shown.append("+".join([*modifiers, format_key(last)]))
    return " / ".join(shown)


#: A status-line entry: the bindings whose keys it shows (as one group), and its label.
StatusEntry = tuple[tuple[str, ...], str]

#: What the status line shows in each context, most useful first (it is cut at the width).
STATUS_LINES: dict[str, tuple[StatusEntry, ...]] = {
    "matches": (
        (("pair.previous", "pair.next"), "pair"),
        (("match.assign",), "partner"),
        (("match.unmatch",), "unmatch"),
        (("match.lock",), "lock"),
        (("match.next-doubtful",), "doubtful"),
        (("match.reviewed",), "reviewed"),
        (("layer.threshold-up", "layer.threshold-down"), "threshold"),
        (("view.play",), "play"),
        (("edit.undo",), "undo"),
        (("table.sort",), "sort"),
        (("table.filter",), "show"),
        (("app.help",), "help"),
        (("app.quit",), "quit"),
    ),
    "layers": (
        (("pair.previous", "pair.next"), "pair"),
        (("layer.threshold-up", "layer.threshold-down"), "threshold"),
        (("layer.threshold-auto",), "auto"),
        (("layer.unmatched-policy",), "carry/grow/drop"),
        (("match.next-doubtful",), "doubtful"),
        (("edit.undo",), "undo"),
        (("app.help",), "help"),
        (("app.quit",), "quit"),
    ),
    "preview": (
        (("pivot.left", "pivot.right", "pivot.up", "pivot.down"), "pivot"),
        ((), "shift ×10"),
        (("view.zoom-in", "view.zoom-out"), "zoom"),
        (("view.zoom-fit",), "fit"),
        (("view.pan-left", "view.pan-down", "view.pan-up", "view.pan-right"), "pan"),
        (("layer.z-down", "layer.z-up"), "z"),
        (("layer.key-settings",), "type"),
        (("view.key",), "key i/j"),
        (("view.guides",), "guides"),
        (("view.fit",), "layer/canvas"),
        (("view.maximise",), "maximise"),
        (("edit.undo",), "undo"),
        (("app.help",), "help"),
    ),
    "picker": (
        (("picker.up", "picker.down"), "candidate"),
        ((), "type to filter"),
        (("picker.pick",), "pick"),
        (("picker.close",), "close"),
        ((), "or click a stroke"),
    ),
    "frames": (
        (("view.play",), "play/pause"),
        (("view.step-back", "view.step-forward"), "step"),
        (("view.onion",), "onion"),
        (("view.light-table",), "light table"),
        (("pair.previous", "pair.next"), "pair"),
        (("view.guides",), "guides"),
        (("app.help",), "help"),
        (("app.quit",), "quit"),
    ),
}


def first_key_display(spec: KeySpec, keymap: Mapping[str, str]) -> str:
    """How the first key of a binding reads (``+`` for ``"+,="``, ``←`` for ``left``)."""
    first = keys_of(spec, keymap).split(",")[0].strip()
    return display_keys(first)
