"""Frame-by-frame redrawn line art: held-out frames of generated sequences, against three
baselines, by the real-art benchmark's protocol.

    python -m benchmarks.redrawn [--out DIR] [--seed N] [--sequences N] [--drawings N]
                                 [--windows 3 5] [--effects NAME ...]
                                 [--strength NAME=VALUE ...] [--json FILE]

A person who animates frame by frame draws every drawing again: the strokes come in another
order, have new ids, run either way, one stroke becomes two or two become one, the nodes sit
elsewhere and the line boils. Nothing of the file's structure says which stroke is which;
only shape does. This generator makes such sequences and scores them with
``benchmarks.realart`` (the same files, held-out protocol, metric, baselines and tables).

The model: a line-art figure of 32 strokes in one layer (head, face, hair, torso, two arms of
upper arm, forearm and hand, two legs of thigh, shin and foot) on a skeleton; a motion poses
it at every drawing (rotation of limbs about their joints, a head turn that slides the face
across the head, squash and stretch about the feet, a lean, translation): ``walk``, ``wave``,
``hop`` and ``turn``, cycled over the sequences (each further round shifts the motion's phase).
Every drawing, held-out ones included, is then redrawn on its own, seeded by the seed, the
sequence and the drawing (:class:`Redraw`):

* ``order``: that share of the strokes moves to new places in document order;
* ``ids``: every stroke gets a new random id (none shared between drawings); off, ids are the
  model's stroke names (``arm_l.upper.outer``), stable as in exported keyed animation;
* ``reverse``: each stroke is drawn the other way with this probability;
* ``split``: each open stroke longer than :data:`MIN_SPLIT_LENGTH` is drawn as two, cut at
  30–70 % of its length, with this probability;
* ``merge``: each pair of strokes that continue one another across a joint (an upper arm's
  contour and its forearm's) is drawn as one stroke with this probability;
* ``refit``: with this probability a stroke's nodes are placed again: a new number of cubic
  segments for its length (:data:`SEGMENT_LENGTHS`), nodes off the even spacing, a closed
  stroke starting elsewhere; otherwise the model's number of nodes at even spacing;
* ``boil``: line boil: every node moves by a normal jitter and the whole stroke by another,
  both of this standard deviation in line widths.

Configurations (``--effects``): ``none`` (the posed model, stable ids: the structure a keyed
export keeps), ``ids`` (new ids only), each other effect alone with new ids (ids are evidence
the engine reads; with stable ids an effect would be hidden by them), and ``all`` (every effect
at once, the realistic case). ``--strength NAME=VALUE`` sets an effect's strength for the
configurations that use it.

Printed: per configuration, the realart table of each window size (keyed layers; the figure's
one layer is keyed in every drawing, so all layers give the same); then one row per
configuration: pooled mean error of each method, best baseline, the engine's ratio to it and
the engine's wins against each baseline. The sequences are written under ``--out`` (default a
temporary folder, removed afterwards) in the realart corpus layout:
``CONFIG/NAME/NAME.NNNN.svg`` and ``CONFIG/NAME/seq.json``.

Not part of the test run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import numpy.typing as npt

from benchmarks.realart import (
    BASELINES,
    METHODS,
    Case,
    flatten_cubic,
    polyline_length,
    print_table,
    resample_fractions,
    score_corpus,
    summary,
)
from dilight_review.samples.make_samples import path_data, rot, smooth

FloatArray = npt.NDArray[np.float64]

CANVAS = 512.0
FPS = 24.0
#: Drawings are on twos: drawing k is at frame ``FIRST_FRAME + FRAME_STEP * k``.
FIRST_FRAME, FRAME_STEP = 1, 2
LAYER = "figure"
INK = "#1a1a1a"
LINE_WIDTH = 3.0
#: Open strokes shorter than this (canvas px) are never split.
MIN_SPLIT_LENGTH = 40.0
#: A refitted stroke gets between ``length / SEGMENT_LENGTHS[0]`` and
#: ``length / SEGMENT_LENGTHS[1]`` cubic segments (at least 1, 3 for a closed stroke).
SEGMENT_LENGTHS = (90.0, 30.0)
#: Nodes of a refitted stroke move off the even spacing by up to this share of a segment.
NODE_SHIFT = 0.3
#: Horizontal slide of the face (eyes, nose, mouth) across the head, px per unit of turn; hair
#: slides half as far.
FACE_SLIDE = 12.0


# The figure -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Bone:
    """A part of the skeleton turning about ``joint`` (rest pose, canvas px) on its parent."""

    name: str
    parent: str | None
    joint: tuple[float, float]


@dataclass(frozen=True)
class ModelStroke:
    """A stroke of the figure in the rest pose: anchors ``(m, 2)`` canvas px of a Catmull–Rom
    spline, the bone that carries it and how far it slides with a head turn (px per unit)."""

    name: str
    bone: str
    anchors: FloatArray
    closed: bool = False
    slide: float = 0.0

    @property
    def segments(self) -> int:
        """The model's number of cubic segments."""
        return len(self.anchors) if self.closed else len(self.anchors) - 1


