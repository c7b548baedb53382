"""Synthetic layered scenes with known stroke correspondence, for benchmarks and tests.

Each layer is a "body part": a few guidelines (simple strokes of 1–3 cubic segments: an
outline arc, a spine, a joint circle, a cross line) and final-art strokes drawn around
them the way details of a drawing are: contour strokes that follow a guideline at a small
offset over part of its length, and small detail strokes (ticks, hooks, little loops) next to
a guideline. Everything is drawn once in the part's model frame; each key poses it with

* a smooth non-rigid warp of the model frame (a sum of low-frequency sine waves, amplitude
  ``warp`` times the part's size), different in every key;
* a rotation about the part's centre that turns by about ``rotation_deg`` (±20 %, random
  sign) from one key to the next, a scale change of up to ±25 % and a translation;
* hand-drawn noise: each stroke shifts a little as a whole and its control points jitter.

Strokes present in one key only (``extra_fraction`` of the strokes per key) are drawn the
same way. No stroke runs along another one within :data:`MIN_STROKE_SEPARATION` (drawn
strokes do not lie on top of each other; no matcher could tell such doubles apart); when
the band along the guidelines is full, a stroke becomes a loose detail elsewhere on the part
(texture, hatching). A key's warp never folds the drawing (:data:`MAX_WARP_STRAIN`).
Stroke order is shuffled and strokes are randomly reversed when asked. Curve ids
are random per key: they never tell which strokes correspond (the matcher must not use
them anyway). The :class:`GroundTruth` says which do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import numpy.typing as npt

from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Scene

FloatArray = npt.NDArray[np.float64]

CANVAS_WIDTH = 1920.0
CANVAS_HEIGHT = 1080.0

#: A body part's radius in canvas units (the guides span about twice that), for up to
#: :data:`CURVES_AT_BASE_SIZE` strokes; parts with more strokes grow so that the density of
#: strokes stays that of a drawing (radius ∝ √strokes), and the canvas grows with them.
PART_RADIUS_RANGE = (110.0, 200.0)
CURVES_AT_BASE_SIZE = 60

#: Hand-drawn noise, canvas units: a stroke's own shift and its control points' jitter.
STROKE_SHIFT_SIGMA = 1.2
POINT_JITTER_SIGMA = 0.6

#: Largest gradient of a key's warp of the model frame: a bound on how much the drawing
#: stretches or shears locally (below 1 it never folds; two keys' warps compose).
MAX_WARP_STRAIN = 0.35

#: Contour strokes sit this far from their guideline (canvas units, either side).
CONTOUR_OFFSET_RANGE = (3.0, 45.0)

#: Share of the final-art strokes that are small details rather than contour strokes.
DETAIL_SHARE = 0.4

#: Strokes of a drawing do not lie on top of each other: a new stroke is drawn again when
#: at least :data:`MAX_OVERLAP_SHARE` of its length runs within this distance (model
#: units) of strokes already drawn. Crossing strokes are fine.
MIN_STROKE_SEPARATION = 6.0
MAX_OVERLAP_SHARE = 0.5

#: Tries to place a stroke before one is accepted whatever its overlap.
MAX_PLACEMENT_TRIES = 8


@dataclass(frozen=True)
class GroundTruth:
    """Which strokes correspond between consecutive keys.

    Attributes:
        pairs: for ``(layer path, key index i, key index i+1)``, the true ``(id in key i,
            id in key i+1)`` pairs of final-art curves.
        guide_pairs: the same for guidelines.
    """

    pairs: Mapping[tuple[str, int, int], frozenset[tuple[str, str]]] = field(
        default_factory=dict)
    guide_pairs: Mapping[tuple[str, int, int], frozenset[tuple[str, str]]] = field(
        default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "pairs", MappingProxyType(dict(self.pairs)))
        object.__setattr__(self, "guide_pairs", MappingProxyType(dict(self.guide_pairs)))

    def for_pair(self, layer: str, key_i: int, key_j: int) -> frozenset[tuple[str, str]]:
        """The true final-art pairs of a layer between two consecutive keys."""
        return self.pairs.get((layer, key_i, key_j), frozenset())


def catmull_rom(anchors: npt.ArrayLike) -> FloatArray:
    """Cubic Bézier control points ``(3(m−1)+1, 2)`` of the Catmull–Rom spline through
    ``m ≥ 2`` anchors ``(m, 2)``."""
    points = np.asarray(anchors, dtype=np.float64)
    padded = np.concatenate((2 * points[:1] - points[1:2], points, 2 * points[-1:] - points[-2:-1]))
    result = [points[0]]
    for k in range(points.shape[0] - 1):
        p0, p1, p2, p3 = padded[k], padded[k + 1], padded[k + 2], padded[k + 3]
        result.extend((p1 + (p2 - p0) / 6.0, p2 - (p3 - p1) / 6.0, p2))
    return np.array(result)


@dataclass(frozen=True)
class _Track:
    """A guideline as a dense polyline with its arc length and unit normals."""

    points: FloatArray  # (m, 2)
    along: FloatArray  # (m,) arc length from the start
    normals: FloatArray  # (m, 2)

    @classmethod
    def of(cls, path: FloatArray) -> _Track:
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        tangent = np.gradient(path, axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1), 1e-12)[:, None]
        return cls(path, np.concatenate(([0.0], np.cumsum(steps))),
                   np.stack((-tangent[:, 1], tangent[:, 0]), axis=-1))

    @property
    def length(self) -> float:
        return float(self.along[-1])

    def at(self, fractions: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Points and unit normals at arc-length ``fractions`` of the length, ``(k, 2)`` each."""
        where = np.clip(fractions, 0.0, 1.0) * self.along[-1]
        index = np.clip(np.searchsorted(self.along, where, side="right") - 1, 0,
                        self.along.shape[0] - 2)
        width = np.maximum(self.along[index + 1] - self.along[index], 1e-12)
        u = ((where - self.along[index]) / width)[:, None]
        points = (1 - u) * self.points[index] + u * self.points[index + 1]
        normals = (1 - u) * self.normals[index] + u * self.normals[index + 1]
        normals /= np.maximum(np.linalg.norm(normals, axis=1), 1e-12)[:, None]
        return points, normals


