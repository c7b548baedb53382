"""The review screen: layer tree, match table and braille preview of one key pair.

The screen owns the view state as reactives (which pair, which layer, guides, fit, which
key is edited, which frame is shown, playing) and the widgets only display what it hands
them. Heavy work (correspondence, the light-table warp, inbetweening, finding doubtful
matches, export) runs in thread workers that fill the session's caches and post a message;
the handlers read the caches on the interface thread. Every edit goes through the session,
which saves the project: a worker writes the file right after each edit (a key press never
waits for the disk), and an edit that cannot be written is taken back with a notice.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar, Literal

from rich.text import Text
from textual import events, work
from textual.app import ComposeResult
from textual.binding import BindingType
from textual.containers import Horizontal, Vertical
from textual.reactive import reactive
from textual.screen import Screen
from textual.timer import Timer
from textual.widget import Widget
from textual.widgets import Input, Label, ProgressBar, Static, Tree
from textual.worker import Worker, WorkerState, get_current_worker

from dilight_review.engine.easing import PRESETS
from dilight_review.engine.types import LayerCorrespondence
from dilight_review.errors import InputError
from dilight_review.export.sequence import ExportKind, ExportOptions, export_sequence
from dilight_review.scene.model import Curve
from dilight_review.scene.project import Project
from dilight_review.session import (
    DoubtfulMatch,
    FixState,
    MatchChange,
    Session,
    Side,
    StrokeHit,
)
from dilight_review.terminal_text import markup_safe, printable
from dilight_review.tui import keymap
from dilight_review.tui.graphics import GraphicsMode
from dilight_review.tui.hit_test import nearest_stroke
from dilight_review.tui.messages import (
    DoubtfulFound,
    ExportFinished,
    ExportProgressed,
    MatchesAccepted,
    MatchesChanged,
    PivotNudged,
    ProjectNotSaved,
    ProjectWriteRequested,
    ViewComputed,
    WorkFailed,
)
from dilight_review.tui.screens.dialogs import EasingDialog, Field, ValueDialog
from dilight_review.tui.screens.export import ExportDialog
from dilight_review.tui.screens.fixes import FixesScreen
from dilight_review.tui.widgets.canvas import (
    INK_LEGEND,
    REVERSE_INKS,
    Ink,
    Picture,
    ink_colours,
)
from dilight_review.tui.widgets.key_bar import KeyBar
from dilight_review.tui.widgets.layer_tree import LayerSummary, LayerTree
from dilight_review.tui.widgets.match_table import (
    FILTERS,
    SORTS,
    MatchRow,
    MatchTable,
    rows_of,
)
from dilight_review.tui.widgets.picker import PICKER_WIDTH, PartnerPicker
from dilight_review.tui.widgets.preview import (
    LARGE_STEP_FACTOR,
    Preview,
    frame_picture,
    key_picture,
    light_table_picture,
    span_bounds,
)

EditSide = Literal["i", "j"]
#: What the threshold dialog's pair field says when the pair follows the layer's threshold.
FOLLOW_LAYER = "layer"
#: Playback draws at most this many frames a second unless ``$DILIGHT_REVIEW_MAX_FPS`` says
#: otherwise: each frame repaints the preview, which costs terminal traffic over SSH.
DEFAULT_MAX_FPS, MAX_FPS_VARIABLE = 12.0, "DILIGHT_REVIEW_MAX_FPS"
#: The confidence the accept dialog proposes.
DEFAULT_ACCEPT_CONFIDENCE = 0.9
#: Sidebar widths the resize keys keep to (columns), and their step.
MIN_SIDEBAR_WIDTH, MIN_PREVIEW_WIDTH, SIDEBAR_STEP = 24, 20, 4
#: While the partner picker is open the sidebar gives way when the preview beside the
#: picker would be narrower than this (columns).
MIN_PICKING_PREVIEW_WIDTH = 48
#: Pairs named one by one in a threshold change's notice.
MAX_LISTED_PAIRS = 4
#: What the reviewer says while the engine's loops compile on a machine's first run.
COMPILING = "compiling the engine (once, about a minute)"
#: How often the compilation notice counts its seconds.
COMPILE_POLL_SECONDS = 1.0
#: Seconds an edit's new matches (or a layer's light table) may take before the table's
#: title says "updating…" (the preview "warping…").
UPDATING_NOTICE_SECONDS = 0.3
#: Seconds the screen stays on a pair and layer before they are saved as where to reopen.
REMEMBER_VIEW_SECONDS = 0.5
#: A session edit ready to run: a call of a ``Session`` editing method, true when it changed
#: the project.
SessionEdit = Callable[[], bool]


def playback_fps_cap(environ: Mapping[str, str] | None = None) -> float:
    """The highest rate playback draws at: ``$DILIGHT_REVIEW_MAX_FPS`` when it is a positive
    number, else ``DEFAULT_MAX_FPS`` (a shot at 24 fps plays every frame, each shown for
    two ticks' worth of time, at half the terminal traffic)."""
    environ = os.environ if environ is None else environ
    try:
        value = float(environ.get(MAX_FPS_VARIABLE, ""))
    except ValueError:
        return DEFAULT_MAX_FPS
    return value if math.isfinite(value) and value > 0 else DEFAULT_MAX_FPS


def threshold_text(value: float | None) -> str:
    """A threshold as typed in the threshold dialog: ``auto`` or the percentage."""
    return "auto" if value is None else f"{value:g}"


def parse_threshold(text: str, field: str) -> float | None:
    """A typed threshold: a percentage (``35``, ``35%``), or ``auto`` (or nothing) for the
    automatic threshold.

    Raises:
        InputError: naming ``field`` when the text is neither.
    """
    cleaned = text.strip().rstrip("%").strip().lower()
    if cleaned in ("", "auto"):
        return None
    try:
        return float(cleaned)
    except ValueError:
        raise InputError("", field, f"{text.strip()!r} is not a percentage or auto") from None


def describe_match_changes(session: Session, description: str,
                           changes: Sequence[MatchChange]) -> str:
    """One line for people: an edit and how many matches it made appear (``+``) or go
    (``−``), pair by pair (``threshold of arm in keys 1 → 13: 40% · matches +2 −1``)."""
    def counted(appeared: int, gone: int) -> str:
        if not appeared and not gone:
            return "no match changes"
        return "matches " + " ".join([*([f"+{appeared}"] if appeared else []),
                                      *([f"−{gone}"] if gone else [])])

    if not changes:
        return f"{description} · no pair follows it"
    total = counted(sum(change.appeared for change in changes),
                    sum(change.gone for change in changes))
    if len(changes) == 1:
        return f"{description} · {total}"
    touched = [change for change in changes if change.appeared or change.gone]
    listed = "; ".join(
        "keys {} → {}: +{} −{}".format(*session.pair_frames(change.pair_index),
                                       change.appeared, change.gone)
        for change in touched[:MAX_LISTED_PAIRS])
    more = (f"; {len(touched) - MAX_LISTED_PAIRS} more pairs"
            if len(touched) > MAX_LISTED_PAIRS else "")
    detail = f" ({listed}{more})" if touched else ""
    return f"{description} · {len(changes)} pairs: {total}{detail}"


#: Where a match stands in the doubt order: confidence, pair, layer's rank, key i's curve.
DoubtRank = tuple[float, int, int, str]


def doubt_rank(item: DoubtfulMatch, layer_ranks: Mapping[str, int]) -> DoubtRank:
    """Where a match stands in the doubt order (lowest confidence first, then the shot's
    order)."""
    return (item.match.confidence, item.pair_index, layer_ranks.get(item.layer, 0),
            item.match.a)


def next_in_doubt_order(found: Sequence[DoubtfulMatch], mark: DoubtRank | None,
                        layer_ranks: Mapping[str, int],
                        ) -> tuple[DoubtfulMatch, DoubtfulMatch]:
    """The first of ``found`` (not empty, in the doubt order) after ``mark`` (the first
    when none is left), and the one after it (wrapping round likewise)."""
    later = [item for item in found
             if mark is None or doubt_rank(item, layer_ranks) > mark]
    target = later[0] if later else found[0]
    rest = later[1:] if later else found[1:]
    return target, rest[0] if rest else found[0]


def describe_run(row: MatchRow) -> str:
    """One line for people on the run a row is a member of (``split: arm → arm-1 + arm-2 ·
    piece 2 of 2``)."""
    run = row.run
    if run is None:
        return ""
    joined_a = " + ".join(map(printable, run.a))
    joined_b = " + ".join(map(printable, run.b))
    return (f"{run.kind}: {joined_a} → {joined_b} · piece {(row.member or 0) + 1} of "
            f"{len(run.members)}")


def describe_error(error: BaseException) -> str:
    """One line for people: an ``InputError``'s own line, else the type and message."""
    if isinstance(error, InputError):
        return error.one_line()
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


@dataclass(frozen=True)
class PendingReport:
    """A threshold edit of the pair and layer on screen, to report once the pair's new
    matches are in.

    Attributes:
        before: the project before the edit.
        after: the project the edit made.
        layer: the layer edited.
        pair_index: the pair edited (the one on screen).
        matches: the ``(a, b)`` matches the table showed before the edit.
        description: the edit, for people.
    """

    before: Project
    after: Project
    layer: str
    pair_index: int
    matches: frozenset[tuple[str, str]]
    description: str


@dataclass(frozen=True)
class ViewRequest:
    """What a view worker computes: a pair's correspondence and what the preview needs."""

    pair_index: int
    layer: str
    guides: bool
    frames: bool


class ReviewScreen(Screen[None]):
    """Review and fix the matches of one key pair at a time."""

    BINDINGS: ClassVar[list[BindingType]] = keymap.bindings(keymap.MAIN_KEYS)
    # Textual types this attribute itself (not as a ClassVar that mypy would accept here).
    HORIZONTAL_BREAKPOINTS = [(0, "-narrow"), (120, "-wide")]  # noqa: RUF012

    # the widgets repaint what they show: a repaint of the screen itself would rewrite every
    # cell of the terminal (tens of KB over SSH) on each pair, layer or frame of playback
    pair_index: reactive[int] = reactive(0, init=False, repaint=False)
    layer_path: reactive[str] = reactive("", init=False, repaint=False)
    show_guides: reactive[bool] = reactive(False, init=False, repaint=False)
    fit_canvas: reactive[bool] = reactive(False, init=False, repaint=False)
    edit_side: reactive[EditSide] = reactive[EditSide]("j", init=False, repaint=False)
    frame_position: reactive[int | None] = reactive[int | None](None, init=False,
                                                                repaint=False)
    playing: reactive[bool] = reactive(False, init=False, repaint=False)
    onion: reactive[bool] = reactive(False, init=False, repaint=False)

    def __init__(self, session: Session, shot_name: str,
                 compiling: threading.Thread | None = None,
                 graphics: GraphicsMode = "braille") -> None:
        super().__init__()
        self.graphics: GraphicsMode = graphics
        self.session = session
        self.shot_name = shot_name
        self._compiling = compiling
        self._view_unsaved = False
        self._last_search = ""
        self._border_texts: dict[tuple[str, bool], str] = {}
        self._line_texts: dict[str, Text] = {}
        self._line_heights: dict[str, int | None] = {}
        self._keys_shown: tuple[str, tuple[tuple[str, str], ...]] | None = None
        self._remember_timer: Timer | None = None
        self._view_remembered = False
        self._compile_started = time.monotonic()
        self.last_edit = ""
        self._requested: tuple[ViewRequest, int] | None = None
        self._failure: str | None = None
        self._play_when_ready = False
        self._timer: Timer | None = None
        self._keep_cursor: tuple[str, str] | None = None
        self._exporting = False
        self._review_mark: DoubtRank | None = None
        self._showing: tuple[int, str] | None = None
        self._reveal = False
        self._candidate: str | None = None
        self._picker: PartnerPicker | None = None
        self._sidebar_hidden_for_picker = False
        #: The doubt order ``n`` follows and the project it was ranked for (an edit
        #: makes the order stale).
        self._doubt_order: tuple[Project, list[DoubtfulMatch]] | None = None
        self._pending_report: PendingReport | None = None
        self._doubt_found: DoubtfulMatch | None = None
        #: The match the next ``n`` shows while the doubt order holds.
        self._next_doubtful: DoubtfulMatch | None = None
        #: The views the prefetch worker was last asked for, and for which project.
        self._prefetched: tuple[int, tuple[tuple[int, str], ...]] | None = None
        self._updating_timer: Timer | None = None
        #: Whether a key came since the status line's report.
        self._report_read = False
        self._warping_timer: Timer | None = None

    # Layout --------------------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        yield Static(id="pair-bar")
        with Horizontal(id="body"):
            with Vertical(id="sidebar"):
                tree = LayerTree(self.session.scene, id="layers")
                tree.border_title = "layers"
                yield tree
                table = MatchTable(id="matches")
                table.border_title = "matches"
                yield table
            with Vertical(id="preview-pane"):
                preview = Preview(id="preview", graphics=self.graphics)
                preview.border_title = "light table"
                yield preview
                yield Static(id="legend")
                yield Static(id="view-info")
        with Horizontal(id="compile-status"):
            yield Label(COMPILING, id="compile-label")
            yield ProgressBar(id="compile-progress", show_eta=False, show_percentage=False)
        with Horizontal(id="export-status"):
            yield Label("exporting", id="export-label")
            yield ProgressBar(id="export-progress", show_eta=False)
        yield KeyBar(id="key-bar")

    @property
    def layer_tree(self) -> LayerTree:
        """The layer tree."""
        return self.query_one("#layers", LayerTree)

    @property
    def match_table(self) -> MatchTable:
        """The match table."""
        return self.query_one("#matches", MatchTable)

    @property
    def preview(self) -> Preview:
        """The braille preview."""
        return self.query_one("#preview", Preview)

    @property
    def picker(self) -> PartnerPicker | None:
        """The partner picker, while it is open."""
        return self._picker

    def on_mount(self) -> None:
        scene = self.session.scene
        with_curves = [layer.path for layer in scene.layers
                       if any(key.layer(layer.path).curves for key in scene.keys)]
        first = with_curves[0] if with_curves else (scene.layers[0].path if scene.layers
                                                    else "")
        last = self.session.last_view()
        if last is not None:
            self.set_reactive(ReviewScreen.pair_index, last[0])
            first = last[1]
        self.set_reactive(ReviewScreen.layer_path, first)
        if first:
            self.layer_tree.select_layer(first)
        self.query_one("#export-status").display = False
        self.query_one("#compile-status").display = self.compiling
        if self.compiling:
            self.set_interval(COMPILE_POLL_SECONDS, self.count_compile_seconds)
        self.match_table.focus()
        self.show_keys()
        # edits are written by a worker: a key press never waits for the disk
        self.session.save_in_background(self.request_project_write)
        self.refresh_view()

    # Watchers ------------------------------------------------------------------------------

    def watch_pair_index(self) -> None:
        self.close_picker()
        self.stop_playback()
        self.set_reactive(ReviewScreen.frame_position, None)
        self._failure = None
        self._keep_cursor = None
        self.refresh_view()

    def watch_layer_path(self) -> None:
        self.close_picker()
        self.layer_tree.select_layer(self.layer_path)
        self._failure = None
        self.refresh_view()

    def watch_show_guides(self) -> None:
        self.refresh_view()

    def watch_fit_canvas(self) -> None:
        self.refresh_view()

    def watch_edit_side(self) -> None:
        self.refresh_view()

    def watch_onion(self) -> None:
        self.show_preview()

    def watch_frame_position(self) -> None:
        if self.frame_position is not None:
            # the picker draws its candidates on the light table, not on the span's frames
            self.close_picker()
        self.show_preview()
        self.show_keys()

    def on_descendant_focus(self, event: events.DescendantFocus) -> None:
        self.show_keys()

    def show_keys(self) -> None:
        """The status line for the focused panel (or the playback)."""
        focused = self.focused
        picker = self.picker
        if picker is not None and focused is not None and picker in focused.ancestors_with_self:
            context = "picker"
        elif self.frame_position is not None:
            context = "frames"
        elif focused is not None and focused.id in ("layers", "preview"):
            context = str(focused.id)
        else:
            context = "matches"
        keys = getattr(self.app, "keymap_in_force", {})
        shown = (context, tuple(sorted(keys.items())))
        if shown != self._keys_shown:
            # each frame of playback comes here: the line is written only when it changes
            self._keys_shown = shown
            self.query_one("#key-bar", KeyBar).show_context(context, keys)

    def say(self, message: str) -> None:
        """Show what an edit did in the status line until the next key (as a pager does): a
        notice would lay the whole screen out as it comes and again as it goes, and a
        timer would write to the terminal while nothing is pressed."""
        self._report_read = False
        self.query_one("#key-bar", KeyBar).say(message)

    def on_key(self, event: events.Key) -> None:
        # the keys come back with the next key, when it draws (here the key's own action
        # has not run yet: a repaint now would be a frame of its own)
        self._report_read = True

    def end_read_report(self) -> None:
        """The keys again in the status line once a key came after its report."""
        if self._report_read:
            self._report_read = False
            self.query_one("#key-bar", KeyBar).show_keys()

    def watch_playing(self) -> None:
        self.show_preview()

    # Showing the state ---------------------------------------------------------------------

    @property
    def compiling(self) -> bool:
        """Whether the engine's loops are being compiled (a machine's first run)."""
        return self._compiling is not None and self._compiling.is_alive()

    def count_compile_seconds(self) -> None:
        """Count the seconds of the first-run compilation; clear the notice when done."""
        if self.compiling:
            seconds = time.monotonic() - self._compile_started
            self.query_one("#compile-label", Label).update(f"{COMPILING} · {seconds:.0f} s")
            return
        if self._compiling is not None:
            self._compiling = None
            self.query_one("#compile-status").display = False
            self.refresh_view()

    @property
    def has_pairs(self) -> bool:
        """Whether the shot has a key pair to review (two keys or more)."""
        return self.session.pair_count > 0

    @property
    def current_key(self) -> int:
        """The key whose pivot and z the keys edit: key j of the pair, or key i."""
        if not self.has_pairs:
            return 0
        key_i, key_j = self.session.pair_keys(self.pair_index)
        return key_i if self.edit_side == "i" else key_j

    def refresh_view(self) -> None:
        """Show everything from the session's caches; ask a worker for what is missing."""
        self.end_read_report()
        self.remember_view()
        self.show_bar()
        if not self.has_pairs or not self.layer_path:
            self.match_table.show_message((self.session.scene.first_frame,) * 2,
                                    "the shot needs two keys to match")
            self.preview.picture = Picture(message="nothing to match")
            self.show_info()
            return
        pair = self.session.cached_correspondence(self.pair_index)
        frames = self.session.pair_frames(self.pair_index)
        if pair is None:
            shown = (self.pair_index, self.layer_path)
            if self._failure is None and self._showing == shown:
                # an edit of what is on screen: keep it until the worker has the new result
                # (no flash of "matching…" for a re-solve that takes milliseconds; the
                # title says "updating…" only when the result is slow to come)
                if self._updating_timer is None:
                    self._updating_timer = self.set_timer(UPDATING_NOTICE_SECONDS,
                                                          self.show_updating)
                self.request_view()
                return
            self._showing = None
            summaries: dict[str, LayerSummary | None] = {
                layer.path: None for layer in self.session.scene.layers}
            self.layer_tree.show_summaries(summaries)
            message = self._failure or (f"{COMPILING}…" if self.compiling else "matching…")
            self.match_table.show_message(frames, message)
            self.preview.picture = Picture(message=message)
            self.show_info()
            self.request_view()
            return
        self._showing = (self.pair_index, self.layer_path)
        if self._updating_timer is not None:
            self._updating_timer.stop()
            self._updating_timer = None
        self.layer_tree.show_summaries({path: self.summary(result)
                                        for path, result in pair.layers.items()})
        self.show_table(pair.layers[self.layer_path])
        self.show_preview()
        self.report_shown_changes()
        self.prefetch_likely_views()

    def show_updating(self) -> None:
        """Say in the table's title that its rows are being recomputed (when that is slow)."""
        self._updating_timer = None
        if (self.has_pairs and self.layer_path
                and self.session.cached_correspondence(self.pair_index) is None
                and self._showing == (self.pair_index, self.layer_path)):
            self.set_border_title(self.match_table, f"matches · "
                                  f"{markup_safe(self.layer_path)} · updating…")

    def set_border_title(self, widget: Widget, title: str, subtitle: bool = False) -> None:
        """Set a panel's border title (or subtitle) when it changes: setting one repaints
        the whole panel."""
        key = (widget.id or "", subtitle)
        if self._border_texts.get(key) == title:
            return
        self._border_texts[key] = title
        if subtitle:
            widget.border_subtitle = title
        else:
            widget.border_title = title

    def remember_view(self) -> None:
        """Save the pair and layer on screen in the project, to reopen there: at once when
        the screen opens, then once it has stayed on a pair and layer for
        ``REMEMBER_VIEW_SECONDS`` (a save writes and syncs the project file: not within
        every key press); leaving the reviewer saves what is pending."""
        if not self._view_remembered:
            self._view_remembered = True
            self.save_view()
            return
        if self._remember_timer is not None:
            self._remember_timer.stop()
        self._remember_timer = self.set_timer(REMEMBER_VIEW_SECONDS, self.save_view)

    def on_unmount(self) -> None:
        if self._remember_timer is not None:
            self._remember_timer.stop()
            self.save_view()
        # what the worker has not written yet is written before the reviewer closes
        self.session.save_in_background(None)
        try:
            self.session.write_pending()
        except (InputError, OSError) as error:
            self.log.error(f"the project could not be saved: {describe_error(error)}")

    def request_project_write(self) -> None:
        """Ask for the writer (from any thread: an edit may come from a worker)."""
        self.post_message(ProjectWriteRequested())

    def on_project_write_requested(self, message: ProjectWriteRequested) -> None:
        self.write_project_file()

    @work(thread=True, group="save", exit_on_error=False)
    def write_project_file(self) -> None:
        """Write the project file until it holds the last edit (in a worker)."""
        try:
            self.session.write_pending()
        except (InputError, OSError) as error:
            self.post_message(ProjectNotSaved(describe_error(error)))

    def on_project_not_saved(self, message: ProjectNotSaved) -> None:
        self.notify(f"the project cannot be saved, the edits since it was last saved are "
                    f"taken back: {message.problem}", severity="error", timeout=10)
        self.last_edit = ""
        self.after_edit()

    def save_view(self) -> None:
        """Save the pair and layer on screen in the project now."""
        self._remember_timer = None
        if not self.has_pairs or not self.layer_path:
            return
        try:
            self.session.remember_view(self.pair_index, self.layer_path)
        except OSError as error:
            if not self._view_unsaved:
                self._view_unsaved = True
                self.notify(f"where the review is cannot be saved: {describe_error(error)}",
                            severity="warning")

    def summary(self, result: LayerCorrespondence) -> LayerSummary:
        """What the tree shows for a layer."""
        return LayerSummary(
            matched=len(result.matches),
            unmatched=len(result.unmatched_a) + len(result.unmatched_b),
            threshold=result.threshold,
            automatic=self.session.project.threshold_for(
                result.layer, *self.session.pair_frames(self.pair_index)) is None,
            needs_review=self.session.needs_review(result),
            own_threshold=self.session.has_own_threshold(self.pair_index, result.layer),
        )

    def show_bar(self) -> None:
        """The header line: shot, key pair, layer, edited key, the match ``n`` found here,
        last saved edit."""
        bar = Text()
        bar.append(" DiLight Review ", style="bold reverse")
        bar.append(f" {printable(self.shot_name)}  ")
        if self.has_pairs:
            frame_i, frame_j = self.session.pair_frames(self.pair_index)
            bar.append(f"keys {frame_i} → {frame_j}", style="bold")
            bar.append(f" (pair {self.pair_index + 1}/{self.session.pair_count})")
            key_frame = self.session.scene.keys[self.current_key].frame
            bar.append(f"  {printable(self.layer_path)} · key {key_frame}", style="dim")
            found = self._doubt_found
            if found is not None and (found.pair_index, found.layer) == (self.pair_index,
                                                                         self.layer_path):
                bar.append(f"  n: {printable(found.match.a)} → {printable(found.match.b)} "
                           f"{found.match.confidence:.2f}", style="bold yellow")
        if self.last_edit:
            bar.append(f"  ✓ {printable(self.last_edit)}", style="green")
        # one line whatever it says (cut with an ellipsis): no layout of the screen for a
        # new text, and no repaint for the same one
        bar.no_wrap, bar.overflow = True, "ellipsis"
        if self._line_texts.get("pair-bar") != bar:
            self._line_texts["pair-bar"] = bar
            self.query_one("#pair-bar", Static).update(bar, layout=False)

    def show_table(self, result: LayerCorrespondence) -> None:
        """Fill the match table from a layer's correspondence."""
        key_i, _ = self.session.pair_keys(self.pair_index)
        fixes = self.session.fixes_of(self.pair_index, self.layer_path)
        forbidden = [(fix.a, fix.b) for fix in fixes if fix.kind == "forbid"]
        order = [curve.id for curve in self.session.layer_curves(key_i, self.layer_path)]
        reviewed = {(match.a, match.b) for match in result.matches
                    if self.session.is_reviewed(self.pair_index, self.layer_path, match.a,
                                                match.b)}
        rows = rows_of(result, forbidden, order, reviewed)
        keep = self._keep_cursor
        if keep is None:
            selected = self.match_table.selected
            if selected is not None:
                keep = selected.cursor
        revealed = self.match_table.show_rows(self.session.pair_frames(self.pair_index), rows,
                                              keep, reveal=self._reveal)
        self._keep_cursor = None
        self._reveal = False
        if revealed:
            self.notify("the table shows every row again: the filter hid the one to show",
                        timeout=4)
        self.set_border_title(self.match_table, f"matches · {markup_safe(self.layer_path)}")

    def show_preview(self) -> None:
        """Draw the light table, key i, or the current frame of the span."""
        self.end_read_report()
        if not self.has_pairs or not self.layer_path:
            return
        scene = self.session.scene
        canvas = (0.0, 0.0, float(scene.width), float(scene.height))
        preview = self.preview
        if self.frame_position is not None:
            frames = self.session.cached_span_frames(self.pair_index)
            if frames is None:
                preview.picture = Picture(message=self._failure or "inbetweening…")
                self.request_view(frames=True)
                self.show_info()
                return
            position = min(self.frame_position, len(frames) - 1)
            bounds = canvas if self.fit_canvas else span_bounds(frames, self.layer_path, canvas)
            selected = self.match_table.selected
            before = frames[position - 1] if self.onion and position > 0 else None
            after = frames[position + 1] if self.onion and position + 1 < len(frames) else None
            preview.picture = frame_picture(
                frames[position], self.layer_path, show_guides=self.show_guides,
                bounds=bounds, before=before, after=after,
                selected_a=selected.a if selected else None,
                selected_b=selected.b if selected else None)
            # the frame number goes under the preview: a changing border title would
            # repaint the whole panel on every frame of the playback
            self.set_border_title(preview, "playback")
            self.show_info(frames[position].alpha,
                           f"frame {frames[position].number} ({position + 1}/{len(frames)})")
            return
        selected = self.match_table.selected
        key_i, key_j = self.session.pair_keys(self.pair_index)
        pivot = self.session.resolved_pivot(self.current_key, self.layer_path)
        picker = self.picker
        if self.edit_side == "i" and picker is None:
            preview.picture = key_picture(
                self.session.layer_curves(key_i, self.layer_path),
                self.session.layer_guides(key_i, self.layer_path) if self.show_guides else (),
                selected=selected.highlighted[0] if selected else (), pivot=pivot,
                canvas=canvas, fit_canvas=self.fit_canvas)
            self.set_border_title(preview, f"key {scene.keys[key_i].frame} as drawn")
            self.show_info()
            return
        warped = self.session.cached_warped_curves(self.pair_index, self.layer_path)
        warped_guides = (self.session.cached_warped_curves(self.pair_index, self.layer_path, True)
                         if self.show_guides else ())
        result = self.session.cached_layer_correspondence(self.pair_index, self.layer_path)
        if warped is None or warped_guides is None or result is None:
            if self._failure is None and preview.picture.strokes:
                # a drawing stays until the new one is ready (usually milliseconds: no
                # flash of "warping…" and no repaint of the whole preview twice); the
                # message shows only when it is slow to come
                if self._warping_timer is None:
                    self._warping_timer = self.set_timer(UPDATING_NOTICE_SECONDS,
                                                         self.show_warping)
            else:
                preview.picture = Picture(message=self._failure or "warping…")
            self.request_view()
            self.show_info()
            return
        if self._warping_timer is not None:
            self._warping_timer.stop()
            self._warping_timer = None
        preview.picture = light_table_picture(
            self.session.layer_curves(key_j, self.layer_path), warped,
            key_j_guides=self.session.layer_guides(key_j, self.layer_path) if self.show_guides
            else (),
            warped_i_guides=warped_guides,
            selected_a=selected.highlighted[0] if selected else (),
            selected_b=selected.highlighted[1] if selected else (),
            candidate_a=self._candidate if picker and picker.candidate_side == "a" else None,
            candidate_b=self._candidate if picker and picker.candidate_side == "b" else None,
            unmatched_a=result.unmatched_a, unmatched_b=result.unmatched_b,
            pivot=pivot, canvas=canvas, fit_canvas=self.fit_canvas)
        self.set_border_title(preview, "light table")
        self.show_info()

    def show_warping(self) -> None:
        """Say in the preview that the light table is being warped (when that is slow)."""
        self._warping_timer = None
        if (self.has_pairs and self.layer_path and self.frame_position is None
                and (self.edit_side == "j" or self.picker is not None)
                and self.session.cached_warped_curves(self.pair_index, self.layer_path)
                is None):
            self.preview.picture = Picture(message=self._failure or "warping…")

    def show_info(self, alpha: float | None = None, frame: str = "") -> None:
        """The legend and the settings line under the preview."""
        legend = Text()
        if not self.has_pairs:
            self.update_line("legend", legend)
            self.update_line("view-info", Text())
            return
        frame_i, frame_j = self.session.pair_frames(self.pair_index)
        if self.frame_position is not None:
            entries = [(Ink.KEY_J, printable(self.layer_path)), (Ink.OTHER, "other layers")]
            if self.onion:
                entries += [(Ink.ONION_BEFORE, "before"), (Ink.ONION_AFTER, "after")]
        elif self.edit_side == "i" and self.picker is None:
            entries = [(Ink.KEY_I, f"key {frame_i}"), (Ink.SELECTED, "selected")]
        else:
            entries = [(Ink.KEY_J, f"key {frame_j}"), (Ink.KEY_I, f"key {frame_i} warped"),
                       (Ink.SELECTED, f"selected in {frame_j}"),
                       (Ink.SELECTED_I, f"in {frame_i}"), (Ink.UNMATCHED, "alone")]
            if self.picker is not None:
                entries.append((Ink.CANDIDATE, "candidate"))
        colours = ink_colours(self.app.console.color_system)
        for ink, label in entries:
            style = f"{colours[ink]} reverse" if ink in REVERSE_INKS else colours[ink]
            legend.append(INK_LEGEND[ink], style=style)
            legend.append(f" {label}  ")
        if self.frame_position is None:
            legend.append(f"{INK_LEGEND[Ink.PIVOT]} ", style=colours[Ink.PIVOT])
            legend.append("pivot")
        self.update_line("legend", legend)
        info = Text()
        if alpha is not None:
            info.append("▶ " if self.playing else "❚❚ ", style="bold")
            info.append(f"{frame}  α {alpha:.2f}  " if frame else f"α {alpha:.2f}  ")
        selected = self.match_table.selected
        if self.frame_position is None and selected is not None and selected.run is not None:
            info.append(f"{describe_run(selected)}  ", style="cyan")
        pivot = self.session.resolved_pivot(self.current_key, self.layer_path)
        z = self.session.resolved_z(self.current_key, self.layer_path)
        key_frame = self.session.scene.keys[self.current_key].frame
        policy = self.session.project.layer_settings(self.layer_path).unmatched
        info.append(f"key {key_frame} pivot {pivot[0]:.4g},{pivot[1]:.4g} z {z:g}  ")
        info.append(f"{printable(self.session.easing(self.pair_index))}  {policy}")
        groups = self.session.groups_note(self.pair_index, self.layer_path)
        if groups:
            info.append(f"  {groups}")
        self.update_line("view-info", info)
        flags = [name for name, on in (("guides", self.show_guides),
                                       ("canvas", self.fit_canvas),
                                       ("onion", self.onion and self.frame_position is not None))
                 if on]
        self.preview.show_flags(flags)

    def update_line(self, widget_id: str, text: Text) -> None:
        """Show ``text`` in a one-line ``Static`` when it differs from what it shows: every
        update repaints the line (a frame of playback changes the info line, not the
        legend)."""
        line = self.query_one(f"#{widget_id}", Static)
        width = line.content_size.width

        def height() -> int | None:
            return len(text.wrap(self.app.console, width)) if width > 0 else None

        if self._line_texts.get(widget_id) == text:
            if self._line_heights.get(widget_id) is None:
                # shown before the screen was laid out: its height is known now
                self._line_heights[widget_id] = height()
            return
        self._line_texts[widget_id] = text
        # the screen is laid out again only when the text needs another number of lines
        lines = height()
        same_height = lines is not None and self._line_heights.get(widget_id) == lines
        self._line_heights[widget_id] = lines
        line.update(text, layout=not same_height)

    # Background work -----------------------------------------------------------------------

    def request_view(self, frames: bool = False) -> None:
        """Start a worker for the current pair unless one is already on the same job or the
        last one failed (an edit or a move clears the failure)."""
        if self._failure is not None:
            return
        frames = frames or self.frame_position is not None
        request = ViewRequest(self.pair_index, self.layer_path,
                              self.show_guides and self.edit_side == "j", frames)
        stamp = (request, id(self.session.project))
        if self._requested == stamp:
            return
        self._requested = stamp
        self.compute_view(request)

    @work(thread=True, exclusive=True, group="view", exit_on_error=False)
    def compute_view(self, request: ViewRequest) -> None:
        """Fill the session's caches for a view (in a worker thread)."""
        worker = get_current_worker()
        try:
            self.session.correspondence(request.pair_index)
            if worker.is_cancelled:
                return
            self.session.warped_curves(request.pair_index, request.layer)
            if request.guides:
                self.session.warped_curves(request.pair_index, request.layer, guides=True)
            if request.frames:
                self.session.span_frames(request.pair_index)
        except Exception as error:
            self.post_message(WorkFailed("matching", describe_error(error)))
            return
        if not worker.is_cancelled:
            self.post_message(ViewComputed(request.pair_index))

    def likely_views(self) -> list[tuple[int, str]]:
        """``(pair, layer)`` views the next keys may well show: the layer on screen in the
        pairs either side (``]``, ``[``) and the next doubtful match's (``n``)."""
        views = [(pair_index, self.layer_path)
                 for pair_index in (self.pair_index + 1, self.pair_index - 1)
                 if 0 <= pair_index < self.session.pair_count]
        following = self._next_doubtful
        ranked = self._doubt_order
        if (following is not None and ranked is not None
                and self.ranked_for_current_project(ranked[0])):
            views.insert(0, (following.pair_index, following.layer))
        return views

    def prefetch_likely_views(self) -> None:
        """Match and warp the likely views that are not ready yet, in a worker, so that the
        key that shows one finds it ready (no worker, no second frame)."""
        missing = tuple(view for view in self.likely_views()
                        if view != (self.pair_index, self.layer_path)
                        and self.session.cached_warped_curves(*view) is None)
        stamp = (id(self.session.project), missing)
        if not missing or self._prefetched == stamp:
            return
        self._prefetched = stamp
        self.prefetch_views(missing)

    @work(thread=True, exclusive=True, group="prefetch", exit_on_error=False)
    def prefetch_views(self, views: Sequence[tuple[int, str]]) -> None:
        """Fill the session's caches for views not on screen yet (in a worker)."""
        worker = get_current_worker()
        for pair_index, layer in views:
            if worker.is_cancelled:
                return
            try:
                self.session.correspondence(pair_index)
                self.session.warped_curves(pair_index, layer)
            except Exception:
                # nothing is shown from here: the view worker reports the failure when
                # the view is asked for
                return

    def on_view_computed(self, message: ViewComputed) -> None:
        self._requested = None
        if message.pair_index != self.pair_index:
            return
        self.refresh_view()
        if self._play_when_ready and self.session.cached_span_frames(self.pair_index):
            self._play_when_ready = False
            self.start_playback()

    def on_work_failed(self, message: WorkFailed) -> None:
        self._requested = None
        self._pending_report = None
        self._failure = f"{message.task} failed: {message.problem}"
        self._play_when_ready = False
        self.notify(self._failure, severity="error", timeout=10)
        self.refresh_view()

    def on_worker_state_changed(self, event: Worker.StateChanged) -> None:
        if event.state == WorkerState.ERROR and event.worker.error is not None:
            self.notify(f"{event.worker.name} failed: {describe_error(event.worker.error)}",
                        severity="error", timeout=10)

    # Editing -------------------------------------------------------------------------------

    def apply(self, edit: SessionEdit) -> bool:
        """Run a session edit (a call of a typed ``Session`` method), show the result; errors
        become notices."""
        try:
            changed = edit()
        except (InputError, ValueError, OSError) as error:
            self.notify(describe_error(error), severity="error")
            return False
        if changed:
            history = self.session.history
            self.last_edit = history[-1].description if history else ""
            self.after_edit()
        return changed

    def after_edit(self) -> None:
        """Recompute what the edit touched (the session's caches know what that is)."""
        self._failure = None
        self.close_picker()
        self.refresh_view()

    def row_or_bell(self) -> MatchRow | None:
        """The selected curve row, or a bell when there is none."""
        row = self.match_table.selected
        if row is None or not self.has_pairs:
            self.app.bell()
        return row

    def ready_or_notice(self) -> LayerCorrespondence | None:
        """The selected layer's current correspondence, or a notice that it is coming."""
        if not self.has_pairs or not self.layer_path:
            self.app.bell()
            return None
        result = self.session.cached_layer_correspondence(self.pair_index, self.layer_path)
        if result is None:
            self.notify("still matching; try again in a moment", severity="warning")
        return result

    # Actions: pairs ------------------------------------------------------------------------

    def action_previous_pair(self) -> None:
        """Go to the previous key pair."""
        if self.pair_index > 0:
            self.pair_index -= 1
        else:
            self.app.bell()

    def action_next_pair(self) -> None:
        """Go to the next key pair."""
        if self.pair_index + 1 < self.session.pair_count:
            self.pair_index += 1
        else:
            self.app.bell()

    def go_to_pair(self, pair_index: int) -> None:
        """Show a key pair."""
        if 0 <= pair_index < self.session.pair_count:
            self.pair_index = pair_index

    def select_layer(self, layer: str) -> None:
        """Show a layer."""
        self.layer_path = layer

    def action_edit_easing(self) -> None:
        """Open the easing dialog for the current span."""
        if not self.has_pairs:
            self.app.bell()
            return
        frame_i, frame_j = self.session.pair_frames(self.pair_index)
        pair_index = self.pair_index

        def submit(text: str) -> str | None:
            try:
                if self.session.set_easing(pair_index, text):
                    self.last_edit = self.session.history[-1].description
            except (InputError, OSError) as error:
                return describe_error(error)
            self.after_edit()
            return None

        self.app.push_screen(EasingDialog(f"Easing of keys {frame_i} → {frame_j}",
                                          self.session.easing(pair_index), tuple(PRESETS),
                                          submit))

    # Actions: matches ----------------------------------------------------------------------

    def action_assign_partner(self) -> None:
        """Open the partner picker beside the light table for the selected curve."""
        row = self.row_or_bell()
        if row is None or self.ready_or_notice() is None:
            return
        side: Side
        if row.a is not None:
            side, curve_id, partner = "a", row.a, row.b
        else:
            side, curve_id, partner = "b", row.b or "", row.a
        self.close_picker(restore=False)
        self.stop_playback()
        self.set_reactive(ReviewScreen.frame_position, None)
        sidebar = self.query_one("#sidebar")
        if sidebar.display and (self.size.width - sidebar.size.width - PICKER_WIDTH
                                < MIN_PICKING_PREVIEW_WIDTH):
            # the preview keeps its room: the table gives way while the picker is open
            sidebar.display = False
            self._sidebar_hidden_for_picker = True
        self._candidate = None
        picker = PartnerPicker(self.session, self.pair_index, self.layer_path, side, curve_id,
                               partner, row.forbidden)
        self._picker = picker
        self.query_one("#body").mount(picker, before="#preview-pane")
        self.show_preview()

    def close_picker(self, restore: bool = True) -> None:
        """Close the partner picker, if open: the candidate's highlight goes and, with
        ``restore``, the sidebar and the focus come back."""
        picker = self.picker
        if picker is None:
            return
        had_focus = self.focused is not None and picker in self.focused.ancestors_with_self
        self._picker = None
        self._candidate = None
        picker.remove()
        if not restore:
            return
        if self._sidebar_hidden_for_picker:
            self._sidebar_hidden_for_picker = False
            self.query_one("#sidebar").display = True
        if had_focus or self.focused is None:
            if self.query_one("#sidebar").display:
                self.match_table.focus()
            else:
                self.preview.focus()
        if self.frame_position is None:
            self.show_preview()
        self.show_keys()

    def on_partner_picker_highlighted(self, message: PartnerPicker.Highlighted) -> None:
        message.stop()
        self._candidate = message.curve_id
        if self.frame_position is None:
            self.show_preview()

    def on_partner_picker_chosen(self, message: PartnerPicker.Chosen) -> None:
        message.stop()
        self.choose_partner(message.partner)

    def on_partner_picker_closed(self, message: PartnerPicker.Closed) -> None:
        message.stop()
        self.close_picker()

    def choose_partner(self, partner: str | None) -> None:
        """Make ``partner`` the partner of the picker's curve (``None``: forbid its current
        match) and close the picker."""
        picker = self.picker
        if picker is None:
            return
        pair_index, layer, side = picker.pair_index, picker.layer_path, picker.side
        curve_id, current = picker.curve_id, picker.partner
        self.close_picker()
        if pair_index != self.pair_index or layer != self.layer_path:
            return
        self._keep_cursor = (side, curve_id)
        if partner is None:
            if current is not None:
                a, b = (curve_id, current) if side == "a" else (current, curve_id)
                self.apply(lambda: self.session.forbid(pair_index, layer, a, b))
            return
        a, b = (curve_id, partner) if side == "a" else (partner, curve_id)
        self.apply(lambda: self.session.force(pair_index, layer, a, b))

    def drawn_curves(self) -> list[tuple[Side, Curve]] | None:
        """The curves the preview draws, each with its side (``"a"`` for key i's, warped on
        the light table), key j's first; ``None`` during playback or before they are
        ready."""
        if not self.has_pairs or not self.layer_path or self.frame_position is not None:
            return None
        key_i, key_j = self.session.pair_keys(self.pair_index)
        if self.edit_side == "i" and self.picker is None:
            return [("a", curve) for curve in self.session.layer_curves(key_i, self.layer_path)]
        warped = self.session.cached_warped_curves(self.pair_index, self.layer_path)
        if warped is None:
            return None
        drawn: list[tuple[Side, Curve]] = [
            ("b", curve) for curve in self.session.layer_curves(key_j, self.layer_path)]
        return drawn + [("a", curve) for curve in warped]

    def on_click(self, event: events.Click) -> None:
        preview = self.preview
        if event.widget is not preview:
            return
        offset = event.get_content_offset(preview)
        point = preview.canvas_point_at(offset.x, offset.y) if offset is not None else None
        viewport = preview.viewport
        drawn = self.drawn_curves()
        if point is None or viewport is None or drawn is None:
            return
        picker = self.picker
        if picker is not None:
            # the picker's candidates are the other key's curves
            side = picker.candidate_side
            partner = nearest_stroke([(curve.id, curve.points) for own, curve in drawn
                                      if own == side], point, viewport.units_per_dot)
            if partner is None:
                self.app.bell()
                picker.filter_field.focus()
                return
            self.choose_partner(partner)
        else:
            hit = nearest_stroke([((own, curve.id), curve.points) for own, curve in drawn],
                                 point, viewport.units_per_dot)
            if hit is None:
                return
            table = self.match_table
            before = table.row_filter
            if table.select_curve(*hit) and table.row_filter != before:
                self.notify("the table shows every row again: the filter hid the clicked "
                            "stroke", timeout=4)
        # the keys go on to the selected row (with the preview focused the arrows would
        # move the pivot)
        if self.query_one("#sidebar").display:
            self.match_table.focus()

    def on_match_table_row_selected(self, event: MatchTable.RowSelected) -> None:
        event.stop()
        self.action_assign_partner()

    def on_match_table_row_highlighted(self, event: MatchTable.RowHighlighted) -> None:
        event.stop()
        picker = self.picker
        row = self.match_table.selected
        if picker is not None and (row is None or not row.names(picker.side, picker.curve_id)):
            # the picker is for the curve it was opened on
            self.close_picker()
        if self.frame_position is None:
            self.show_preview()

    def action_cycle_sort(self) -> None:
        """Sort the table by the next key: drawing order, confidence, state, id."""
        table = self.match_table
        table.set_view(sort=SORTS[(SORTS.index(table.sort_key) + 1) % len(SORTS)],
                       descending=False)

    def action_reverse_sort(self) -> None:
        """Reverse the table's order."""
        table = self.match_table
        table.set_view(descending=not table.descending)

    def action_cycle_filter(self, step: int) -> None:
        """Show the next (or previous) filter's rows: all, doubtful, alone, fixed, not
        reviewed."""
        table = self.match_table
        row_filter = FILTERS[(FILTERS.index(table.row_filter) + step) % len(FILTERS)]
        table.set_view(row_filter=row_filter)

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        # space plays the span (a priority key) except where a space is typed
        return not (action == "toggle_play" and isinstance(self.focused, Input))

    def action_unmatch(self) -> None:
        """Forbid the selected match: its curves never pair again in this span."""
        row = self.row_or_bell()
        if row is None:
            return
        a, b = row.a, row.b
        if a is None or b is None:
            self.notify("this curve has no partner to unmatch", severity="warning")
            return
        self._keep_cursor = ("a", a)
        self.apply(lambda: self.session.forbid(self.pair_index, self.layer_path, a, b))

    def _selected_match(self, action: str) -> tuple[MatchRow, str, str] | None:
        """The selected row and its two curve ids when it is a match; else a bell or a
        warning that only a match can be ``action`` (``None``)."""
        row = self.row_or_bell()
        if row is None:
            return None
        a, b = row.a, row.b
        if row.run is not None:
            self.notify(f"only a match of one stroke to one can be {action}: a "
                        f"{row.run.kind} changes with m (another partner) or x (forbid the "
                        "pair)", severity="warning")
            return None
        if row.match is None or a is None or b is None:
            self.notify(f"only a match can be {action}", severity="warning")
            return None
        return row, a, b

    def action_lock_match(self) -> None:
        """Keep the selected automatic match whatever happens (a force of it)."""
        selected = self._selected_match("locked")
        if selected is None:
            return
        row, a, b = selected
        if row.match is not None and row.match.source == "forced":
            self.notify(f"{a} → {b} is already fixed")
            return
        if self.ready_or_notice() is None:
            return
        self._keep_cursor = ("a", a)
        self.apply(lambda: self.session.lock(self.pair_index, self.layer_path, a, b))

    def action_search(self) -> None:
        """Find a stroke by id or label across the shot; the same text again goes to the next
        one."""
        if not self.has_pairs:
            self.app.bell()
            return

        def submit(values: dict[str, str]) -> str | None:
            text = values["id"].strip()
            hits = self.session.find_strokes(text)
            if not hits:
                return (f"no stroke id or label contains {text!r}" if text
                        else "type part of an id or label")
            here = (self.pair_index, self.layer_path)
            selected = self.match_table.selected
            start = 0
            if text.casefold() == self._last_search.casefold() and selected is not None:
                # the next hit after the one on screen
                for index, hit in enumerate(hits):
                    if (hit.pair_index, hit.layer) == here and selected.names(hit.side,
                                                                               hit.curve_id):
                        start = index + 1
                        break
            self._last_search = text
            index = start % len(hits)
            self.show_stroke(hits[index])
            frame_i, frame_j = self.session.pair_frames(hits[index].pair_index)
            self.notify(f"{hits[index].curve_id} in {hits[index].layer}, keys {frame_i} → "
                        f"{frame_j} ({index + 1} of {len(hits)}; / and enter for the next)",
                        timeout=4)
            return None

        self.app.push_screen(ValueDialog(
            "Find a stroke", [Field("id", "id contains", self._last_search)], submit,
            hint="Part of a stroke id or label, any case; the whole shot is searched."))

    def show_stroke(self, hit: StrokeHit) -> None:
        """Show a stroke's pair and layer with the cursor on its row."""
        self._failure = None
        self._go_to(hit.pair_index, hit.layer, (hit.side, hit.curve_id))

    def _go_to(self, pair_index: int, layer: str, cursor: tuple[str, str]) -> None:
        """Show ``layer`` of pair ``pair_index`` with the table's cursor on ``cursor``
        (side, curve id)."""
        self.close_picker()
        self._keep_cursor = cursor
        self._reveal = True
        if pair_index != self.pair_index:
            self.set_reactive(ReviewScreen.pair_index, pair_index)
            self.stop_playback()
            self.set_reactive(ReviewScreen.frame_position, None)
        if layer != self.layer_path:
            self.set_reactive(ReviewScreen.layer_path, layer)
            self.layer_tree.select_layer(layer)
        self.refresh_view()
        self.match_table.focus()

    def action_list_fixes(self) -> None:
        """List every fix of the shot, flagging those that no longer fit the drawing."""
        def chosen(state: FixState | None) -> None:
            if state is None or state.pair_index is None:
                return
            fix = state.fix
            if fix.layer in {layer.path for layer in self.session.scene.layers}:
                self.show_stroke(StrokeHit(state.pair_index, fix.layer, "a", fix.a))

        self.app.push_screen(FixesScreen(self.session.fix_states()), chosen)

    def action_toggle_reviewed(self) -> None:
        """Mark the selected automatic match as reviewed (it leaves the doubtful ones), or
        take the mark off."""
        selected = self._selected_match("marked reviewed")
        if selected is None:
            return
        row, a, b = selected
        pair_index, layer = self.pair_index, self.layer_path
        self._keep_cursor = ("a", a)
        self.apply(lambda: self.session.set_reviewed(pair_index, layer, a, b,
                                                     not row.reviewed))

    def action_accept_above(self) -> None:
        """Type a confidence; every automatic match of the shot at or above it is marked
        reviewed (in the background: every pair is matched)."""
        if not self.has_pairs:
            self.app.bell()
            return

        def submit(values: dict[str, str]) -> str | None:
            text = values["confidence"].strip()
            try:
                confidence = float(text)
            except ValueError:
                return f"{text!r} is not a confidence between 0 and 1"
            if not 0.0 <= confidence <= 1.0:
                return f"{confidence:g} is not a confidence between 0 and 1"
            self.accept_matches_above(confidence)
            return None

        self.app.push_screen(ValueDialog(
            "Accept the confident matches",
            [Field("confidence", "confidence", f"{DEFAULT_ACCEPT_CONFIDENCE:g}")], submit,
            hint="Every automatic match of the shot at this confidence or above is marked "
                 "reviewed; u undoes it."))

    @work(thread=True, exclusive=True, group="accept", exit_on_error=False)
    def accept_matches_above(self, confidence: float) -> None:
        """Match every pair and mark the confident matches (in a worker)."""
        try:
            count = self.session.accept_above(confidence)
        except Exception as error:
            self.post_message(WorkFailed("accepting matches", describe_error(error)))
            return
        self.post_message(MatchesAccepted(confidence, count))

    def on_matches_accepted(self, message: MatchesAccepted) -> None:
        if not message.count:
            self.notify(f"no automatic match left at confidence {message.confidence:g} or "
                        "above")
            return
        self.last_edit = self.session.history[-1].description
        self.notify(self.last_edit, timeout=4)
        self._remember_cursor()
        self.after_edit()

    def action_clear_curve_fixes(self) -> None:
        """Remove the fixes that name the selected curve(s) in this span."""
        row = self.row_or_bell()
        if row is None:
            return
        if not self.session.fixes_of(self.pair_index, self.layer_path, row.a, row.b):
            self.notify("no fix names this curve here")
            return
        self._keep_cursor = ("a", row.a) if row.a is not None else ("b", row.b or "")
        self.apply(lambda: self.session.clear_fixes(self.pair_index, self.layer_path, row.a,
                                                    row.b))

    def action_clear_layer_fixes(self) -> None:
        """Remove every fix of the layer in this span."""
        if not self.has_pairs or not self.session.fixes_of(self.pair_index, self.layer_path):
            self.notify("no fixes in this layer and span")
            return
        self.apply(lambda: self.session.clear_fixes(self.pair_index, self.layer_path))

    def action_next_doubtful(self) -> None:
        """Jump to the next doubtful match (lowest confidence first) of the whole shot."""
        if not self.has_pairs:
            self.app.bell()
            return
        ranked = self._doubt_order
        if ranked is not None and self.ranked_for_current_project(ranked[0]):
            # no edit since the shot was ranked: the order holds
            self.go_to_next_doubtful(ranked[1])
            return
        self.find_doubtful(self._review_mark)

    def ranked_for_current_project(self, project: Project) -> bool:
        """Whether the doubt order ranked for ``project`` holds now: no edit since (where
        the reviewer is, saved to reopen there, changes no match)."""
        current = self.session.project
        return project is current or project.with_last_view(current.last_view) == current

    @work(thread=True, exclusive=True, group="doubtful", exit_on_error=False)
    def find_doubtful(self, mark: DoubtRank | None) -> None:
        """Match every pair (in a worker) and rank the automatic matches; the light table of
        the one ``n`` goes to (the first after ``mark``) is warped here too."""
        project = self.session.project
        try:
            found = self.session.doubtful(include_forced=False, include_reviewed=False)
            if found:
                target, _ = next_in_doubt_order(found, mark, self.layer_ranks)
                self.session.warped_curves(target.pair_index, target.layer)
        except Exception as error:
            self.post_message(WorkFailed("finding doubtful matches", describe_error(error)))
            return
        self.post_message(DoubtfulFound(found, project))

    def on_doubtful_found(self, message: DoubtfulFound) -> None:
        if message.project is not None and self.ranked_for_current_project(message.project):
            self._doubt_order = (message.project, message.matches)
        self.go_to_next_doubtful(message.matches)

    def go_to_next_doubtful(self, found: list[DoubtfulMatch]) -> None:
        """Show the first match of the doubt order after the last one shown (the first
        when none is left)."""
        if not found:
            self.notify("no automatic match left to review")
            return
        target, following = next_in_doubt_order(found, self._review_mark, self.layer_ranks)
        self._review_mark = doubt_rank(target, self.layer_ranks)
        # the header line names the match found (it changes with the pair and layer
        # anyway: no notice to lay out and take away again)
        self._doubt_found = target
        # the match after it is where the next ``n`` goes: its light table is warped
        # while this one is looked at
        self._next_doubtful = following
        self._go_to(target.pair_index, target.layer, ("a", target.match.a))

    @property
    def layer_ranks(self) -> dict[str, int]:
        """Each layer's place in the shot's order."""
        return {layer.path: index for index, layer in enumerate(self.session.scene.layers)}

    # Actions: layer settings ---------------------------------------------------------------

    def action_threshold_step(self, steps: int) -> None:
        """Move the layer's threshold in this pair by whole steps (live re-matching follows;
        the status line says how many matches appear or go)."""
        if self.ready_or_notice() is None:
            return
        self._remember_cursor()
        pair_index, layer = self.pair_index, self.layer_path
        self.apply_threshold(lambda: self.session.step_threshold(pair_index, layer, steps),
                             layer, [pair_index])

    def action_threshold_auto(self) -> None:
        """The automatic threshold in this pair."""
        if not self.has_pairs or not self.layer_path:
            self.app.bell()
            return
        self._remember_cursor()
        pair_index, layer = self.pair_index, self.layer_path
        self.apply_threshold(lambda: self.session.set_pair_threshold(pair_index, layer, None),
                             layer, [pair_index])

    def apply_threshold(self, edit: SessionEdit, layer: str, pairs: list[int],
                        raising: bool = False) -> None:
        """Make a threshold edit, then report how many matches it made appear or go in the
        pairs it touched: for the pair and layer on screen, against the matches the table
        showed, with the table's new rows; else from a worker."""
        before = self.session.project
        shown = (self.session.cached_layer_correspondence(self.pair_index, layer)
                 if pairs == [self.pair_index] and layer == self.layer_path else None)
        self.report_pending_from_worker()
        if raising:
            self.apply_or_raise(edit)
        elif not self.apply(edit):
            return
        after = self.session.project
        if after is before:
            return
        description = self.session.history[-1].description
        if shown is None:
            self.report_match_changes(before, after, layer, pairs, description)
            return
        self._pending_report = PendingReport(
            before, after, layer, self.pair_index,
            frozenset((match.a, match.b) for match in shown.matches), description)
        self.report_shown_changes()

    def report_shown_changes(self) -> None:
        """Say what the last threshold edit changed once its pair's new matches are in
        (with them on screen)."""
        pending = self._pending_report
        if pending is None:
            return
        if self.session.project is not pending.after:
            # another edit came first: counted in the background
            self.report_pending_from_worker()
            return
        result = self.session.cached_layer_correspondence(pending.pair_index, pending.layer)
        if result is None:
            return
        self._pending_report = None
        new = {(match.a, match.b) for match in result.matches}
        change = MatchChange(pending.pair_index, len(new - pending.matches),
                             len(pending.matches - new))
        self.say(describe_match_changes(self.session, pending.description, [change]))

    def report_pending_from_worker(self) -> None:
        """Hand a report still waiting for its pair's matches to a worker."""
        pending, self._pending_report = self._pending_report, None
        if pending is not None:
            self.report_match_changes(pending.before, pending.after, pending.layer,
                                      [pending.pair_index], pending.description)

    @work(thread=True, group="threshold-report", exit_on_error=False)
    def report_match_changes(self, before: Project, after: Project, layer: str,
                             pairs: list[int], description: str) -> None:
        """Count the matches that appear or go in each touched pair (in a worker)."""
        try:
            changes = self.session.match_changes(before, after, layer, pairs)
        except Exception as error:
            self.post_message(WorkFailed("counting the changed matches",
                                         describe_error(error)))
            return
        self.post_message(MatchesChanged(description, changes))

    def on_matches_changed(self, message: MatchesChanged) -> None:
        report = describe_match_changes(self.session, message.description, message.changes)
        if len(message.changes) > 1:
            # the pairs touched, one by one, need more room than the status line
            self.notify(report, timeout=6)
        else:
            self.say(report)

    def action_edit_threshold(self) -> None:
        """Type the layer's threshold in this pair and its shot-wide threshold."""
        if not self.has_pairs or not self.layer_path:
            self.app.bell()
            return
        layer, pair_index = self.layer_path, self.pair_index
        frame_i, frame_j = self.session.pair_frames(pair_index)
        project = self.session.project
        shot_wide = project.layer_settings(layer).threshold
        own_value = (threshold_text(project.threshold_for(layer, frame_i, frame_j))
                     if self.session.has_own_threshold(pair_index, layer) else FOLLOW_LAYER)

        def submit(values: dict[str, str]) -> str | None:
            pair_text = values["pair"].strip().lower()
            follow = pair_text == FOLLOW_LAYER
            try:
                new_shot_wide = parse_threshold(values["layer"], "every pair")
                new_own = None if follow else parse_threshold(pair_text, "this pair")
                if new_shot_wide != shot_wide:
                    self.apply_threshold(
                        lambda: self.session.set_threshold(layer, new_shot_wide), layer,
                        self.session.pairs_following_layer(layer), raising=True)
                if pair_text != own_value:
                    edit: SessionEdit = (
                        (lambda: self.session.follow_layer_threshold(pair_index, layer))
                        if follow else
                        (lambda: self.session.set_pair_threshold(pair_index, layer, new_own)))
                    self.apply_threshold(edit, layer, [pair_index], raising=True)
            except (InputError, OSError) as error:
                return describe_error(error)
            return None

        self.app.push_screen(ValueDialog(
            f"Threshold of {markup_safe(layer)}",
            [Field("pair", f"keys {frame_i} → {frame_j}", own_value, FOLLOW_LAYER),
             Field("layer", "every pair", threshold_text(shot_wide), "auto")],
            submit,
            hint="Percent of the layer's largest curve distance, or auto. A pair set to "
                 f"{FOLLOW_LAYER} uses the layer's threshold for every pair."))

    def apply_or_raise(self, edit: SessionEdit) -> None:
        """Run a session edit, letting its errors through to the caller (dialogs)."""
        if edit():
            self.last_edit = self.session.history[-1].description
            self.after_edit()

    def action_toggle_unmatched(self) -> None:
        """Switch the layer's unmatched curves to the next of carry, grow and drop."""
        if self.layer_path:
            self.apply(lambda: self.session.toggle_unmatched(self.layer_path))

    def action_z_step(self, delta: int) -> None:
        """Move the layer's z index in the edited key."""
        if self.has_pairs and self.layer_path:
            self.apply(lambda: self.session.step_z(self.current_key, self.layer_path,
                                                   float(delta)))

    def action_edit_key_settings(self) -> None:
        """Type the pivot and the z index of the layer in the edited key."""
        if not self.has_pairs or not self.layer_path:
            self.app.bell()
            return
        key_index, layer = self.current_key, self.layer_path
        frame = self.session.scene.keys[key_index].frame
        pivot = self.session.resolved_pivot(key_index, layer)
        z = self.session.resolved_z(key_index, layer)

        def submit(values: dict[str, str]) -> str | None:
            x_text, y_text = values["x"].strip(), values["y"].strip()
            z_text = values["z"].strip()
            if bool(x_text) != bool(y_text):
                return "give both x and y, or leave both empty for the drawing's pivot"
            try:
                new_pivot = (float(x_text), float(y_text)) if x_text else None
                new_z = float(z_text) if z_text else None
            except ValueError:
                return "pivot and z are numbers (empty: the drawing's value)"
            try:
                self.apply_or_raise(lambda: self.session.set_key_settings(
                    key_index, layer, new_pivot, new_z))
            except (InputError, OSError) as error:
                return describe_error(error)
            return None

        self.app.push_screen(ValueDialog(
            f"Pivot and z of {markup_safe(layer)} in key {frame}",
            [Field("x", "pivot x", f"{pivot[0]:g}"), Field("y", "pivot y", f"{pivot[1]:g}"),
             Field("z", "z index", f"{z:g}")], submit,
            hint="Canvas units. Empty fields take the drawing's value."))

    def on_pivot_nudged(self, message: PivotNudged) -> None:
        if not self.has_pairs or not self.layer_path:
            return
        step = self.preview.pivot_step() * (LARGE_STEP_FACTOR if message.large else 1)
        self.apply(lambda: self.session.nudge_pivot(self.current_key, self.layer_path,
                                                    message.dx * step, message.dy * step))

    # Actions: preview and playback ---------------------------------------------------------

    def action_toggle_guides(self) -> None:
        """Show or hide the guidelines in the preview."""
        self.show_guides = not self.show_guides

    def action_toggle_maximise(self) -> None:
        """Give the preview the whole width, or show the sidebar again."""
        sidebar = self.query_one("#sidebar")
        sidebar.display = not sidebar.display
        if not sidebar.display and self.focused is not self.preview:
            self.preview.focus()

    def action_resize_sidebar(self, direction: int) -> None:
        """Make the sidebar (layer tree and match table) narrower or wider by a step."""
        sidebar = self.query_one("#sidebar")
        if not sidebar.display:
            sidebar.display = True
        widest = max(self.size.width - MIN_PREVIEW_WIDTH, MIN_SIDEBAR_WIDTH)
        width = sidebar.size.width + direction * SIDEBAR_STEP
        width = min(max(width, MIN_SIDEBAR_WIDTH), widest)
        if width == sidebar.size.width:
            self.app.bell()
            return
        sidebar.styles.width = width

    def action_toggle_fit(self) -> None:
        """Fit the preview to the layer or to the whole canvas."""
        self.fit_canvas = not self.fit_canvas

    def action_toggle_key(self) -> None:
        """Preview (and edit the pivot and z of) key i or key j."""
        self.stop_playback()
        self.set_reactive(ReviewScreen.frame_position, None)
        self.edit_side = "i" if self.edit_side == "j" else "j"

    def action_toggle_play(self) -> None:
        """Play or pause the span's frames in the preview."""
        if not self.has_pairs:
            self.app.bell()
            return
        if self.playing:
            self.stop_playback()
            return
        if self.session.cached_span_frames(self.pair_index) is None:
            self._play_when_ready = True
            if self.frame_position is None:
                self.frame_position = 0
            else:
                self.show_preview()
            return
        self.start_playback()

    def start_playback(self) -> None:
        """Advance the frame at the scene's rate."""
        if self.frame_position is None:
            self.set_reactive(ReviewScreen.frame_position, 0)
        if self._timer is not None:
            self._timer.stop()
        rate = min(max(self.session.fps, 1.0), playback_fps_cap())
        self._timer = self.set_interval(1.0 / rate, self.advance_frame)
        self.playing = True

    def stop_playback(self) -> None:
        """Pause on the current frame."""
        self._play_when_ready = False
        if self._timer is not None:
            self._timer.stop()
            self._timer = None
        if self.playing:
            self.playing = False

    def advance_frame(self) -> None:
        """Show the next frame of the span, looping."""
        frames = self.session.cached_span_frames(self.pair_index)
        if not frames:
            return
        position = -1 if self.frame_position is None else self.frame_position
        self.frame_position = (position + 1) % len(frames)

    def action_step_frame(self, delta: int) -> None:
        """Pause and step to the previous or next frame of the span."""
        if not self.has_pairs:
            self.app.bell()
            return
        self.stop_playback()
        frames = self.session.cached_span_frames(self.pair_index)
        count = len(frames) if frames else None
        if self.frame_position is None:
            target = 0 if delta > 0 or count is None else count - 1
        else:
            target = self.frame_position + delta
            if count is not None:
                target = min(max(target, 0), count - 1)
            target = max(target, 0)
        if target == self.frame_position:
            self.app.bell()
        self.frame_position = target

    def action_toggle_onion(self) -> None:
        """Show the frames before and after the one in the preview, dimmed (playback)."""
        self.onion = not self.onion
        if self.frame_position is None:
            self.notify(f"onion skin {'on' if self.onion else 'off'}: shown in playback",
                        timeout=3)

    def action_light_table(self) -> None:
        """Leave playback and go back to the light table; close the partner picker."""
        if self.picker is not None:
            self.close_picker()
            return
        self.stop_playback()
        self.frame_position = None

    # Actions: export and undo --------------------------------------------------------------

    def action_export(self, kind: ExportKind = "png") -> None:
        """Open the export dialog; the export runs in the background."""
        if self._exporting:
            self.notify("an export is already running", severity="warning")
            return
        scene = self.session.scene
        path = self.session.project_path
        base_dir = path.resolve().parent if path is not None else Path.cwd()

        def chosen(options: ExportOptions | None) -> None:
            if options is not None:
                self.start_export(options)

        self.app.push_screen(ExportDialog(self.shot_name, base_dir, scene.first_frame,
                                          scene.last_frame,
                                          (float(scene.width), float(scene.height)), kind),
                             chosen)

    def start_export(self, options: ExportOptions) -> None:
        """Show the progress bar and start the export worker."""
        self._exporting = True
        status = self.query_one("#export-status")
        status.display = True
        self.query_one("#export-label", Label).update(f"exporting {options.kind.upper()}")
        self.query_one("#export-progress", ProgressBar).update(total=None, progress=0)
        self.run_export(options)

    @work(thread=True, exclusive=True, group="export", exit_on_error=False)
    def run_export(self, options: ExportOptions) -> None:
        """Write the frames (in a worker thread), reporting progress."""
        def progress(done: int, total: int) -> None:
            self.post_message(ExportProgressed(done, total))

        try:
            result = export_sequence(self.session.scene, self.session.frames,
                                     options, progress=progress)
        except Exception as error:
            self.post_message(ExportFinished(f"export failed: {describe_error(error)}", True))
            return
        base = options.base_dir or Path.cwd()
        folders = sorted({str(path.parent) for path in result.paths.values()})
        where = folders[0] if len(folders) == 1 else str(base)
        summary = (f"wrote {len(result.written)} {options.kind.upper()} frames, skipped "
                   f"{len(result.skipped)}, to {where}")
        if result.failed:
            frame, problem = result.failed[0]
            summary += f"; {len(result.failed)} failed (frame {frame}: {problem})"
        self.post_message(ExportFinished(summary, bool(result.failed)))

    def on_export_progressed(self, message: ExportProgressed) -> None:
        self.query_one("#export-progress", ProgressBar).update(total=message.total,
                                                               progress=message.done)

    def on_export_finished(self, message: ExportFinished) -> None:
        self._exporting = False
        self.query_one("#export-status").display = False
        self.notify(message.summary, severity="error" if message.failed else "information",
                    timeout=10)

    def action_undo(self) -> None:
        """Undo the last edit (saved at once)."""
        self._undo_or_redo("undo")

    def action_redo(self) -> None:
        """Redo the last undone edit (saved at once)."""
        self._undo_or_redo("redo")

    def _undo_or_redo(self, which: str) -> None:
        self._remember_cursor()
        try:
            edit = self.session.undo() if which == "undo" else self.session.redo()
        except OSError as error:
            self.notify(describe_error(error), severity="error")
            return
        if edit is None:
            self.notify(f"nothing to {which}")
            return
        self.last_edit = f"{which} {edit.description}"
        self.notify(f"{which}: {edit.description}", timeout=3)
        self.after_edit()

    def _remember_cursor(self) -> None:
        row = self.match_table.selected
        if row is not None:
            self._keep_cursor = row.cursor

    # Tree --------------------------------------------------------------------------------

    def on_tree_node_highlighted(self, event: Tree.NodeHighlighted[str]) -> None:
        event.stop()
        if event.node.data is not None and event.node.data != self.layer_path:
            self.layer_path = event.node.data
