"""The scene model: immutable values that every other part of DiLight Review reads.

A scene is an ordered list of key frames. Each key holds, for every layer it draws, the
layer's guidelines, its final-art curves, its filled regions, its pivot (centre of rotation)
and its z index. Layers are identified by their path in the hierarchy (``"arm/forearm"``);
layers with the same path in two keys are the same layer.

Coordinates are SVG user units of the canvas (y pointing down). Curves are piecewise cubic
Bézier curves: ``n`` segments stored as ``3n + 1`` control points, segment ``k`` being
``points[3k : 3k + 4]`` (the paper's section 3).

Everything here is frozen; an edit builds a new value (``dataclasses.replace``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
FillRule = Literal["nonzero", "evenodd"]
LineCap = Literal["butt", "round", "square"]
LineJoin = Literal["miter", "round", "bevel"]
LINE_CAPS: tuple[LineCap, ...] = ("butt", "round", "square")
LINE_JOINS: tuple[LineJoin, ...] = ("miter", "round", "bevel")
DEFAULT_MITER_LIMIT = 4.0
"""SVG's initial ``stroke-miterlimit``: a miter longer than 4 stroke widths is bevelled."""

DEFAULT_FPS = 24.0


def frozen_points(points: npt.ArrayLike) -> FloatArray:
    """Return ``points`` as a read-only C-contiguous float64 array of shape ``(3n+1, 2)``.

    Raises:
        ValueError: when the shape is not ``(3n+1, 2)`` with ``n >= 0`` or a value is not finite.
    """
    array = np.array(points, dtype=np.float64, copy=True).reshape(-1, 2) if np.size(
        points
    ) else np.zeros((0, 2))
    if array.shape[0] == 0 or (array.shape[0] - 1) % 3 != 0:
        raise ValueError(f"a curve needs 3n+1 control points, got {array.shape[0]}")
    if not np.all(np.isfinite(array)):
        raise ValueError("a curve has a control point that is not a finite number")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Curve:
    """One stroke: a piecewise cubic Bézier curve.

    Attributes:
        id: the curve's id (docs/format.md): the element id, ``id.k`` for subpath ``k``, or a
            generated id. For people and fixes only; matching never looks at it.
        points: control points, float64 array of shape ``(3n+1, 2)`` in canvas units.
        stroke: stroke colour ``"#rrggbb"``, or ``None`` when the curve is not painted as a
            stroke (the contour of a fill-only region).
        stroke_width: stroke width in canvas units.
        opacity: stroke opacity in [0, 1] (element opacity times stroke-opacity).
        closed: whether the last control point joins the first (a closed subpath).
        linecap: ``"butt"``, ``"round"`` or ``"square"`` (SVG ``stroke-linecap``).
        linejoin: ``"miter"``, ``"round"`` or ``"bevel"`` (SVG ``stroke-linejoin``).
        miterlimit: SVG ``stroke-miterlimit`` (≥ 1): a miter join longer than this many
            stroke widths is bevelled.
        element: the id of what the curve is composited with: the element that drew it
            (shared by every subpath of the element and by its region), or the outermost group
            of its layer drawn with an opacity below 1 that holds it (shared by every fill and
            stroke in that group); ``""``: the curve's own id.
        element_opacity: the ``opacity`` of that element or group times its ancestors' (in
            [0, 1]), the part of ``opacity`` that applies to everything composited with the
            curve painted together (as SVG composites a group), not to each separately.
        label: the name the drawing program gave the element (Inkscape's or Krita's label,
            Affinity's name, ``data-name``), when it is not its id; ``""`` otherwise. For
            people (search, display) only, like the id.
    """

    id: str
    points: FloatArray
    stroke: str | None = "#000000"
    stroke_width: float = 1.0
    opacity: float = 1.0
    closed: bool = False
    linecap: LineCap = "round"
    linejoin: LineJoin = "round"
    miterlimit: float = DEFAULT_MITER_LIMIT
    element: str = ""
    element_opacity: float = 1.0
    label: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", frozen_points(self.points))

    @property
    def segment_count(self) -> int:
        """Number of cubic segments ``n`` (``points`` has ``3n + 1`` rows)."""
        return (self.points.shape[0] - 1) // 3

    def with_points(self, points: npt.ArrayLike) -> Curve:
        """A copy of this curve with other control points (same id and style)."""
        return Curve(self.id, frozen_points(points), self.stroke, self.stroke_width,
                     self.opacity, self.closed, self.linecap, self.linejoin, self.miterlimit,
                     self.element, self.element_opacity, self.label)

    @property
    def element_id(self) -> str:
        """The id of the element that drew the curve (``element``, else the curve's id)."""
        return self.element or self.id

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Curve):
            return NotImplemented
        return (
            self.id == other.id
            and self.stroke == other.stroke
            and self.stroke_width == other.stroke_width
            and self.opacity == other.opacity
            and self.closed == other.closed
            and self.linecap == other.linecap
            and self.linejoin == other.linejoin
            and self.miterlimit == other.miterlimit
            and self.element == other.element
            and self.element_opacity == other.element_opacity
            and self.points.shape == other.points.shape
            and bool(np.array_equal(self.points, other.points))
        )

    def __hash__(self) -> int:
        return hash((self.id, self.points.shape, self.points.tobytes()))