def _guide_shapes(rng: np.random.Generator, radius: float, count: int,
                  ) -> tuple[list[FloatArray], list[_Track]]:
    """``count`` distinct guidelines (1–3 segments) and a dense polyline of each."""
    guides, paths = [], []
    kinds = ["outline", "spine", "joint", "cross"]
    for index in range(count):
        kind = kinds[index % len(kinds)] if index < len(kinds) else str(rng.choice(kinds))
        segments = int(rng.integers(1, 4))
        if kind == "outline":
            start = rng.uniform(0, 2 * math.pi)
            sweep = rng.uniform(0.6, 1.6) * math.pi
            a, b = radius * rng.uniform(0.7, 1.0), radius * rng.uniform(0.45, 0.8)
            angles = start + sweep * np.linspace(0, 1, segments + 1)
            anchors = np.stack((a * np.cos(angles), b * np.sin(angles)), axis=-1)
        elif kind == "spine":
            angle = rng.uniform(0, math.pi)
            direction = np.array([math.cos(angle), math.sin(angle)])
            normal = np.array([-direction[1], direction[0]])
            along = np.linspace(-1, 1, segments + 1) * radius * rng.uniform(0.6, 1.0)
            bend = rng.uniform(-0.25, 0.25) * radius * (1 - (along / radius) ** 2)
            offset = rng.uniform(-0.3, 0.3) * radius * normal
            anchors = along[:, None] * direction + bend[:, None] * normal + offset
        elif kind == "joint":
            centre = rng.uniform(-0.6, 0.6, 2) * radius
            size = radius * rng.uniform(0.15, 0.3)
            angles = rng.uniform(0, 2 * math.pi) + np.linspace(0, 2 * math.pi * 0.85,
                                                               max(segments, 2) + 1)
            anchors = centre + size * np.stack((np.cos(angles), np.sin(angles)), axis=-1)
        else:
            centre = rng.uniform(-0.5, 0.5, 2) * radius
            angle = rng.uniform(0, math.pi)
            direction = np.array([math.cos(angle), math.sin(angle)])
            length = radius * rng.uniform(0.35, 0.7)
            along = np.linspace(-0.5, 0.5, segments + 1) * length
            anchors = centre + along[:, None] * direction + rng.normal(
                0, 0.05 * length, (segments + 1, 2))
        guide = catmull_rom(anchors)
        guides.append(guide)
        paths.append(_Track.of(_dense(guide)))
    return guides, paths


