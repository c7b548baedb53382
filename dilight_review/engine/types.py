"""Values the engine hands to its callers: transforms, correspondences and frames.

These are the contract between the correspondence engine, the inbetweening engine, the
exporter and the reviewer. All are frozen; arrays are float64 in canvas units.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal, TypeVar

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
MatchSource = Literal["auto", "forced"]
PointMap = Callable[[FloatArray], FloatArray]
Instance = TypeVar("Instance")


def fillable(cls: type) -> bool:
    """Whether instances of a dataclass can be made by :func:`filled`: it has no
    ``__post_init__`` and no slots."""
    return not hasattr(cls, "__post_init__") and not hasattr(cls, "__slots__")


#: :func:`fillable` of each class :func:`filled` has made.
_FILLABLE: dict[type, bool] = {}


def filled(cls: type[Instance], fields: dict[str, object]) -> Instance:
    """``cls(**fields)`` for a dataclass given every field, made by setting ``fields`` as
    the new instance's ``__dict__`` (a frozen dataclass's ``__init__`` sets each field
    through ``object.__setattr__``, several times slower); through the constructor when
    the class is not :func:`fillable`. ``fields`` is taken over, not copied."""
    can_fill = _FILLABLE.get(cls)
    if can_fill is None:
        can_fill = _FILLABLE.setdefault(cls, fillable(cls))
    if not can_fill:
        return cls(**fields)
    instance: Instance = object.__new__(cls)
    object.__setattr__(instance, "__dict__", fields)
    return instance


@dataclass(frozen=True)
class Similarity:
    """A similarity transform ``p ↦ s·R(θ)·p + t`` of the plane.

    Attributes:
        scale: the scale factor ``s`` (> 0).
        angle: the rotation ``θ`` in radians (counter-clockwise in a y-up frame; with SVG's
            y-down axis it turns clockwise on screen).
        tx: the x translation in canvas units.
        ty: the y translation in canvas units.
    """

    scale: float = 1.0
    angle: float = 0.0
    tx: float = 0.0
    ty: float = 0.0

    @property
    def matrix(self) -> FloatArray:
        """The 3×3 homogeneous matrix, shape ``(3, 3)``."""
        c, s = self.scale * math.cos(self.angle), self.scale * math.sin(self.angle)
        return np.array([[c, -s, self.tx], [s, c, self.ty], [0.0, 0.0, 1.0]])

    def apply(self, points: npt.ArrayLike) -> FloatArray:
        """Transform points of shape ``(..., 2)``; returns the same shape."""
        array = np.asarray(points, dtype=np.float64)
        c, s = self.scale * math.cos(self.angle), self.scale * math.sin(self.angle)
        if array.shape == (2,):  # one point (a pivot): the same arithmetic on floats
            px, py = float(array[0]), float(array[1])
            return np.array([c * px - s * py + self.tx, s * px + c * py + self.ty])
        x, y = array[..., 0], array[..., 1]
        return np.stack((c * x - s * y + self.tx, s * x + c * y + self.ty), axis=-1)

    def inverse(self) -> Similarity:
        """The inverse transform."""
        inverse_scale = 1.0 / self.scale
        c, s = math.cos(-self.angle), math.sin(-self.angle)
        tx = -inverse_scale * (c * self.tx - s * self.ty)
        ty = -inverse_scale * (s * self.tx + c * self.ty)
        return Similarity(inverse_scale, -self.angle, tx, ty)

    def compose(self, first: Similarity) -> Similarity:
        """``self ∘ first``: apply ``first``, then ``self``."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        tx = self.scale * (c * first.tx - s * first.ty) + self.tx
        ty = self.scale * (s * first.tx + c * first.ty) + self.ty
        return Similarity(self.scale * first.scale, self.angle + first.angle, tx, ty)

    @property
    def angle_deg(self) -> float:
        """The rotation in degrees, in (−180, 180]."""
        degrees = math.degrees(self.angle) % 360.0
        return degrees - 360.0 if degrees > 180.0 else degrees


IDENTITY = Similarity()


@dataclass(frozen=True)
class Match:
    """A pair of corresponding curves of one layer between key i (``a``) and key j (``b``).

    Attributes:
        a: the curve id in key i.
        b: the curve id in key j.
        distance: the curve distance of Eq. (1) between ``a`` warped by M∘A and ``b``, canvas
            units.
        confidence: in [0, 1]; for the final art, the calibrated share of such matches
            that are right (``docs/confidence.md``), low when another partner is about as
            close or the partner's length or shape differs; 1 for a forced match. Reviewers
            go through the lowest first.
        reversed: true when ``b`` runs the other way (dfw > dbw): interpolation reverses it.
        source: ``"auto"`` (found by the matcher) or ``"forced"`` (a user's fix, including
            an automatic match the user locked).
    """

    a: str
    b: str
    distance: float
    confidence: float = 1.0
    reversed: bool = False
    source: MatchSource = "auto"


