"""The export dialog: PNG sequence or SVG frames, name pattern, frame range and size.

The dialog only gathers and checks the options; the review screen runs the export in a
worker, with a progress bar, while the user goes on reviewing. A pattern that would write
over a file of the shot (a key drawing, the project) is refused in the dialog, and the
export carries the same guard down to every file it writes. Frames already on disk are kept
unless "overwrite" is ticked; it starts unticked.
"""

from __future__ import annotations

import re
from pathlib import Path

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, Checkbox, Input, Label, RadioButton, RadioSet, Static

from dilight_review.errors import InputError
from dilight_review.export.patterns import parse_frames, parse_pattern, resolve_output
from dilight_review.export.sequence import ExportKind, ExportOptions
from dilight_review.output_guard import OutputGuard
from dilight_review.scene.project import key_paths
from dilight_review.tui.screens.dialogs import FormDialog

#: Default folder of exported frames, relative to the project file.
RENDER_FOLDER = "renders"
#: Largest PNG width the dialog accepts (the renderer's own limit).
MAX_WIDTH = 16384


def default_pattern(shot: str, kind: ExportKind) -> str:
    """``renders/<shot>.####.png`` (or ``.svg``)."""
    return f"{RENDER_FOLDER}/{shot}.####.{kind}"


def parse_size(text: str) -> tuple[int | None, float | None]:
    """Read the size field: blank (canvas size), a width in pixels (``1920``) or a scale
    (``50%``, ``0.5x``).

    Returns:
        ``(width, scale)``, at most one of them set.

    Raises:
        InputError: for anything else, or a width or scale out of range.
    """
    cleaned = text.strip().lower()
    if not cleaned:
        return None, None
    percent = re.fullmatch(r"(\d+(?:\.\d+)?)\s*%", cleaned)
    factor = re.fullmatch(r"(\d+(?:\.\d+)?)\s*x", cleaned)
    number = percent or factor
    if number is not None:
        scale = float(number.group(1)) / (100.0 if percent else 1.0)
        if not 0.01 <= scale <= 16.0:
            raise InputError("", "size", f"scale {text.strip()} is outside 1%–1600%")
        return None, scale
    if re.fullmatch(r"\d+", cleaned):
        width = int(cleaned)
        if not 1 <= width <= MAX_WIDTH:
            raise InputError("", "size", f"width {width} is outside 1–{MAX_WIDTH} pixels")
        return width, None
    raise InputError("", "size", f"{text.strip()!r} is not a width in pixels (1920) or a "
                                 "scale (50%)")


class ExportDialog(FormDialog[ExportOptions | None]):
    """Gathers export options; dismisses with them, or ``None`` on cancel."""

    def __init__(self, shot: str, base_dir: Path, first_frame: int, last_frame: int,
                 canvas: tuple[float, float], kind: ExportKind = "png",
                 guard: OutputGuard | None = None) -> None:
        """``guard``: the shot's inputs; by default those of the application's session (its
        key files and project)."""
        super().__init__(None, classes="dialog-screen")
        self.shot = shot
        self.base_dir = base_dir
        self.first_frame = first_frame
        self.last_frame = last_frame
        self.canvas = canvas
        self.kind: ExportKind = kind
        self._guard = guard

    @property
    def guard(self) -> OutputGuard:
        """The inputs no export from this dialog may write over."""
        if self._guard is None:
            session = getattr(self.app, "session", None)
            project_path = getattr(session, "project_path", None)
            project = getattr(session, "project", None)
            self._guard = OutputGuard.for_shot(
                getattr(session, "scene", None),
                key_paths(project, project_path) if project_path and project else (),
                project_path)
        return self._guard

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog", id="export"):
            yield Label("Export frames", classes="dialog-title")
            with RadioSet(id="export-kind"):
                yield RadioButton("PNG sequence", value=self.kind == "png", id="kind-png")
                yield RadioButton("SVG frames", value=self.kind == "svg", id="kind-svg")
            with Horizontal(classes="field"):
                yield Label("pattern", classes="field-label")
                yield Input(default_pattern(self.shot, self.kind), id="export-pattern")
            with Horizontal(classes="field"):
                yield Label("frames", classes="field-label")
                yield Input(f"{self.first_frame}-{self.last_frame}", id="export-frames")
            with Horizontal(classes="field"):
                yield Label("size", classes="field-label")
                width, height = self.canvas
                yield Input("", placeholder=f"{width:g}×{height:g} (or 1920, 50%)",
                            id="export-size")
            with Horizontal(classes="field"):
                yield Checkbox("guidelines", id="export-guides")
                yield Checkbox("overwrite", value=False, id="export-overwrite")
            yield Static("Relative patterns start in the project's folder; ####, %04d or "
                         "{frame:04d} is the frame number.", classes="dialog-hint")
            yield Static("", id="dialog-error", classes="dialog-error")
            with Horizontal(classes="dialog-buttons"):
                yield Button("Export", variant="primary", id="apply")
                yield Button("Cancel", id="cancel")

    def on_mount(self) -> None:
        self.query_one("#export-pattern", Input).focus()

    def on_radio_set_changed(self, event: RadioSet.Changed) -> None:
        kind: ExportKind = "svg" if event.pressed.id == "kind-svg" else "png"
        pattern = self.query_one("#export-pattern", Input)
        if pattern.value == default_pattern(self.shot, self.kind):
            pattern.value = default_pattern(self.shot, kind)
        self.kind = kind

    def options(self) -> ExportOptions:
        """The options as typed.

        Raises:
            InputError: for a bad pattern, frame range or size, or a pattern naming a file
                of the shot.
        """
        pattern = self.query_one("#export-pattern", Input).value.strip()
        parsed = parse_pattern(pattern)
        frames = parse_frames(self.query_one("#export-frames", Input).value,
                              first=self.first_frame, last=self.last_frame, source="frames")
        width, scale = parse_size(self.query_one("#export-size", Input).value)
        options = ExportOptions(
            kind=self.kind, pattern=pattern, frames=frames, width=width, scale=scale,
            guides=self.query_one("#export-guides", Checkbox).value,
            overwrite=self.query_one("#export-overwrite", Checkbox).value,
            base_dir=self.base_dir, guard=self.guard,
        )
        if len(frames) <= options.max_frames:
            self.guard.check_all((resolve_output(parsed, frame, self.base_dir)
                                  for frame in frames), "pattern")
        return options

    def apply(self) -> None:
        """Close with the options, or show what is wrong with them."""
        try:
            options = self.options()
        except InputError as error:
            self.query_one("#dialog-error", Static).update(error.one_line())
            return
        self.dismiss(options)
