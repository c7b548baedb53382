"""Real-art benchmark: held-out frames of artists' animations, against three baselines.

    python -m benchmarks.realart [CORPUS] [--windows 3 5] [--ids stable shuffled none]
                                 [--unmatched carry|grow|drop] [--sequences NAME ...]
                                 [--json FILE]

``CORPUS`` is a folder of sequences (``NAME/NAME.NNNN.svg`` and ``NAME/seq.json``, the layout
of the ``realart`` corpus); by default ``../shared/corpora/realart`` beside the repository.

The held-out-frame protocol: for every window of consecutive drawings of a sequence (3: A, B, C;
5: A, B1, B2, B3, C), only the outer drawings are loaded as keys, the correspondence and the
frames at the held-out drawings' frame numbers are computed in this process through
``dilight_review.api``, and each generated frame is compared with the artist's drawing of that
frame by the symmetric Chamfer distance between outlines (:func:`chamfer`): every stroke and
every fill contour, sampled every pixel of arc length, canvas px. Three baselines are scored the
same way, at ``alpha = (fB − fA) / (fC − fA)``:

* ``hold``: key A's drawing;
* ``nearest``: the nearer key's drawing (A when ``alpha <= 0.5``);
* ``blend``: a straight blend pairing, within each layer, the k-th stroke of A with the k-th
  stroke of C and the k-th fill contour with the k-th (document order), both sampled at equal
  arc-length fractions; a stroke or contour without a partner is drawn from its key while that
  key is the nearer one.

Every score is given twice: over *keyed* layers only (the layers that the held-out drawing's
``seq.json`` entry lists in ``keyed_layers``, with their sub-layers: there the drawing is a
designer's key; other layers at that frame are the source file's own interpolation, which a
blend can come close to), and over *all* layers. ``keyed`` is the figure reported first.

``ids``: ``stable`` uses the drawings as they are (the corpus keeps curve ids stable per layer);
``shuffled`` permutes the curve ids within every layer of every key (fill contours follow their
curves), so that ids carry no evidence; ``none`` renames key C's curve ids so that the keys
share none (the engine then matches by shape alone). Baselines do not read ids and are the
same in all. When ``shuffled`` and ``none`` both run, the report says whether the engine's
scores agree exactly (they should: shuffled ids are not evidence).

``--unmatched`` sets every layer's policy for unmatched curves (by default the project's
default policy).

Per sequence: the mean error of each method over the sequence's held-out drawings, the best
baseline, the engine's ratio to it and the share of held-out drawings where the engine beats
each baseline. ``overall`` is the mean over sequences of those means (each sequence weighs the
same); ``pooled`` the mean over all held-out drawings.

Not part of the test run.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import time
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

import dilight_review.api as api
from dilight_review.engine.bezier import bernstein, segments
from dilight_review.engine.types import Frame
from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene
from dilight_review.scene.model import Key, LayerKey, Scene
from dilight_review.scene.project import UNMATCHED_POLICIES, Project, UnmatchedPolicy

FloatArray = npt.NDArray[np.float64]

REPOSITORY = Path(__file__).resolve().parent.parent
CORPUS_PLACE = Path("shared") / "corpora" / "realart"


def default_corpus() -> Path:
    """``../shared/corpora/realart`` beside the repository (or beside a folder holding it,
    for a checkout kept one level deeper); the first candidate when none exists."""
    candidates = [parent / CORPUS_PLACE for parent in REPOSITORY.parents]
    return next((path for path in candidates if path.is_dir()), candidates[0])

METHODS = ("engine", "hold", "nearest", "blend")
BASELINES = METHODS[1:]
#: The arc-length step of outline samples, canvas px.
SAMPLE_STEP = 1.0
#: Flattening density of a cubic segment: points per px of its control polygon.
FLATTEN_DENSITY = 2.0
MAX_FLATTEN_POINTS = 4096
#: Lengths within this many steps of a whole number of steps count as whole (rounding noise).
LENGTH_TOLERANCE = 1e-6

#: One outline: ``(layer path, kind, polyline of shape (m, 2))``, canvas px.
Outline = tuple[str, str, FloatArray]


# Outlines and the metric -------------------------------------------------------------------


def flatten_cubic(points: FloatArray, closed: bool = False) -> FloatArray:
    """A polyline through a piecewise cubic path of shape ``(3n+1, 2)``, shape ``(m, 2)``.

    Each segment is evaluated at a number of parameters proportional to its control polygon's
    length (``FLATTEN_DENSITY`` per px, so consecutive points lie well under a pixel apart);
    ``closed`` adds the straight segment from the last point back to the first.
    """
    points = np.asarray(points, dtype=np.float64)
    if points.shape[0] == 1:
        polyline = points.copy()
    else:
        pieces = [points[:1]]
        for segment in segments(points):
            polygon = float(np.linalg.norm(np.diff(segment, axis=0), axis=1).sum())
            count = int(min(max(math.ceil(polygon * FLATTEN_DENSITY), 2), MAX_FLATTEN_POINTS))
            t = np.linspace(0.0, 1.0, count + 1)[1:]
            pieces.append(bernstein(t) @ segment)
        polyline = np.concatenate(pieces)
    if closed and polyline.shape[0] > 1 and not np.allclose(polyline[0], polyline[-1]):
        polyline = np.concatenate((polyline, polyline[:1]))
    return polyline


def polyline_length(polyline: FloatArray) -> float:
    """The length of a polyline of shape ``(m, 2)``, canvas px."""
    return float(np.linalg.norm(np.diff(polyline, axis=0), axis=1).sum())


def resample_fractions(polyline: FloatArray, fractions: FloatArray) -> FloatArray:
    """Points at the given fractions (in [0, 1]) of a polyline's arc length, shape ``(k, 2)``.

    A polyline of zero length gives its first point for every fraction.
    """
    steps = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    along = np.concatenate(([0.0], np.cumsum(steps)))
    total = along[-1]
    if polyline.shape[0] < 2 or total <= 0.0:
        return np.repeat(polyline[:1], fractions.shape[0], axis=0)
    wanted = fractions * total
    return np.stack((np.interp(wanted, along, polyline[:, 0]),
                     np.interp(wanted, along, polyline[:, 1])), axis=-1)


def arc_samples(polyline: FloatArray, step: float = SAMPLE_STEP) -> FloatArray:
    """Points every ``step`` px of arc length along a polyline, both ends included; shape
    ``(k, 2)`` with ``k = ceil(length / step) + 1`` (one point for a polyline of no length)."""
    length = polyline_length(polyline)
    if length <= 0.0:
        return polyline[:1].copy()
    count = math.ceil(length / step - LENGTH_TOLERANCE) + 1
    return resample_fractions(polyline, np.linspace(0.0, 1.0, count))


def frame_outlines(frame: Frame) -> list[Outline]:
    """Every stroke and every fill contour of a frame's final art as polylines, paint order."""
    outlines: list[Outline] = []
    for drawable in frame.drawables:
        if drawable.guide:
            continue
        closed = drawable.kind == "fill" or drawable.closed
        for path in drawable.paths:
            outlines.append((drawable.layer, drawable.kind, flatten_cubic(path, closed)))
    return outlines