RunKind = Literal["split", "merge"]


@dataclass(frozen=True)
class RunMatch:
    """One stroke of one key matched to a run of strokes of the other, drawn end to end.

    ``"split"``: one stroke of key i (``a``, one id) is drawn as the strokes ``b`` in key j;
    ``"merge"``: the strokes ``a`` of key i are drawn as one stroke ``b`` in key j. The
    members (the side with several ids) are listed in order along the single stroke; member
    ``k`` becomes the piece of the single stroke between arc-length fractions
    ``cuts[k - 1]`` and ``cuts[k]`` (0 and 1 at the ends).

    Attributes:
        kind: ``"split"`` or ``"merge"``.
        a: the curve ids in key i (one for a split).
        b: the curve ids in key j (one for a merge).
        distance: Eq. (1) between the single stroke and the members joined end to end, key
            i's side carried by M∘A∘A_p, canvas units.
        cuts: arc-length fractions of the single stroke in (0, 1), increasing, one fewer
            than the members: where it is cut into the members' pieces.
        reversed: per member, true when it runs against the single stroke.
    """

    kind: RunKind
    a: tuple[str, ...]
    b: tuple[str, ...]
    distance: float
    cuts: tuple[float, ...]
    reversed: tuple[bool, ...]

    @property
    def single(self) -> str:
        """The id of the single stroke."""
        return self.a[0] if self.kind == "split" else self.b[0]

    @property
    def members(self) -> tuple[str, ...]:
        """The ids of the run's strokes, in order along the single stroke."""
        return self.b if self.kind == "split" else self.a


@dataclass(frozen=True)
class RegionMatch:
    """A pair of corresponding regions (section 5.2), ids in key i and key j."""

    a: str
    b: str
    distance: float = 0.0


@dataclass(frozen=True)
class ArticulatedGroup:
    """Matched strokes of one layer that move together on a motion of their own (a leg, an
    arm drawn with the body; ``engine.articulation``).

    Attributes:
        members: ids of the member curves in key i (each matched).
        partners: ids of their partners in key j, in the same order.
        similarity: the group's own similarity ``G``: key i's space after the parent's
            similarity to key j's (as the layer's ``A``).
        centre: the centre the group turns and scales about, in key j's space, canvas
            units.
        attached: true when the group hangs from the layer's motion or from another group
            (``parent``): its centre is the joint, the fixed point of its motion relative
            to what it hangs from (``G∘A⁻¹``, or ``G∘P⁻¹`` with ``P`` the parent group's
            similarity); false when it moves on its own about the fixed point of ``G``
            (no stroke of the layer follows ``A`` and the group is the root of the others).
        cost: the members' summed residual after ``G`` (mean distance of corresponding
            samples per pair), canvas units.
        layer_cost: the same after the layer's ``A``.
        parent: the index, among the layer's groups, of the group this one hangs from
            (groups are listed parents first); ``None`` when it hangs from the layer's
            motion (``attached``) or from nothing.
    """

    members: tuple[str, ...]
    partners: tuple[str, ...]
    similarity: Similarity
    centre: tuple[float, float]
    attached: bool
    cost: float
    layer_cost: float
    parent: int | None = None


@dataclass(frozen=True)
class LayerCorrespondence:
    """What the correspondence engine found for one layer between keys i and j.

    Attributes:
        layer: the layer's path.
        key_i: index of the first key in ``Scene.keys``.
        key_j: index of the second key.
        similarity: A, fitted on the guidelines after the parent's A (Eq. 4). Key i's
            drawing of this layer is carried into key j's space by ``warp ∘ similarity ∘
            parent_similarity``.
        parent_similarity: the parent layer's full similarity (identity at the top level).
        warp: M, the MFFD warp fitted after A; a function of points ``(N, 2) → (N, 2)``.
        guides: the guideline matches (ids of guidelines).
        matches: the final-art matches.
        runs: strokes matched to runs of strokes of the other key (their curves are in no
            one-to-one match and not unmatched).
        unmatched_a: final-art curve ids of key i left unmatched.
        unmatched_b: final-art curve ids of key j left unmatched.
        regions: region matches.
        threshold: the threshold used, percent of ``max_distance``.
        threshold_auto: true when the threshold was chosen automatically.
        max_distance: the largest distance among the layer's curve pairs (the 100% mark).
        guides_from_art: true when the layer had no guidelines and its final art stood in.
        groups: groups of matched strokes that move on motions of their own (empty when
            one similarity explains the layer).
    """

    layer: str
    key_i: int
    key_j: int
    similarity: Similarity = IDENTITY
    parent_similarity: Similarity = IDENTITY
    warp: PointMap | None = None
    guides: tuple[Match, ...] = ()
    matches: tuple[Match, ...] = ()
    unmatched_a: tuple[str, ...] = ()
    unmatched_b: tuple[str, ...] = ()
    regions: tuple[RegionMatch, ...] = ()
    threshold: float = 100.0
    threshold_auto: bool = True
    max_distance: float = 0.0
    guides_from_art: bool = False
    groups: tuple[ArticulatedGroup, ...] = ()
    runs: tuple[RunMatch, ...] = ()

    @property
    def full_similarity(self) -> Similarity:
        """``A ∘ A_p``: key i's space to key j's, before the warp."""
        return self.similarity.compose(self.parent_similarity)

    def transform_points(self, points: npt.ArrayLike) -> FloatArray:
        """Map key-i points of shape ``(N, 2)`` into key j's space by M∘A∘A_p."""
        moved = self.full_similarity.apply(points)
        return self.warp(moved) if self.warp is not None else moved