def _dense(points: FloatArray, per_segment: int = 24) -> FloatArray:
    """A dense polyline ``(m, 2)`` of a piecewise cubic ``(3n+1, 2)``."""
    t = np.linspace(0, 1, per_segment + 1)[:-1]
    basis = np.stack(((1 - t) ** 3, 3 * (1 - t) ** 2 * t, 3 * (1 - t) * t**2, t**3), axis=-1)
    count = (points.shape[0] - 1) // 3
    parts = [basis @ points[3 * k:3 * k + 4] for k in range(count)]
    return np.concatenate((*parts, points[-1:]))


def _art_stroke(rng: np.random.Generator, base_radius: float, growth: float,
                guide_paths: list[_Track]) -> FloatArray:
    """One final-art stroke near a guideline, in the model frame.

    Stroke sizes follow ``base_radius`` (the part's radius before it grew for many strokes);
    the band around the guidelines that strokes fill widens with ``growth``.
    """
    track = guide_paths[int(rng.integers(len(guide_paths)))]
    if rng.random() >= DETAIL_SHARE:
        # contour: follow a stretch of the guideline at an offset, with a little wobble
        span = min(0.9, rng.uniform(0.4, 1.2) * base_radius / max(track.length, 1e-9))
        start = rng.uniform(0, 1 - span)
        segments = int(rng.integers(2, 6))
        fractions = start + span * np.linspace(0, 1, segments + 1)
        points, normals = track.at(fractions)
        offset = rng.uniform(*CONTOUR_OFFSET_RANGE) * growth * rng.choice([-1.0, 1.0])
        wobble = rng.normal(0, 2.0, segments + 1)
        anchors = points + (offset + wobble)[:, None] * normals
    else:
        # detail: a small tick, hook or loop beside the guideline
        point, normal = track.at(np.array([rng.uniform(0, 1)]))
        size = rng.uniform(0.06, 0.2) * base_radius
        centre = point[0] + normal[0] * rng.uniform(-40.0, 40.0) * growth
        segments = int(rng.integers(2, 5))
        start = rng.uniform(0, 2 * math.pi)
        sweep = rng.uniform(0.5, 1.8) * math.pi
        angles = start + sweep * np.linspace(0, 1, segments + 1)
        radii = size * rng.uniform(0.5, 1.0, segments + 1)
        anchors = centre + radii[:, None] * np.stack((np.cos(angles), np.sin(angles)), axis=-1)
    return catmull_rom(anchors)


class _Occupancy:
    """Where strokes were drawn so far: a boolean raster of the model frame, cells half
    the separation wide, each stroke marking the cells within the separation of it."""

    def __init__(self, half_extent: float, separation: float) -> None:
        self.cell = separation / 2.0
        self.half_extent = half_extent
        self.reach = math.ceil(separation / self.cell)
        self.size = math.ceil(2.0 * half_extent / self.cell) + 1
        padded = self.size + 2 * self.reach
        self.grid = np.zeros((padded, padded), dtype=bool)
        dx, dy = np.meshgrid(np.arange(-self.reach, self.reach + 1),
                             np.arange(-self.reach, self.reach + 1))
        inside = (dx**2 + dy**2) * self.cell**2 <= separation**2
        self.offset_x, self.offset_y = dx[inside], dy[inside]

    def _cells(self, points: FloatArray) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        index = np.floor((points + self.half_extent) / self.cell).astype(np.intp)
        index = np.clip(index, 0, self.size - 1) + self.reach
        return index[:, 0], index[:, 1]

    def overlap(self, samples: FloatArray) -> float:
        """Share of ``samples`` ``(m, 2)`` within the separation of strokes already drawn."""
        ix, iy = self._cells(samples)
        return float(self.grid[iy, ix].mean()) if samples.shape[0] else 0.0

    def add(self, samples: FloatArray) -> None:
        ix, iy = self._cells(samples)
        self.grid[iy[:, None] + self.offset_y[None, :], ix[:, None] + self.offset_x[None, :]] = (
            True)