def outline_samples(outlines: Iterable[Outline], step: float = SAMPLE_STEP) -> FloatArray:
    """The samples of every outline every ``step`` px, stacked: shape ``(k, 2)``."""
    samples = [arc_samples(polyline, step) for _, _, polyline in outlines]
    return np.concatenate(samples) if samples else np.zeros((0, 2))


def chamfer(first: FloatArray, second: FloatArray, empty: float) -> float:
    """The symmetric Chamfer distance of two point sets of shapes ``(k, 2)`` and ``(l, 2)``.

    ``(mean_p min_q |p − q| + mean_q min_p |q − p|) / 2``, in the points' units: 0 for equal
    sets, ``d`` for a straight outline moved by ``d`` across itself. ``empty`` is returned when
    exactly one set is empty (0 when both are).
    """
    if first.shape[0] == 0 or second.shape[0] == 0:
        return 0.0 if first.shape[0] == second.shape[0] else float(empty)
    forward, _ = cKDTree(second).query(first)
    backward, _ = cKDTree(first).query(second)
    return 0.5 * (float(np.mean(forward)) + float(np.mean(backward)))


# Baselines ------------------------------------------------------------------------------------


def blend_polylines(first: FloatArray, second: FloatArray, alpha: float) -> FloatArray:
    """``(1 − alpha)·first + alpha·second`` after sampling both at the same arc-length
    fractions (one per px of the longer, at least two); shape ``(k, 2)``."""
    count = max(math.ceil(max(polyline_length(first), polyline_length(second))) + 1, 2)
    fractions = np.linspace(0.0, 1.0, count)
    return ((1.0 - alpha) * resample_fractions(first, fractions)
            + alpha * resample_fractions(second, fractions))


