"""The review screen: layer tree, match table and braille preview of one key pair.

The screen owns the view state as reactives (which pair, which layer, guides, fit, which
key is edited, which frame is shown, playing) and the widgets only display what it hands
them. Heavy work (correspondence, the light-table warp, inbetweening, finding doubtful
matches, export) runs in thread workers that fill the session's caches and post a message;
the handlers read the caches on the interface thread. Every edit goes through the session,
which saves the project at once.
"""

from __future__ import annotations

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
from textual.widgets import DataTable, Label, ProgressBar, Static, Tree
from textual.worker import Worker, WorkerState, get_current_worker

from dilight_review.engine.easing import PRESETS
from dilight_review.engine.types import LayerCorrespondence
from dilight_review.errors import InputError
from dilight_review.export.sequence import ExportKind, ExportOptions, export_sequence
from dilight_review.session import DoubtfulMatch, Session, Side
from dilight_review.tui import keymap
from dilight_review.tui.messages import (
    DoubtfulFound,
    ExportFinished,
    ExportProgressed,
    PivotNudged,
    ViewComputed,
    WorkFailed,
)
from dilight_review.tui.screens.dialogs import EasingDialog, Field, ValueDialog
from dilight_review.tui.screens.export import ExportDialog
from dilight_review.tui.screens.picker import PartnerPicker, PickerChoice
from dilight_review.tui.widgets.canvas import INK_COLOURS, Ink, Picture
from dilight_review.tui.widgets.key_bar import KeyBar
from dilight_review.tui.widgets.layer_tree import LayerSummary, LayerTree
from dilight_review.tui.widgets.match_table import MatchRow, MatchTable, rows_of
from dilight_review.tui.widgets.preview import (
    LARGE_STEP_FACTOR,
    Preview,
    frame_picture,
    key_picture,
    light_table_picture,
    span_bounds,
)

EditSide = Literal["i", "j"]


