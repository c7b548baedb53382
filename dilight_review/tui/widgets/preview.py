"""The preview: the light table (key j with key i carried over by M∘A) or a frame of the
span (with the frames before and after it dimmed, as an onion skin), drawn in braille;
with focus, the arrow keys move the layer's pivot, ``+`` ``-`` zoom on the selected stroke,
``H J K L`` pan and ``0`` fits the drawing again."""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Sequence
from typing import Any, ClassVar

import numpy as np
from textual.app import ComposeResult
from textual.binding import BindingType
from textual.strip import Strip

from dilight_review.engine.types import Frame
from dilight_review.scene.model import Curve
from dilight_review.tui import keymap
from dilight_review.tui.graphics import GraphicsMode, cell_pixels, image_widget_class, picture_image
from dilight_review.tui.messages import PivotNudged
from dilight_review.tui.widgets.canvas import (
    BrailleCanvas,
    Ink,
    Picture,
    Stroke,
    View,
    Viewport,
    ink_colours,
)

#: Padding around a fitted drawing, as a share of its size.
FIT_PADDING = 0.06
#: How many small pivot steps a large (shift) step makes.
LARGE_STEP_FACTOR = 10
#: Magnification of one zoom step.
ZOOM_STEP = 1.5
#: One pan step, as a share of the width or height in view.
PAN_SHARE = 0.25