def straight_blend(outlines_a: Sequence[Outline], outlines_c: Sequence[Outline],
                   alpha: float) -> list[Outline]:
    """The draw-order blend of two drawings at ``alpha`` (0 gives A, 1 gives C).

    Within each layer and kind (stroke, fill contour) the k-th outline of A is blended with the
    k-th of C; outlines without a partner are drawn as they are from the nearer key (A's when
    ``alpha <= 0.5``, C's otherwise).
    """
    grouped_a: dict[tuple[str, str], list[FloatArray]] = defaultdict(list)
    grouped_c: dict[tuple[str, str], list[FloatArray]] = defaultdict(list)
    for layer, kind, polyline in outlines_a:
        grouped_a[(layer, kind)].append(polyline)
    for layer, kind, polyline in outlines_c:
        grouped_c[(layer, kind)].append(polyline)
    result: list[Outline] = []
    for group in list(grouped_a) + [group for group in grouped_c if group not in grouped_a]:
        side_a, side_c = grouped_a.get(group, []), grouped_c.get(group, [])
        paired = min(len(side_a), len(side_c))
        for first, second in zip(side_a[:paired], side_c[:paired], strict=True):
            result.append((*group, blend_polylines(first, second, alpha)))
        extras = side_a[paired:] if alpha <= 0.5 else side_c[paired:]
        result.extend((*group, polyline) for polyline in extras)
    return result


# Corpus and scenes ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Drawing:
    """One drawing of a sequence: its file, frame number and the layers it keys."""

    path: Path
    frame: int
    keyed_layers: tuple[str, ...]


@dataclass
class Animation:
    """A corpus sequence: its drawings in frame order."""

    name: str
    drawings: list[Drawing]


def read_corpus(root: Path, names: Sequence[str] | None = None) -> list[Animation]:
    """The sequences under ``root`` (folders with a ``seq.json``), by name.

    Raises:
        InputError: when ``root`` holds no sequence or a named sequence is missing.
    """
    if not root.is_dir():
        raise InputError(root, "", "the real-art corpus is not there (give its folder as the "
                                   "first argument)")
    folders = sorted(path.parent for path in root.glob("*/seq.json"))
    if not folders:
        raise InputError(root, "", "no sequence folder (NAME/seq.json) in the real-art corpus")
    if names:
        known = {folder.name for folder in folders}
        for name in names:
            if name not in known:
                raise InputError(root, name, "no such sequence in the corpus")
        folders = [folder for folder in folders if folder.name in set(names)]
    result = []
    for folder in folders:
        info = json.loads((folder / "seq.json").read_text(encoding="utf-8"))
        drawings = [Drawing(folder / entry["file"], int(entry["frame"]),
                            tuple(entry.get("keyed_layers") or entry.get("layers") or ()))
                    for entry in info["frames"]]
        drawings.sort(key=lambda drawing: drawing.frame)
        result.append(Animation(folder.name, drawings))
    return result


def in_layers(layer: str, names: Iterable[str]) -> bool:
    """Whether layer path ``layer`` is one of ``names`` or lies inside one of them."""
    return any(layer == name or layer.startswith(name + "/") for name in names)


def shuffled_ids(key: Key, rng: random.Random) -> Key:
    """``key`` with the final-art curve ids permuted within every layer (region contours
    renamed with their curves), so that ids say nothing about which curve is which."""
    layers = {}
    for path, layer_key in key.layers.items():
        ids = [curve.id for curve in layer_key.curves]
        permuted = ids[:]
        rng.shuffle(permuted)
        layers[path] = renamed(layer_key, dict(zip(ids, permuted, strict=True)))
    return replace(key, layers=layers)