@dataclass(frozen=True)
class PairCorrespondence:
    """Every layer's correspondence for one key pair, by layer path (parents first)."""

    key_i: int
    key_j: int
    layers: Mapping[str, LayerCorrespondence] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "layers", MappingProxyType(dict(self.layers)))


DrawableKind = Literal["fill", "stroke"]


@dataclass(frozen=True, eq=False)
class Drawable:
    """One thing to paint in a frame: a stroked curve or a filled region.

    Attributes:
        layer: the layer's path.
        kind: ``"stroke"`` or ``"fill"``.
        paths: the geometry: one or more piecewise cubic paths, each of shape ``(3n+1, 2)``
            in canvas units. A stroke has exactly one; a fill has one per closed loop.
        closed: whether a stroke's path is closed (fills are always closed).
        color: ``"#rrggbb"``: stroke colour or fill colour.
        opacity: in [0, 1].
        stroke_width: stroke width in canvas units (0 for fills).
        fill_rule: ``"nonzero"`` or ``"evenodd"`` (fills).
        source_a: id in key i of the curve or region this comes from, ``None`` when it comes
            from key j alone.
        source_b: id in key j, ``None`` when it comes from key i alone.
        z: the interpolated z index of its layer.
        guide: true for a guideline (drawn only when asked: ``--guides``, the reviewer's
            guide view); false for final art.
        linecap: a stroke's ends: ``"butt"``, ``"round"`` or ``"square"``.
        linejoin: a stroke's corners: ``"miter"``, ``"round"`` or ``"bevel"``.
        miterlimit: the miter limit of ``"miter"`` joins, in stroke widths (≥ 1).
        group: drawables of one layer with the same group (the fill and strokes of one
            element drawn with an ``opacity``) are composited together: painted at
            ``opacity / group_opacity`` into a layer of their own that is then laid down at
            ``group_opacity``, where the first of them is painted. ``None``: painted alone.
        group_opacity: the group's opacity in [0, 1], the part of ``opacity`` shared by the
            group (1 when ``group`` is ``None``).
    """

    layer: str
    kind: DrawableKind
    paths: tuple[FloatArray, ...]
    color: str
    opacity: float = 1.0
    stroke_width: float = 0.0
    closed: bool = False
    fill_rule: Literal["nonzero", "evenodd"] = "nonzero"
    source_a: str | None = None
    source_b: str | None = None
    z: float = 0.0
    guide: bool = False
    linecap: Literal["butt", "round", "square"] = "round"
    linejoin: Literal["miter", "round", "bevel"] = "round"
    miterlimit: float = 4.0
    group: str | None = None
    group_opacity: float = 1.0


@dataclass(frozen=True)
class Frame:
    """One frame of the shot, ready to paint.

    Attributes:
        number: the scene's frame number.
        span: ``(i, j)`` key indices of the span it lies in (a key frame ending a span reports
            that span; the first key reports ``(0, 1)``; a one-key scene ``(0, 0)``).
        alpha: the interpolation parameter after timing, 0 at key i and 1 at key j.
        key_index: the key's index when this frame is a key frame, else ``None``.
        drawables: everything to paint, in paint order (ascending z, then fills below strokes).
        layer_order: ``(layer path, z)`` of the layers in paint order.
    """

    number: int
    span: tuple[int, int]
    alpha: float
    key_index: int | None
    drawables: tuple[Drawable, ...]
    layer_order: tuple[tuple[str, float], ...] = ()