def bounds_of(point_sets: Iterable[np.ndarray],
              fallback: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """The padded bounding box of point arrays of shape ``(m, 2)`` (``fallback`` if none)."""
    arrays = [np.asarray(points, dtype=np.float64).reshape(-1, 2) for points in point_sets]
    arrays = [points for points in arrays if points.size]
    if not arrays:
        return fallback
    stacked = np.concatenate(arrays)
    x0, y0 = stacked.min(axis=0)
    x1, y1 = stacked.max(axis=0)
    pad = FIT_PADDING * max(x1 - x0, y1 - y0, 1.0)
    return float(x0 - pad), float(y0 - pad), float(x1 + pad), float(y1 + pad)


def nice_step(units: float) -> float:
    """The smallest of 1, 2 and 5 times a power of ten that is at least ``units``."""
    if not math.isfinite(units) or units <= 0:
        return 1.0
    power = 10.0 ** math.floor(math.log10(units))
    for factor in (1.0, 2.0, 5.0, 10.0):
        if factor * power >= units * (1 - 1e-9):
            return factor * power
    return 10.0 * power


def middle_of(point_sets: Iterable[np.ndarray]) -> tuple[float, float] | None:
    """The middle of the bounding box of point arrays of shape ``(m, 2)`` (``None`` if
    none has a point)."""
    arrays = [np.asarray(points, dtype=np.float64).reshape(-1, 2) for points in point_sets]
    arrays = [points for points in arrays if points.size]
    if not arrays:
        return None
    stacked = np.concatenate(arrays)
    low, high = stacked.min(axis=0), stacked.max(axis=0)
    return float((low[0] + high[0]) / 2), float((low[1] + high[1]) / 2)


def light_table_picture(
    key_j_curves: Sequence[Curve],
    warped_i_curves: Sequence[Curve],
    *,
    key_j_guides: Sequence[Curve] = (),
    warped_i_guides: Sequence[Curve] = (),
    selected_a: Collection[str] = (),
    selected_b: Collection[str] = (),
    candidate_a: str | None = None,
    candidate_b: str | None = None,
    unmatched_a: Iterable[str] = (),
    unmatched_b: Iterable[str] = (),
    pivot: tuple[float, float] | None = None,
    canvas: tuple[float, float, float, float],
    fit_canvas: bool = False,
) -> Picture:
    """Key j in one ink, key i warped into key j's space in another, the selected strokes
    (``selected_a`` of key i, ``selected_b`` of key j: a pair, or a split or merge) in the
    highlight inks, unmatched curves marked, guidelines dim; ``candidate_a`` (key i) or
    ``candidate_b`` (key j), the partner picker's candidate under its cursor, above all."""
    alone_a, alone_b = set(unmatched_a), set(unmatched_b)
    strokes = [Stroke(curve.points, Ink.GUIDE) for curve in (*key_j_guides, *warped_i_guides)]
    for curve in warped_i_curves:
        ink = (Ink.CANDIDATE if curve.id == candidate_a else
               Ink.SELECTED_I if curve.id in selected_a else
               Ink.UNMATCHED if curve.id in alone_a else Ink.KEY_I)
        strokes.append(Stroke(curve.points, ink))
    for curve in key_j_curves:
        ink = (Ink.CANDIDATE if curve.id == candidate_b else
               Ink.SELECTED if curve.id in selected_b else
               Ink.UNMATCHED if curve.id in alone_b else Ink.KEY_J)
        strokes.append(Stroke(curve.points, ink))
    drawn = [stroke.points for stroke in strokes]
    if pivot is not None:
        drawn.append(np.array([pivot]))
    bounds = canvas if fit_canvas else bounds_of(drawn, canvas)
    focus = middle_of(stroke.points for stroke in strokes
                      if stroke.ink in (Ink.SELECTED, Ink.SELECTED_I))
    return Picture(tuple(strokes), bounds, (pivot,) if pivot is not None else (),
                   focus=focus)


def key_picture(curves: Sequence[Curve], guides: Sequence[Curve], *,
                selected: Collection[str], pivot: tuple[float, float] | None,
                canvas: tuple[float, float, float, float], fit_canvas: bool,
                ink: Ink = Ink.KEY_I) -> Picture:
    """One key's drawing of a layer as drawn, for editing that key's pivot and z; the
    ``selected`` strokes highlighted."""
    strokes = [Stroke(curve.points, Ink.GUIDE) for curve in guides]
    strokes += [Stroke(curve.points, Ink.SELECTED if curve.id in selected else ink)
                for curve in curves]
    drawn = [stroke.points for stroke in strokes]
    if pivot is not None:
        drawn.append(np.array([pivot]))
    bounds = canvas if fit_canvas else bounds_of(drawn, canvas)
    focus = middle_of(stroke.points for stroke in strokes if stroke.ink == Ink.SELECTED)
    return Picture(tuple(strokes), bounds, (pivot,) if pivot is not None else (),
                   focus=focus)


def frame_picture(frame: Frame, layer: str, *, show_guides: bool,
                  bounds: tuple[float, float, float, float],
                  before: Frame | None = None, after: Frame | None = None,
                  selected_a: str | None = None, selected_b: str | None = None) -> Picture:
    """A frame of the span: the selected layer's strokes in the key-j ink, other layers and
    the outlines of fills grey; with
    an onion skin, the selected layer of the frame ``before`` and the frame ``after``
    dimmed underneath. A zoom centres on the strokes that come from the selected match."""
    strokes: list[Stroke] = []
    for neighbour, onion_ink in ((before, Ink.ONION_BEFORE), (after, Ink.ONION_AFTER)):
        if neighbour is None:
            continue
        strokes.extend(Stroke(path, onion_ink) for drawable in neighbour.drawables
                       if drawable.layer == layer and not drawable.guide
                       and drawable.kind == "stroke" for path in drawable.paths)
    focus_paths = [path for drawable in frame.drawables
                   if drawable.layer == layer and not drawable.guide
                   and ((selected_a is not None and drawable.source_a == selected_a)
                        or (selected_b is not None and drawable.source_b == selected_b))
                   for path in drawable.paths]
    for drawable in frame.drawables:
        if drawable.guide and not show_guides:
            continue
        # the outlines of fills are grey like the other layers: a frame in two inks changes
        # colour along a line only where the selected layer starts or ends
        if drawable.guide:
            ink = Ink.GUIDE
        elif drawable.layer == layer and drawable.kind == "stroke":
            ink = Ink.KEY_J
        else:
            ink = Ink.OTHER
        strokes.extend(Stroke(path, ink) for path in drawable.paths)
    neighbours = tuple((neighbour, onion_ink) for neighbour, onion_ink
                       in ((before, Ink.ONION_BEFORE), (after, Ink.ONION_AFTER))
                       if neighbour is not None)
    return Picture(tuple(strokes), bounds, focus=middle_of(focus_paths), frame=frame,
                   neighbours=neighbours, layer=layer, guides=show_guides)


def span_bounds(frames: Sequence[Frame], layer: str | None,
                canvas: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """Bounds that hold a layer (every layer for ``None``) in every frame of a span, so that
    playback does not jump."""
    return bounds_of((path for frame in frames for drawable in frame.drawables
                      if layer is None or drawable.layer == layer
                      for path in drawable.paths), canvas)


class Preview(BrailleCanvas, can_focus=True):
    """The braille preview; arrow keys (shift for a large step) move the pivot, ``+``
    ``-`` zoom on the selected stroke, ``H J K L`` pan, ``0`` fits again."""

    BINDINGS: ClassVar[list[BindingType]] = keymap.bindings(keymap.PREVIEW_KEYS)

    DEFAULT_CSS = """
    Preview > .preview-pixels {
        width: 1fr;
        height: 1fr;
    }
    """

    def __init__(self, *, graphics: GraphicsMode = "braille", name: str | None = None,
                 id: str | None = None, classes: str | None = None) -> None:
        super().__init__(name=name, id=id, classes=classes)
        self._flags: tuple[str, ...] = ()
        #: ``braille``, or the terminal graphics that show the pixels of the drawing.
        self.graphics: GraphicsMode = graphics
        self.pixels: Any = None

    def compose(self) -> ComposeResult:
        if self.graphics != "braille":
            self.pixels = image_widget_class(self.graphics)(classes="preview-pixels")
            yield self.pixels

    def _rebuild(self) -> None:
        if self.graphics == "braille" or self.picture.message or self.pixels is None:
            if self.pixels is not None and self.pixels.image is not None:
                self.pixels.image = None
            super()._rebuild()
            return
        size = self.content_size
        key = (self._version, size, self.view)
        if self._drawn_for == key:
            return
        self._drawn_for = key
        # the pixels cover the cells: the viewport (pivot steps, pans) is the braille one
        self.fitted_viewport = Viewport.fit(self.picture.bounds, 2 * size.width,
                                            4 * size.height)
        self.viewport = self.fitted_viewport.zoomed(self.view)
        self._cells = None
        self._strips = [Strip.blank(size.width, self.rich_style)] * size.height
        if not size.width or not size.height:
            return
        cell_width, cell_height = cell_pixels()
        background = self.rich_style.bgcolor
        red, green, blue = (background.get_truecolor() if background is not None
                            else (0, 0, 0))
        self.pixels.image = picture_image(
            self.picture, self.view, size.width * cell_width, size.height * cell_height,
            (red, green, blue, 255), ink_colours(self.app.console.color_system))

    def show_flags(self, flags: Sequence[str]) -> None:
        """Name the view's settings (``guides``, ``canvas``…) under the preview, with the
        zoom."""
        self._flags = tuple(flags)
        self._show_subtitle()

    def _show_subtitle(self) -> None:
        zoom = self.zoom_text()
        text = " · ".join([*self._flags, zoom] if zoom else self._flags)
        # a new subtitle repaints the whole panel: only when it changes
        if self.border_subtitle != text:
            self.border_subtitle = text

    def set_view(self, view: View) -> None:
        super().set_view(view)
        self._show_subtitle()

    def watch_picture(self, previous: Picture, picture: Picture) -> None:
        # zoomed in, a selection out of view brings the view to it (``n``, a search)
        focus, view, viewport = picture.focus, self.view, self.viewport
        if focus is not None and view.zoom > 1.0 and viewport is not None:
            x0, y0, x1, y1 = viewport.visible_box()
            if not (x0 <= focus[0] <= x1 and y0 <= focus[1] <= y1):
                self.view = View(view.zoom, focus)
                self._version += 1
                self.repaint_changes()
                return
        super().watch_picture(previous, picture)

    def _fitted_middle(self) -> tuple[float, float]:
        fitted = self.fitted_viewport
        if fitted is not None:
            return fitted.middle
        x0, y0, x1, y1 = self.picture.bounds
        return (x0 + x1) / 2, (y0 + y1) / 2

    def action_zoom(self, steps: int) -> None:
        """Zoom in (about the selected stroke) or out by whole steps."""
        about = self.picture.focus if steps > 0 else None
        view = self.view.zoom_by(ZOOM_STEP ** steps, about, self._fitted_middle())
        if view == self.view:
            self.app.bell()
        self.set_view(view)

    def action_pan(self, dx: int, dy: int) -> None:
        """Move the view by a share of what it shows."""
        viewport = self.viewport
        if viewport is None:
            self.app.bell()
            return
        x0, y0, x1, y1 = viewport.visible_box()
        self.set_view(self.view.pan(dx * PAN_SHARE * (x1 - x0), dy * PAN_SHARE * (y1 - y0),
                                    self._fitted_middle()))

    def action_fit_view(self) -> None:
        """Back to the fitted view."""
        self.set_view(View())

    def zoom_text(self) -> str:
        """How the border shows the view: ``zoom 2.2×``, or nothing when fitted."""
        return "" if self.view.fitted else f"zoom {self.view.zoom:.3g}×"

    def pivot_step(self) -> float:
        """A small pivot step in canvas units: about one braille dot, rounded."""
        viewport = self.viewport
        return nice_step(viewport.units_per_dot if viewport is not None else 1.0)

    def action_nudge_pivot(self, dx: int, dy: int, large: bool = False) -> None:
        """Ask the screen to move the pivot by whole steps."""
        self.post_message(PivotNudged(dx, dy, large))