def unshared_ids(key: Key) -> Key:
    """``key`` with every final-art curve id renamed (``other:ID``, region contours renamed
    with their curves), so that it shares no curve id with another key."""
    layers = {path: renamed(layer_key, {curve.id: f"other:{curve.id}"
                                        for curve in layer_key.curves})
              for path, layer_key in key.layers.items()}
    return replace(key, layers=layers)


def renamed(layer_key: LayerKey, rename: dict[str, str]) -> LayerKey:
    """``layer_key`` with its final-art curves renamed by ``rename`` (every curve id is a
    key), region contours renamed with them."""
    curves = tuple(replace(curve, id=rename[curve.id]) for curve in layer_key.curves)
    regions = tuple(replace(region, contour=tuple(rename.get(curve_id, curve_id)
                                                  for curve_id in region.contour))
                    for region in layer_key.regions)
    return LayerKey(layer_key.guides, curves, regions, layer_key.pivot, layer_key.z,
                    layer_key.hidden)


def pair_scene(full: Scene, key_a: Key, key_c: Key) -> Scene:
    """A two-key scene of ``key_a`` and ``key_c`` with the layers either draws (and their
    parents), in the order of ``full``'s layers."""
    drawn = set(key_a.layers) | set(key_c.layers)
    layers = tuple(layer for layer in full.layers
                   if layer.path in drawn or any(path.startswith(layer.path + "/")
                                                 for path in drawn))
    return Scene(full.width, full.height, full.fps, layers, (key_a, key_c))


# The run --------------------------------------------------------------------------------------


@dataclass
class Case:
    """The scores of one held-out drawing: method → error over keyed layers and all layers."""

    sequence: str
    window: int
    ids: str
    frames: tuple[int, int, int]
    keyed: dict[str, float] = field(default_factory=dict)
    whole: dict[str, float] = field(default_factory=dict)


def score_window(full: Scene, drawings: Sequence[Drawing], keys: dict[int, Key],
                 ids: str, sequence: str, project: Project) -> list[Case]:
    """Generate the held-out frames of one window and score every method on each."""
    first, last = drawings[0], drawings[-1]
    key_a, key_c = keys[first.frame], keys[last.frame]
    if ids == "shuffled":
        key_a = shuffled_ids(key_a, random.Random(f"{sequence}/{first.frame}"))
        key_c = shuffled_ids(key_c, random.Random(f"{sequence}/{last.frame}"))
    elif ids == "none":
        key_c = unshared_ids(key_c)
    scene = pair_scene(full, key_a, key_c)
    held = [drawing.frame for drawing in drawings[1:-1]]
    pairs = api.correspond(scene, project)
    frames = {frame.number: frame for frame in api.inbetween(
        scene, project, pairs, frames=[first.frame, *held, last.frame])}
    outlines_a = frame_outlines(frames[first.frame])
    outlines_c = frame_outlines(frames[last.frame])
    empty = math.hypot(full.width, full.height)
    cases = []
    for drawing in drawings[1:-1]:
        alpha = (drawing.frame - first.frame) / (last.frame - first.frame)
        truth = frame_outlines(api.inbetween(
            Scene(full.width, full.height, full.fps, full.layers, (keys[drawing.frame],)),
            project, [])[0])
        made = {
            "engine": frame_outlines(frames[drawing.frame]),
            "hold": outlines_a,
            "nearest": outlines_a if alpha <= 0.5 else outlines_c,
            "blend": straight_blend(outlines_a, outlines_c, alpha),
        }
        case = Case(sequence, len(drawings), ids, (first.frame, drawing.frame, last.frame))
        truth_all = outline_samples(truth)
        truth_keyed = outline_samples(o for o in truth if in_layers(o[0], drawing.keyed_layers))
        for method, outlines in made.items():
            case.whole[method] = chamfer(outline_samples(outlines), truth_all, empty)
            case.keyed[method] = chamfer(
                outline_samples(o for o in outlines if in_layers(o[0], drawing.keyed_layers)),
                truth_keyed, empty)
        cases.append(case)
    return cases