HIPS = (256.0, 300.0)
#: Squash and stretch keep the feet on this line (canvas y).
GROUND = 452.0

BONES = (
    Bone("root", None, HIPS),
    Bone("torso", "root", HIPS),
    Bone("head", "torso", (256.0, 200.0)),
    Bone("upper_arm_l", "torso", (228.0, 212.0)),
    Bone("fore_arm_l", "upper_arm_l", (214.0, 262.0)),
    Bone("upper_arm_r", "torso", (284.0, 212.0)),
    Bone("fore_arm_r", "upper_arm_r", (298.0, 262.0)),
    Bone("thigh_l", "root", (240.0, 300.0)),
    Bone("shin_l", "thigh_l", (238.0, 372.0)),
    Bone("thigh_r", "root", (272.0, 300.0)),
    Bone("shin_r", "thigh_r", (274.0, 372.0)),
)


def _points(*xy: tuple[float, float]) -> FloatArray:
    return np.array(xy, dtype=np.float64)


def _loop(centre: tuple[float, float], radius: float, count: int) -> FloatArray:
    angles = -0.5 * math.pi + np.arange(count) * 2.0 * math.pi / count
    return np.asarray(centre) + radius * np.stack((np.cos(angles), np.sin(angles)), axis=-1)


def _limb(name: str, bone: str, start: tuple[float, float], end: tuple[float, float],
          half_width: float, bulge: float) -> list[ModelStroke]:
    """The two contour strokes of a limb from ``start`` to ``end`` (``NAME.outer`` on the
    figure's left of the bone, ``NAME.inner`` on its right), bulging by ``bulge`` px."""
    a, b = np.asarray(start), np.asarray(end)
    direction = (b - a) / np.linalg.norm(b - a)
    normal = np.array([direction[1], -direction[0]])
    strokes = []
    for side, label in ((1.0, "outer"), (-1.0, "inner")):
        offset = side * half_width * normal
        middle = (a + b) / 2 + offset + side * bulge * normal
        strokes.append(ModelStroke(f"{name}.{label}", bone,
                                   np.stack((a + offset, middle, b + offset))))
    return strokes


