"""Drawing cubic Bézier curves in a terminal with braille characters.

Each terminal cell holds a 2 × 4 grid of braille dots (U+2800–U+28FF), so a cell is two dots
wide and four tall; with cells about twice as tall as they are wide the dots come out roughly
square, and a drawing keeps its proportions. Curves are sampled densely enough that
consecutive samples are less than a dot apart and the samples are set as dots: no line
drawing is needed, and every curve of a picture is sampled and plotted in a few numpy
operations.

A cell shows one colour. Every dot carries an ink, a small integer whose order is its
priority: where inks share a cell, the highest one colours it (the selected match above the
drawings, the drawings above the guidelines and the onion skin).

A ``View`` zooms and pans the fitted drawing: a zoom factor (1 is the fitted view) and the
canvas point shown at the middle of the preview.

``BrailleRaster`` is the headless part (numpy only); ``BrailleCanvas`` is the Textual widget
that shows a ``Picture``. Over SSH every byte counts: the canvas sends only the lines that
changed, each cut after its last changed cell, and a blank cell takes the style of the ink
before it so that a line changes style only where its ink does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from rich.segment import Segment
from rich.style import Style
from textual.geometry import Region, Size
from textual.reactive import reactive
from textual.strip import Strip
from textual.widget import Widget

if TYPE_CHECKING:
    from dilight_review.engine.types import Frame

FloatArray = npt.NDArray[np.float64]

#: First braille code point: the empty pattern.
BRAILLE_BASE = 0x2800
#: Bit of each dot in a braille pattern, indexed by (row 0–3, column 0–1) within the cell.
DOT_BITS = np.array([[0x01, 0x08], [0x02, 0x10], [0x04, 0x20], [0x40, 0x80]], dtype=np.uint8)
#: Braille dots per cell, across and down.
DOTS_X, DOTS_Y = 2, 4
#: Spacing of curve samples in dots: below one, so that samples of a stroke touch.
SAMPLE_SPACING_DOTS = 0.7
#: Most samples per segment (a segment far larger than the view is clipped, not sampled
#: finely all along).
MAX_SAMPLES_PER_SEGMENT = 4096
#: Zoom factors a view keeps to: from the fitted view to 64 times closer.
MIN_ZOOM, MAX_ZOOM = 1.0, 64.0


class Ink(IntEnum):
    """What a dot shows, in increasing priority (0 is an empty dot)."""

    EMPTY = 0
    ONION_BEFORE = 1
    ONION_AFTER = 2
    GUIDE = 3
    OTHER = 4
    KEY_I = 5
    KEY_J = 6
    UNMATCHED = 7
    SELECTED_I = 8
    SELECTED = 9
    CANDIDATE = 10
    PIVOT = 11


#: Colour of each ink, from the Okabe–Ito palette (told apart with the common colour
#: vision deficiencies), independent of the theme so that both drawings stay distinct.
INK_COLOURS: dict[Ink, str] = {
    Ink.ONION_BEFORE: "#6e4a3a",
    Ink.ONION_AFTER: "#3a5a6e",
    Ink.GUIDE: "#6b7785",
    Ink.OTHER: "#8a8f98",
    Ink.KEY_I: "#e69f00",
    Ink.KEY_J: "#56b4e9",
    Ink.UNMATCHED: "#d55e00",
    Ink.SELECTED_I: "#cc79a7",
    Ink.SELECTED: "#f0e442",
    Ink.CANDIDATE: "#0072b2",
    Ink.PIVOT: "#009e73",
}
#: The same inks on a 16-colour terminal, each a different colour (left to Rich, the
#: truecolour ones above would fold warped and alone into one red).
INK_COLOURS_16: dict[Ink, str] = {
    Ink.ONION_BEFORE: "red",
    Ink.ONION_AFTER: "blue",
    Ink.GUIDE: "bright_black",
    Ink.OTHER: "white",
    Ink.KEY_I: "yellow",
    Ink.KEY_J: "bright_cyan",
    Ink.UNMATCHED: "bright_red",
    Ink.SELECTED_I: "bright_magenta",
    Ink.SELECTED: "bright_white",
    Ink.CANDIDATE: "bright_blue",
    Ink.PIVOT: "bright_green",
}
#: Cues that do not depend on colour (with ``NO_COLOR`` every ink is one grey): dashes as
#: (samples drawn, samples skipped) along a stroke, and heavy inks drawn two dots thick.
INK_DASHES: dict[Ink, tuple[int, int]] = {Ink.KEY_I: (4, 3), Ink.SELECTED_I: (6, 2),
                                          Ink.UNMATCHED: (2, 2), Ink.GUIDE: (1, 2),
                                          Ink.ONION_BEFORE: (2, 2), Ink.ONION_AFTER: (2, 2)}
HEAVY_INKS = frozenset({Ink.UNMATCHED, Ink.SELECTED, Ink.SELECTED_I, Ink.CANDIDATE})
#: Inks shown in reverse video (the cell takes the ink as its background): the candidate
#: under the partner picker's cursor stands out whatever the terminal's colours.
REVERSE_INKS = frozenset({Ink.CANDIDATE})
#: How the legend draws each ink: the line it makes in the preview.
INK_LEGEND: dict[Ink, str] = {
    Ink.ONION_BEFORE: "··", Ink.ONION_AFTER: "··", Ink.GUIDE: "┈┈", Ink.OTHER: "──",
    Ink.KEY_I: "╌╌", Ink.KEY_J: "──",
    Ink.UNMATCHED: "╍╍", Ink.SELECTED_I: "┅┅", Ink.SELECTED: "━━", Ink.CANDIDATE: "━━",
    Ink.PIVOT: "+",
}


def ink_colours(color_system: str | None) -> dict[Ink, str]:
    """The ink colours for a terminal's colour system (Rich's name: ``"standard"`` is 16
    colours)."""
    return INK_COLOURS_16 if color_system in ("standard", "windows") else INK_COLOURS


@dataclass(frozen=True)
class Viewport:
    """A uniform scale and offset from canvas units to dot coordinates.

    Attributes:
        scale: dots per canvas unit.
        offset_x: dot x of canvas x = 0.
        offset_y: dot y of canvas y = 0.
        dots_wide: width of the dot grid.
        dots_high: height of the dot grid.
    """

    scale: float
    offset_x: float
    offset_y: float
    dots_wide: int
    dots_high: int

    @classmethod
    def fit(cls, bounds: tuple[float, float, float, float], dots_wide: int, dots_high: int,
            margin: int = 2) -> Viewport:
        """The viewport showing ``bounds = (x0, y0, x1, y1)`` whole and centred, keeping
        proportions, with ``margin`` dots free on every side."""
        x0, y0, x1, y1 = bounds
        width, height = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
        usable_x = max(dots_wide - 1 - 2 * margin, 1)
        usable_y = max(dots_high - 1 - 2 * margin, 1)
        scale = min(usable_x / width, usable_y / height)
        offset_x = (dots_wide - 1) / 2 - scale * (x0 + x1) / 2
        offset_y = (dots_high - 1) / 2 - scale * (y0 + y1) / 2
        return cls(scale, offset_x, offset_y, dots_wide, dots_high)

    def to_dots(self, points: npt.ArrayLike) -> FloatArray:
        """Canvas points of shape ``(..., 2)`` in dot coordinates, same shape."""
        array = np.asarray(points, dtype=np.float64)
        return np.stack((array[..., 0] * self.scale + self.offset_x,
                         array[..., 1] * self.scale + self.offset_y), axis=-1)

    def to_canvas(self, dots: npt.ArrayLike) -> FloatArray:
        """Dot coordinates of shape ``(..., 2)`` in canvas units, same shape (the inverse
        of ``to_dots``)."""
        array = np.asarray(dots, dtype=np.float64)
        scale = self.scale if self.scale > 0 else 1.0
        return np.stack(((array[..., 0] - self.offset_x) / scale,
                         (array[..., 1] - self.offset_y) / scale), axis=-1)

    @property
    def units_per_dot(self) -> float:
        """Canvas units covered by one dot."""
        return 1.0 / self.scale if self.scale > 0 else 1.0

    @property
    def middle(self) -> tuple[float, float]:
        """The canvas point at the middle of the dot grid."""
        scale = self.scale if self.scale > 0 else 1.0
        return ((self.dots_wide - 1) / 2 - self.offset_x) / scale, \
            ((self.dots_high - 1) / 2 - self.offset_y) / scale

    def zoomed(self, view: View) -> Viewport:
        """This (fitted) viewport zoomed by ``view.zoom`` about ``view.centre`` (canvas
        units), which comes to the middle of the grid; about the present middle when the
        view has no centre."""
        if view.zoom == 1.0 and view.centre is None:
            return self
        cx, cy = view.centre if view.centre is not None else self.middle
        scale = self.scale * view.zoom
        return Viewport(scale, (self.dots_wide - 1) / 2 - scale * cx,
                        (self.dots_high - 1) / 2 - scale * cy, self.dots_wide, self.dots_high)

    def visible_box(self) -> tuple[float, float, float, float]:
        """The canvas area the grid shows, ``(x0, y0, x1, y1)``: dot centres run from 0 to
        ``dots - 1``, and each dot covers half a dot either side."""
        scale = self.scale if self.scale > 0 else 1.0
        return ((-0.5 - self.offset_x) / scale, (-0.5 - self.offset_y) / scale,
                (self.dots_wide - 0.5 - self.offset_x) / scale,
                (self.dots_high - 0.5 - self.offset_y) / scale)


@dataclass(frozen=True)
class View:
    """How far the preview is zoomed into its fitted drawing, and where.

    Attributes:
        zoom: magnification over the fitted view (1: the whole drawing fits).
        centre: the canvas point shown at the middle, or ``None`` for the fitted middle.
    """

    zoom: float = 1.0
    centre: tuple[float, float] | None = None

    @property
    def fitted(self) -> bool:
        """Whether this is the fitted view."""
        return self.zoom == 1.0 and self.centre is None

    def zoom_by(self, factor: float, about: tuple[float, float] | None,
                fitted_middle: tuple[float, float]) -> View:
        """Zoomed by ``factor`` (kept within ``MIN_ZOOM``–``MAX_ZOOM``), centred on
        ``about`` when given (the selected stroke), else on the present centre. Back at
        zoom 1 the view is the fitted one again."""
        zoom = min(max(self.zoom * factor, MIN_ZOOM), MAX_ZOOM)
        if zoom <= MIN_ZOOM:
            return View()
        centre = about if about is not None else (self.centre or fitted_middle)
        return View(zoom, centre)

    def pan(self, dx: float, dy: float, fitted_middle: tuple[float, float]) -> View:
        """Moved by ``(dx, dy)`` canvas units."""
        cx, cy = self.centre or fitted_middle
        return View(self.zoom, (cx + dx, cy + dy))


def sample_each(curves: Sequence[FloatArray], spacing: float = SAMPLE_SPACING_DOTS,
                limit: float | None = None) -> list[FloatArray]:
    """Points along each of some piecewise cubic curves, less than ``spacing`` apart.

    Args:
        curves: control points in dot coordinates, each of shape ``(3n+1, 2)``.
        spacing: the largest gap between consecutive samples along a segment, in dots
            (never exceeded: a cubic's speed is at most three times its longest control
            leg).
        limit: a segment's samples are capped as if its speed were at most this (dots per
            unit of parameter), so that a segment far outside the view stays cheap.

    Returns:
        For each curve, its samples of shape ``(m, 2)`` in order along it (a curve of
        fewer than four points: its first point; an empty curve: none).
    """
    pieces = [np.asarray(points, dtype=np.float64).reshape(-1, 2) for points in curves]
    segment_counts = np.array([(points.shape[0] - 1) // 3 if points.shape[0] >= 4 else 0
                               for points in pieces], dtype=np.int64)
    segment_sets = []
    for points, count in zip(pieces, segment_counts.tolist(), strict=True):
        if count:
            corners = 3 * np.arange(count)[:, None] + np.arange(4)[None, :]
            segment_sets.append(points[corners])
    result: list[FloatArray] = [points[:1] for points in pieces]
    if not segment_sets:
        return result
    segments = np.concatenate(segment_sets)                        # (S, 4, 2)
    # |B'(t)| <= 3 · (longest control leg): with that many steps per unit of t no two
    # consecutive samples are farther apart than ``spacing``
    speed = 3.0 * np.linalg.norm(np.diff(segments, axis=1), axis=2).max(axis=1)
    if limit is not None:
        speed = np.minimum(speed, limit)
    counts = np.clip(np.ceil(speed / spacing).astype(np.int64) + 1, 2,
                     MAX_SAMPLES_PER_SEGMENT)
    owner = np.repeat(np.arange(segments.shape[0]), counts)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    t = (np.arange(owner.shape[0]) - starts[owner]) / (counts[owner] - 1)
    u = 1.0 - t
    basis = np.stack((u * u * u, 3 * u * u * t, 3 * u * t * t, t * t * t), axis=1)
    samples = np.einsum("mk,mkd->md", basis, segments[owner])
    # split the samples curve by curve: each curve owns a run of segments
    segment_owner = np.repeat(np.arange(len(pieces)), segment_counts)
    per_curve = np.bincount(segment_owner, weights=counts, minlength=len(pieces))
    parts = np.split(samples, np.cumsum(per_curve.astype(np.int64))[:-1])
    for index, part in enumerate(parts):
        if segment_counts[index]:
            result[index] = part
    return result


def sample_curves(curves: Sequence[FloatArray], spacing: float = SAMPLE_SPACING_DOTS,
                  limit: float | None = None) -> FloatArray:
    """The samples of ``sample_each`` for all the curves together, shape ``(m, 2)``."""
    parts = sample_each(curves, spacing, limit)
    return np.concatenate(parts) if parts else np.zeros((0, 2))


class SampleCache:
    """The samples of curves in dot coordinates, kept by curve array and viewport, so that
    a picture drawn again with other inks (a new selection) or the pair on screen before
    (``]`` then ``[``) samples only the curves it has not seen.

    A curve is known by its array object (its ``id`` and a reference, so that a new array
    at a recycled address is never taken for it); the oldest entries go past
    ``capacity``.
    """

    def __init__(self, capacity: int = 8192) -> None:
        self.capacity = capacity
        self._entries: dict[tuple[int, Viewport], tuple[FloatArray, FloatArray]] = {}

    def samples(self, curves: Sequence[FloatArray], viewport: Viewport,
                limit: float | None) -> list[FloatArray]:
        """The samples (dot coordinates) of curves given in canvas units."""
        found: list[FloatArray | None] = []
        missing = []
        for index, points in enumerate(curves):
            entry = self._entries.get((id(points), viewport))
            if entry is not None and entry[0] is points:
                found.append(entry[1])
            else:
                found.append(None)
                missing.append(index)
        if missing:
            fresh = sample_each([viewport.to_dots(curves[index]) for index in missing],
                                limit=limit)
            for index, samples in zip(missing, fresh, strict=True):
                found[index] = samples
                self._entries[(id(curves[index]), viewport)] = (curves[index], samples)
            while len(self._entries) > self.capacity:
                del self._entries[next(iter(self._entries))]
        return [samples for samples in found if samples is not None]


class BrailleRaster:
    """A grid of braille dots, ``columns × rows`` cells, each dot holding an ``Ink``."""

    def __init__(self, columns: int, rows: int) -> None:
        self.columns, self.rows = max(columns, 0), max(rows, 0)
        self.dots = np.zeros((self.rows * DOTS_Y, self.columns * DOTS_X), dtype=np.uint8)

    @property
    def dots_wide(self) -> int:
        """Width of the dot grid."""
        return self.columns * DOTS_X

    @property
    def dots_high(self) -> int:
        """Height of the dot grid."""
        return self.rows * DOTS_Y

    def plot(self, points: npt.ArrayLike, ink: Ink) -> None:
        """Set the dots under points of shape ``(m, 2)`` (dot coordinates) to ``ink`` where it
        outranks what is there; points outside the grid are ignored."""
        array = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if array.size == 0 or self.dots.size == 0:
            return
        x = np.rint(array[:, 0]).astype(np.int64)
        y = np.rint(array[:, 1]).astype(np.int64)
        inside = (x >= 0) & (x < self.dots_wide) & (y >= 0) & (y < self.dots_high)
        x, y = x[inside], y[inside]
        # every point of one call carries the same ink: a repeated dot gets the same value
        self.dots[y, x] = np.maximum(self.dots[y, x], np.uint8(ink))

    @property
    def sample_limit(self) -> float:
        """The speed cap of ``sample_each`` for this grid: a segment far outside it is
        sampled no finer than one that crosses it a few times."""
        return 4.0 * (self.dots_wide + self.dots_high) + 8.0

    def draw_curves(self, curves: Sequence[FloatArray], ink: Ink) -> None:
        """Draw piecewise cubic curves given in dot coordinates, dashed or heavy as the ink
        says (``INK_DASHES``, ``HEAVY_INKS``)."""
        self.draw_samples(sample_each(curves, limit=self.sample_limit), ink)

    def draw_samples(self, samples: Sequence[FloatArray], ink: Ink) -> None:
        """Draw curves given by their samples (dot coordinates, each ``(m, 2)``), each
        dashed from its start or heavy as the ink says."""
        parts = [part for part in samples if len(part)]
        if not parts:
            return
        points = np.concatenate(parts)
        dashes = INK_DASHES.get(ink)
        if dashes is not None:
            drawn, skipped = dashes
            lengths = np.array([len(part) for part in parts])
            starts = np.repeat(np.cumsum(lengths) - lengths, lengths)
            along = np.arange(len(points)) - starts
            points = points[along % (drawn + skipped) < drawn]
        self.plot(points, ink)
        if ink in HEAVY_INKS:
            self.plot(points + np.array([1.0, 0.0]), ink)
            self.plot(points + np.array([0.0, 1.0]), ink)

    def draw_cross(self, centre: tuple[float, float], ink: Ink, arm: int = 3) -> None:
        """A small ``+`` mark of ``arm`` dots each way around a dot-coordinate point."""
        offsets = np.arange(-arm, arm + 1, dtype=np.float64)
        zeros = np.zeros_like(offsets)
        cx, cy = centre
        self.plot(np.stack((cx + offsets, cy + zeros), axis=1), ink)
        self.plot(np.stack((cx + zeros, cy + offsets), axis=1), ink)

    def cells(self) -> tuple[npt.NDArray[np.uint32], npt.NDArray[np.uint8]]:
        """The characters (code points) and inks of the cells, both of shape
        ``(rows, columns)``.

        A cell's character has a dot for every inked dot; a cell without one is a plain
        space (terminals draw U+2800 as a blank anyway, and a space copies and pastes
        cleanly). Its ink is the highest of its dots'.
        """
        patterns = np.zeros((self.rows, self.columns), dtype=np.uint8)
        inks = np.zeros((self.rows, self.columns), dtype=np.uint8)
        if self.dots.size:
            for row in range(DOTS_Y):
                for column in range(DOTS_X):
                    dots = self.dots[row::DOTS_Y, column::DOTS_X]
                    patterns |= np.where(dots > 0, DOT_BITS[row, column], 0).astype(np.uint8)
                    np.maximum(inks, dots, out=inks)
        codes = np.where(patterns > 0, BRAILLE_BASE + patterns.astype(np.uint32),
                         ord(" ")).astype(np.uint32)
        return codes, inks

    def lines(self) -> list[list[tuple[str, Ink]]]:
        """Each row as runs of ``(text, ink)`` with one ink per run, as few as can be: a
        blank cell shows no ink, so it joins the run before it."""
        return runs_of(*self.cells())


def carried_inks(inks: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """The ink each cell is written in, shape ``(rows, columns)`` like ``inks``: its own,
    or for a blank cell the ink of the nearest inked cell before it in the row, or for the
    blanks that start a row the ink of its first inked cell (``EMPTY`` in a blank row)."""
    if inks.size == 0:
        return inks
    columns = np.arange(inks.shape[1])[None, :]
    last_inked = np.maximum.accumulate(np.where(inks > 0, columns, 0), axis=1)
    carried = np.take_along_axis(inks, last_inked, axis=1)
    # only the blanks before a row's first inked cell are still EMPTY
    first_ink = inks[np.arange(inks.shape[0]), np.argmax(inks > 0, axis=1)]
    return np.where(carried == 0, first_ink[:, None], carried).astype(np.uint8)


def runs_of(codes: npt.NDArray[np.uint32],
            inks: npt.NDArray[np.uint8]) -> list[list[tuple[str, Ink]]]:
    """The rows of cells (code points and inks, shape ``(rows, columns)``) as runs of
    ``(text, ink)``, blanks carried into the ink before them (``carried_inks``)."""
    rows, columns = inks.shape if inks.ndim == 2 else (0, 0)
    if not columns:
        return [[] for _ in range(rows)]
    written = carried_inks(inks)
    text = np.ascontiguousarray(codes, dtype="<u4").tobytes().decode("utf-32-le")
    starts = np.ones((rows, columns), dtype=bool)
    starts[:, 1:] = written[:, 1:] != written[:, :-1]
    start_rows, start_columns = np.nonzero(starts)
    start_inks = written[start_rows, start_columns]
    lines: list[list[tuple[str, Ink]]] = [[] for _ in range(rows)]
    count = len(start_rows)
    for index, (row, column, ink) in enumerate(zip(start_rows.tolist(),
                                                   start_columns.tolist(),
                                                   start_inks.tolist(), strict=True)):
        end = (start_columns[index + 1]
               if index + 1 < count and start_rows[index + 1] == row else columns)
        base = row * columns
        lines[row].append((text[base + column:base + int(end)], Ink(ink)))
    return lines


@dataclass(frozen=True, eq=False)
class Stroke:
    """A curve to draw: control points ``(3n+1, 2)`` in canvas units, and its ink."""

    points: FloatArray
    ink: Ink


@dataclass(frozen=True, eq=False)
class Picture:
    """What the canvas shows.

    Attributes:
        strokes: the curves, any order (inks decide what shows on top).
        bounds: the canvas area to fit, ``(x0, y0, x1, y1)``.
        pivots: points marked with a cross (canvas units).
        message: text shown centred instead of a drawing when there is nothing to draw
            (``"matching…"``).
        pivot_ink: the ink of the pivot crosses.
        focus: the canvas point a zoom centres on (the middle of the selected strokes), or
            ``None`` to zoom about the middle of the view.
        frame: the frame of the span this picture shows (playback), which a pixel preview
            paints as the export does; ``None`` for the light table and a key.
        neighbours: the onion skin's frames, each with its ink (``ONION_BEFORE``,
            ``ONION_AFTER``).
        layer: the layer the onion skin shows.
        guides: whether the frame's guidelines are painted.
    """

    strokes: tuple[Stroke, ...] = ()
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 1.0)
    pivots: tuple[tuple[float, float], ...] = ()
    message: str = ""
    pivot_ink: Ink = Ink.PIVOT
    focus: tuple[float, float] | None = None
    frame: Frame | None = None
    neighbours: tuple[tuple[Frame, Ink], ...] = ()
    layer: str = ""
    guides: bool = False


def same_drawing(first: Picture, second: Picture) -> bool:
    """Whether two pictures draw the same: the same curve arrays (the very objects) in the
    same inks, bounds, pivots and message. A picture rebuilt from the same cached curves
    (a cursor event that selects the row already selected) is not drawn again."""
    if first is second:
        return True
    if (first.bounds != second.bounds or first.pivots != second.pivots
            or first.message != second.message or first.pivot_ink != second.pivot_ink
            or first.focus != second.focus or len(first.strokes) != len(second.strokes)
            or first.frame is not second.frame or first.guides != second.guides
            or len(first.neighbours) != len(second.neighbours)
            or any(a[0] is not b[0] for a, b in zip(first.neighbours, second.neighbours,
                                                     strict=True))):
        return False
    return all(a.points is b.points and a.ink == b.ink
               for a, b in zip(first.strokes, second.strokes, strict=True))


def rasterise(picture: Picture, columns: int, rows: int, view: View | None = None,
              cache: SampleCache | None = None) -> tuple[BrailleRaster, Viewport]:
    """Draw a picture into a raster of ``columns × rows`` cells, zoomed and panned by
    ``view`` (fitted when ``None``), the curves' samples taken from ``cache`` when it has
    them."""
    raster = BrailleRaster(columns, rows)
    viewport = Viewport.fit(picture.bounds, raster.dots_wide, raster.dots_high)
    if view is not None:
        viewport = viewport.zoomed(view)
    by_ink: dict[Ink, list[FloatArray]] = {}
    for stroke in picture.strokes:
        by_ink.setdefault(stroke.ink, []).append(stroke.points)
    limit = raster.sample_limit
    for ink, curves in sorted(by_ink.items()):
        raster.draw_samples(
            cache.samples(curves, viewport, limit) if cache is not None
            else sample_each([viewport.to_dots(points) for points in curves], limit=limit),
            ink)
    for pivot in picture.pivots:
        dot = viewport.to_dots(np.array(pivot))
        raster.draw_cross((float(dot[0]), float(dot[1])), picture.pivot_ink)
    return raster, viewport


class BrailleCanvas(Widget):
    """A widget showing a ``Picture`` in braille, redrawn when the picture, the view or the
    size changes; only the cells that changed are sent to the terminal."""

    DEFAULT_CSS = """
    BrailleCanvas {
        width: 1fr;
        height: 1fr;
    }
    """

    # repainted by ``watch_picture``, line by line
    picture: reactive[Picture] = reactive(Picture, layout=False, repaint=False,
                                          always_update=True)

    def __init__(self, *, name: str | None = None, id: str | None = None,
                 classes: str | None = None) -> None:
        super().__init__(name=name, id=id, classes=classes)
        self._strips: list[Strip] = []
        self._cells: tuple[npt.NDArray[np.uint32], npt.NDArray[np.uint8]] | None = None
        self._styles: tuple[tuple[Style, str | None], dict[Ink, Style]] | None = None
        self._drawn_for: tuple[int, Size, View] | None = None
        # counts the pictures that draw something new (``same_drawing``)
        self._version = 0
        self._samples = SampleCache()
        self.view = View()
        self.viewport: Viewport | None = None
        self.fitted_viewport: Viewport | None = None

    def watch_picture(self, previous: Picture, picture: Picture) -> None:
        if self._strips and same_drawing(previous, picture):
            return
        self._version += 1
        self.repaint_changes()

    def set_view(self, view: View) -> None:
        """Zoom and pan the drawing."""
        if view != self.view:
            self.view = view
            self.repaint_changes()

    def repaint_changes(self) -> None:
        """Redraw, and ask the terminal to repaint only the cells that changed."""
        previous, previous_cells = self._strips, self._cells
        self._drawn_for = None
        size = self.content_size
        if not previous or not size.width or not size.height:
            self.refresh()
            return
        self._rebuild()
        cells = self._cells
        if (len(self._strips) != len(previous) or cells is None or previous_cells is None
                or cells[1].shape != previous_cells[1].shape):
            self.refresh()
            return
        # a cell changed when its character or its ink did (a blank looks the same in any
        # ink); a line is repainted from its start to its last change
        changed = (cells[0] != previous_cells[0]) | (cells[1] != previous_cells[1])
        rows = np.flatnonzero(changed.any(axis=1))
        if not len(rows):
            return
        # the last changed cell of each changed line: one refresh for them all
        lasts = changed.shape[1] - np.argmax(changed[rows, ::-1], axis=1)
        self.refresh(*(Region(0, y, last, 1)
                       for y, last in zip(rows.tolist(), lasts.tolist(), strict=True)))

    def _rebuild(self) -> None:
        size = self.content_size
        key = (self._version, size, self.view)
        if self._drawn_for == key:
            return
        self._drawn_for = key
        base = self.rich_style
        width, height = size.width, size.height
        if self.picture.message:
            self.viewport = self.fitted_viewport = None
            self._strips = self._message_strips(self.picture.message, width, height, base)
            self._cells = None
            return
        raster, self.viewport = rasterise(self.picture, width, height, self.view,
                                          self._samples)
        self.fitted_viewport = Viewport.fit(self.picture.bounds, raster.dots_wide,
                                            raster.dots_high)
        characters, inks = raster.cells()
        self._cells = (characters, inks)
        styles = self._ink_styles(base)
        self._strips = [Strip([Segment(text, styles[ink]) for text, ink in runs], width)
                        for runs in runs_of(characters, inks)]

    def _ink_styles(self, base: Style) -> dict[Ink, Style]:
        """The style of each ink over the widget's own (made once per style and colour
        system)."""
        color_system = self.app.console.color_system
        if self._styles is None or self._styles[0] != (base, color_system):
            styles = {ink: base + Style(color=colour,
                                        reverse=True if ink in REVERSE_INKS else None)
                      for ink, colour in ink_colours(color_system).items()}
            styles[Ink.EMPTY] = base
            self._styles = ((base, color_system), styles)
        return self._styles[1]

    @staticmethod
    def _message_strips(message: str, width: int, height: int, base: Style) -> list[Strip]:
        blank = Strip([Segment(" " * width, base)], width)
        strips = [blank] * height
        if message and height:
            text = message[:width].center(width)
            strips = list(strips)
            strips[height // 2] = Strip([Segment(text, base + Style(dim=True))], width)
        return strips

    def canvas_point_at(self, x: int, y: int) -> tuple[float, float] | None:
        """The drawing point (canvas units) at the centre of content cell ``(x, y)``, by the
        transform the shown picture was drawn with; ``None`` when no drawing is shown."""
        if self.content_size.width and self.content_size.height:
            self._rebuild()
        viewport = self.viewport
        if viewport is None or self.picture.message:
            return None
        point = viewport.to_canvas((x * DOTS_X + (DOTS_X - 1) / 2,
                                    y * DOTS_Y + (DOTS_Y - 1) / 2))
        return float(point[0]), float(point[1])

    def render_line(self, y: int) -> Strip:
        self._rebuild()
        if 0 <= y < len(self._strips):
            return self._strips[y]
        return Strip.blank(self.content_size.width, self.rich_style)

    def on_resize(self) -> None:
        self._drawn_for = None
        self.refresh()