def _trace(points: FloatArray, spacing: float) -> FloatArray:
    """Points along a piecewise cubic ``(3n+1, 2)`` about ``spacing`` apart at most."""
    polygon = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    segments = max((points.shape[0] - 1) // 3, 1)
    return _dense(points, per_segment=max(2, math.ceil(polygon / spacing / segments)))


def _loose_detail(rng: np.random.Generator, base_radius: float, radius: float) -> FloatArray:
    """A small detail stroke anywhere on the part (hatching, texture), in the model frame."""
    where = rng.uniform(0, 1) ** 0.5 * radius * 1.2
    angle = rng.uniform(0, 2 * math.pi)
    centre = where * np.array([math.cos(angle), math.sin(angle)])
    size = rng.uniform(0.06, 0.2) * base_radius
    segments = int(rng.integers(2, 5))
    start = rng.uniform(0, 2 * math.pi)
    angles = start + rng.uniform(0.5, 1.8) * math.pi * np.linspace(0, 1, segments + 1)
    radii = size * rng.uniform(0.5, 1.0, segments + 1)
    return catmull_rom(centre + radii[:, None] * np.stack((np.cos(angles), np.sin(angles)),
                                                          axis=-1))


def _placed_stroke(rng: np.random.Generator, base_radius: float, radius: float, growth: float,
                   guide_paths: list[_Track], occupancy: _Occupancy) -> FloatArray:
    """A final-art stroke that does not run along one already drawn (see
    :data:`MIN_STROKE_SEPARATION`): near a guideline when there is room, else a loose
    detail anywhere on the part."""
    for attempt in range(2 * MAX_PLACEMENT_TRIES):
        stroke = (_art_stroke(rng, base_radius, growth, guide_paths)
                  if attempt < MAX_PLACEMENT_TRIES else _loose_detail(rng, base_radius, radius))
        samples = _trace(stroke, occupancy.cell)
        if occupancy.overlap(samples) < MAX_OVERLAP_SHARE:
            break
    occupancy.add(samples)
    return stroke


@dataclass(frozen=True)
class _Pose:
    """How a key places a part: warp of the model frame, then rotation, scale, move."""

    angle: float
    scale: float
    centre: FloatArray
    wave_amplitude: FloatArray  # (W, 2)
    wave_frequency: FloatArray  # (W, 2)
    wave_phase: FloatArray  # (W, 2)

    def apply(self, points: FloatArray) -> FloatArray:
        arguments = points @ self.wave_frequency.T + self.wave_phase[:, 0]  # (N, W)
        bent = points + np.sin(arguments) @ self.wave_amplitude
        c, s = math.cos(self.angle), math.sin(self.angle)
        rotated = bent @ np.array([[c, s], [-s, c]])
        return self.centre + self.scale * rotated


def _pose(rng: np.random.Generator, radius: float, angle: float, scale: float,
          centre: FloatArray, warp: float) -> _Pose:
    waves = 3
    frequency = rng.normal(0, 1, (waves, 2)) * (1.2 / radius)
    amplitude = rng.normal(0, 1, (waves, 2)) * (warp * radius / math.sqrt(waves))
    # a drawing bends, it does not fold: bound the warp's gradient (Σ |a|·|ω| per axis)
    strain = float(np.abs(amplitude).sum(axis=1) @ np.linalg.norm(frequency, axis=1))
    if strain > MAX_WARP_STRAIN:
        amplitude *= MAX_WARP_STRAIN / strain
    phase = rng.uniform(0, 2 * math.pi, (waves, 2))
    return _Pose(angle, scale, centre, amplitude, frequency, phase)


def _random_id(rng: np.random.Generator, used: set[str]) -> str:
    while True:
        candidate = f"path{int(rng.integers(16**6)):06x}"
        if candidate not in used:
            used.add(candidate)
            return candidate


def generate_scene(layers: int, guides_per_key: int, curves_per_key: int, keys: int,
                   inbetweens: int, *, rotation_deg: float = 40, warp: float = 0.1,
                   extra_fraction: float = 0.05, shuffle: bool = True, reverse: bool = True,
                   seed: int = 0) -> tuple[Scene, GroundTruth]:
    """A layered scene with known correspondence (see the module docstring).

    Args:
        layers: number of (top-level) layers, ``part0``, ``part1``, …
        guides_per_key: guidelines per layer and key.
        curves_per_key: final-art strokes per layer and key, extras included.
        keys: number of key frames.
        inbetweens: frames between consecutive keys (key frames are ``inbetweens + 1``
            apart, the first at frame 1).
        rotation_deg: how much each part turns from one key to the next, degrees (±20 %).
        warp: amplitude of the non-rigid warp, as a fraction of the part's radius.
        extra_fraction: share of each key's strokes that no other key has.
        shuffle: shuffle the strokes' order in every key.
        reverse: reverse each stroke's direction with probability 1/2.
        seed: random seed; the same arguments give the same scene.

    Returns:
        the scene and its ground truth.
    """
    rng = np.random.default_rng(seed)
    growth = math.sqrt(max(1.0, curves_per_key / CURVES_AT_BASE_SIZE))
    canvas_width = max(CANVAS_WIDTH, 5.0 * PART_RADIUS_RANGE[1] * growth)
    canvas_height = max(CANVAS_HEIGHT, 5.0 * PART_RADIUS_RANGE[1] * growth)
    extras_per_key = round(extra_fraction * curves_per_key)
    shared = max(curves_per_key - extras_per_key, 0)
    layer_list: list[Layer] = []
    contents: list[dict[str, LayerKey]] = [{} for _ in range(keys)]
    truth: dict[tuple[str, int, int], frozenset[tuple[str, str]]] = {}
    guide_truth: dict[tuple[str, int, int], frozenset[tuple[str, str]]] = {}
    for layer_index in range(layers):
        path = f"part{layer_index}"
        layer_list.append(Layer(path, path))
        base_radius = float(rng.uniform(*PART_RADIUS_RANGE))
        radius = base_radius * growth
        guides, guide_paths = _guide_shapes(rng, radius, guides_per_key)
        occupancy = _Occupancy(1.6 * radius + 80.0 * growth, MIN_STROKE_SEPARATION)
        strokes = [_placed_stroke(rng, base_radius, radius, growth, guide_paths, occupancy)
                   for _ in range(shared)]
        extras = [[_placed_stroke(rng, base_radius, radius, growth, guide_paths, occupancy)
                   for _ in range(extras_per_key)] for _ in range(keys)]
        angle = float(rng.uniform(0, 2 * math.pi))
        scale = 1.0
        margin = min(2.2 * radius, canvas_height / 2)
        centre = np.array([rng.uniform(margin, canvas_width - margin),
                           rng.uniform(margin, canvas_height - margin)])
        ids_by_key: list[list[str]] = []
        guide_ids_by_key: list[list[str]] = []
        for key_index in range(keys):
            if key_index > 0:
                turn = math.radians(rotation_deg) * rng.uniform(0.8, 1.2)
                angle += turn * rng.choice([-1.0, 1.0])
                scale *= float(rng.uniform(0.8, 1.25))
                centre = centre + rng.uniform(-80, 80, 2)
            pose = _pose(rng, radius, angle, scale, centre, warp)
            used: set[str] = set()

            def drawn(points: FloatArray, pose: _Pose = pose) -> FloatArray:
                moved = pose.apply(points + rng.normal(0, STROKE_SHIFT_SIGMA, 2))
                moved = moved + rng.normal(0, POINT_JITTER_SIGMA, moved.shape)
                if reverse and rng.random() < 0.5:
                    moved = moved[::-1].copy()
                return moved

            stroke_ids = [_random_id(rng, used) for _ in strokes]
            extra_ids = [_random_id(rng, used) for _ in extras[key_index]]
            guide_ids = [_random_id(rng, used) for _ in guides]
            art = [Curve(i, drawn(p)) for i, p in zip(stroke_ids, strokes, strict=True)]
            art += [Curve(i, drawn(p)) for i, p in zip(extra_ids, extras[key_index],
                                                         strict=True)]
            guide_curves = [Curve(i, drawn(p), stroke="#4fa3ff")
                            for i, p in zip(guide_ids, guides, strict=True)]
            if shuffle:
                art = [art[k] for k in rng.permutation(len(art))]
                guide_curves = [guide_curves[k] for k in rng.permutation(len(guide_curves))]
            contents[key_index][path] = LayerKey(
                guides=tuple(guide_curves), curves=tuple(art),
                pivot=(float(centre[0]), float(centre[1])), z=float(layer_index))
            ids_by_key.append(stroke_ids)
            guide_ids_by_key.append(guide_ids)
        for key_index in range(keys - 1):
            truth[(path, key_index, key_index + 1)] = frozenset(
                zip(ids_by_key[key_index], ids_by_key[key_index + 1], strict=True))
            guide_truth[(path, key_index, key_index + 1)] = frozenset(
                zip(guide_ids_by_key[key_index], guide_ids_by_key[key_index + 1],
                    strict=True))
    scene = Scene(canvas_width, canvas_height, layers=tuple(layer_list), keys=tuple(
        Key(1 + k * (inbetweens + 1), f"generated key {k}", contents[k]) for k in range(keys)))
    return scene, GroundTruth(truth, guide_truth)