def figure() -> tuple[list[ModelStroke], list[tuple[str, str]]]:
    """The figure's strokes in document order, and the pairs of strokes that continue one
    another across a joint (the first's end meets the second's start)."""
    strokes = [
        ModelStroke("head", "head", _loop((256.0, 160.0), 34.0, 8), closed=True),
        ModelStroke("eye_l", "head", _points((238, 157), (244, 152), (250, 157)),
                    slide=FACE_SLIDE),
        ModelStroke("eye_r", "head", _points((262, 157), (268, 152), (274, 157)),
                    slide=FACE_SLIDE),
        ModelStroke("nose", "head", _points((256, 160), (252, 171), (259, 174)),
                    slide=FACE_SLIDE),
        ModelStroke("mouth", "head", _points((244, 181), (256, 188), (268, 181)),
                    slide=FACE_SLIDE),
        ModelStroke("hair_1", "head", _points((230, 146), (238, 124), (254, 117)),
                    slide=FACE_SLIDE / 2),
        ModelStroke("hair_2", "head", _points((248, 126), (262, 113), (277, 123)),
                    slide=FACE_SLIDE / 2),
        ModelStroke("hair_3", "head", _points((268, 128), (283, 136), (290, 152)),
                    slide=FACE_SLIDE / 2),
        ModelStroke("torso_l", "torso", _points((232, 210), (225, 240), (229, 272),
                                                (238, 300))),
        ModelStroke("torso_r", "torso", _points((280, 210), (287, 240), (283, 272),
                                                (274, 300))),
        ModelStroke("collar", "torso", _points((234, 206), (256, 215), (278, 206))),
        ModelStroke("belt", "torso", _points((236, 294), (256, 302), (276, 294))),
    ]
    chains = []
    for side, sign in (("l", -1.0), ("r", 1.0)):
        shoulder = next(b.joint for b in BONES if b.name == f"upper_arm_{side}")
        elbow = next(b.joint for b in BONES if b.name == f"fore_arm_{side}")
        wrist = (elbow[0] + sign * 8.0, elbow[1] + 50.0)
        hip = next(b.joint for b in BONES if b.name == f"thigh_{side}")
        knee = next(b.joint for b in BONES if b.name == f"shin_{side}")
        ankle = (knee[0] - sign * 2.0, 440.0)
        upper = _limb(f"arm_{side}.upper", f"upper_arm_{side}", shoulder, elbow, 7.0, 1.5)
        fore = _limb(f"arm_{side}.fore", f"fore_arm_{side}", elbow, wrist, 6.0, 1.0)
        thigh = _limb(f"leg_{side}.thigh", f"thigh_{side}", hip, knee, 9.0, 2.0)
        shin = _limb(f"leg_{side}.shin", f"shin_{side}", knee, ankle, 7.0, 1.5)
        hand = ModelStroke(f"arm_{side}.hand", f"fore_arm_{side}",
                           _loop((wrist[0], wrist[1] + 9.0), 9.0, 5), closed=True)
        toe = ankle[0] + sign * 26.0
        foot = ModelStroke(f"leg_{side}.foot", f"shin_{side}",
                           _points((ankle[0] - sign * 8, ankle[1] + 2),
                                   (ankle[0] - sign * 6, GROUND),
                                   (toe, GROUND), (toe + sign * 2, ankle[1] + 4)))
        strokes += [*upper, *fore, hand, *thigh, *shin, foot]
        chains += [(upper[0].name, fore[0].name), (upper[1].name, fore[1].name),
                   (thigh[0].name, shin[0].name), (thigh[1].name, shin[1].name)]
    return strokes, chains


# Motion -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Pose:
    """The figure at one drawing: each bone's turn about its joint (degrees, clockwise on
    screen), the head turn (−1 … 1), squash (height ×, width ÷ √), lean about the hips
    (degrees) and translation (canvas px)."""

    angles: dict[str, float]
    turn: float = 0.0
    squash: float = 1.0
    lean: float = 0.0
    offset: tuple[float, float] = (0.0, 0.0)


def _walk(t: float) -> Pose:
    phase = 2.0 * math.pi * t
    swing = math.sin(phase)
    return Pose({"thigh_l": 28 * swing, "thigh_r": -28 * swing,
                 "shin_l": -12 + 14 * math.cos(phase), "shin_r": 12 + 14 * math.cos(phase),
                 "upper_arm_l": -22 * swing, "upper_arm_r": -22 * swing,
                 "fore_arm_l": -14 - 8 * swing, "fore_arm_r": 14 - 8 * swing,
                 "torso": 3 * math.sin(2 * phase), "head": -4 * math.sin(2 * phase)},
                offset=(-60.0 + 120.0 * t, -8.0 * abs(math.sin(phase))))


def _wave(t: float) -> Pose:
    phase = 2.0 * math.pi * t
    return Pose({"upper_arm_r": -125 + 12 * math.sin(phase),
                 "fore_arm_r": -25 + 38 * math.sin(2 * phase),
                 "upper_arm_l": 8 * math.sin(phase), "fore_arm_l": 6,
                 "head": 9 * math.sin(phase), "torso": -4 * math.sin(phase),
                 "thigh_l": 3, "thigh_r": -3},
                turn=0.8 * math.sin(phase), lean=-3 * math.sin(phase))