def run(corpus: list[Animation], windows: Sequence[int], id_modes: Sequence[str],
        project: Project | None = None, progress: bool = True,
        unmatched: UnmatchedPolicy | None = None) -> list[Case]:
    """Every held-out case of every sequence, window size and id mode (``unmatched``: every
    layer's policy for unmatched curves, ``None`` for ``project``'s)."""
    base = project if project is not None else Project()
    cases: list[Case] = []
    for sequence in corpus:
        full = load_scene([drawing.path for drawing in sequence.drawings])
        project = base
        if unmatched is not None:
            for layer in full.layers:
                project = project.with_layer_settings(layer.path, unmatched=unmatched)
        keys = {key.frame: key for key in full.keys}
        started = time.perf_counter()
        for ids in id_modes:
            for window in windows:
                for start in range(len(sequence.drawings) - window + 1):
                    cases.extend(score_window(full, sequence.drawings[start:start + window],
                                              keys, ids, sequence.name, project))
        if progress:
            print(f"  {sequence.name}: {time.perf_counter() - started:.1f} s", file=sys.stderr)
    return cases


# Reporting ------------------------------------------------------------------------------------


def summary(cases: Sequence[Case], scope: str) -> dict[str, Any]:
    """Per-sequence means, best baseline, ratio and wins; overall and pooled means."""
    by_sequence: dict[str, list[Case]] = defaultdict(list)
    for case in cases:
        by_sequence[case.sequence].append(case)
    rows: dict[str, dict[str, Any]] = {}
    for name, group in by_sequence.items():
        errors = {method: [getattr(case, scope)[method] for case in group] for method in METHODS}
        means = {method: float(np.mean(values)) for method, values in errors.items()}
        best = min(BASELINES, key=lambda method: means[method])
        wins = {method: float(np.mean([engine < other for engine, other
                                       in zip(errors["engine"], errors[method], strict=True)]))
                for method in BASELINES}
        rows[name] = {"cases": len(group), "mean": means, "best_baseline": best,
                      "ratio": means["engine"] / means[best] if means[best] > 0 else math.inf,
                      "wins": wins}
    overall = {method: float(np.mean([row["mean"][method] for row in rows.values()]))
               for method in METHODS}
    pooled = {method: float(np.mean([getattr(case, scope)[method] for case in cases]))
              for method in METHODS}
    best = min(BASELINES, key=lambda method: overall[method])
    worse = sorted(name for name, row in rows.items()
                   if row["mean"]["engine"] > row["mean"][row["best_baseline"]])
    wins = {method: float(np.mean([getattr(case, scope)["engine"] < getattr(case, scope)[method]
                                   for case in cases])) for method in BASELINES}
    return {"sequences": rows, "overall": overall, "pooled": pooled, "best_baseline": best,
            "ratio": overall["engine"] / overall[best], "wins": wins,
            "worse_than_best_baseline": worse}


def print_table(title: str, table: dict[str, Any]) -> None:
    rows: dict[str, dict[str, Any]] = table["sequences"]
    print(f"\n{title}")
    header = (f"{'sequence':<18}{'n':>4}" + "".join(f"{m:>9}" for m in METHODS)
              + f"{'best':>9}{'ratio':>7}" + "".join(f"{'>' + m:>9}" for m in BASELINES))
    print(header)
    for name in sorted(rows):
        row = rows[name]
        print(f"{name:<18}{row['cases']:>4}"
              + "".join(f"{row['mean'][m]:>9.2f}" for m in METHODS)
              + f"{row['best_baseline']:>9}{row['ratio']:>7.2f}"
              + "".join(f"{row['wins'][m]:>9.0%}" for m in BASELINES))
    for label in ("overall", "pooled"):
        means: dict[str, float] = table[label]
        best = min(BASELINES, key=lambda method: means[method])
        line = (f"{label:<18}{'':>4}" + "".join(f"{means[m]:>9.2f}" for m in METHODS)
                + f"{best:>9}{means['engine'] / means[best]:>7.2f}")
        if label == "pooled":
            wins: dict[str, float] = table["wins"]
            line += "".join(f"{wins[m]:>9.0%}" for m in BASELINES)
        print(line)
    worse = table["worse_than_best_baseline"]
    print(f"sequences where the engine is worse than the best baseline: "
          f"{', '.join(worse) if worse else 'none'}")


