"""A review session: a scene, its project, and everything derived from them, without any
user interface.

The reviewer (and any other front end) works through a ``Session``. It holds the scene, the
project and the project file's path; it computes correspondences and inbetween frames on
demand and caches them; and it applies every edit the same way: the new project is saved
atomically first, then it becomes current and goes onto the undo stack.

Caching. A layer's correspondence for a key pair depends on the layer's threshold, the fixes
of that layer in that span, and (for a sub-layer) its parent's correspondence. Each cached
result is stored under a fingerprint of exactly those inputs, so an edit invalidates only the
layers and pairs it touches (and the sub-layers below them), and undoing an edit finds the
earlier results still cached. The expensive, threshold-independent part of a layer (A, M,
the warped art, the distances) comes from the session's cache of prepared layers, so an edit
only solves the matching again, in milliseconds. Span frames are cached the same way under a
fingerprint that adds the span's easing, the keys' pivots and z indices and the
unmatched-curve policies.

Threads. Computations may run in worker threads while the user keeps editing: a computation
reads one snapshot of the project and stores its result under that snapshot's fingerprints,
so a result computed for an older project is never mistaken for a current one. Edits, undo
and redo are serialised by a lock.

This module must not import textual or rich: the engine and the session stay headless.
"""

from __future__ import annotations

import bisect
import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from dilight_review.engine import correspond, inbetween, pivots_and_depth
from dilight_review.engine.easing import parse_easing
from dilight_review.engine.prepared import PreparedLayers
from dilight_review.engine.types import (
    Frame,
    LayerCorrespondence,
    Match,
    PairCorrespondence,
)
from dilight_review.errors import InputError
from dilight_review.scene.model import Curve, Scene
from dilight_review.scene.project import (
    UNMATCHED_POLICIES,
    Fix,
    FixKind,
    LastView,
    Project,
    ReviewedMatch,
    UnmatchedPolicy,
    save_project,
)

#: Steps of the threshold keys, in percentage points of the layer's largest distance: 5
#: points above 10 %, 1 point down to 1 %, then 0.1 (automatic thresholds of layers with
#: many close strokes can be a few percent).
THRESHOLD_STEPS = ((10.0, 5.0), (1.0, 1.0), (0.0, 0.1))
#: The lowest threshold the step keys go down to (0 would forbid every match).
THRESHOLD_STEP_MIN = 0.1
#: The threshold range a user may type (percent of the layer's largest curve distance).
THRESHOLD_MIN, THRESHOLD_MAX = 0.0, 100.0
#: Automatic matches below this confidence are flagged for review.
DOUBTFUL_CONFIDENCE = 0.5
#: Results kept per (pair, layer) for earlier project states, so undo is instant.
CACHE_DEPTH = 4
#: Largest z index a user may set (a guard against typos such as 1e300).
Z_LIMIT = 1e6

Side = Literal["a", "b"]


@dataclass(frozen=True)
class Edit:
    """One entry of the undo stack.

    Attributes:
        description: what the edit did, for people ("threshold of arm: 40%").
        before: the project before the edit.
        after: the project after it.
    """

    description: str
    before: Project
    after: Project


@dataclass(frozen=True)
class DoubtfulMatch:
    """A match to review, located in the shot.

    Attributes:
        pair_index: index of the key pair in ``Scene.pairs``.
        layer: the layer's path.
        match: the match itself.
    """

    pair_index: int
    layer: str
    match: Match


@dataclass(frozen=True)
class MatchChange:
    """What a settings change did to one layer's matches in one key pair.

    Attributes:
        pair_index: index of the key pair in ``Scene.pairs``.
        appeared: matches the new settings make that the old ones did not.
        gone: matches of the old settings the new ones no longer make.
    """

    pair_index: int
    appeared: int
    gone: int


@dataclass(frozen=True)
class StrokeHit:
    """A stroke found by its id, located in the shot.

    Attributes:
        pair_index: the key pair that shows it (the pair starting at its key; the last key's
            strokes in the last pair).
        layer: the layer's path.
        side: ``"a"`` for a stroke of the pair's key i, ``"b"`` for key j.
        curve_id: the stroke's id.
    """

    pair_index: int
    layer: str
    side: Side
    curve_id: str


@dataclass(frozen=True)
class FixState:
    """A fix of the project and whether it still fits the drawing.

    Attributes:
        fix: the fix.
        pair_index: the key pair of its span, or ``None`` when the shot has no such span.
        problem: why it no longer fits (a curve or the span is gone), or ``""``.
    """

    fix: Fix
    pair_index: int | None
    problem: str


@dataclass(frozen=True)
class _ThresholdStep:
    """A threshold step that a step the other way undoes: where it was made, which way,
    the pair's own threshold before it (absent: ``has_own`` false) and the project after."""

    pair_index: int
    layer: str
    direction: int
    has_own: bool
    own: float | None
    after: Project


@dataclass(frozen=True)
class Candidate:
    """A possible partner of a curve.

    Attributes:
        curve_id: the partner's id in the other key.
        distance: curve distance (Eq. 1) after the light-table warp, canvas units.
        reversed: whether the partner runs the other way.
        label: the partner's label in its file (``Curve.label``), ``""`` when it has none.
    """

    curve_id: str
    distance: float
    reversed: bool
    label: str = ""


def next_threshold(current: float, up: bool) -> float:
    """One threshold step up or down from ``current`` (percent), on the step grid."""
    step = THRESHOLD_STEPS[-1][1]
    for floor, size in THRESHOLD_STEPS:
        if (current >= floor) if up else (current > floor):
            step = size
            break
    if up:
        target = (math.floor(current / step + 1e-9) + 1) * step
    else:
        target = (math.ceil(current / step - 1e-9) - 1) * step
    return round(min(max(target, THRESHOLD_STEP_MIN), THRESHOLD_MAX), 3)