def _hop(t: float) -> Pose:
    t = t**0.8  # quick take-off, slow landing: no two drawings repeat a pose
    rise = math.sin(math.pi * t)
    crouch = 1.0 - rise
    return Pose({"upper_arm_l": 25 + 80 * rise, "upper_arm_r": -25 - 80 * rise,
                 "fore_arm_l": 20 * rise, "fore_arm_r": -20 * rise,
                 "thigh_l": 8 + 14 * crouch, "thigh_r": -8 - 14 * crouch,
                 "shin_l": -8 - 24 * crouch, "shin_r": 8 + 24 * crouch,
                 "head": -6 * rise},
                squash=1.0 - 0.2 * math.cos(2.0 * math.pi * t), offset=(0.0, -45.0 * rise))


def _turn(t: float) -> Pose:
    return Pose({"head": 10 * math.sin(2 * math.pi * t), "torso": 7 * math.sin(math.pi * t),
                 "upper_arm_l": 15 + 40 * t, "fore_arm_l": -10 - 60 * t,
                 "upper_arm_r": -15 - 20 * math.sin(math.pi * t), "fore_arm_r": 30 * t,
                 "thigh_l": 5 * t, "thigh_r": -5 * t},
                turn=-1.0 + 2.0 * t, lean=5 * math.sin(math.pi * t),
                offset=(30.0 * math.sin(math.pi * t), 0.0))


MOTIONS: dict[str, Callable[[float], Pose]] = {
    "walk": _walk, "wave": _wave, "hop": _hop, "turn": _turn}
#: Each further round of the motions shifts their time by this share of a sequence.
PHASE_STEP = 0.37


def _about(point: tuple[float, float], degrees: float) -> FloatArray:
    """The 3 × 3 affine turning by ``degrees`` (clockwise on screen) about ``point``."""
    matrix = np.eye(3)
    turn = rot(degrees)
    matrix[:2, :2] = turn
    matrix[:2, 2] = np.asarray(point) - turn @ np.asarray(point)
    return matrix


def bone_transforms(pose: Pose) -> dict[str, FloatArray]:
    """Each bone's 3 × 3 affine from the rest pose to the drawing (forward kinematics)."""
    placement = np.eye(3)
    placement[:2, 2] = pose.offset
    squash = np.diag([1.0 / math.sqrt(pose.squash), pose.squash, 1.0])
    squash[:2, 2] = (HIPS[0] * (1.0 - squash[0, 0]), GROUND * (1.0 - pose.squash))
    world: dict[str, FloatArray] = {}
    for bone in BONES:
        base = (placement @ squash @ _about(HIPS, pose.lean) if bone.parent is None
                else world[bone.parent])
        world[bone.name] = base @ _about(bone.joint, pose.angles.get(bone.name, 0.0))
    return world


@dataclass(frozen=True)
class Posed:
    """A model stroke in one drawing: its dense polyline ``(m, 2)`` (canvas px)."""

    name: str
    polyline: FloatArray
    closed: bool
    segments: int


def posed_figure(strokes: Sequence[ModelStroke], pose: Pose) -> list[Posed]:
    """Every stroke of the figure posed, document order."""
    world = bone_transforms(pose)
    result = []
    for stroke in strokes:
        rest = flatten_cubic(smooth(stroke.anchors, closed=stroke.closed), stroke.closed)
        rest = rest + np.array([stroke.slide * pose.turn, 0.0])
        matrix = world[stroke.bone]
        result.append(Posed(stroke.name, rest @ matrix[:2, :2].T + matrix[:2, 2],
                            stroke.closed, stroke.segments))
    return result


# Redrawing --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Redraw:
    """How strongly each drawing is redrawn (see the module docstring)."""

    order: float = 0.0
    ids: bool = False
    reverse: float = 0.0
    split: float = 0.0
    merge: float = 0.0
    refit: float = 0.0
    boil: float = 0.0


#: Every effect at the strength of a person redrawing each drawing.
DEFAULT_STRENGTHS = Redraw(order=1.0, ids=True, reverse=0.5, split=0.15, merge=0.25,
                           refit=1.0, boil=0.25)
EFFECTS = tuple(f.name for f in fields(Redraw))
CONFIGURATIONS = ("none", *EFFECTS, "all")


def configuration(name: str, strengths: Redraw = DEFAULT_STRENGTHS) -> Redraw:
    """The redraw of a configuration: ``none``, ``all``, or one effect (with new ids)."""
    if name == "none":
        return Redraw()
    if name == "all":
        return strengths
    return replace(Redraw(ids=True), **{name: getattr(strengths, name)})


