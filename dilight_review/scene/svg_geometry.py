"""Everything an SVG draws becomes cubic Bézier segments (part of the SVG reader,
``scene.svg``): path data's segments, elliptical arcs in pieces of at most 90°, circles,
ellipses and rounded rectangles as quarter arcs."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

_CIRCLE_ARC_PIECES_PER_TURN = 4
"""Arcs are cut into pieces of at most 90° before each piece becomes one cubic."""
_QUARTER_ARC_HANDLE = 4.0 / 3.0 * math.tan(math.pi / 8.0)
"""Handle length, relative to the radius, of the cubic closest to a quarter circle."""


@dataclass(frozen=True)
class Subpath:
    points: FloatArray
    closed: bool


def point_xy(point: Any) -> tuple[float, float]:
    """``(x, y)`` of an svgelements point.

    Raises:
        ValueError: when the point lacks a coordinate.
    """
    if point is None or point.x is None or point.y is None:
        raise ValueError("incomplete point")
    return float(point.x), float(point.y)




class SubpathBuilder:
    """Collects subpaths as control points ``p0, (c1, c2, p3)*`` of consecutive cubics.

    A subpath with no drawing command (a lone move-to) is dropped; one whose drawing commands
    add no segment (``M x y Z``, a zero-length arc) is kept as one degenerate segment of four
    equal points.
    """

    def __init__(self) -> None:
        self.subpaths: list[Subpath] = []
        self.points: list[tuple[float, float]] | None = None
        self.drawn = False

    @property
    def current(self) -> tuple[float, float]:
        assert self.points is not None
        return self.points[-1]

    def move(self, point: tuple[float, float]) -> None:
        self.finish()
        self.points = [point]
        self.drawn = False

    def start_at(self, point: tuple[float, float]) -> None:
        """Begin a subpath at ``point`` when drawing resumes without a move-to."""
        if self.points is None:
            self.points = [point]
            self.drawn = False

    def cubic(self, control1: tuple[float, float], control2: tuple[float, float],
              end: tuple[float, float]) -> None:
        assert self.points is not None
        self.points += [control1, control2, end]
        self.drawn = True

    def line(self, end: tuple[float, float]) -> None:
        """A straight segment, elevated exactly: inner points at 1/3 and 2/3."""
        x0, y0 = self.current
        x1, y1 = end
        self.cubic((x0 + (x1 - x0) / 3.0, y0 + (y1 - y0) / 3.0),
                   (x0 + 2.0 * (x1 - x0) / 3.0, y0 + 2.0 * (y1 - y0) / 3.0), end)

    def quadratic(self, control: tuple[float, float], end: tuple[float, float]) -> None:
        """A quadratic segment, elevated exactly: ``c1 = p0 + 2/3 (q − p0)``, ``c2 = p2 +
        2/3 (q − p2)``."""
        x0, y0 = self.current
        qx, qy = control
        x2, y2 = end
        self.cubic((x0 + 2.0 * (qx - x0) / 3.0, y0 + 2.0 * (qy - y0) / 3.0),
                   (x2 + 2.0 * (qx - x2) / 3.0, y2 + 2.0 * (qy - y2) / 3.0), end)

    def mark_drawn(self) -> None:
        self.drawn = True

    def close(self) -> None:
        """Close the subpath: a straight segment back to its start unless already there."""
        assert self.points is not None
        start = self.points[0]
        if self.current != start:
            self.line(start)
        self.drawn = True
        self.finish(closed=True)

    def finish(self, closed: bool = False) -> None:
        if self.points is not None and self.drawn:
            points = self.points if len(self.points) > 1 else self.points * 4
            self.subpaths.append(Subpath(np.array(points, dtype=np.float64), closed))
        self.points = None
        self.drawn = False


def add_arc(builder: SubpathBuilder, arc: Any, end: tuple[float, float]) -> None:
    """An elliptical arc as cubics of at most 90° each (SVG's out-of-range radii rules are
    applied by svgelements); a zero radius is a straight line, equal end points omit it."""
    start = builder.current
    if start == end:
        builder.mark_drawn()
        return
    rx, ry = float(arc.rx), float(arc.ry)
    sweep = float(arc.sweep)
    centre_x, centre_y = point_xy(arc.center)
    rotation = float(arc.get_rotation())
    start_t = float(arc.get_start_t())
    if not (rx > 0 and ry > 0 and sweep != 0
            and all(math.isfinite(value) for value in (rx, ry, sweep, rotation, start_t))):
        builder.line(end)
        return
    cos_r, sin_r = math.cos(rotation), math.sin(rotation)
    pieces = max(1, math.ceil(abs(sweep) / (2.0 * math.pi / _CIRCLE_ARC_PIECES_PER_TURN) - 1e-9))
    step = sweep / pieces
    handle = 4.0 / 3.0 * math.tan(step / 4.0)

    def point(t: float) -> tuple[float, float]:
        x, y = rx * math.cos(t), ry * math.sin(t)
        return centre_x + x * cos_r - y * sin_r, centre_y + x * sin_r + y * cos_r

    def tangent(t: float) -> tuple[float, float]:
        x, y = -rx * math.sin(t), ry * math.cos(t)
        return x * cos_r - y * sin_r, x * sin_r + y * cos_r

    for piece in range(pieces):
        t0 = start_t + step * piece
        t1 = start_t + step * (piece + 1)
        p0 = builder.current
        p3 = end if piece == pieces - 1 else point(t1)
        d0, d1 = tangent(t0), tangent(t1)
        builder.cubic((p0[0] + handle * d0[0], p0[1] + handle * d0[1]),
                      (p3[0] - handle * d1[0], p3[1] - handle * d1[1]), p3)


def _quarter(builder: SubpathBuilder, corner: tuple[float, float],
             end: tuple[float, float]) -> None:
    """A quarter ellipse from the current point to ``end`` whose tangents meet at ``corner``."""
    x0, y0 = builder.current
    k = _QUARTER_ARC_HANDLE
    builder.cubic((x0 + k * (corner[0] - x0), y0 + k * (corner[1] - y0)),
                  (end[0] + k * (corner[0] - end[0]), end[1] + k * (corner[1] - end[1])), end)


def add_ellipse(builder: SubpathBuilder, cx: float, cy: float, rx: float, ry: float) -> None:
    """Four quarter arcs from ``(cx + rx, cy)`` in the direction of increasing angle."""
    builder.move((cx + rx, cy))
    _quarter(builder, (cx + rx, cy + ry), (cx, cy + ry))
    _quarter(builder, (cx - rx, cy + ry), (cx - rx, cy))
    _quarter(builder, (cx - rx, cy - ry), (cx, cy - ry))
    _quarter(builder, (cx + rx, cy - ry), (cx + rx, cy))
    builder.close()


def add_rounded_rectangle(builder: SubpathBuilder, x: float, y: float, w: float, h: float,
                       rx: float, ry: float) -> None:
    """SVG 2's equivalent path of ``<rect>``: clockwise from the top edge, quarter-ellipse
    corners when both radii are positive; zero-length edges are left out."""
    if rx <= 0 or ry <= 0:
        builder.move((x, y))
        builder.line((x + w, y))
        builder.line((x + w, y + h))
        builder.line((x, y + h))
        builder.close()
        return
    right, bottom = x + w, y + h
    builder.move((x + rx, y))
    if right - rx != x + rx:
        builder.line((right - rx, y))
    _quarter(builder, (right, y), (right, y + ry))
    if bottom - ry != y + ry:
        builder.line((right, bottom - ry))
    _quarter(builder, (right, bottom), (right - rx, bottom))
    if right - rx != x + rx:
        builder.line((x + rx, bottom))
    _quarter(builder, (x, bottom), (x, bottom - ry))
    if bottom - ry != y + ry:
        builder.line((x, y + ry))
    _quarter(builder, (x, y), (x + rx, y))
    builder.close()
