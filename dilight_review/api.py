"""The library's front door: open a shot, correspond its keys, compute its frames, export them.

The CLI, the reviewer and pipelines all go through these functions (or the engine functions
they call); none re-implements a step::

    import dilight_review as dl

    shot = dl.load(["walk.0001.svg", "walk.0009.svg"])
    pairs = dl.correspond(shot.scene, shot.project)
    frames = dl.inbetween(shot.scene, shot.project, pairs)   # every frame, in paint order
    dl.export_shot(shot.scene, shot.project, "out/walk.####.png")
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from dilight_review.engine.correspond import correspond_pair
from dilight_review.engine.inbetween import scene_frames
from dilight_review.engine.prepared import PreparedLayers
from dilight_review.engine.types import Frame, PairCorrespondence
from dilight_review.export.sequence import ExportOptions, ExportResult, export_sequence
from dilight_review.scene.model import Scene
from dilight_review.scene.project import Project
from dilight_review.workspace import Shot, open_shot


def load(paths: Sequence[Path | str], *, create_project: bool = False) -> Shot:
    """Open a project file or key files (see ``workspace.open_shot``)."""
    return open_shot([Path(path) for path in paths], create_project=create_project)


def correspond(scene: Scene, project: Project | None = None,
               pairs: Iterable[tuple[int, int]] | None = None,
               cache: PreparedLayers | None = None) -> list[PairCorrespondence]:
    """The correspondence of every consecutive key pair (or of the given index pairs).

    ``cache`` keeps the scene's prepared layers between calls (another threshold or other
    fixes then only solve the matching); without one, a cache lives for this call only.
    """
    project = project if project is not None else Project()
    chosen = scene.pairs if pairs is None else tuple(pairs)
    cache = cache if cache is not None else PreparedLayers(scene)
    return [correspond_pair(scene, key_i, key_j, project, cache=cache)
            for key_i, key_j in chosen]


def inbetween(scene: Scene, project: Project | None = None,
              pairs: Sequence[PairCorrespondence] | None = None,
              frames: Iterable[int] | None = None) -> list[Frame]:
    """Every frame of the shot (or the given frame numbers), each a list of drawables in
    paint order; correspondences are computed when not given."""
    project = project if project is not None else Project()
    if pairs is None:
        pairs = correspond(scene, project)
    return scene_frames(scene, project, pairs, frames=frames)


def export_shot(scene: Scene, project: Project | None, pattern: str,
                **options: object) -> ExportResult:
    """Write the shot's frames; ``pattern`` ending in ``.svg`` writes SVG, in ``.exr``
    OpenEXR, else PNG.

    ``options`` are the fields of ``ExportOptions`` (frames, width, scale, background, guides,
    depth, jobs, renderer, overwrite).
    """
    suffix = pattern.lower().rsplit(".", 1)[-1]
    kind = suffix if suffix in ("svg", "exr") else "png"
    settings = ExportOptions(kind=kind, pattern=pattern, **options)  # type: ignore[arg-type]
    return export_sequence(scene, ShotFrames(scene, project or Project()), settings)


class ShotFrames:
    """The frames provider of a shot.

    Inbetweens of one span share the span's plan (segment equalisation of every matched
    pair, the timing curve), which the engine builds once per ``scene_frames`` call; so the
    frames of a span that the export will ask for (announced by ``prepare``) are computed
    in one call when the first of them is asked for, and handed out as they are asked. Each
    key pair's correspondence is computed the first time an inbetween of its span needs it;
    key frames need none.
    """

    def __init__(self, scene: Scene, project: Project) -> None:
        self.scene = scene
        self.project = project
        self.keys = [key.frame for key in scene.keys]
        self.pairs: dict[tuple[int, int], PairCorrespondence] = {}
        self.wanted: set[int] = set()
        self.ready: dict[int, Frame] = {}
        self.failed_spans: set[int | None] = set()
        self.prepared = PreparedLayers(scene)

    def span_of(self, frame: int) -> int | None:
        """Index ``i`` of the span ``(i, i+1)`` holding ``frame`` (a key ending a span is in
        that span, the first key in the first); ``None`` for a one-key scene."""
        if len(self.keys) < 2:
            return None
        for index in range(1, len(self.keys)):
            if frame <= self.keys[index]:
                return index - 1
        return len(self.keys) - 2

    def pair_of(self, frame: int) -> tuple[int, int] | None:
        """The key pair whose correspondence ``frame`` needs: its span's for an inbetween,
        ``None`` for a key frame (and in a one-key scene)."""
        span = self.span_of(frame)
        if span is None or frame in self.keys:
            return None
        return (span, span + 1)

    def prepare(self, frames: Sequence[int]) -> None:
        """Announce the frames that will be asked for (in any batches)."""
        self.wanted = set(frames)

    def __call__(self, numbers: Sequence[int]) -> list[Frame]:
        missing = [number for number in numbers if number not in self.ready]
        spans = sorted({self.span_of(number) for number in missing},
                       key=lambda span: -1 if span is None else span)
        for span in spans:
            asked = [number for number in missing if self.span_of(number) == span]
            group = set(asked)
            if span not in self.failed_spans:
                group.update(number for number in self.wanted
                             if self.span_of(number) == span and number not in self.ready)
            for number in sorted(group):
                pair = self.pair_of(number)
                if pair is not None and pair not in self.pairs:
                    self.pairs[pair] = correspond_pair(self.scene, pair[0], pair[1],
                                                       self.project, cache=self.prepared)
            try:
                made = scene_frames(self.scene, self.project, list(self.pairs.values()),
                                    frames=sorted(group))
            except Exception:
                if group == set(asked):
                    raise
                self.failed_spans.add(span)
                made = scene_frames(self.scene, self.project, list(self.pairs.values()),
                                    frames=sorted(asked))
            self.ready.update((frame.number, frame) for frame in made)
        return [self.ready.pop(number) for number in numbers if number in self.ready]