def describe_error(error: BaseException) -> str:
    """One line for people: an ``InputError``'s own line, else the type and message."""
    if isinstance(error, InputError):
        return error.one_line()
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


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

    pair_index: reactive[int] = reactive(0, init=False)
    layer_path: reactive[str] = reactive("", init=False)
    show_guides: reactive[bool] = reactive(False, init=False)
    fit_canvas: reactive[bool] = reactive(False, init=False)
    edit_side: reactive[EditSide] = reactive[EditSide]("j", init=False)
    frame_position: reactive[int | None] = reactive[int | None](None, init=False)
    playing: reactive[bool] = reactive(False, init=False)

    def __init__(self, session: Session, shot_name: str) -> None:
        super().__init__()
        self.session = session
        self.shot_name = shot_name
        self.last_edit = ""
        self._requested: tuple[ViewRequest, int] | None = None
        self._failure: str | None = None
        self._play_when_ready = False
        self._timer: Timer | None = None
        self._keep_cursor: tuple[str, str] | None = None
        self._exporting = False
        self._review_mark: tuple[float, int, int, str] | None = None
        self._showing: tuple[int, str] | None = None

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
                preview = Preview(id="preview")
                preview.border_title = "light table"
                yield preview
                yield Static(id="legend")
                yield Static(id="view-info")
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

    def on_mount(self) -> None:
        scene = self.session.scene
        with_curves = [layer.path for layer in scene.layers
                       if any(key.layer(layer.path).curves for key in scene.keys)]
        first = with_curves[0] if with_curves else (scene.layers[0].path if scene.layers
                                                    else "")
        self.set_reactive(ReviewScreen.layer_path, first)
        if first:
            self.layer_tree.select_layer(first)
        self.query_one("#export-status").display = False
        self.match_table.focus()
        self.show_keys()
        self.refresh_view()

    # Watchers ------------------------------------------------------------------------------

    def watch_pair_index(self) -> None:
        self.stop_playback()
        self.set_reactive(ReviewScreen.frame_position, None)
        self._failure = None
        self._keep_cursor = None
        self.refresh_view()

    def watch_layer_path(self) -> None:
        self.layer_tree.select_layer(self.layer_path)
        self._failure = None
        self.refresh_view()

    def watch_show_guides(self) -> None:
        self.refresh_view()

    def watch_fit_canvas(self) -> None:
        self.refresh_view()

    def watch_edit_side(self) -> None:
        self.refresh_view()

    def watch_frame_position(self) -> None:
        self.show_preview()
        self.show_keys()

    def on_descendant_focus(self, event: events.DescendantFocus) -> None:
        self.show_keys()

    def show_keys(self) -> None:
        """The status line for the focused panel (or the playback)."""
        focused = self.focused
        if self.frame_position is not None:
            context = "frames"
        elif focused is not None and focused.id in ("layers", "preview"):
            context = str(focused.id)
        else:
            context = "matches"
        keys = getattr(self.app, "keymap_in_force", {})
        self.query_one("#key-bar", KeyBar).show_context(context, keys)

    def watch_playing(self) -> None:
        self.show_preview()

    # Showing the state ---------------------------------------------------------------------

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
                # (no flash of "matching…" for a re-solve that takes milliseconds)
                self.match_table.border_title = f"matches · {self.layer_path} · updating…"
                self.request_view()
                return
            self._showing = None
            summaries: dict[str, LayerSummary | None] = {
                layer.path: None for layer in self.session.scene.layers}
            self.layer_tree.show_summaries(summaries)
            message = self._failure or "matching…"
            self.match_table.show_message(frames, message)
            self.preview.picture = Picture(message=message)
            self.show_info()
            self.request_view()
            return
        self._showing = (self.pair_index, self.layer_path)
        self.layer_tree.show_summaries({path: self.summary(result)
                                        for path, result in pair.layers.items()})
        self.show_table(pair.layers[self.layer_path])
        self.show_preview()

    def summary(self, result: LayerCorrespondence) -> LayerSummary:
        """What the tree shows for a layer."""
        return LayerSummary(
            matched=len(result.matches),
            unmatched=len(result.unmatched_a) + len(result.unmatched_b),
            threshold=result.threshold,
            automatic=self.session.project.layer_settings(result.layer).threshold is None,
            needs_review=self.session.needs_review(result),
        )

    def show_bar(self) -> None:
        """The header line: shot, key pair, layer, edited key, last saved edit."""
        bar = Text()
        bar.append(" DiLight Review ", style="bold reverse")
        bar.append(f" {self.shot_name}  ")
        if self.has_pairs:
            frame_i, frame_j = self.session.pair_frames(self.pair_index)
            bar.append(f"keys {frame_i} → {frame_j}", style="bold")
            bar.append(f" (pair {self.pair_index + 1}/{self.session.pair_count})")
            key_frame = self.session.scene.keys[self.current_key].frame
            bar.append(f"  {self.layer_path} · key {key_frame}", style="dim")
        if self.last_edit:
            bar.append(f"  ✓ {self.last_edit}", style="green")
        self.query_one("#pair-bar", Static).update(bar)

    def show_table(self, result: LayerCorrespondence) -> None:
        """Fill the match table from a layer's correspondence."""
        key_i, _ = self.session.pair_keys(self.pair_index)
        fixes = self.session.fixes_of(self.pair_index, self.layer_path)
        forbidden = [(fix.a, fix.b) for fix in fixes if fix.kind == "forbid"]
        order = [curve.id for curve in self.session.layer_curves(key_i, self.layer_path)]
        rows = rows_of(result, forbidden, order)
        keep = self._keep_cursor
        if keep is None:
            selected = self.match_table.selected
            if selected is not None:
                keep = ("a", selected.a) if selected.a is not None else ("b", selected.b or "")
        self.match_table.show_rows(self.session.pair_frames(self.pair_index), rows, keep)
        self._keep_cursor = None
        self.match_table.border_title = f"matches · {self.layer_path}"

    def show_preview(self) -> None:
        """Draw the light table, key i, or the current frame of the span."""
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
            preview.picture = frame_picture(frames[position], self.layer_path,
                                            show_guides=self.show_guides, bounds=bounds)
            preview.border_title = (f"frame {frames[position].number} "
                                    f"({position + 1}/{len(frames)})")
            self.show_info(frames[position].alpha)
            return
        selected = self.match_table.selected
        key_i, key_j = self.session.pair_keys(self.pair_index)
        pivot = self.session.resolved_pivot(self.current_key, self.layer_path)
        if self.edit_side == "i":
            preview.picture = key_picture(
                self.session.layer_curves(key_i, self.layer_path),
                self.session.layer_guides(key_i, self.layer_path) if self.show_guides else (),
                selected=selected.a if selected else None, pivot=pivot, canvas=canvas,
                fit_canvas=self.fit_canvas)
            preview.border_title = f"key {scene.keys[key_i].frame} as drawn"
            self.show_info()
            return
        warped = self.session.cached_warped_curves(self.pair_index, self.layer_path)
        warped_guides = (self.session.cached_warped_curves(self.pair_index, self.layer_path, True)
                         if self.show_guides else ())
        result = self.session.cached_layer_correspondence(self.pair_index, self.layer_path)
        if warped is None or warped_guides is None or result is None:
            preview.picture = Picture(message=self._failure or "warping…")
            self.request_view()
            self.show_info()
            return
        preview.picture = light_table_picture(
            self.session.layer_curves(key_j, self.layer_path), warped,
            key_j_guides=self.session.layer_guides(key_j, self.layer_path) if self.show_guides
            else (),
            warped_i_guides=warped_guides,
            selected_a=selected.a if selected else None,
            selected_b=selected.b if selected else None,
            unmatched_a=result.unmatched_a, unmatched_b=result.unmatched_b,
            pivot=pivot, canvas=canvas, fit_canvas=self.fit_canvas)
        preview.border_title = "light table"
        self.show_info()

    def show_info(self, alpha: float | None = None) -> None:
        """The legend and the settings line under the preview."""
        legend = Text()
        if not self.has_pairs:
            self.query_one("#legend", Static).update(legend)
            self.query_one("#view-info", Static).update("")
            return
        frame_i, frame_j = self.session.pair_frames(self.pair_index)
        if self.frame_position is not None:
            entries = [(Ink.KEY_J, self.layer_path), (Ink.OTHER, "other layers")]
        elif self.edit_side == "i":
            entries = [(Ink.KEY_I, f"key {frame_i}"), (Ink.SELECTED, "selected")]
        else:
            entries = [(Ink.KEY_J, f"key {frame_j}"), (Ink.KEY_I, f"key {frame_i} warped"),
                       (Ink.SELECTED, "selected"), (Ink.UNMATCHED, "alone")]
        for ink, label in entries:
            legend.append("━ ", style=INK_COLOURS[ink])
            legend.append(f"{label}  ")
        if self.frame_position is None:
            legend.append("+ ", style=INK_COLOURS[Ink.PIVOT])
            legend.append("pivot")
        self.query_one("#legend", Static).update(legend)
        info = Text()
        if alpha is not None:
            info.append("▶ " if self.playing else "❚❚ ", style="bold")
            info.append(f"α {alpha:.2f}  ")
        pivot = self.session.resolved_pivot(self.current_key, self.layer_path)
        z = self.session.resolved_z(self.current_key, self.layer_path)
        key_frame = self.session.scene.keys[self.current_key].frame
        policy = self.session.project.layer_settings(self.layer_path).unmatched
        info.append(f"key {key_frame} pivot {pivot[0]:.4g},{pivot[1]:.4g} z {z:g}  ")
        info.append(f"{self.session.easing(self.pair_index)}  {policy}")
        self.query_one("#view-info", Static).update(info)
        flags = [name for name, on in (("guides", self.show_guides),
                                       ("canvas", self.fit_canvas)) if on]
        self.preview.border_subtitle = " · ".join(flags)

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
        self._failure = f"{message.task} failed: {message.problem}"
        self._play_when_ready = False
        self.notify(self._failure, severity="error", timeout=10)
        self.refresh_view()

    def on_worker_state_changed(self, event: Worker.StateChanged) -> None:
        if event.state == WorkerState.ERROR and event.worker.error is not None:
            self.notify(f"{event.worker.name} failed: {describe_error(event.worker.error)}",
                        severity="error", timeout=10)

    # Editing -------------------------------------------------------------------------------

    def apply(self, edit: str, *args: object) -> bool:
        """Run a session edit method by name, show the result; errors become notices."""
        try:
            changed = bool(getattr(self.session, edit)(*args))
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
        """Open the partner picker for the selected curve."""
        row = self.row_or_bell()
        if row is None or self.ready_or_notice() is None:
            return
        pair_index, layer = self.pair_index, self.layer_path
        side: Side
        if row.a is not None:
            side, curve_id, partner = "a", row.a, row.b
        else:
            side, curve_id, partner = "b", row.b or "", row.a

        def chosen(choice: PickerChoice | None) -> None:
            if choice is None or pair_index != self.pair_index or layer != self.layer_path:
                return
            self._keep_cursor = (side, curve_id)
            if choice.partner is None:
                if row.a is not None and row.b is not None:
                    self.apply("forbid", pair_index, layer, row.a, row.b)
                return
            a, b = (curve_id, choice.partner) if side == "a" else (choice.partner, curve_id)
            self.apply("force", pair_index, layer, a, b)

        self.app.push_screen(PartnerPicker(self.session, pair_index, layer, side, curve_id,
                                           partner, row.forbidden), chosen)

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        event.stop()
        self.action_assign_partner()

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        event.stop()
        if self.frame_position is None:
            self.show_preview()

    def action_unmatch(self) -> None:
        """Forbid the selected match: its curves never pair again in this span."""
        row = self.row_or_bell()
        if row is None:
            return
        if row.a is None or row.b is None:
            self.notify("this curve has no partner to unmatch", severity="warning")
            return
        self._keep_cursor = ("a", row.a)
        self.apply("forbid", self.pair_index, self.layer_path, row.a, row.b)

    def action_lock_match(self) -> None:
        """Keep the selected automatic match whatever happens (a force of it)."""
        row = self.row_or_bell()
        if row is None:
            return
        if row.match is None or row.a is None or row.b is None:
            self.notify("only a match can be locked", severity="warning")
            return
        if row.match.source == "forced":
            self.notify(f"{row.a} → {row.b} is already fixed")
            return
        if self.ready_or_notice() is None:
            return
        self._keep_cursor = ("a", row.a)
        self.apply("lock", self.pair_index, self.layer_path, row.a, row.b)

    def action_clear_curve_fixes(self) -> None:
        """Remove the fixes that name the selected curve(s) in this span."""
        row = self.row_or_bell()
        if row is None:
            return
        if not self.session.fixes_of(self.pair_index, self.layer_path, row.a, row.b):
            self.notify("no fix names this curve here")
            return
        self._keep_cursor = ("a", row.a) if row.a is not None else ("b", row.b or "")
        self.apply("clear_fixes", self.pair_index, self.layer_path, row.a, row.b)

    def action_clear_layer_fixes(self) -> None:
        """Remove every fix of the layer in this span."""
        if not self.has_pairs or not self.session.fixes_of(self.pair_index, self.layer_path):
            self.notify("no fixes in this layer and span")
            return
        self.apply("clear_fixes", self.pair_index, self.layer_path)

    def action_next_doubtful(self) -> None:
        """Jump to the next doubtful match (lowest confidence first) of the whole shot."""
        if not self.has_pairs:
            self.app.bell()
            return
        self.find_doubtful()

    @work(thread=True, exclusive=True, group="doubtful", exit_on_error=False)
    def find_doubtful(self) -> None:
        """Match every pair (in a worker) and rank the automatic matches."""
        try:
            found = self.session.doubtful(include_forced=False)
        except Exception as error:
            self.post_message(WorkFailed("finding doubtful matches", describe_error(error)))
            return
        self.post_message(DoubtfulFound(found))

    def on_doubtful_found(self, message: DoubtfulFound) -> None:
        found: list[DoubtfulMatch] = message.matches
        if not found:
            self.notify("no automatic match left to review")
            return
        rank = {layer.path: index for index, layer in enumerate(self.session.scene.layers)}

        def order(item: DoubtfulMatch) -> tuple[float, int, int, str]:
            return (item.match.confidence, item.pair_index, rank.get(item.layer, 0),
                    item.match.a)

        mark = self._review_mark
        later = [item for item in found if mark is None or order(item) > mark]
        target = later[0] if later else found[0]
        self._review_mark = order(target)
        self._keep_cursor = ("a", target.match.a)
        if target.pair_index != self.pair_index:
            self.set_reactive(ReviewScreen.pair_index, target.pair_index)
            self.stop_playback()
            self.set_reactive(ReviewScreen.frame_position, None)
        if target.layer != self.layer_path:
            self.set_reactive(ReviewScreen.layer_path, target.layer)
            self.layer_tree.select_layer(target.layer)
        self.refresh_view()
        self.match_table.focus()
        self.notify(f"{target.match.a} → {target.match.b} in {target.layer}: confidence "
                    f"{target.match.confidence:.2f}", timeout=3)

    # Actions: layer settings ---------------------------------------------------------------

    def action_threshold_step(self, steps: int) -> None:
        """Move the layer's threshold by whole steps (live re-matching follows)."""
        if self.ready_or_notice() is None:
            return
        self._remember_cursor()
        self.apply("step_threshold", self.pair_index, self.layer_path, steps)

    def action_threshold_auto(self) -> None:
        """Go back to the automatic threshold."""
        if not self.layer_path:
            return
        self._remember_cursor()
        self.apply("set_threshold", self.layer_path, None)

    def action_edit_threshold(self) -> None:
        """Type the layer's threshold (a percentage, or auto)."""
        if not self.layer_path:
            return
        layer = self.layer_path
        chosen = self.session.project.layer_settings(layer).threshold
        value = "auto" if chosen is None else f"{chosen:g}"

        def submit(values: dict[str, str]) -> str | None:
            text = values["threshold"].strip().rstrip("%").strip().lower()
            try:
                threshold = None if text in ("", "auto") else float(text)
                self.apply_or_raise("set_threshold", layer, threshold)
            except ValueError as error:
                return (describe_error(error) if isinstance(error, InputError)
                        else f"{values['threshold']!r} is not a number or auto")
            except OSError as error:
                return describe_error(error)
            return None

        self.app.push_screen(ValueDialog(
            f"Threshold of {layer}", [Field("threshold", "percent", value, "auto")], submit,
            hint="Percent of the layer's largest curve distance, or auto."))

    def apply_or_raise(self, edit: str, *args: object) -> None:
        """Run a session edit, letting its errors through to the caller (dialogs)."""
        if getattr(self.session, edit)(*args):
            self.last_edit = self.session.history[-1].description
            self.after_edit()

    def action_toggle_unmatched(self) -> None:
        """Switch the layer's unmatched curves between carry and drop."""
        if self.layer_path:
            self.apply("toggle_unmatched", self.layer_path)

    def action_z_step(self, delta: int) -> None:
        """Move the layer's z index in the edited key."""
        if self.has_pairs and self.layer_path:
            self.apply("step_z", self.current_key, self.layer_path, float(delta))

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
                self.apply_or_raise("set_key_settings", key_index, layer, new_pivot, new_z)
            except (InputError, OSError) as error:
                return describe_error(error)
            return None

        self.app.push_screen(ValueDialog(
            f"Pivot and z of {layer} in key {frame}",
            [Field("x", "pivot x", f"{pivot[0]:g}"), Field("y", "pivot y", f"{pivot[1]:g}"),
             Field("z", "z index", f"{z:g}")], submit,
            hint="Canvas units. Empty fields take the drawing's value."))

    def on_pivot_nudged(self, message: PivotNudged) -> None:
        if not self.has_pairs or not self.layer_path:
            return
        step = self.preview.pivot_step() * (LARGE_STEP_FACTOR if message.large else 1)
        self.apply("nudge_pivot", self.current_key, self.layer_path, message.dx * step,
                   message.dy * step)

    # Actions: preview and playback ---------------------------------------------------------

    def action_toggle_guides(self) -> None:
        """Show or hide the guidelines in the preview."""
        self.show_guides = not self.show_guides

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
        self._timer = self.set_interval(1.0 / max(self.session.fps, 1.0), self.advance_frame)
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

    def action_light_table(self) -> None:
        """Leave playback and go back to the light table."""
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
            self._keep_cursor = ("a", row.a) if row.a is not None else ("b", row.b or "")

    # Tree --------------------------------------------------------------------------------

    def on_tree_node_highlighted(self, event: Tree.NodeHighlighted[str]) -> None:
        event.stop()
        if event.node.data is not None and event.node.data != self.layer_path:
            self.layer_path = event.node.data