SCOPES = (("keyed", "keyed layers"), ("whole", "all layers"))


def report(cases: Sequence[Case], windows: Sequence[int], id_modes: Sequence[str],
           printed: bool = True) -> dict[str, dict[str, Any]]:
    """The tables of :func:`summary` for every window size, id mode and scope, by
    ``"w{window}/{ids}/{scope}"``; each printed under its title when ``printed``."""
    tables = {}
    for window in windows:
        for ids in id_modes:
            chosen = [case for case in cases if case.window == window and case.ids == ids]
            for scope, label in SCOPES:
                table = summary(chosen, scope)
                tables[f"w{window}/{ids}/{scope}"] = table
                if printed:
                    print_table(f"window {window}, ids {ids}, {label}", table)
    return tables


def score_corpus(root: Path, windows: Sequence[int], id_modes: Sequence[str],
                 names: Sequence[str] | None = None, project: Project | None = None,
                 unmatched: UnmatchedPolicy | None = None, progress: bool = True,
                 printed: bool = True) -> tuple[list[Case], dict[str, dict[str, Any]]]:
    """Every held-out case of the corpus folder ``root`` (:func:`read_corpus`,
    :func:`run`) and its tables (:func:`report`).

    Raises:
        InputError: when ``root`` holds no sequence or a named sequence is missing.
    """
    cases = run(read_corpus(root, names), windows, id_modes, project, progress, unmatched)
    return cases, report(cases, windows, id_modes, printed)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.realart",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("corpus", nargs="?", type=Path, default=None,
                        help="the corpus folder (default: ../shared/corpora/realart)")
    parser.add_argument("--windows", nargs="+", type=int, choices=(3, 5), default=[3, 5])
    parser.add_argument("--ids", nargs="+", choices=("stable", "shuffled", "none"),
                        default=["stable", "shuffled"])
    parser.add_argument("--unmatched", choices=UNMATCHED_POLICIES, default=None,
                        help="every layer's policy for unmatched curves (default: the "
                             "project's default)")
    parser.add_argument("--sequences", nargs="+", metavar="NAME")
    parser.add_argument("--json", type=Path, metavar="FILE",
                        help="also write every case's scores and the tables as JSON")
    args = parser.parse_args(argv)
    try:
        args.corpus = args.corpus if args.corpus is not None else default_corpus()
        corpus = read_corpus(args.corpus, args.sequences)
    except InputError as error:
        print(f"benchmarks.realart: {error}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    cases = run(corpus, args.windows, args.ids, unmatched=args.unmatched)
    print(f"real-art held-out frames: {len(corpus)} sequences from {args.corpus}, "
          f"{time.perf_counter() - started:.0f} s; errors are symmetric Chamfer distances, "
          f"canvas px (lower is better); '>x' is the share of held-out drawings where the "
          f"engine beats x")
    tables = report(cases, args.windows, args.ids)
    if "shuffled" in args.ids and "none" in args.ids:
        by_ids: dict[str, dict[tuple[str, int, tuple[int, int, int]], tuple[float, float]]] = {
            ids: {(case.sequence, case.window, case.frames): (case.keyed["engine"],
                                                             case.whole["engine"])
                  for case in cases if case.ids == ids} for ids in ("shuffled", "none")}
        differing = sum(by_ids["shuffled"][name] != by_ids["none"].get(name)
                        for name in by_ids["shuffled"])
        print(f"\nshuffled ids against no shared ids: the engine's scores differ in "
              f"{differing} of {len(by_ids['shuffled'])} held-out drawings")
    if args.json is not None:
        args.json.write_text(json.dumps({
            "tables": tables,
            "cases": [{"sequence": case.sequence, "window": case.window, "ids": case.ids,
                       "frames": case.frames, "keyed": case.keyed, "whole": case.whole}
                      for case in cases]}, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
