"""The plan of a span and its frames (``docs/architecture.md``).

For each span (a pair of consecutive keys and their :class:`PairCorrespondence`) a plan is
made once: per layer, its motion (similarity, pivots, parent), every matched curve and
guideline equalised (``equalise``), every matched region cut into equal loop pairs
(``regions``), the unmatched material carried into key j's space; then all layers' curves
are stacked into one blend batch for the span. The frames of a span are built together: a
blend of the stacked control points at every α (``interpolate.BlendBatch``), one similarity
per layer and α (``placement``), then the drawables' styles.

What a frame holds, per layer:

* matched curves and guidelines, interpolated (``source_a`` and ``source_b`` set);
* each stroke matched to a run of strokes (``LayerCorrespondence.runs``) cut into one piece
  per member at the run's arc-length fractions, each piece interpolated with its member as
  a matched pair (one drawable per member, open);
* unmatched curves, guidelines and regions by the layer's policy: ``"carry"`` moves them with
  the layer's interpolated transform, key i's shown for α < 0.5 and key j's for α ≥ 0.5, each
  exactly in place at its own key; ``"grow"`` moves them alike but shows strokes and
  guidelines throughout the span, key i's shrinking away along their length (the leading
  ``1 − α`` of the curve parameter, whose segments take shares of their length) and key j's
  drawing on (the leading ``α``), whole at their own key and gone at the other (regions as
  with ``"carry"``); ``"drop"`` leaves them out of the inbetweens;
* matched regions as closed fills (``regions``), below the strokes; guidelines last, flagged
  ``guide=True`` (the exporter draws them only on request).

Layers paint in ascending z (each key's z, project override first, interpolated with α; ties
keep the scene's layer order). Inside a layer the order is key i's document order for
α < 0.5 and key j's for α ≥ 0.5.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from dilight_review.engine.bezier import locate, split_segment
from dilight_review.engine.easing import parse_easing, span_alphas
from dilight_review.engine.equalise import EqualisedPair, close_loop, equalise_many
from dilight_review.engine.interpolate import BlendBatch
from dilight_review.engine.kernels.compiled import frames as frame_kernels
from dilight_review.engine.key_frames import element_group, hidden_in_key, unit_interval
from dilight_review.engine.pivots_and_depth import span_pivots, span_z
from dilight_review.engine.placement import (
    LayerMotion,
    check_similarity,
    layer_motion,
    placement_rows,
)
from dilight_review.engine.regions import (
    AnchorPair,
    PendingRegions,
    RegionBlend,
    blend_colour,
    blend_value,
    region_loops,
)
from dilight_review.engine.stopwatch import Timings, timed
from dilight_review.engine.stroke_runs import run_pieces
from dilight_review.engine.types import (
    IDENTITY,
    ArticulatedGroup,
    Drawable,
    Frame,
    LayerCorrespondence,
    Match,
    PairCorrespondence,
    RunMatch,
    Similarity,
    filled,
)
from dilight_review.scene.model import Curve, LayerKey, Region, Scene
from dilight_review.scene.project import Project

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

ItemKind = Literal["fill", "stroke", "guide"]

#: α at and above which an inbetween shows key j's side (carried curves, hidden flags,
#: document order, non-blendable styles).
SWITCH_ALPHA = 0.5

STAGE_EQUALISATION = "equalisation"

STAGE_INTERPOLATION = "interpolation"

STAGE_PREPARATION = "preparation"


# Span plans ---------------------------------------------------------------------------------


@dataclass
class _Item:
    """One drawable of a layer's inbetweens.

    ``slots`` index the blended (``source == "blend"``) or carried geometry; ``order_a`` and
    ``order_b`` are its document positions in key i and key j (``None`` when absent).
    """

    kind: ItemKind
    source: Literal["blend", "carry_a", "carry_b"]
    slots: tuple[int, ...]
    order_a: int | None
    order_b: int | None
    curve_a: Curve | None = None
    curve_b: Curve | None = None
    region_a: Region | None = None
    region_b: Region | None = None
    rows: tuple[tuple[int, int], ...] = ()
    style: _Style | None = None
    grows: bool = False
    piece: bool = False

@dataclass
class _Style:
    """What an item's drawable is at any α, worked out once per span.

    ``fields_a`` and ``fields_b`` are the drawable's fields that do not change with α in the
    first and the second half of the span; colour, opacity and width blend from ``*_start``
    (α = 0) to ``*_end`` (α = 1); ``colour`` is set when both ends have the same colour.
    ``width_start`` is ``None`` for a fill (no width). The group's opacity blends from
    ``group_start`` to ``group_end`` and a stroke's miter limit from ``miter_start`` to
    ``miter_end``; a matched pair keeps key i's caps and joins throughout the span, and the
    group of the end drawn with the lower element opacity.
    """

    fields_a: dict[str, object]
    fields_b: dict[str, object]
    colour_start: str
    colour_end: str
    colour: str | None
    opacity_start: float
    opacity_end: float
    width_start: float | None
    width_end: float
    group_start: float = 1.0
    group_end: float = 1.0
    miter_start: float = 4.0
    miter_end: float = 4.0

def _item_style(path: str, item: _Item) -> _Style:
    """The :class:`_Style` of an item: colours, opacities and widths of its two ends.

    A side that is missing takes the other's values; a stroke without colour on one side
    fades from or to opacity 0 there.
    """
    if item.kind == "fill":
        region_a, region_b = item.region_a, item.region_b
        first = region_a if region_a is not None else region_b
        last = region_b if region_b is not None else region_a
        assert first is not None and last is not None
        common: dict[str, object] = {
            "layer": path, "kind": "fill", "paths": (), "color": "", "opacity": 0.0,
            "stroke_width": 0.0, "closed": True, "fill_rule": first.fill_rule,
            "source_a": region_a.id if region_a is not None else None,
            "source_b": region_b.id if region_b is not None else None, "z": 0.0,
            "guide": False, "linecap": "round", "linejoin": "round", "miterlimit": 4.0,
            **_span_group(first, last, False)}
        second = dict(common, fill_rule=last.fill_rule)
        return _Style(common, second, first.fill, last.fill,
                      first.fill if first.fill == last.fill else None,
                      first.opacity, last.opacity, None, 0.0,
                      first.element_opacity, last.element_opacity)
    curve_a, curve_b = item.curve_a, item.curve_b
    first_curve = curve_a if curve_a is not None else curve_b
    last_curve = curve_b if curve_b is not None else curve_a
    assert first_curve is not None and last_curve is not None
    colour_a, colour_b = first_curve.stroke, last_curve.stroke
    start = colour_a or colour_b or "#000000"
    end = colour_b or colour_a or "#000000"
    common = {
        "layer": path, "kind": "stroke", "paths": (), "color": "", "opacity": 0.0,
        "stroke_width": 0.0, "closed": first_curve.closed and not item.piece,
        "fill_rule": "nonzero",
        "source_a": curve_a.id if curve_a is not None else None,
        "source_b": curve_b.id if curve_b is not None else None, "z": 0.0,
        "guide": item.kind == "guide", "linecap": first_curve.linecap,
        "linejoin": first_curve.linejoin, "miterlimit": float(first_curve.miterlimit),
        **_span_group(first_curve, last_curve, item.kind == "guide")}
    second = dict(common, closed=last_curve.closed and not item.piece)
    return _Style(common, second, start, end, start if start == end else None,
                  first_curve.opacity if colour_a is not None else 0.0,
                  last_curve.opacity if colour_b is not None else 0.0,
                  first_curve.stroke_width, last_curve.stroke_width,
                  first_curve.element_opacity, last_curve.element_opacity,
                  first_curve.miterlimit, last_curve.miterlimit)

def _span_group(first: Curve | Region, last: Curve | Region,
                guide: bool) -> dict[str, object]:
    """The group fields of an item's drawables over a span, from its ends in key i and key j
    (the same one when a key has none): what the end with the lower element opacity is
    composited with (key i's on a tie), when either end is drawn with one below 1; so a
    group's opacity that is 1 in one key fades the group as a whole."""
    chosen = last if last.element_opacity < first.element_opacity else first
    return element_group(chosen.element_id, min(first.element_opacity, last.element_opacity),
                         guide)

class _Stack:
    """Arrays of shape ``(k_i, 2)`` stacked into one, to transform them in one call."""

    def __init__(self) -> None:
        self.parts: list[FloatArray] = []
        self.data: FloatArray = np.zeros((0, 2))

    def add(self, points: FloatArray) -> int:
        """Queue one array; returns its slot."""
        self.parts.append(np.asarray(points, dtype=np.float64))
        return len(self.parts) - 1

    def freeze(self, transform: Similarity | None = None) -> None:
        """Stack the queued arrays, moved by ``transform`` when given (call once, after the
        last ``add``)."""
        if self.parts:
            self.data = np.concatenate(self.parts)
            if transform is not None:
                self.data = transform.apply(self.data)

    def rows(self) -> list[tuple[int, int]]:
        """``(start, stop)`` rows of each slot in :attr:`data`."""
        return _rows([part.shape[0] for part in self.parts])

def _rows(sizes: Sequence[int], offset: int = 0) -> list[tuple[int, int]]:
    """``(start, stop)`` of consecutive blocks of these sizes, the first at ``offset``."""
    rows = []
    for size in sizes:
        rows.append((offset, offset + size))
        offset += size
    return rows

@dataclass
class _Drawing:
    """What a frame needs to draw one layer in one half of the span, in paint order.

    ``fills`` hold ``(fields, source, rows)`` and ``strokes`` (strokes, then guidelines)
    ``(fields, source, start, stop, growth)``: the half's constant fields, where the geometry
    is (0: the blend, 1: key i's carried stack, 2: key j's) and its span-wide rows; a stroke
    of the ``"grow"`` policy has ``growth`` 1 when it shrinks away (key i's) and 2 when it
    draws on (key j's), others 0. Their widths, opacities and colours are the span's items
    ``first`` onwards, fills first.
    """

    fills: list[tuple[dict[str, object], int, tuple[tuple[int, int], ...]]] = field(
        default_factory=list)
    strokes: list[tuple[dict[str, object], int, int, int, int]] = field(default_factory=list)
    first: int = 0

@dataclass
class _LayerPlan:
    """Everything about one layer in one span that does not depend on α."""

    path: str
    order: int
    motion: LayerMotion
    z_i: float
    z_j: float
    hidden_i: bool
    hidden_j: bool
    present: bool
    items: list[_Item] = field(default_factory=list)
    blend_pairs: list[tuple[FloatArray, FloatArray, bool]] = field(default_factory=list)
    group_motions: list[LayerMotion] = field(default_factory=list)
    blend_motions: list[int] = field(default_factory=list)
    carried_a: _Stack = field(default_factory=_Stack)
    carried_b: _Stack = field(default_factory=_Stack)
    order_a: list[_Item] = field(default_factory=list)
    order_b: list[_Item] = field(default_factory=list)
    drawing_a: _Drawing = field(default_factory=_Drawing)
    drawing_b: _Drawing = field(default_factory=_Drawing)

    def visible(self, alpha: float) -> bool:
        return self.present and not (self.hidden_j if alpha >= SWITCH_ALPHA else self.hidden_i)

@dataclass
class _Content:
    """A layer's drawing in a span while its plan is being built."""

    plan: _LayerPlan
    correspondence: LayerCorrespondence
    layer_i: LayerKey
    layer_j: LayerKey
    carry: Similarity
    curve_pairs: list[tuple[int, int, Match]] = field(default_factory=list)
    guide_pairs: list[tuple[int, int, Match]] = field(default_factory=list)
    run_pairs: list[tuple[int, int, FloatArray, FloatArray]] = field(default_factory=list)
    requests: list[tuple[FloatArray, FloatArray]] = field(default_factory=list)
    closed: list[bool] = field(default_factory=list)
    blend_pairs: list[tuple[FloatArray, FloatArray, bool]] = field(default_factory=list)
    blend_motions: list[int] = field(default_factory=list)
    carries: list[Similarity] = field(default_factory=list)
    request_motions: list[int] = field(default_factory=list)
    curve_motions: dict[str, int] = field(default_factory=dict)
    region_motions: list[int] = field(default_factory=list)
    region_pairs: list[tuple[int, int]] = field(default_factory=list)
    regions_a: set[int] = field(default_factory=set)
    regions_b: set[int] = field(default_factory=set)
    pending: PendingRegions | None = None
    region_blends: list[RegionBlend] = field(default_factory=list)

def _index_by_id(curves: Sequence[Curve]) -> dict[str, int]:
    return {curve.id: k for k, curve in enumerate(curves)}

def _matched_pairs(matches: Sequence[Match], curves_i: Sequence[Curve],
                   curves_j: Sequence[Curve], path: str, what: str,
                   frames: tuple[int, int]) -> list[tuple[int, int, Match]]:
    index_i, index_j = _index_by_id(curves_i), _index_by_id(curves_j)
    found = []
    for match in matches:
        if match.a not in index_i:
            raise ValueError(f"layer {path}: the correspondence names {what} {match.a!r}, "
                             f"which key {frames[0]} does not have")
        if match.b not in index_j:
            raise ValueError(f"layer {path}: the correspondence names {what} {match.b!r}, "
                             f"which key {frames[1]} does not have")
        found.append((index_i[match.a], index_j[match.b], match))
    return found

def _run_pairs(runs: Sequence[RunMatch], curves_i: Sequence[Curve], curves_j: Sequence[Curve],
               path: str, frames: tuple[int, int],
               ) -> list[tuple[int, int, FloatArray, FloatArray]]:
    """Each run's members with their pieces of its single stroke: ``(index in key i, index
    in key j, key i's points, key j's points oriented like them)`` per member (a closed
    stroke is cut as its explicit loop)."""
    index_i, index_j = _index_by_id(curves_i), _index_by_id(curves_j)
    found = []
    for run in runs:
        for ids, index, frame in ((run.a, index_i, frames[0]), (run.b, index_j, frames[1])):
            for curve_id in ids:
                if curve_id not in index:
                    raise ValueError(f"layer {path}: the correspondence names curve "
                                     f"{curve_id!r} in a run, which key {frame} does not have")
        single_curves = curves_i if run.kind == "split" else curves_j
        single = single_curves[(index_i if run.kind == "split" else index_j)[run.single]]
        pieces = run_pieces(close_loop(single.points) if single.closed else single.points,
                            run)
        for member, piece, back in zip(run.members, pieces, run.reversed, strict=True):
            if run.kind == "split":
                other = curves_j[index_j[member]]
                points = close_loop(other.points) if other.closed else other.points
                found.append((index_i[run.single], index_j[member], piece,
                              points[::-1] if back else points))
            else:
                other = curves_i[index_i[member]]
                points = close_loop(other.points) if other.closed else other.points
                found.append((index_i[member], index_j[run.single], points,
                              piece[::-1] if back else piece))
    return found

class SpanPlan:
    """A span prepared for inbetweening: build once, then ask for frames at any α.

    Args:
        scene: the scene.
        project: the project (policies, pivots, z, easing).
        pair: the correspondence of the span's two keys.
        timings: optional dict accumulating seconds per stage (``"equalisation"``,
            ``"preparation"``; :meth:`frame` adds ``"interpolation"``).

    Raises:
        ValueError: when the correspondence names curves the keys do not have, or holds a
            similarity without a finite positive scale.
    """

    def __init__(self, scene: Scene, project: Project, pair: PairCorrespondence,
                 timings: Timings | None = None) -> None:
        if not (0 <= pair.key_i < len(scene.keys) and 0 <= pair.key_j < len(scene.keys)
                and pair.key_i < pair.key_j):
            raise ValueError(f"a span needs two keys of the scene in order, got "
                             f"{pair.key_i} and {pair.key_j}")
        self.scene, self.project, self.pair = scene, project, pair
        self.key_i, self.key_j = pair.key_i, pair.key_j
        self.frames = (scene.keys[pair.key_i].frame, scene.keys[pair.key_j].frame)
        self.easing = parse_easing(project.easing(*self.frames))
        self.timings = timings
        self.layers: dict[str, _LayerPlan] = {}
        self._order = {layer.path: k for k, layer in enumerate(scene.layers)}
        self._contents: list[_Content] = []
        for layer in scene.layers:
            self._plan_layer(layer.path)
        self._equalise_curves()
        self._equalise_regions()
        for content in self._contents:
            self._finish(content)
        self.paint_layers = sorted(self.layers.values(), key=lambda plan: plan.order)
        self._assemble()

    # Planning -------------------------------------------------------------------------------

    def _correspondence(self, path: str) -> LayerCorrespondence:
        found = self.pair.layers.get(path)
        if found is not None:
            return found
        layer = self.scene.layer(path)
        parent_full = IDENTITY
        if layer.parent is not None and layer.parent in self.layers:
            parent_full = self.layers[layer.parent].motion.full_similarity
        return LayerCorrespondence(layer=path, key_i=self.key_i, key_j=self.key_j,
                                   parent_similarity=parent_full)

    def _plan_layer(self, path: str) -> _LayerPlan:
        if path in self.layers:
            return self.layers[path]
        scene, project = self.scene, self.project
        layer = scene.layer(path)
        parent_motion = None
        if layer.parent is not None:
            try:
                parent_motion = self._plan_layer(layer.parent).motion
            except KeyError:
                parent_motion = None
        with timed(self.timings, STAGE_PREPARATION):
            correspondence = self._correspondence(path)
            check_similarity(correspondence.similarity, f"layer {path}")
            check_similarity(correspondence.parent_similarity, f"layer {path} (parent)")
            carry = correspondence.full_similarity
            pivot_i, pivot_j = span_pivots(scene, project, self.key_i, self.key_j, path, carry)
            motion = layer_motion(carry, pivot_i, pivot_j, parent_motion)
            z_i, z_j = span_z(scene, project, self.key_i, self.key_j, path)
            key_i, key_j = scene.keys[self.key_i], scene.keys[self.key_j]
            present = path in key_i.layers or path in key_j.layers
            hidden_i = hidden_in_key(scene, self.key_i, path)
            hidden_j = hidden_in_key(scene, self.key_j, path)
            if path not in key_i.layers:
                hidden_i = hidden_j
            if path not in key_j.layers:
                hidden_j = hidden_i
            plan = _LayerPlan(path, self._order[path], motion,
                              z_i, z_j, hidden_i, hidden_j, present)
            self.layers[path] = plan
        if present:
            self._plan_content(plan, correspondence, key_i.layer(path), key_j.layer(path),
                               carry, parent_motion)
        return plan

    def _plan_content(self, plan: _LayerPlan, correspondence: LayerCorrespondence,
                      layer_i: LayerKey, layer_j: LayerKey, carry: Similarity,
                      parent_motion: LayerMotion | None) -> None:
        """Queue a layer's matched curves and guidelines for equalisation, each carried into
        key j's space by its articulated group's similarity or the layer's."""
        path = plan.path
        with timed(self.timings, STAGE_PREPARATION):
            content = _Content(plan, correspondence, layer_i, layer_j, carry)
            content.carries = [carry]
            group_of: dict[tuple[str, str], int] = {}
            placed: list[tuple[Similarity, LayerMotion]] = []
            for group in correspondence.groups:
                full, motion = group_motion(group, correspondence.parent_similarity,
                                            plan.motion, parent_motion, placed)
                placed.append((full, motion))
                content.carries.append(full)
                plan.group_motions.append(motion)
                for member, partner in zip(group.members, group.partners, strict=True):
                    group_of[(member, partner)] = len(content.carries) - 1
                    content.curve_motions[member] = len(content.carries) - 1
            content.curve_pairs = _matched_pairs(correspondence.matches, layer_i.curves,
                                                 layer_j.curves, path, "curve", self.frames)
            content.guide_pairs = _matched_pairs(correspondence.guides, layer_i.guides,
                                                 layer_j.guides, path, "guideline", self.frames)
            content.run_pairs = _run_pairs(correspondence.runs, layer_i.curves,
                                           layer_j.curves, path, self.frames)
            firsts: list[FloatArray] = []
            for pairs, curves_i, curves_j, art in (
                    (content.curve_pairs, layer_i.curves, layer_j.curves, True),
                    (content.guide_pairs, layer_i.guides, layer_j.guides, False)):
                for index_i, index_j, match in pairs:
                    a, b = curves_i[index_i], curves_j[index_j]
                    firsts.append(a.points)
                    content.requests.append((a.points, b.points[::-1] if match.reversed
                                             else b.points))
                    content.closed.append(a.closed and b.closed)
                    content.request_motions.append(group_of.get((a.id, b.id), 0) if art else 0)
            for _, _, piece_a, piece_b in content.run_pairs:
                firsts.append(piece_a)
                content.requests.append((piece_a, piece_b))
                content.closed.append(False)
                content.request_motions.append(0)
            if firsts:  # key i's curves carried into key j's space, one transform per motion
                moved: list[FloatArray] = list(firsts)
                motions = np.asarray(content.request_motions, dtype=np.intp)
                for index, transform in enumerate(content.carries):
                    chosen = np.flatnonzero(motions == index)
                    if chosen.shape[0] == 0:
                        continue
                    carried = transform.apply(np.concatenate([firsts[k] for k in chosen]))
                    stops = np.cumsum([firsts[k].shape[0] for k in chosen]).tolist()
                    for k, stop in zip(chosen.tolist(), stops, strict=True):
                        moved[k] = carried[stop - firsts[k].shape[0]:stop]
                content.requests = [(points, b_points) for points, (_, b_points)
                                    in zip(moved, content.requests, strict=True)]
            self._contents.append(content)

    def _equalise_curves(self) -> None:
        """Equalise every layer's matched curves and guidelines in one call."""
        requests = [request for content in self._contents for request in content.requests]
        closed = [flag for content in self._contents for flag in content.closed]
        # the warp was fitted after the layer's similarity: it steers only pairs carried by it
        warps = [content.correspondence.warp if motion == 0 else None
                 for content in self._contents for motion in content.request_motions]
        with timed(self.timings, STAGE_EQUALISATION):
            equalised = equalise_many(requests, closed, warps=warps) if requests else []
        results = iter(equalised)
        with timed(self.timings, STAGE_PREPARATION):
            for content in self._contents:
                self._blend_curves(content, [next(results) for _ in content.requests])

    def _blend_curves(self, content: _Content, equalised: list[EqualisedPair]) -> None:
        """Items and anchors of a layer's equalised curves; its regions queued."""
        plan, layer_i, layer_j = content.plan, content.layer_i, content.layer_j
        content.region_pairs, content.regions_a, content.regions_b = self._region_pairs(
            content.correspondence, layer_i, layer_j)
        anchors: dict[tuple[str, str], AnchorPair] = {}
        with_anchors = bool(content.region_pairs)  # only matched regions are built on them
        results = iter(zip(equalised, content.closed, content.request_motions, strict=True))
        kinds: tuple[tuple[ItemKind, list[tuple[int, int, Match]], tuple[Curve, ...],
                           tuple[Curve, ...]], ...] = (
            ("stroke", content.curve_pairs, layer_i.curves, layer_j.curves),
            ("guide", content.guide_pairs, layer_i.guides, layer_j.guides))
        for kind, group, curves_i, curves_j in kinds:
            for index_i, index_j, match in group:
                result, is_closed, motion = next(results)
                a, b = curves_i[index_i], curves_j[index_j]
                if kind == "stroke":
                    if with_anchors:
                        anchors[(a.id, b.id)] = AnchorPair(
                            result.a, result.b, match.reversed != result.b_reversed)
                    if a.stroke is None and b.stroke is None:
                        continue
                content.blend_pairs.append((result.a, result.b, is_closed))
                content.blend_motions.append(motion)
                plan.items.append(_Item(kind, "blend", (len(content.blend_pairs) - 1,),
                                        index_i, index_j, curve_a=a, curve_b=b))
        for index_i, index_j, _, _ in content.run_pairs:  # each member with its piece
            result, is_closed, motion = next(results)
            a, b = layer_i.curves[index_i], layer_j.curves[index_j]
            if a.stroke is None and b.stroke is None:
                continue
            content.blend_pairs.append((result.a, result.b, is_closed))
            content.blend_motions.append(motion)
            plan.items.append(_Item("stroke", "blend", (len(content.blend_pairs) - 1,),
                                    index_i, index_j, curve_a=a, curve_b=b, piece=True))
        region_pairs = [(layer_i.regions[x], layer_j.regions[y])
                        for x, y in content.region_pairs]
        content.region_motions = [_region_motion(region, content.curve_motions)
                                  for region, _ in region_pairs]
        content.pending = PendingRegions(
            region_pairs, layer_i, layer_j, content.carry, anchors,
            carries=[content.carries[motion] for motion in content.region_motions])

    def _equalise_regions(self) -> None:
        """Equalise every layer's region runs in one call."""
        pendings = [content.pending for content in self._contents
                    if content.pending is not None]
        requests = [request for pending in pendings for request in pending.requests]
        closed = [flag for pending in pendings for flag in pending.closed]
        warps = [content.correspondence.warp if motion == 0 else None
                 for content in self._contents if content.pending is not None
                 for motion in (content.region_motions[owner]
                                for owner in content.pending.owners)]
        with timed(self.timings, STAGE_EQUALISATION):
            equalised = equalise_many(requests, closed, warps=warps) if requests else []
            results = iter(equalised)
            for content in self._contents:
                if content.pending is not None:
                    content.region_blends = content.pending.finish(
                        [next(results) for _ in content.pending.requests])

    def _finish(self, content: _Content) -> None:
        """A layer's region items, blend pairs, carried material and paint orders (item rows
        are the layer's own until :meth:`_assemble` stacks the span)."""
        plan = content.plan
        with timed(self.timings, STAGE_PREPARATION):
            for (index_i, index_j), region_blend, motion in zip(
                    content.region_pairs, content.region_blends, content.region_motions,
                    strict=True):
                slots = []
                for loop_a, loop_b in region_blend.loops:
                    content.blend_pairs.append((loop_a, loop_b, True))
                    content.blend_motions.append(motion)
                    slots.append(len(content.blend_pairs) - 1)
                plan.items.append(_Item("fill", "blend", tuple(slots), index_i, index_j,
                                        region_a=region_blend.region_a,
                                        region_b=region_blend.region_b))
            plan.blend_pairs = content.blend_pairs
            plan.blend_motions = content.blend_motions
            policy = self.project.layer_settings(plan.path).unmatched
            if policy in ("carry", "grow"):
                in_runs = [(x, y, None) for x, y, _, _ in content.run_pairs]
                self._plan_carried(plan, content.layer_i, content.layer_j,
                                   [*content.curve_pairs, *in_runs], content.guide_pairs,
                                   content.regions_a, content.regions_b, policy == "grow")
            plan.carried_a.freeze(content.carry)  # key i's material into key j's space
            plan.carried_b.freeze()
            blend_rows = _rows([first.shape[0] for first, _, _ in plan.blend_pairs])
            carried_rows = {"carry_a": plan.carried_a.rows(), "carry_b": plan.carried_b.rows()}
            for item in plan.items:
                rows = blend_rows if item.source == "blend" else carried_rows[item.source]
                item.rows = tuple(rows[slot] for slot in item.slots)
                item.style = _item_style(plan.path, item)
            rank = {"fill": 0, "stroke": 1, "guide": 2}
            # a growing stroke of one key is drawn in the other key's half too, after that
            # key's own drawing of its kind
            plan.order_a = sorted((item for item in plan.items
                                   if item.order_a is not None or item.grows),
                                  key=lambda item: (rank[item.kind], item.order_a is None,
                                                    item.order_a or item.order_b or 0))
            plan.order_b = sorted((item for item in plan.items
                                   if item.order_b is not None or item.grows),
                                  key=lambda item: (rank[item.kind], item.order_b is None,
                                                    item.order_b or item.order_a or 0))

    def _region_pairs(self, correspondence: LayerCorrespondence, layer_i: LayerKey,
                      layer_j: LayerKey) -> tuple[list[tuple[int, int]], set[int], set[int]]:
        index_i = {region.id: k for k, region in enumerate(layer_i.regions)}
        index_j = {region.id: k for k, region in enumerate(layer_j.regions)}
        pairs = []
        for match in correspondence.regions:
            if match.a not in index_i or match.b not in index_j:
                missing = match.a if match.a not in index_i else match.b
                raise ValueError(f"layer {correspondence.layer}: the correspondence names "
                                 f"region {missing!r}, which its key does not have")
            pairs.append((index_i[match.a], index_j[match.b]))
        return pairs, {x for x, _ in pairs}, {y for _, y in pairs}

    def _plan_carried(self, plan: _LayerPlan, layer_i: LayerKey, layer_j: LayerKey,
                      curve_pairs: Sequence[tuple[int, int, Match | None]],
                      guide_pairs: list[tuple[int, int, Match]], regions_a: set[int],
                      regions_b: set[int], grow: bool = False) -> None:
        """Unmatched material queued on each side's stack as drawn (key i's stack is carried
        into key j's space when it is frozen); with ``grow`` its strokes and guidelines
        grow (shown in both halves, trimmed along their length)."""
        for side, layer_key, stack, taken_curves, taken_guides, taken_regions in (
                ("a", layer_i, plan.carried_a, {x for x, _, _ in curve_pairs},
                 {x for x, _, _ in guide_pairs}, regions_a),
                ("b", layer_j, plan.carried_b, {y for _, y, _ in curve_pairs},
                 {y for _, y, _ in guide_pairs}, regions_b)):
            source: Literal["carry_a", "carry_b"] = "carry_a" if side == "a" else "carry_b"
            for k, region in enumerate(layer_key.regions):
                if k in taken_regions:
                    continue
                loops = region_loops(layer_key, region)
                if not loops:
                    continue
                slots = tuple(stack.add(loop) for loop in loops)
                plan.items.append(_Item(
                    "fill", source, slots, k if side == "a" else None,
                    k if side == "b" else None,
                    region_a=region if side == "a" else None,
                    region_b=region if side == "b" else None))
            for kind, curves, taken in (("stroke", layer_key.curves, taken_curves),
                                        ("guide", layer_key.guides, taken_guides)):
                for k, curve in enumerate(curves):
                    if k in taken or (kind == "stroke" and curve.stroke is None):
                        continue
                    plan.items.append(_Item(
                        "stroke" if kind == "stroke" else "guide", source,
                        (stack.add(curve.points),),
                        k if side == "a" else None, k if side == "b" else None,
                        curve_a=curve if side == "a" else None,
                        curve_b=curve if side == "b" else None, grows=grow))

    def _assemble(self) -> None:
        """Stack the span: every layer's blend pairs in one batch and its carried material in
        one array per side, each point tagged with its layer; items' rows made span-wide and
        each half's drawing entries listed in paint order."""
        with timed(self.timings, STAGE_PREPARATION):
            pairs: list[tuple[FloatArray, FloatArray, bool]] = []
            blend_groups: list[IntArray] = []
            stacks: dict[str, list[FloatArray]] = {"carry_a": [], "carry_b": []}
            stack_groups: dict[str, list[IntArray]] = {"carry_a": [], "carry_b": []}
            offsets = {"blend": 0, "carry_a": 0, "carry_b": 0}
            items: list[_Item] = []
            motions = [plan.motion for plan in self.paint_layers]
            for column, plan in enumerate(self.paint_layers):
                sizes = {"blend": sum(first.shape[0] for first, _, _ in plan.blend_pairs),
                         "carry_a": int(plan.carried_a.data.shape[0]),
                         "carry_b": int(plan.carried_b.data.shape[0])}
                for item in plan.items:
                    shift = offsets[item.source]
                    item.rows = tuple((start + shift, stop + shift) for start, stop in item.rows)
                pairs.extend(plan.blend_pairs)
                # each blend pair placed by its layer's motion or its articulated group's
                columns = [column]
                for group in plan.group_motions:
                    columns.append(len(motions))
                    motions.append(group)
                blend_groups.append(np.repeat(
                    np.asarray([columns[motion] for motion in plan.blend_motions],
                               dtype=np.intp),
                    [first.shape[0] for first, _, _ in plan.blend_pairs]))
                for source, stack in (("carry_a", plan.carried_a), ("carry_b", plan.carried_b)):
                    if stack.parts:
                        stacks[source].append(stack.data)
                        stack_groups[source].append(
                            np.full(sizes[source], column, dtype=np.intp))
                for source, size in sizes.items():
                    offsets[source] += size
                for drawing, order, carried_source, second_half in (
                        (plan.drawing_a, plan.order_a, "carry_a", False),
                        (plan.drawing_b, plan.order_b, "carry_b", True)):
                    drawing.first = len(items)
                    for item in order:  # fills come first in paint order
                        drawn_here = item.grows or item.source in ("blend", carried_source)
                        if not item.rows or not drawn_here:
                            continue
                        style = item.style
                        assert style is not None
                        fields = style.fields_b if second_half else style.fields_a
                        geometry = _GEOMETRY[item.source]
                        if item.kind == "fill":
                            drawing.fills.append((fields, geometry, item.rows))
                        else:
                            drawing.strokes.append((fields, geometry, *item.rows[0],
                                                    geometry if item.grows else 0))
                        items.append(item)
            self._items = items
            self._motions = motions
            self._blend = BlendBatch(pairs)
            self._blend_groups = _joined(blend_groups)
            self._carried = {source: np.concatenate(parts) if parts else np.zeros((0, 2))
                             for source, parts in stacks.items()}
            self._carried_groups = {source: _joined(parts)
                                    for source, parts in stack_groups.items()}

    # Frames ---------------------------------------------------------------------------------

    def alphas(self) -> tuple[list[int], FloatArray]:
        """The span's frame numbers (both keys included) and their α after easing."""
        return span_alphas(self.frames[0], self.frames[1], self.easing)

    def frame(self, alpha: float, number: int) -> Frame:
        """The frame at ``alpha`` computed by interpolation (also at α = 0 or 1).

        Use :func:`span_frames` for the span's frames: it gives the keys their own drawing.
        """
        return self._frames([float(alpha)], [number])[0]

    def _frames(self, alphas: Sequence[float], numbers: Sequence[int]) -> list[Frame]:
        """:meth:`frame` at each of ``alphas``, numbered ``numbers``: the placements, blends
        and carried material of all of them in one compiled call each, then the drawables."""
        with timed(self.timings, STAGE_INTERPOLATION):
            alpha_array = np.asarray(alphas, dtype=np.float64)
            layers = self.paint_layers
            placement = placement_rows(self._motions, alpha_array)
            blended = self._blend.blended_many(alpha_array, self._blend_groups, placement)
            carried = {source: frame_kernels.placed_points(points, self._carried_groups[source],
                                                           placement)
                       for source, points in self._carried.items()}
            widths, opacities, colours, groups, miters = self._item_values(alpha_array)
            frames = []
            for f, (alpha, number) in enumerate(zip(alphas, numbers, strict=True)):
                second_half = alpha >= SWITCH_ALPHA
                sources = (blended[f], carried["carry_a"][f], carried["carry_b"][f])
                # the share of its length a growing stroke shows: key i's, key j's
                shown = (1.0, 1.0 - alpha, alpha)
                frame_widths, frame_opacities, frame_colours = widths[f], opacities[f], \
                    colours[f]
                frame_groups, frame_miters = groups[f], miters[f]
                painted = []
                for plan in layers:
                    if not plan.visible(alpha):
                        continue
                    z = blend_value(plan.z_i, plan.z_j, alpha)
                    drawables: list[Drawable] = []
                    append = drawables.append
                    drawing = plan.drawing_b if second_half else plan.drawing_a
                    first = drawing.first
                    middle = first + len(drawing.fills)
                    last = middle + len(drawing.strokes)
                    for (fields_template, source, rows), colour, opacity, group in zip(
                            drawing.fills, frame_colours[first:middle],
                            frame_opacities[first:middle], frame_groups[first:middle],
                            strict=True):
                        data = sources[source]
                        fields = fields_template.copy()
                        fields["paths"] = tuple([data[start:stop] for start, stop in rows])
                        fields["color"] = colour
                        fields["opacity"] = opacity
                        fields["z"] = z
                        if fields["group"] is not None:
                            fields["group_opacity"] = group
                        append(filled(Drawable, fields))
                    for (fields_template, source, start, stop, growth), width, colour, \
                            opacity, group, miter in zip(
                            drawing.strokes, frame_widths[middle:last],
                            frame_colours[middle:last], frame_opacities[middle:last],
                            frame_groups[middle:last], frame_miters[middle:last],
                            strict=True):
                        points = sources[source][start:stop]
                        fields = fields_template.copy()
                        if growth and shown[growth] < 1.0:
                            if shown[growth] <= 0.0:
                                continue
                            points = leading_part(points, shown[growth])
                            fields["closed"] = False
                        fields["paths"] = (points,)
                        fields["stroke_width"] = width
                        fields["color"] = colour
                        fields["opacity"] = opacity
                        fields["z"] = z
                        fields["miterlimit"] = miter
                        if fields["group"] is not None:
                            fields["group_opacity"] = group
                        append(filled(Drawable, fields))
                    painted.append((z, plan.order, plan.path, drawables))
                painted.sort(key=lambda entry: (entry[0], entry[1]))
                frames.append(Frame(
                    number=number, span=(self.key_i, self.key_j), alpha=float(alpha),
                    key_index=None,
                    drawables=tuple(itertools.chain.from_iterable(
                        entry[3] for entry in painted)),
                    layer_order=tuple((path, z) for z, _, path, _ in painted)))
            return frames

    def _item_values(self, alphas: FloatArray) -> tuple[
            list[list[float]], list[list[float]], list[list[str]], list[list[float]],
            list[list[float]]]:
        """Width, opacity, colour, group opacity and miter limit of every drawn item at every
        α, ``[frame][item]``.

        Between the keys ``(1 − α)·start + α·end`` (widths and opacities clamped as
        ``unit_interval`` does); at α = 0 and 1 exactly the end's values.
        """
        styles = []
        for item in self._items:
            assert item.style is not None
            styles.append(item.style)
        width_start = np.array([0.0 if style.width_start is None else style.width_start
                                for style in styles], dtype=np.float64)
        width_end = np.array([style.width_end for style in styles], dtype=np.float64)
        opacity_start = np.array([style.opacity_start for style in styles], dtype=np.float64)
        opacity_end = np.array([style.opacity_end for style in styles], dtype=np.float64)
        alpha, rest = alphas[:, None], 1.0 - alphas[:, None]
        width = rest * width_start + alpha * width_end
        width = np.where(width > 0.0, width, 0.0)
        opacity = rest * opacity_start + alpha * opacity_end
        opacity = np.where(opacity > 0.0, opacity, 0.0)
        opacity = np.where(opacity < 1.0, opacity, 1.0)
        widths, opacities = width.tolist(), opacity.tolist()
        group_start = np.array([style.group_start for style in styles], dtype=np.float64)
        group_end = np.array([style.group_end for style in styles], dtype=np.float64)
        miter_start = np.array([style.miter_start for style in styles], dtype=np.float64)
        miter_end = np.array([style.miter_end for style in styles], dtype=np.float64)
        groups = np.clip(rest * group_start + alpha * group_end, 0.0, 1.0).tolist()
        miters = np.maximum(rest * miter_start + alpha * miter_end, 1.0).tolist()
        fixed = [style.colour or "" for style in styles]
        varying = [k for k, style in enumerate(styles) if style.colour is None]
        colours = []
        for f, value in enumerate(alphas.tolist()):
            if value in (0.0, 1.0):
                widths[f] = [0.0 if style.width_start is None
                             else _end_value(style.width_start, style.width_end, value)
                             for style in styles]
                opacities[f] = [unit_interval(_end_value(style.opacity_start,
                                                         style.opacity_end, value))
                                for style in styles]
            if not varying:
                colours.append(fixed)
                continue
            row = list(fixed)
            mixed: dict[tuple[str, str], str] = {}
            for k in varying:
                ends = (styles[k].colour_start, styles[k].colour_end)
                if ends not in mixed:
                    mixed[ends] = blend_colour(*ends, value)
                row[k] = mixed[ends]
            colours.append(row)
        return widths, opacities, colours, groups, miters

#: Where an item's geometry is in a frame's sources: the blend, key i's carried stack, key j's.
_GEOMETRY = {"blend": 0, "carry_a": 1, "carry_b": 2}


def group_motion(group: ArticulatedGroup, parent_similarity: Similarity, layer: LayerMotion,
                 parent: LayerMotion | None,
                 groups: Sequence[tuple[Similarity, LayerMotion]] = ()
                 ) -> tuple[Similarity, LayerMotion]:
    """An articulated group's full similarity ``G∘A_p`` (key i's space to key j's) and its
    motion over the span: turning and scaling about the group's centre ``c`` (key j's space).

    An attached group hangs from its layer's motion, or from the motion of the group it
    names as its parent (``groups``: the full similarities and motions of the layer's
    groups before it): its own similarity relative to that one, about the joint ``c``,
    which travels with what it hangs from. A free one moves from the layer's parent like a
    layer of its own, about ``c`` carried back by ``G`` at key i. Either way the keys are
    exact: ``A_k = (G∘A_p)⁻¹`` at α = 0 and the identity at α = 1 (``placement``).
    """
    full = group.similarity.compose(parent_similarity)
    above: LayerMotion | None
    if group.parent is not None:
        carrier, above = groups[group.parent]
    elif group.attached:
        carrier, above = layer.full_similarity, layer
    else:
        carrier, above = full, parent
    centre = np.asarray(group.centre, dtype=np.float64)
    back = carrier.inverse().apply(centre)
    return full, layer_motion(full, (float(back[0]), float(back[1])),
                              (float(centre[0]), float(centre[1])), above)


def _region_motion(region: Region, curve_motions: dict[str, int]) -> int:
    """The motion a matched region follows: the articulated group holding most of its key-i
    contour curves, when they are at least half of them; else the layer's (0)."""
    contour = list(dict.fromkeys(region.contour))
    if not contour or not curve_motions:
        return 0
    counts: dict[int, int] = {}
    for curve_id in contour:
        motion = curve_motions.get(curve_id, 0)
        counts[motion] = counts.get(motion, 0) + 1
    motion, count = max(counts.items(), key=lambda entry: (entry[1], -entry[0]))
    return motion if 2 * count >= len(contour) else 0


def leading_part(points: FloatArray, share: float) -> FloatArray:
    """The start of a piecewise cubic ``(3n+1, 2)`` up to global parameter ``share`` in
    [0, 1] (segments take shares of the parameter by their length, ``bezier.parameter_breaks``),
    the last segment split there: ``(3m+1, 2)``, ``m ≤ n``; the curve itself for ``share ≥ 1``,
    its first point for ``share ≤ 0``."""
    if share >= 1.0 or points.shape[0] < 4:
        return points
    if share <= 0.0:
        return points[:1]
    index, local = locate(points, [share])
    segment = int(index[0])
    head = points[:3 * segment + 1]
    part = float(local[0])
    if part <= 0.0:
        return head
    left, _ = split_segment(points[3 * segment:3 * segment + 4], part)
    return np.concatenate((head, left[1:]))


def _end_value(start: float, end: float, alpha: float) -> float:
    """A width or opacity at a key (α = 0 or 1), non-negative."""
    value = blend_value(start, end, alpha)
    return value if value > 0.0 else 0.0

def _joined(parts: Sequence[IntArray]) -> IntArray:
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.intp)

def plan_span(scene: Scene, project: Project, pair: PairCorrespondence,
              timings: Timings | None = None) -> SpanPlan:
    """Prepare a span once (equalisation and everything else that does not depend on α)."""
    return SpanPlan(scene, project, pair, timings)