@dataclass(frozen=True)
class Region:
    """A filled area bounded by final-art curves (the paper's section 5.2).

    The contour is read in order: a closed curve is a loop of its own; a run of consecutive
    open curves is chained into one loop, with straight segments bridging any gaps and
    closing it.

    Attributes:
        id: the region's id (the id of the filled element it came from).
        contour: ids of the curves of the same layer and key that bound it, in order.
        fill: fill colour ``"#rrggbb"``.
        opacity: fill opacity in [0, 1] (element opacity times fill-opacity).
        fill_rule: ``"nonzero"`` or ``"evenodd"``.
        element_opacity: the part of ``opacity`` shared with the element's strokes and the
            rest of its group (see ``Curve.element_opacity``).
        element: the id of what the region is composited with (see ``Curve.element``;
            ``""``: the region's own id, the id of its element).
    """

    id: str
    contour: tuple[str, ...]
    fill: str = "#808080"
    opacity: float = 1.0
    fill_rule: FillRule = "nonzero"
    element_opacity: float = 1.0
    element: str = ""

    @property
    def element_id(self) -> str:
        """The id of what the region is composited with (``element``, else its own id)."""
        return self.element or self.id


@dataclass(frozen=True)
class Layer:
    """A layer of the scene, the same across all keys.

    Attributes:
        path: the layer's path in the hierarchy, names joined by ``/`` (``"arm/forearm"``).
        name: the last part of the path, as the artist named it.
        parent: the parent layer's path, or ``None`` for a top-level layer.
        hidden: true when the layer is hidden in every key that has it.
    """

    path: str
    name: str
    parent: str | None = None
    hidden: bool = False


@dataclass(frozen=True)
class LayerKey:
    """What one layer draws in one key frame.

    Attributes:
        guides: the guidelines (rough construction strokes), in document order.
        curves: the final-art curves, in document order (paint order of the strokes).
        regions: the filled regions, in document order (painted below the strokes).
        pivot: the centre of rotation ``(x, y)`` in canvas units, or ``None`` when the
            drawing gives none.
        z: the layer's z index in this key; layers paint in ascending z.
        hidden: whether the layer is hidden in this key (kept, flagged).
    """

    guides: tuple[Curve, ...] = ()
    curves: tuple[Curve, ...] = ()
    regions: tuple[Region, ...] = ()
    pivot: tuple[float, float] | None = None
    z: float = 0.0
    hidden: bool = False

    def curve(self, curve_id: str) -> Curve:
        """The final-art curve with this id.

        Raises:
            KeyError: when no final-art curve has that id.
        """
        for curve in self.curves:
            if curve.id == curve_id:
                return curve
        raise KeyError(curve_id)


@dataclass(frozen=True)
class Key:
    """A key frame.

    Attributes:
        frame: the frame number in the shot (from the file name's last run of digits).
        source: the file the key was read from (as given), for messages.
        layers: what each layer draws in this key, by layer path, in document order.
    """

    frame: int
    source: str = ""
    layers: Mapping[str, LayerKey] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "layers", MappingProxyType(dict(self.layers)))

    def layer(self, path: str) -> LayerKey:
        """What layer ``path`` draws in this key; an empty ``LayerKey`` when it is absent."""
        return self.layers.get(path, EMPTY_LAYER_KEY)


EMPTY_LAYER_KEY = LayerKey()


@dataclass(frozen=True)
class Scene:
    """A shot: a canvas, a frame rate, the layers and the key frames in frame order.

    Attributes:
        width: canvas width in user units (pixels at scale 1).
        height: canvas height in user units.
        fps: frames per second of playback.
        layers: every layer of every key, parents before children, in document order.
        keys: the key frames, sorted by frame number, frame numbers unique.
        warnings: what loading had to guess or found suspicious, one line each (a canvas
            guessed, keys that share no layer, a layer missing in some keys, sizes that depend
            on a resolution). Not part of the scene's value: equal scenes may differ in it.
    """

    width: float
    height: float
    fps: float = DEFAULT_FPS
    layers: tuple[Layer, ...] = ()
    keys: tuple[Key, ...] = ()
    warnings: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        frames = [key.frame for key in self.keys]
        if frames != sorted(frames) or len(set(frames)) != len(frames):
            raise ValueError(f"key frames must be in increasing frame order, got {frames}")

    def layer(self, path: str) -> Layer:
        """The layer with this path.

        Raises:
            KeyError: when the scene has no such layer.
        """
        for layer in self.layers:
            if layer.path == path:
                return layer
        raise KeyError(path)

    def children(self, path: str | None) -> tuple[Layer, ...]:
        """The direct sub-layers of ``path`` (top-level layers for ``None``)."""
        return tuple(layer for layer in self.layers if layer.parent == path)

    @property
    def pairs(self) -> tuple[tuple[int, int], ...]:
        """Consecutive key pairs as key indices: ``((0, 1), (1, 2), ...)``."""
        return tuple((k, k + 1) for k in range(len(self.keys) - 1))

    @property
    def first_frame(self) -> int:
        """Frame number of the first key (0 for a scene without keys)."""
        return self.keys[0].frame if self.keys else 0

    @property
    def last_frame(self) -> int:
        """Frame number of the last key (0 for a scene without keys)."""
        return self.keys[-1].frame if self.keys else 0