@dataclass(frozen=True)
class Drawn:
    """A stroke as written: id, control points ``(3n+1, 2)``, closed."""

    id: str
    points: FloatArray
    closed: bool


def _cut(polyline: FloatArray, fraction: float) -> tuple[FloatArray, FloatArray]:
    """A polyline ``(m, 2)`` cut at ``fraction`` of its length into two that meet there."""
    along = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(polyline, axis=0),
                                                            axis=1))))
    at = fraction * along[-1]
    point = resample_fractions(polyline, np.array([fraction]))
    return (np.concatenate((polyline[along < at], point)),
            np.concatenate((point, polyline[along > at])))


def _nodes(stroke: Posed, redraw: Redraw, rng: np.random.Generator) -> FloatArray:
    """The anchors ``(k, 2)`` a stroke is drawn through (Catmull–Rom), refitted and boiled."""
    refit = rng.random() < redraw.refit
    count = stroke.segments
    shift = 0.0
    if refit:
        length = polyline_length(stroke.polyline)
        low = max(math.ceil(length / SEGMENT_LENGTHS[0]), 3 if stroke.closed else 1)
        high = max(math.ceil(length / SEGMENT_LENGTHS[1]), low)
        count = int(rng.integers(low, high + 1))
        shift = NODE_SHIFT
    if stroke.closed:
        start = float(rng.random()) if refit else 0.0
        fractions = (start + (np.arange(count) + rng.uniform(-shift, shift, count)) / count) % 1.0
        fractions = np.sort(fractions)
    else:
        inner = (np.arange(1, count) + rng.uniform(-shift, shift, count - 1)) / count
        fractions = np.concatenate(([0.0], np.sort(inner), [1.0]))
    nodes = resample_fractions(stroke.polyline, fractions)
    sigma = redraw.boil * LINE_WIDTH
    return nodes + rng.normal(0.0, sigma, nodes.shape) + rng.normal(0.0, sigma, 2)


def redrawn(posed: Sequence[Posed], chains: Sequence[tuple[str, str]], redraw: Redraw,
            rng: np.random.Generator) -> list[Drawn]:
    """One drawing of the posed figure redrawn by ``redraw``; every random choice from
    ``rng``, in a fixed order (the same generator state gives the same drawing)."""
    strokes = {stroke.name: stroke for stroke in posed}
    names = [stroke.name for stroke in posed]
    for first, second in chains:
        if rng.random() < redraw.merge and first in strokes and second in strokes:
            a, b = strokes.pop(first), strokes.pop(second)
            joined = Posed(f"{first}+{second}", np.concatenate((a.polyline, b.polyline)),
                           False, a.segments + b.segments)
            strokes[joined.name] = joined
            names[names.index(first)] = joined.name
            names.remove(second)
    pieces: list[Posed] = []
    for name in names:
        stroke = strokes[name]
        if (not stroke.closed and rng.random() < redraw.split
                and polyline_length(stroke.polyline) > MIN_SPLIT_LENGTH):
            fraction = float(rng.uniform(0.3, 0.7))
            halves = _cut(stroke.polyline, fraction)
            counts = (max(1, round(stroke.segments * fraction)),
                      max(1, round(stroke.segments * (1.0 - fraction))))
            pieces += [Posed(f"{name}.{k + 1}", half, False, count)
                       for k, (half, count) in enumerate(zip(halves, counts, strict=True))]
        else:
            pieces.append(stroke)
    drawn = []
    for stroke in pieces:
        nodes = _nodes(stroke, redraw, rng)
        if rng.random() < redraw.reverse:
            nodes = nodes[::-1].copy()
        drawn.append(Drawn(stroke.name, smooth(nodes, closed=stroke.closed), stroke.closed))
    moved = np.flatnonzero(rng.random(len(drawn)) < redraw.order)
    order = np.arange(len(drawn))
    order[moved] = rng.permutation(moved)
    drawn = [drawn[index] for index in order]
    if redraw.ids:
        new_ids: list[str] = []
        while len(new_ids) < len(drawn):
            candidate = f"p{int(rng.integers(16**6)):06x}"
            if candidate not in new_ids:
                new_ids.append(candidate)
        drawn = [replace(stroke, id=new_id)
                 for stroke, new_id in zip(drawn, new_ids, strict=True)]
    return drawn


# Files ------------------------------------------------------------------------------------