def _checked_threshold(value: float | None) -> float | None:
    """A threshold in percent rounded to 1/1000 (``None`` stays ``None``).

    Raises:
        InputError: when it is not a number in [``THRESHOLD_MIN``, ``THRESHOLD_MAX``].
    """
    if value is None:
        return None
    value = float(value)
    if not math.isfinite(value) or not THRESHOLD_MIN <= value <= THRESHOLD_MAX:
        raise InputError("", "threshold", f"{value:g} is not a percentage between "
                                          f"{THRESHOLD_MIN:g} and {THRESHOLD_MAX:g}")
    return round(value, 3)


def checked_pivot(pivot: tuple[float, float] | None) -> tuple[float, float] | None:
    """A pivot rounded to 1/1000 of a canvas unit (``None`` stays ``None``).

    Raises:
        InputError: when a coordinate is not a finite number.
    """
    if pivot is None:
        return None
    x, y = float(pivot[0]), float(pivot[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError("", "pivot", "the pivot needs two finite numbers")
    return round(x, 3), round(y, 3)


def checked_z(z: float | None) -> float | None:
    """A z index as a float (``None`` stays ``None``).

    Raises:
        InputError: when it is not a finite number within ±``Z_LIMIT``.
    """
    if z is None:
        return None
    value = float(z)
    if not math.isfinite(value) or abs(value) > Z_LIMIT:
        raise InputError("", "z", f"{value:g} is not a z index between {-Z_LIMIT:g} and "
                                  f"{Z_LIMIT:g}")
    return value


class _BoundedCache:
    """A dict of fingerprint → value per slot, keeping the most recent ``depth`` values."""

    def __init__(self, depth: int) -> None:
        self._depth = depth
        self._slots: dict[Hashable, OrderedDict[Hashable, object]] = {}

    def get(self, slot: Hashable, fingerprint: Hashable) -> object | None:
        entries = self._slots.get(slot)
        if entries is None or fingerprint not in entries:
            return None
        entries.move_to_end(fingerprint)
        return entries[fingerprint]

    def put(self, slot: Hashable, fingerprint: Hashable, value: object) -> None:
        entries = self._slots.setdefault(slot, OrderedDict())
        entries[fingerprint] = value
        entries.move_to_end(fingerprint)
        while len(entries) > self._depth:
            entries.popitem(last=False)


class Session:
    """A scene and its project under review, with caches, editing and undo.

    Attributes:
        scene: the key frames (never changed by the session).
        project_path: where edits are saved; ``None`` keeps them in memory only.
        messages: warnings from opening the shot, one line each.
    """

    def __init__(self, scene: Scene, project: Project, project_path: Path | None = None,
                 messages: Sequence[str] = ()) -> None:
        self.scene = scene
        self.project_path = Path(project_path) if project_path is not None else None
        self.messages = list(messages)
        self._project = project
        self._lock = threading.RLock()
        self._undo: list[Edit] = []
        self._redo: list[Edit] = []
        self._layers = {layer.path: layer for layer in scene.layers}
        self._solve_lock = threading.Lock()
        self._prepared_layers = PreparedLayers(scene)
        self._correspondences = _BoundedCache(CACHE_DEPTH)
        self._warped = _BoundedCache(CACHE_DEPTH)
        self._frames = _BoundedCache(CACHE_DEPTH)
        self._threshold_steps: list[_ThresholdStep] = []
        #: The project the project file holds (what an edit that cannot be saved goes back
        #: to), and the writer of :meth:`save_in_background` with whether it is running.
        self._saved_project = project
        self._start_writer: Callable[[], None] | None = None
        self._writing = False
        self._write_lock = threading.Lock()

    @classmethod
    def open(cls, paths: Sequence[Path], *, create_project: bool = False) -> Session:
        """Open a project file or key files (see ``workspace.open_shot``).

        Raises:
            InputError: when a file is missing or not a valid key or project file.
        """
        from dilight_review.workspace import open_shot

        shot = open_shot(list(paths), create_project=create_project)
        return cls(shot.scene, shot.project, shot.project_path, shot.messages)

    # State ---------------------------------------------------------------------------------

    @property
    def project(self) -> Project:
        """The current project (after every edit so far)."""
        return self._project

    @property
    def pair_count(self) -> int:
        """Number of consecutive key pairs (spans) in the shot."""
        return len(self.scene.pairs)

    @property
    def fps(self) -> float:
        """Playback rate: the project's when set, else the scene's."""
        return self._project.fps or self.scene.fps

    @property
    def can_undo(self) -> bool:
        """Whether there is an edit to undo."""
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        """Whether there is an undone edit to redo."""
        return bool(self._redo)

    @property
    def history(self) -> tuple[Edit, ...]:
        """The edits that can be undone, oldest first."""
        return tuple(self._undo)

    def pair_keys(self, pair_index: int) -> tuple[int, int]:
        """Key indices ``(i, j)`` of a pair.

        Raises:
            InputError: when the shot has no such pair.
        """
        pairs = self.scene.pairs
        if not 0 <= pair_index < len(pairs):
            raise InputError("", "pair", f"no key pair {pair_index + 1} (the shot has "
                                         f"{len(pairs)})")
        return pairs[pair_index]

    def pair_frames(self, pair_index: int) -> tuple[int, int]:
        """Frame numbers of a pair's two keys."""
        key_i, key_j = self.pair_keys(pair_index)
        return self.scene.keys[key_i].frame, self.scene.keys[key_j].frame

    def layer_curves(self, key_index: int, layer: str) -> tuple[Curve, ...]:
        """The final-art curves of a layer in a key."""
        return self.scene.keys[key_index].layer(layer).curves

    def layer_guides(self, key_index: int, layer: str) -> tuple[Curve, ...]:
        """The guidelines of a layer in a key."""
        return self.scene.keys[key_index].layer(layer).guides

    # Fingerprints of what a result depends on ----------------------------------------------

    def _layer_fingerprint(self, project: Project, pair_index: int, layer: str) -> Hashable:
        frame_i, frame_j = self.pair_frames(pair_index)
        fixes = tuple((fix.kind, fix.a, fix.b)
                      for fix in project.fixes_for(layer, frame_i, frame_j))
        parent = self._layers[layer].parent if layer in self._layers else None
        parent_fingerprint = (self._layer_fingerprint(project, pair_index, parent)
                              if parent is not None else None)
        return (project.threshold_for(layer, frame_i, frame_j), fixes, parent_fingerprint)

    def _frames_fingerprint(self, project: Project, pair_index: int) -> Hashable:
        frame_i, frame_j = self.pair_frames(pair_index)
        layers = tuple(self._layer_fingerprint(project, pair_index, layer.path)
                       for layer in self.scene.layers)
        overrides = tuple(sorted(
            (frame, layer, value.pivot, value.z)
            for (frame, layer), value in project.key_layers.items()
            if frame in (frame_i, frame_j)
        ))
        policies = tuple(project.layer_settings(layer.path).unmatched
                         for layer in self.scene.layers)
        return (layers, project.easing(frame_i, frame_j), overrides, policies,
                project.fps)

    # Correspondence ------------------------------------------------------------------------

    def layer_correspondence(self, pair_index: int, layer: str,
                             project: Project | None = None) -> LayerCorrespondence:
        """One layer's correspondence for a key pair, computed (with its parents) when needed.

        The expensive part (A, M, the warped art, the distances) is prepared once per pair
        and layer; a threshold or a fix only solves the matching again, in milliseconds.

        Raises:
            InputError: when the shot has no such pair or layer.
        """
        if layer not in self._layers:
            raise InputError("", "layer", f"the shot has no layer {layer!r}")
        project = self._project if project is None else project
        fingerprint = self._layer_fingerprint(project, pair_index, layer)
        with self._lock:
            cached = self._correspondences.get((pair_index, layer), fingerprint)
        if isinstance(cached, LayerCorrespondence):
            return cached
        prepared = self._prepared_layer(pair_index, layer, project)
        frame_i, frame_j = self.pair_frames(pair_index)
        ids = correspond.ids_evidence(self._prepared_layers, *self.pair_keys(pair_index))
        with self._solve_lock:
            result = correspond.solve_layer(prepared,
                                            project.threshold_for(layer, frame_i, frame_j),
                                            project.fixes_for(layer, frame_i, frame_j), ids=ids)
        with self._lock:
            self._correspondences.put((pair_index, layer), fingerprint, result)
        return result

    def _prepared_layer(self, pair_index: int, layer: str,
                        project: Project) -> correspond.PreparedLayer:
        """The threshold-independent part of a layer's correspondence under ``project`` (its
        parent's correspondence decides A_p), from the session's cache of prepared layers
        (keyed by layer, keys and the parent's similarity)."""
        parent_path = self._layers[layer].parent
        parent = (self.layer_correspondence(pair_index, parent_path, project)
                  if parent_path is not None else None)
        key_i, key_j = self.pair_keys(pair_index)
        return correspond.prepare_layer_cached(self._prepared_layers, layer, key_i, key_j,
                                               parent)

    def correspondence(self, pair_index: int) -> PairCorrespondence:
        """Every layer's correspondence for a key pair (cached layer by layer)."""
        project = self._project
        key_i, key_j = self.pair_keys(pair_index)
        layers = {layer.path: self.layer_correspondence(pair_index, layer.path, project)
                  for layer in self.scene.layers}
        return PairCorrespondence(key_i, key_j, layers)

    def cached_layer_correspondence(self, pair_index: int,
                                    layer: str) -> LayerCorrespondence | None:
        """A layer's correspondence for the current project when it is already computed."""
        if layer not in self._layers or not 0 <= pair_index < self.pair_count:
            return None
        fingerprint = self._layer_fingerprint(self._project, pair_index, layer)
        with self._lock:
            cached = self._correspondences.get((pair_index, layer), fingerprint)
        return cached if isinstance(cached, LayerCorrespondence) else None

    def groups_note(self, pair_index: int, layer: str) -> str:
        """A short note of the layer's articulated groups for the reviewer's info line
        (``"2 moving parts: 4+3 strokes"``), from a correspondence already computed; empty
        when it is not computed yet or the layer moves as one."""
        found = self.cached_layer_correspondence(pair_index, layer)
        if found is None or not found.groups:
            return ""
        sizes = "+".join(str(len(group.members)) for group in found.groups)
        parts = "moving part" if len(found.groups) == 1 else "moving parts"
        return f"{len(found.groups)} {parts}: {sizes} strokes"

    def cached_correspondence(self, pair_index: int) -> PairCorrespondence | None:
        """The pair's correspondence for the current project when every layer is computed."""
        if not 0 <= pair_index < self.pair_count:
            return None
        layers = {}
        for layer in self.scene.layers:
            found = self.cached_layer_correspondence(pair_index, layer.path)
            if found is None:
                return None
            layers[layer.path] = found
        key_i, key_j = self.pair_keys(pair_index)
        return PairCorrespondence(key_i, key_j, layers)

    def warped_curves(self, pair_index: int, layer: str,
                      guides: bool = False) -> tuple[Curve, ...]:
        """Key i's curves (or guidelines) of a layer carried into key j's space by M∘A: the
        light table."""
        project = self._project
        found = self.layer_correspondence(pair_index, layer, project)
        fingerprint = (self._layer_fingerprint(project, pair_index, layer), guides)
        with self._lock:
            cached = self._warped.get((pair_index, layer), fingerprint)
        if isinstance(cached, tuple):
            return cached
        key_i, _ = self.pair_keys(pair_index)
        source = self.layer_guides(key_i, layer) if guides else self.layer_curves(key_i, layer)
        prepared = self._prepared_layer(pair_index, layer, project)
        if not guides and len(prepared.warped_a) == len(source):
            # the matcher already carried key i's art by M∘A∘A_p: reuse it
            result = tuple(curve.with_points(points)
                           for curve, points in zip(source, prepared.warped_a, strict=True))
        else:
            result = tuple(correspond.warp_curve(found, curve) for curve in source)
        with self._lock:
            self._warped.put((pair_index, layer), fingerprint, result)
        return result

    def cached_warped_curves(self, pair_index: int, layer: str,
                             guides: bool = False) -> tuple[Curve, ...] | None:
        """The light-table curves for the current project when already computed."""
        if self.cached_layer_correspondence(pair_index, layer) is None:
            return None
        fingerprint = (self._layer_fingerprint(self._project, pair_index, layer), guides)
        with self._lock:
            cached = self._warped.get((pair_index, layer), fingerprint)
        return cached if isinstance(cached, tuple) else None

    def candidates(self, pair_index: int, layer: str, side: Side, curve_id: str,
                   limit: int = 20) -> list[Candidate]:
        """Possible partners of a curve, nearest first.

        Args:
            side: ``"a"`` for a curve of key i (partners come from key j), ``"b"`` for a
                curve of key j.
        """
        if layer not in self._layers:
            raise InputError("", "layer", f"the shot has no layer {layer!r}")
        prepared = self._prepared_layer(pair_index, layer, self._project)
        key_i, key_j = self.pair_keys(pair_index)
        labels = {curve.id: curve.label
                  for curve in self.layer_curves(key_j if side == "a" else key_i, layer)}
        return [Candidate(str(other), float(distance), bool(reverse), labels.get(other, ""))
                for other, distance, reverse
                in correspond.candidates(prepared, side, curve_id, limit=limit)]

    def doubtful(self, include_forced: bool = True,
                 include_reviewed: bool = True) -> list[DoubtfulMatch]:
        """Every match of every layer and pair, lowest confidence first.

        Ties keep the shot's order (pair, then layer, then key i's curve order). With
        ``include_forced`` false, matches a user fixed are left out; with
        ``include_reviewed`` false, those a user marked as reviewed.
        """
        reviewed = self._project.reviewed
        found: list[tuple[float, int, int, int, DoubtfulMatch]] = []
        layer_order = {layer.path: index for index, layer in enumerate(self.scene.layers)}
        for pair_index in range(self.pair_count):
            pair = self.correspondence(pair_index)
            for layer, result in pair.layers.items():
                for position, match in enumerate(result.matches):
                    if match.source == "forced" and not include_forced:
                        continue
                    if not include_reviewed and self._reviewed_mark(
                            pair_index, layer, match.a, match.b) in reviewed:
                        continue
                    found.append((match.confidence, pair_index, layer_order[layer], position,
                                  DoubtfulMatch(pair_index, layer, match)))
        found.sort(key=lambda entry: entry[:4])
        return [entry[4] for entry in found]

    def _reviewed_mark(self, pair_index: int, layer: str, a: str, b: str) -> ReviewedMatch:
        frame_i, frame_j = self.pair_frames(pair_index)
        return ReviewedMatch(layer, frame_i, frame_j, a, b)

    def is_reviewed(self, pair_index: int, layer: str, a: str, b: str) -> bool:
        """Whether a user marked the match ``a``–``b`` of a layer in a pair as reviewed."""
        return self._reviewed_mark(pair_index, layer, a, b) in self._project.reviewed

    def set_reviewed(self, pair_index: int, layer: str, a: str, b: str,
                     reviewed: bool = True) -> bool:
        """Mark the match ``a``–``b`` as reviewed (accepted as it is), or take the mark off.

        Raises:
            InputError: when marking a pair that is not a current match of the layer.
        """
        self._require_layer(layer)
        if reviewed and not any(match.a == a and match.b == b for match in
                                self.layer_correspondence(pair_index, layer).matches):
            raise InputError("", "match", f"{a} → {b} is not a match of layer {layer} now")
        mark = self._reviewed_mark(pair_index, layer, a, b)
        verb = "reviewed" if reviewed else "not reviewed"
        return self.edit(self._project.with_reviewed([mark], reviewed),
                         f"{a} → {b} in {layer}: {verb}")

    def accept_above(self, confidence: float) -> int:
        """Mark as reviewed every automatic match of the shot at ``confidence`` or above
        (every pair is matched; meant for a worker thread); returns how many were marked.

        Raises:
            InputError: when ``confidence`` is not a number in [0, 1].
        """
        value = float(confidence)
        if not math.isfinite(value) or not 0.0 <= value <= 1.0:
            raise InputError("", "confidence", f"{value:g} is not a confidence between 0 "
                                               "and 1")
        marks = [self._reviewed_mark(found.pair_index, found.layer, found.match.a,
                                     found.match.b)
                 for found in self.doubtful(include_forced=False, include_reviewed=False)
                 if found.match.confidence >= value]
        if not marks:
            return 0
        noun = "match" if len(marks) == 1 else "matches"
        self.edit(self._project.with_reviewed(marks),
                  f"accept {len(marks)} {noun} at confidence {value:g} or above")
        return len(marks)

    def remember_view(self, pair_index: int, layer: str) -> None:
        """Save where the reviewer is (a pair and a layer) to reopen there; not an edit (no
        undo entry).

        Raises:
            OSError: when the project file cannot be written.
        """
        self._require_layer(layer)
        frame_i, frame_j = self.pair_frames(pair_index)
        view = LastView(frame_i, frame_j, layer)
        with self._lock:
            if self._project.last_view == view:
                return
            project = self._project.with_last_view(view)
            self._save(project)
            self._project = project

    def last_view(self) -> tuple[int, str] | None:
        """The pair index and layer the reviewer was on last, when the shot still has them."""
        view = self._project.last_view
        if view is None or view.layer not in self._layers:
            return None
        for index in range(self.pair_count):
            if self.pair_frames(index) == (view.from_frame, view.to_frame):
                return index, view.layer
        return None

    def fix_states(self) -> list[FixState]:
        """Every fix of the project, oldest first, each with what keeps it from fitting the
        drawing now (a key, a layer or a curve that is gone)."""
        spans = {self.pair_frames(index): index for index in range(self.pair_count)}
        states = []
        for fix in self._project.fixes:
            pair_index = spans.get((fix.from_frame, fix.to_frame))
            problem = ""
            if pair_index is None:
                problem = f"keys {fix.from_frame} → {fix.to_frame} are no longer a pair"
            elif fix.layer not in self._layers:
                problem = f"layer {fix.layer} is gone"
            else:
                key_i, key_j = self.pair_keys(pair_index)
                ids_a = {curve.id for curve in self.layer_curves(key_i, fix.layer)}
                ids_b = {curve.id for curve in self.layer_curves(key_j, fix.layer)}
                gone = [name for name, ids in ((fix.a, ids_a), (fix.b, ids_b))
                        if name not in ids]
                if gone:
                    problem = f"no curve {' or '.join(gone)} in the drawing"
            states.append(FixState(fix, pair_index, problem))
        return states

    def find_strokes(self, text: str) -> list[StrokeHit]:
        """The strokes of the shot whose id or label contains ``text`` (any case), in the
        shot's order: pair, layer, key i's strokes then the last key's."""
        wanted = text.strip().casefold()
        if not wanted:
            return []
        hits = []
        for pair_index in range(self.pair_count):
            key_i, key_j = self.pair_keys(pair_index)
            sides: list[tuple[Side, int]] = [("a", key_i)]
            if pair_index == self.pair_count - 1:
                sides.append(("b", key_j))
            for layer in self.scene.layers:
                for side, key_index in sides:
                    hits += [StrokeHit(pair_index, layer.path, side, curve.id)
                             for curve in self.layer_curves(key_index, layer.path)
                             if wanted in curve.id.casefold()
                             or wanted in curve.label.casefold()]
        return hits

    def needs_review(self, result: LayerCorrespondence) -> bool:
        """Whether a layer's correspondence has unmatched curves or doubtful automatic
        matches."""
        if result.unmatched_a or result.unmatched_b:
            return True
        return any(match.source == "auto" and match.confidence < DOUBTFUL_CONFIDENCE
                   for match in result.matches)

    # Inbetweens ----------------------------------------------------------------------------

    def span_frames(self, pair_index: int) -> list[Frame]:
        """Every frame of a span, both keys included, computed when needed."""
        project = self._project
        fingerprint = self._frames_fingerprint(project, pair_index)
        with self._lock:
            cached = self._frames.get(pair_index, fingerprint)
        if isinstance(cached, list):
            return cached
        key_i, key_j = self.pair_keys(pair_index)
        layers = {layer.path: self.layer_correspondence(pair_index, layer.path, project)
                  for layer in self.scene.layers}
        pair = PairCorrespondence(key_i, key_j, layers)
        frames = list(inbetween.span_frames(self.scene, project, pair, include_keys=True))
        with self._lock:
            self._frames.put(pair_index, fingerprint, frames)
        return frames

    def cached_span_frames(self, pair_index: int) -> list[Frame] | None:
        """The span's frames for the current project when already computed."""
        if not 0 <= pair_index < self.pair_count:
            return None
        fingerprint = self._frames_fingerprint(self._project, pair_index)
        with self._lock:
            cached = self._frames.get(pair_index, fingerprint)
        return cached if isinstance(cached, list) else None

    def frames(self, numbers: Iterable[int]) -> list[Frame]:
        """Frames of the shot by frame number, from the cached spans (the export's frames
        provider). A key shared by two spans reports the span it ends; the first key the
        first span, as ``engine.inbetween.scene_frames`` does.

        Raises:
            InputError: for a frame outside the shot.
        """
        keys = self.scene.keys
        starts = [keys[i].frame for i, _ in self.scene.pairs]
        result = []
        for number in numbers:
            number = int(number)
            if not self.scene.first_frame <= number <= self.scene.last_frame:
                raise InputError("", "frames", f"frame {number} is outside the shot "
                                               f"({self.scene.first_frame}-"
                                               f"{self.scene.last_frame})")
            if not starts:
                result.append(inbetween.key_frame(self.scene, self._project, 0))
                continue
            pair_index = max(bisect.bisect_left(starts, number) - 1, 0)
            by_number = {frame.number: frame for frame in self.span_frames(pair_index)}
            result.append(by_number[number])
        return result

    def resolved_pivot(self, key_index: int, layer: str) -> tuple[float, float]:
        """The pivot of a layer in a key: the user's, else the drawing's, else the engine's
        default."""
        x, y = pivots_and_depth.resolved_pivot(self.scene, self._project, key_index, layer)
        return float(x), float(y)

    def resolved_z(self, key_index: int, layer: str) -> float:
        """The z index of a layer in a key: the user's, else the drawing's."""
        return float(pivots_and_depth.resolved_z(self.scene, self._project, key_index, layer))

    # Editing -------------------------------------------------------------------------------

    def edit(self, new_project: Project, description: str) -> bool:
        """Make ``new_project`` current: save it, push it on the undo stack.

        Returns false (and does nothing) when it equals the current project.

        Raises:
            OSError: when the project file cannot be written; the project stays as it was.
        """
        with self._lock:
            if new_project == self._project:
                return False
            self._save(new_project)
            self._undo.append(Edit(description, self._project, new_project))
            self._redo.clear()
            self._project = new_project
            return True

    def undo(self) -> Edit | None:
        """Undo the last edit (saved at once); returns it, or ``None`` when there is none."""
        with self._lock:
            if not self._undo:
                return None
            last = self._undo[-1]
            project = last.before.with_last_view(self._project.last_view)
            self._save(project)
            self._undo.pop()
            self._redo.append(last)
            self._project = project
            return last

    def redo(self) -> Edit | None:
        """Redo the last undone edit (saved at once); returns it, or ``None``."""
        with self._lock:
            if not self._redo:
                return None
            last = self._redo[-1]
            project = last.after.with_last_view(self._project.last_view)
            self._save(project)
            self._redo.pop()
            self._undo.append(last)
            self._project = project
            return last

    def _save(self, project: Project) -> None:
        """Save ``project``, about to become the current one (the lock held): at once, or
        with :meth:`save_in_background`, by starting the writer unless it is running."""
        if self.project_path is None:
            return
        if self._start_writer is None:
            save_project(project, self.project_path)
            self._saved_project = project
        elif not self._writing:
            self._writing = True
            self._start_writer()

    def save_in_background(self, start_writer: Callable[[], None] | None) -> None:
        """Keep edits in memory when they are made and save them from another thread: each
        edit calls ``start_writer`` (with the session's lock held, from the thread making
        the edit) unless the writer is already running; it must arrange for
        :meth:`write_pending` to run soon in another thread without waiting for it (the
        reviewer's edits then never wait for the disk). ``None``: save each edit at once
        again (what is pending is written by the next :meth:`write_pending`)."""
        with self._lock:
            self._start_writer = start_writer
            self._writing = False

    def write_pending(self) -> None:
        """Write the project file until it holds the current project (the writer's loop:
        edits made while it writes are written next).

        Raises:
            OSError, InputError: when the file cannot be written; the edits made since the
                file was last written are taken back first (as when an edit saved at once
                cannot be saved, the project stays as the file has it).
        """
        if self.project_path is None:
            return
        with self._write_lock:
            while True:
                with self._lock:
                    project = self._project
                    if project is self._saved_project:
                        self._writing = False
                        return
                try:
                    save_project(project, self.project_path)
                except (OSError, InputError):
                    with self._lock:
                        self._take_back_unsaved()
                        self._writing = False
                    raise
                with self._lock:
                    self._saved_project = project

    def _take_back_unsaved(self) -> None:
        """Go back to the project the file holds, the unsaved edits off the undo stack."""
        while (self._undo and self._project is not self._saved_project
               and self._undo[-1].after is self._project):
            self._project = self._undo.pop().before
        self._project = self._saved_project
        self._redo.clear()

    # Convenience edits ---------------------------------------------------------------------

    def _require_layer(self, layer: str) -> None:
        if layer not in self._layers:
            raise InputError("", "layer", f"the shot has no layer {layer!r}")

    def _require_key(self, key_index: int) -> int:
        if not 0 <= key_index < len(self.scene.keys):
            raise InputError("", "key", f"no key {key_index + 1} (the shot has "
                                        f"{len(self.scene.keys)})")
        return self.scene.keys[key_index].frame

    def effective_threshold(self, pair_index: int, layer: str) -> float:
        """The threshold a layer uses in a pair: the pair's own or the layer's shot-wide one,
        else the pair's automatic one."""
        chosen = self._project.threshold_for(layer, *self.pair_frames(pair_index))
        if chosen is not None:
            return chosen
        return self.layer_correspondence(pair_index, layer).threshold

    def has_own_threshold(self, pair_index: int, layer: str) -> bool:
        """Whether a layer has its own threshold in a pair (else it follows the layer's
        shot-wide one)."""
        frame_i, frame_j = self.pair_frames(pair_index)
        return (layer, frame_i, frame_j) in self._project.pair_thresholds

    def pairs_following_layer(self, layer: str) -> list[int]:
        """The key pairs where a layer follows its shot-wide threshold."""
        return [index for index in range(self.pair_count)
                if not self.has_own_threshold(index, layer)]

    def set_threshold(self, layer: str, value: float | None) -> bool:
        """Set a layer's shot-wide matching threshold in percent (``None``: automatic), used
        by every key pair without a threshold of its own.

        Raises:
            InputError: when the value is not a number in [0, 100].
        """
        self._require_layer(layer)
        value = _checked_threshold(value)
        shown = "automatic" if value is None else f"{value:g}%"
        following = len(self.pairs_following_layer(layer))
        where = ("every pair" if following == self.pair_count
                 else f"{following} of {self.pair_count} pairs")
        return self.edit(self._project.with_layer_settings(layer, threshold=value),
                         f"threshold of {layer} in {where}: {shown}")

    def set_pair_threshold(self, pair_index: int, layer: str, value: float | None) -> bool:
        """Set a layer's threshold in one key pair (``None``: the pair's automatic threshold).
        A value equal to the layer's shot-wide one makes the pair follow it again.

        Raises:
            InputError: when the value is not a number in [0, 100].
        """
        self._require_layer(layer)
        value = _checked_threshold(value)
        frame_i, frame_j = self.pair_frames(pair_index)
        shown = "automatic" if value is None else f"{value:g}%"
        if value == self._project.layer_settings(layer).threshold:
            project = self._project.without_pair_threshold(layer, frame_i, frame_j)
        else:
            project = self._project.with_pair_threshold(layer, frame_i, frame_j, value)
        return self.edit(project, f"threshold of {layer} in keys {frame_i} → {frame_j}: "
                                  f"{shown}")

    def follow_layer_threshold(self, pair_index: int, layer: str) -> bool:
        """Drop a layer's own threshold in one key pair: it follows the shot-wide one."""
        self._require_layer(layer)
        frame_i, frame_j = self.pair_frames(pair_index)
        return self.edit(self._project.without_pair_threshold(layer, frame_i, frame_j),
                         f"threshold of {layer} in keys {frame_i} → {frame_j}: the layer's")

    def step_threshold(self, pair_index: int, layer: str, steps: int) -> bool:
        """Move a layer's threshold in one key pair by ``steps`` steps (up when positive),
        from the value in use (automatic when none is set), snapping to the step grid
        (``THRESHOLD_STEPS``), within [``THRESHOLD_STEP_MIN``, 100].

        A step the other way straight after a step (no other edit between) returns to the
        threshold before that step, automatic or the layer's included, not to the grid.
        """
        if steps == 0:
            return False
        direction = 1 if steps > 0 else -1
        frame_i, frame_j = self.pair_frames(pair_index)
        trail = self._threshold_steps
        if trail and trail[-1].after is not self._project:
            trail.clear()
        if (trail and trail[-1].pair_index == pair_index and trail[-1].layer == layer
                and trail[-1].direction == -direction):
            last = trail.pop()
            project = (self._project.with_pair_threshold(layer, frame_i, frame_j, last.own)
                       if last.has_own
                       else self._project.without_pair_threshold(layer, frame_i, frame_j))
            value = project.threshold_for(layer, frame_i, frame_j)
            shown = "automatic" if value is None else f"{value:g}%"
            changed = self.edit(project, f"threshold of {layer} in keys {frame_i} → "
                                         f"{frame_j}: back to {shown}")
            if trail:
                # the step before it can be undone in turn, from the project now current
                trail[-1] = replace(trail[-1], after=self._project)
            if abs(steps) > 1:
                return self.step_threshold(pair_index, layer, steps - direction) or changed
            return changed
        key = (layer, frame_i, frame_j)
        has_own = key in self._project.pair_thresholds
        own = self._project.pair_thresholds.get(key)
        value = self.effective_threshold(pair_index, layer)
        for _ in range(abs(steps)):
            value = next_threshold(value, up=steps > 0)
        changed = self.edit(self._project.with_pair_threshold(layer, frame_i, frame_j, value),
                            f"threshold of {layer} in keys {frame_i} → {frame_j}: {value:g}%")
        if changed:
            trail.append(_ThresholdStep(pair_index, layer, direction, has_own, own,
                                        self._project))
        return changed

    def match_changes(self, before: Project, after: Project, layer: str,
                      pair_indices: Iterable[int]) -> list[MatchChange]:
        """How a layer's matches differ between two projects in the given key pairs
        (computed when needed; meant for a worker thread)."""
        changes = []
        for pair_index in pair_indices:
            old = {(match.a, match.b)
                   for match in self.layer_correspondence(pair_index, layer, before).matches}
            new = {(match.a, match.b)
                   for match in self.layer_correspondence(pair_index, layer, after).matches}
            changes.append(MatchChange(pair_index, len(new - old), len(old - new)))
        return changes

    def _fix(self, pair_index: int, layer: str, kind: FixKind, a: str, b: str) -> Fix:
        self._require_layer(layer)
        key_i, key_j = self.pair_keys(pair_index)
        ids_a = {curve.id for curve in self.layer_curves(key_i, layer)}
        ids_b = {curve.id for curve in self.layer_curves(key_j, layer)}
        if a not in ids_a:
            raise InputError("", "curve", f"layer {layer} has no curve {a!r} in key "
                                          f"{self.scene.keys[key_i].frame}")
        if b not in ids_b:
            raise InputError("", "curve", f"layer {layer} has no curve {b!r} in key "
                                          f"{self.scene.keys[key_j].frame}")
        frame_i, frame_j = self.pair_frames(pair_index)
        return Fix(layer, frame_i, frame_j, kind, a, b)

    def force(self, pair_index: int, layer: str, a: str, b: str) -> bool:
        """Pair key i's curve ``a`` with key j's curve ``b`` (replacing their other forces)."""
        fix = self._fix(pair_index, layer, "force", a, b)
        return self.edit(self._project.with_fix(fix), f"match {a} → {b} in {layer}")

    def forbid(self, pair_index: int, layer: str, a: str, b: str) -> bool:
        """Never pair key i's ``a`` with key j's ``b``."""
        fix = self._fix(pair_index, layer, "forbid", a, b)
        return self.edit(self._project.with_fix(fix), f"unmatch {a} ✕ {b} in {layer}")

    def lock(self, pair_index: int, layer: str, a: str, b: str) -> bool:
        """Keep the automatic match ``a``–``b`` whatever later edits do (a force of it).

        Raises:
            InputError: when ``a``–``b`` is not a current match of the layer.
        """
        found = self.layer_correspondence(pair_index, layer)
        if not any(match.a == a and match.b == b for match in found.matches):
            raise InputError("", "match", f"{a} → {b} is not a match of layer {layer} now")
        fix = self._fix(pair_index, layer, "force", a, b)
        return self.edit(self._project.with_fix(fix), f"lock {a} → {b} in {layer}")

    def fixes_of(self, pair_index: int, layer: str, a: str | None = None,
                 b: str | None = None) -> tuple[Fix, ...]:
        """The fixes of a layer in a span, narrowed to those naming curve ``a`` of key i or
        curve ``b`` of key j when given."""
        frame_i, frame_j = self.pair_frames(pair_index)
        fixes = self._project.fixes_for(layer, frame_i, frame_j)
        if a is None and b is None:
            return fixes
        return tuple(fix for fix in fixes
                     if (a is not None and fix.a == a) or (b is not None and fix.b == b))

    def clear_fixes(self, pair_index: int, layer: str, a: str | None = None,
                    b: str | None = None) -> bool:
        """Remove the fixes of a layer in a span (those naming ``a`` or ``b`` when given)."""
        self._require_layer(layer)
        dropped = self.fixes_of(pair_index, layer, a, b)
        if not dropped:
            return False
        which = " ".join(name for name in (a, b) if name) or "all curves"
        noun = "fix" if len(dropped) == 1 else "fixes"
        return self.edit(self._project.without_fixes(dropped),
                         f"clear {len(dropped)} {noun} of {which} in {layer}")

    def set_pivot(self, key_index: int, layer: str,
                  pivot: tuple[float, float] | None) -> bool:
        """Set a layer's pivot in a key (``None``: the drawing's pivot).

        Raises:
            InputError: when a coordinate is not a finite number.
        """
        self._require_layer(layer)
        frame = self._require_key(key_index)
        pivot = checked_pivot(pivot)
        description = (f"pivot of {layer} in key {frame}: the drawing's" if pivot is None
                       else f"pivot of {layer} in key {frame}: {pivot[0]:g}, {pivot[1]:g}")
        return self.edit(self._project.with_key_layer_settings(frame, layer, pivot=pivot),
                         description)

    def nudge_pivot(self, key_index: int, layer: str, dx: float, dy: float) -> bool:
        """Move a layer's pivot in a key by ``(dx, dy)`` canvas units."""
        x, y = self.resolved_pivot(key_index, layer)
        return self.set_pivot(key_index, layer, (x + dx, y + dy))

    def set_z(self, key_index: int, layer: str, z: float | None) -> bool:
        """Set a layer's z index in a key (``None``: the drawing's).

        Raises:
            InputError: when ``z`` is not a finite number within ±1e6.
        """
        self._require_layer(layer)
        frame = self._require_key(key_index)
        z = checked_z(z)
        description = (f"z of {layer} in key {frame}: the drawing's" if z is None
                       else f"z of {layer} in key {frame}: {z:g}")
        return self.edit(self._project.with_key_layer_settings(frame, layer, z=z),
                         description)

    def set_key_settings(self, key_index: int, layer: str, pivot: tuple[float, float] | None,
                         z: float | None) -> bool:
        """Set a layer's pivot and z index in a key in one edit (``None``: the drawing's).

        Raises:
            InputError: when a value is not a finite number (z within ±1e6).
        """
        self._require_layer(layer)
        frame = self._require_key(key_index)
        project = self._project.with_key_layer_settings(frame, layer, pivot=checked_pivot(pivot),
                                                        z=checked_z(z))
        return self.edit(project, f"pivot and z of {layer} in key {frame}")

    def step_z(self, key_index: int, layer: str, delta: float) -> bool:
        """Move a layer's z index in a key by ``delta``."""
        return self.set_z(key_index, layer, self.resolved_z(key_index, layer) + delta)

    def easing(self, pair_index: int) -> str:
        """The easing text of a span."""
        return self._project.easing(*self.pair_frames(pair_index))

    def set_easing(self, pair_index: int, text: str) -> bool:
        """Set a span's easing: a preset name or ``cubic-bezier(x1, y1, x2, y2)``.

        Raises:
            InputError: when the text is not an easing; the project is unchanged.
        """
        cleaned = " ".join(str(text).split())
        try:
            parse_easing(cleaned)
        except ValueError as error:
            raise InputError("", "easing", str(error)) from None
        frame_i, frame_j = self.pair_frames(pair_index)
        return self.edit(self._project.with_easing(frame_i, frame_j, cleaned),
                         f"easing of keys {frame_i} → {frame_j}: {cleaned}")

    def set_unmatched(self, layer: str, policy: UnmatchedPolicy) -> bool:
        """Set what happens to a layer's unmatched curves: ``"carry"`` or ``"drop"``.

        Raises:
            InputError: for any other policy.
        """
        self._require_layer(layer)
        if policy not in UNMATCHED_POLICIES:
            raise InputError("", "unmatched", f"{policy!r} is not one of "
                                              f"{', '.join(UNMATCHED_POLICIES)}")
        return self.edit(self._project.with_layer_settings(layer, unmatched=policy),
                         f"unmatched curves of {layer}: {policy}")

    def toggle_unmatched(self, layer: str) -> bool:
        """Switch a layer's unmatched-curve policy to the next of carry, grow and drop."""
        current = self._project.layer_settings(layer).unmatched
        following = UNMATCHED_POLICIES[(UNMATCHED_POLICIES.index(current) + 1)
                                       % len(UNMATCHED_POLICIES)]
        return self.set_unmatched(layer, following)