def drawing_svg(strokes: Sequence[Drawn], title: str) -> str:
    """One drawing as a key file (docs/format.md): one Inkscape layer, absolute cubics."""
    style = (f"fill:none;stroke:{INK};stroke-width:{LINE_WIDTH:g};stroke-linecap:round;"
             "stroke-linejoin:round")
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<svg xmlns="http://www.w3.org/2000/svg" '
             'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
             f'width="{CANVAS:g}" height="{CANVAS:g}" viewBox="0 0 {CANVAS:g} {CANVAS:g}">',
             f"  <title>{title}</title>",
             f'  <g inkscape:groupmode="layer" inkscape:label="{LAYER}" id="L-{LAYER}" '
             'data-dilight-z="0">']
    lines += [f"    <path id={quoteattr(stroke.id)} style=\"{style}\" "
              f"d=\"{path_data(stroke.points, stroke.closed)}\"/>" for stroke in strokes]
    lines += ["  </g>", "</svg>", ""]
    return "\n".join(lines)


def sequence_name(index: int) -> str:
    """The ``index``-th sequence's name: its motion and round (``walk-1``)."""
    motion = list(MOTIONS)[index % len(MOTIONS)]
    return f"{motion}-{index // len(MOTIONS) + 1}"


def write_sequence(folder: Path, index: int, drawings: int, redraw: Redraw, seed: int) -> Path:
    """The ``index``-th sequence redrawn by ``redraw`` under ``folder`` in the realart
    layout (``NAME/NAME.NNNN.svg``, ``NAME/seq.json``); returns its folder."""
    name = sequence_name(index)
    motion = list(MOTIONS)[index % len(MOTIONS)]
    phase = PHASE_STEP * (index // len(MOTIONS))
    model, chains = figure()
    place = folder / name
    place.mkdir(parents=True, exist_ok=True)
    frames = []
    for k in range(drawings):
        t = (k / (drawings - 1) + phase) % 1.0 if phase else k / (drawings - 1)
        posed = posed_figure(model, MOTIONS[motion](t))
        strokes = redrawn(posed, chains, redraw, np.random.default_rng([seed, index, k]))
        frame = FIRST_FRAME + FRAME_STEP * k
        file = f"{name}.{frame:04d}.svg"
        (place / file).write_text(drawing_svg(strokes, f"{name} drawing {k + 1} (redrawn)"),
                                  encoding="utf-8")
        frames.append({"file": file, "frame": frame, "time": frame / FPS,
                       "keyed_layers": [LAYER], "layers": [LAYER]})
    info = {"name": name, "kind": "generated frame-by-frame redrawn line art",
            "what": f"a line-art figure ({motion}), every drawing redrawn on its own",
            "source": {"generator": "benchmarks.redrawn", "seed": seed, "motion": motion,
                       "phase": phase, "redraw": asdict(redraw)},
            "fps": FPS, "canvas": [CANVAS, CANVAS], "frames": frames}
    (place / "seq.json").write_text(json.dumps(info, indent=1), encoding="utf-8")
    return place


def write_corpus(folder: Path, sequences: int, drawings: int, redraw: Redraw,
                 seed: int) -> list[Path]:
    """``sequences`` sequences of ``drawings`` drawings each under ``folder``."""
    if drawings < 3:
        raise ValueError("a sequence needs at least 3 drawings (a held-out one between keys)")
    return [write_sequence(folder, index, drawings, redraw, seed) for index in range(sequences)]


# The run ----------------------------------------------------------------------------------


def effect_row(cases: Sequence[Case]) -> dict[str, Any]:
    """Pooled means, best baseline, ratio and wins of one configuration's cases."""
    table = summary(cases, "keyed")
    means: dict[str, float] = table["pooled"]
    best = min(BASELINES, key=lambda method: means[method])
    return {"cases": len(cases), "mean": means, "best_baseline": best,
            "ratio": means["engine"] / means[best] if means[best] > 0 else math.inf,
            "wins": table["wins"]}


def print_effect_table(rows: dict[str, dict[str, Any]], window: int) -> None:
    print(f"\nby redraw effect, window {window} (pooled over the sequences' held-out drawings)")
    print(f"{'effect':<10}{'n':>5}" + "".join(f"{m:>9}" for m in METHODS)
          + f"{'best':>9}{'ratio':>7}" + "".join(f"{'>' + m:>9}" for m in BASELINES))
    for name, row in rows.items():
        print(f"{name:<10}{row['cases']:>5}" + "".join(f"{row['mean'][m]:>9.2f}" for m in METHODS)
              + f"{row['best_baseline']:>9}{row['ratio']:>7.2f}"
              + "".join(f"{row['wins'][m]:>9.0%}" for m in BASELINES))


def run_configurations(root: Path, names: Sequence[str], strengths: Redraw, sequences: int,
                       drawings: int, windows: Sequence[int], seed: int,
                       printed: bool = True) -> dict[str, list[Case]]:
    """Write and score every configuration under ``root/NAME``; each one's cases."""
    cases: dict[str, list[Case]] = {}
    for name in names:
        write_corpus(root / name, sequences, drawings, configuration(name, strengths), seed)
        cases[name], tables = score_corpus(root / name, windows, ["stable"], progress=False,
                                           printed=False)
        if printed:
            for window in windows:
                print_table(f"{name}: window {window}", tables[f"w{window}/stable/keyed"])
    return cases


def _strength(text: str) -> tuple[str, float]:
    name, _, value = text.partition("=")
    if name not in EFFECTS or name == "ids" or not value:
        raise argparse.ArgumentTypeError(
            f"{text!r}: give EFFECT=VALUE, EFFECT one of "
            f"{', '.join(e for e in EFFECTS if e != 'ids')}")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: {value!r} is not a number") from None
    if not math.isfinite(number) or number < 0.0 or (name != "boil" and number > 1.0):
        raise argparse.ArgumentTypeError(
            f"{text!r}: a strength is a share in [0, 1] (boil: line widths, at least 0)")
    return name, number


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.redrawn",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="write the sequences here and keep them (default: a temporary "
                             "folder, removed afterwards)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sequences", type=int, default=4, metavar="N")
    parser.add_argument("--drawings", type=int, default=8, metavar="N",
                        help="drawings per sequence (at least the largest window)")
    parser.add_argument("--windows", nargs="+", type=int, choices=(3, 5), default=[3])
    parser.add_argument("--effects", nargs="+", choices=CONFIGURATIONS,
                        default=list(CONFIGURATIONS), metavar="NAME",
                        help=f"configurations to run, of {', '.join(CONFIGURATIONS)}")
    parser.add_argument("--strength", nargs="+", type=_strength, default=[],
                        metavar="EFFECT=VALUE", help="an effect's strength (default: "
                        + ", ".join(f"{k}={v}" for k, v in asdict(DEFAULT_STRENGTHS).items()
                                    if k != "ids") + ")")
    parser.add_argument("--json", type=Path, metavar="FILE",
                        help="also write every case's scores and the effect rows as JSON")
    args = parser.parse_args(argv)
    if args.sequences < 1 or args.drawings < max(args.windows):
        parser.error("--sequences must be at least 1 and --drawings at least the largest "
                     "window")
    strengths = replace(DEFAULT_STRENGTHS, **dict(args.strength))
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="dilight-redrawn-") as scratch:
        root = args.out if args.out is not None else Path(scratch)
        cases = run_configurations(root, args.effects, strengths, args.sequences,
                                   args.drawings, args.windows, args.seed)
    print(f"\nredrawn line art: {args.sequences} sequences of {args.drawings} drawings, seed "
          f"{args.seed}, strengths {asdict(strengths)}, {time.perf_counter() - started:.0f} s; "
          "errors are symmetric Chamfer distances, canvas px (lower is better); '>x' is the "
          "share of held-out drawings where the engine beats x")
    rows: dict[int, dict[str, dict[str, Any]]] = {}
    for window in args.windows:
        rows[window] = {name: effect_row([case for case in found if case.window == window])
                        for name, found in cases.items()}
        print_effect_table(rows[window], window)
    if args.out is not None:
        print(f"sequences written under {args.out}")
    if args.json is not None:
        args.json.write_text(json.dumps({
            "strengths": asdict(strengths), "seed": args.seed,
            "effects": {str(window): table for window, table in rows.items()},
            "cases": [{"effect": name, "sequence": case.sequence, "window": case.window,
                       "frames": case.frames, "errors": case.keyed}
                      for name, found in cases.items() for case in found]},
            indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
