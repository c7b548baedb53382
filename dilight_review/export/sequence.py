"""Exporting a shot's frames as a PNG or OpenEXR sequence or as SVG files, whole or one layer
per pass.

``export_sequence`` asks a frames provider for the frames it needs, in batches, renders each
one (PNG) or writes its SVG, and writes every file through a temporary file that is renamed
into place (``atomic_write_bytes``). So a file under its final name is always complete, and a
rerun skips the frames whose files exist, unless ``overwrite``: an interrupted export
resumes where it stopped.

With ``jobs > 1`` frames are rendered and written by worker processes, started by the
``forkserver`` method where the platform has it (a clean server process that has imported
numpy, skia and this package once forks each worker: nothing of the caller's state, threads
or locks is inherited, and a worker starts in milliseconds), else by ``spawn``. A frame's
bytes depend on that frame alone, never on its batch, its worker or the job count: any
split of the frames and any number of jobs give byte-identical files.

Given a recipe (settings, key hashes, fixes: :mod:`dilight_review.export.manifest`), an
export records it beside the frames and in each PNG, skips only the frames made with the same
recipe, and refuses frames made otherwise unless forced, so that a sequence never mixes
settings or keys unnoticed (``ExportResult.mixed`` names frames left from another recipe).
"""

from __future__ import annotations

import multiprocessing
import os
import stat
import tempfile
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

from dilight_review.engine.types import Frame
from dilight_review.errors import InputError
from dilight_review.export.exr import channel_prefixes, encode_exr
from dilight_review.export.manifest import (
    EXR_ATTRIBUTE,
    Manifest,
    Recipe,
    differences,
    manifest_path,
    png_text,
    read_manifest,
    recorded_digest,
    svg_comment,
    write_manifest,
)
from dilight_review.export.patterns import (
    NamePattern,
    format_frames,
    parse_pattern,
    resolve_output,
)
from dilight_review.export.png import encode_png
from dilight_review.export.render import (
    DEPTHS,
    RGBA,
    output_size,
    render_frame,
    resolve_renderer,
)
from dilight_review.export.svg import CanvasLike, build_svg
from dilight_review.fsutil import atomic_write_bytes
from dilight_review.scene.model import Layer

ExportKind = Literal["png", "svg", "exr"]
FramesProvider = Callable[[Sequence[int]], list[Frame]]
Progress = Callable[[int, int], None]

#: Frames asked of the provider at once, per job: enough to keep the workers busy while the
#: next batch is computed, few enough to keep memory flat.
BATCH_PER_JOB = 4
#: Rendered-but-unwritten frames in flight per job.
IN_FLIGHT_PER_JOB = 3


@dataclass(frozen=True)
class ExportOptions:
    """What to export and how.

    Attributes:
        kind: ``"png"``, ``"svg"`` or ``"exr"`` (:mod:`dilight_review.export.exr`).
        pattern: the file name pattern (``shot.####.png``, ``shot.%04d.png``,
            ``shot.{frame:04d}.png``), relative to ``base_dir`` unless absolute.
        frames: the scene frame numbers to export, or ``None`` for every frame from the
            first key to the last.
        width: output width in pixels (PNG), the height following the canvas's aspect.
        scale: output size as a factor of the canvas size (PNG); default 1.
        background: ``(r, g, b, a)`` in 0–255 under everything, or ``None`` (transparent).
        guides: draw the guidelines too.
        depth: PNG bits per channel, 8 or 16.
        jobs: worker processes; 1 renders in this process.
        renderer: ``"auto"``, ``"skia"`` or ``"resvg"``.
        overwrite: rewrite frames whose files exist (otherwise they are skipped).
        base_dir: the folder relative patterns start from (default: the current folder).
        confine: refuse a pattern that leads out of ``base_dir`` (for patterns read from
            files).
        batch_size: frames per provider call; 0 picks ``BATCH_PER_JOB × jobs``.
        recipe: what the frames depend on (settings, key hashes, fixes). When given, a
            manifest beside the frames records each frame's recipe, PNG frames carry it, and a
            frame already there with another recipe (or none recorded) refuses the export
            unless ``force`` (see :mod:`dilight_review.export.manifest`).
        force: re-render the frames already there that were made with another recipe.
        layer_pass: paint only this layer's own drawables (a per-layer pass), or ``None``.
    """

    kind: ExportKind
    pattern: str
    frames: tuple[int, ...] | None = None
    width: int | None = None
    scale: float | None = None
    background: RGBA | None = None
    guides: bool = False
    depth: int = 8
    jobs: int = 1
    renderer: str = "auto"
    overwrite: bool = False
    base_dir: Path | None = None
    confine: bool = False
    batch_size: int = 0
    recipe: Recipe | None = None
    force: bool = False
    layer_pass: str | None = None


@dataclass
class ExportResult:
    """What an export did.

    Attributes:
        written: frame numbers written in this run, ascending.
        skipped: frame numbers whose files were already there, ascending.
        failed: ``(frame, message)`` for frames that could not be made, ascending.
        paths: every requested frame's output path.
        renderer: the rasteriser used (``"skia"``/``"resvg"``), ``None`` for SVG.
        size: the PNG size ``(width, height)`` in pixels, ``None`` for SVG.
        rerendered: frames that were there with another recipe and were made again.
        mixed: frames of the sequence still on disk that another recipe made (outside the
            frames asked for): the sequence mixes settings.
        manifest: the manifest written, ``None`` without a recipe.
    """

    written: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    failed: list[tuple[int, str]] = field(default_factory=list)
    paths: dict[int, Path] = field(default_factory=dict)
    renderer: str | None = None
    size: tuple[int, int] | None = None
    rerendered: list[int] = field(default_factory=list)
    mixed: list[int] = field(default_factory=list)
    manifest: Path | None = None

    @property
    def ok(self) -> bool:
        """True when every frame was written or skipped and the sequence does not mix."""
        return not self.failed and not self.mixed


@dataclass(frozen=True)
class _Settings:
    """Everything a worker needs besides the frame; sent once per worker."""

    kind: ExportKind
    scene_size: tuple[float, float]
    layers: tuple[Layer, ...]
    pixel_size: tuple[int, int]
    background: RGBA | None
    guides: bool
    depth: int
    renderer: str
    recipe: Recipe | None = None
    layer_pass: str | None = None


_worker_settings: _Settings | None = None


def frame_bytes(frame: Frame, settings: _Settings) -> bytes:
    """The file content of one frame: PNG bytes, or the SVG document as UTF-8."""
    frame = layer_pass(frame, settings.layer_pass)
    if settings.kind == "svg":
        document = build_svg(frame, settings.scene_size, layers=settings.layers,
                             guides=settings.guides, background=settings.background)
        if settings.recipe is not None:
            document += svg_comment(settings.recipe, frame.number)
        return document.encode("utf-8")
    width, height = settings.pixel_size

    def render(part: Frame, background: RGBA | None) -> Any:
        # EXR half floats hold more than 8 bits: its samples are always rendered at 16
        return render_frame(part, settings.scene_size, width, height, background=background,
                            guides=settings.guides,
                            depth=16 if settings.kind == "exr" else settings.depth,
                            renderer=settings.renderer)

    if settings.kind == "exr":
        paths = [layer.path for layer in settings.layers]
        passes = [(prefix, render(layer_pass(frame, path), None))
                  for prefix, path in zip(channel_prefixes(paths), paths, strict=True)]
        attributes = {EXR_ATTRIBUTE: settings.recipe.digest} if settings.recipe else {}
        return encode_exr(render(frame, settings.background), passes, attributes)
    pixels = render(frame, settings.background)
    text = png_text(settings.recipe, frame.number) if settings.recipe is not None else None
    return encode_png(pixels, text=text)


def layer_pass(frame: Frame, layer: str | None) -> Frame:
    """``frame`` with only what layer ``layer`` paints itself (not its sub-layers), for a
    per-layer pass; the whole frame for ``None``."""
    if layer is None:
        return frame
    return replace(frame, drawables=tuple(drawable for drawable in frame.drawables
                                          if drawable.layer == layer),
                   layer_order=tuple(item for item in frame.layer_order if item[0] == layer))


def _write_frame(frame: Frame, path: Path, settings: _Settings) -> None:
    atomic_write_bytes(path, frame_bytes(frame, settings))


def _init_worker(settings: _Settings) -> None:
    global _worker_settings
    _worker_settings = settings


def _worker_write(frame: Frame, path: Path) -> int:
    assert _worker_settings is not None, "worker started without settings"
    _write_frame(frame, path, _worker_settings)
    return frame.number


def _is_complete(path: Path) -> bool:
    """A regular file under the final name is complete: only whole files are renamed there.
    A symlink is not (it is replaced, never followed)."""
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def _describe(error: BaseException) -> str:
    if isinstance(error, InputError):
        return error.one_line()
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def _batches(frames: Sequence[int], size: int) -> Iterator[list[int]]:
    for start in range(0, len(frames), size):
        yield list(frames[start:start + size])


def scene_frame_numbers(first: int, last: int) -> tuple[int, ...]:
    """Every frame number of a shot from its first key to its last."""
    return tuple(range(first, last + 1))


def export_sequence(scene: CanvasLike, frames_provider: FramesProvider,
                    options: ExportOptions, progress: Progress | None = None) -> ExportResult:
    """Write the frames of a shot as files.

    Args:
        scene: the scene (canvas size, layers; ``first_frame``/``last_frame`` when it has
            them, for the default frame range).
        frames_provider: called with a batch of frame numbers; returns their frames (any
            order). An exception fails the frames it was asked for (each is retried alone
            to name the ones at fault). When it has a ``prepare`` method, that is called
            first with every frame number it will be asked for (the frames not skipped),
            so that it can plan its work.
        options: what to export.
        progress: called as ``progress(done, total)`` after each frame is written, skipped
            or failed.

    Returns:
        What was written, skipped and failed.

    Raises:
        InputError: for bad options (pattern, size, depth, renderer, jobs, frames).
    """
    if options.kind not in ("png", "svg", "exr"):
        raise InputError("", "kind", f"unknown export kind {options.kind!r}")
    if options.depth not in DEPTHS:
        raise InputError("--depth", str(options.depth), "must be 8 or 16")
    if options.jobs < 1:
        raise InputError("--jobs", str(options.jobs), "must be at least 1")
    pattern: NamePattern = parse_pattern(options.pattern)
    frames = _requested_frames(scene, options)
    if not pattern.has_frame and len(frames) > 1:
        raise InputError("", options.pattern, "the pattern has no frame number (####, %04d or "
                                              "{frame:04d}) but several frames are exported")
    scene_size = (float(scene.width), float(scene.height))
    base_dir = Path(options.base_dir) if options.base_dir is not None else Path.cwd()

    result = ExportResult()
    if options.kind in ("png", "exr"):
        result.size = output_size(scene_size, width=options.width, scale=options.scale)
        result.renderer = resolve_renderer(options.renderer)
    settings = _Settings(
        kind=options.kind, scene_size=scene_size, layers=tuple(scene.layers),
        pixel_size=result.size or (0, 0), background=options.background,
        guides=options.guides, depth=options.depth, renderer=result.renderer or "auto",
        recipe=options.recipe, layer_pass=options.layer_pass,
    )
    for frame in frames:
        result.paths[frame] = resolve_output(pattern, frame, base_dir, confine=options.confine)
    manifest: Manifest | None = None
    if options.recipe is not None:
        result.manifest = manifest_path(pattern, result.paths[frames[0]])
        manifest = read_manifest(result.manifest, pattern.text)

    total = len(frames)
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)

    todo: list[int] = []
    stale: dict[int, str | None] = {}
    for frame in frames:
        path = result.paths[frame]
        if not options.overwrite and _is_complete(path):
            recorded = _recorded_digest(manifest, frame, path)
            if options.recipe is None or recorded == options.recipe.digest:
                result.skipped.append(frame)
                tick()
                continue
            stale[frame] = recorded
            todo.append(frame)
        elif path.is_dir() and not path.is_symlink():
            result.failed.append((frame, f"{path} is a folder"))
            tick()
        else:
            todo.append(frame)
    if stale and options.recipe is not None and manifest is not None:
        if not options.force:
            first = min(stale)
            digest = stale[first]
            if digest is None or digest in manifest.recipes:
                how = differences(manifest.recipes.get(digest or ""), options.recipe)
            else:
                how = "with other settings or keys"
            raise InputError(pattern.text, "", f"{len(stale)} frame"
                             f"{'' if len(stale) == 1 else 's'} already there "
                             f"({format_frames(sorted(stale))}) were made {how}; pass --force "
                             "to re-render them or --overwrite to rewrite every frame")
        result.rerendered = sorted(stale)
    for folder in sorted({result.paths[frame].parent for frame in todo}):
        prepare_folder(folder)

    batch_size = options.batch_size or BATCH_PER_JOB * options.jobs
    prepare = getattr(frames_provider, "prepare", None)
    if callable(prepare):
        prepare(list(todo))
    try:
        _write_frames(frames_provider, todo, batch_size, settings, options, result, tick)
    finally:
        if manifest is not None and result.manifest is not None and options.recipe is not None:
            for frame in result.skipped:
                manifest.frames.setdefault(frame, options.recipe.digest)
            manifest.record(options.recipe, result.written)
            write_manifest(result.manifest, manifest)
            result.mixed = sorted(
                frame for frame, digest in manifest.frames.items()
                if digest != options.recipe.digest and frame not in result.paths
                and _is_complete(resolve_output(pattern, frame, base_dir)))
    result.written.sort()
    result.skipped.sort()
    result.failed.sort()
    return result


def _recorded_digest(manifest: Manifest | None, frame: int, path: Path) -> str | None:
    """The recipe a frame on disk was made with: the manifest's record, else the file's own."""
    if manifest is None:
        return None
    recorded = manifest.frames.get(frame)
    return recorded if recorded is not None else recorded_digest(path)


def _write_frames(frames_provider: FramesProvider, todo: list[int], batch_size: int,
                  settings: _Settings, options: ExportOptions, result: ExportResult,
                  tick: Callable[[], None]) -> None:
    workers = min(options.jobs, len(todo))  # no idle processes for a short run
    if workers <= 1:
        for number, frame_or_error in provide_frames(frames_provider, todo, batch_size):
            if isinstance(frame_or_error, str):
                result.failed.append((number, frame_or_error))
            else:
                try:
                    _write_frame(frame_or_error, result.paths[number], settings)
                except Exception as error:
                    result.failed.append((number, _describe(error)))
                else:
                    result.written.append(number)
            tick()
    else:
        _export_parallel(frames_provider, todo, batch_size, settings, workers, result, tick)


def prepare_folder(folder: Path) -> None:
    """Make sure files can be written in ``folder``: create it (and its parents) if missing.

    Raises:
        InputError: naming the folder when it (or the nearest existing folder above it)
            exists but cannot be written, is not a folder, or cannot be created.
    """
    existing = folder
    while not existing.exists() and existing.parent != existing:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        raise InputError(existing, "", "is not a folder, so the output cannot go there")
    if existing != folder:
        _probe_writable(existing)
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise InputError(folder, "", f"cannot create the output folder: "
                                         f"{error.strerror or error}") from None
    _probe_writable(folder)


def _probe_writable(folder: Path) -> None:
    """Create and remove a file in ``folder``: permissions alone do not tell (a read-only
    mount, ``/proc``, a superuser's access checks)."""
    try:
        handle, name = tempfile.mkstemp(dir=folder, prefix=".dilight-probe-")
    except OSError as error:
        raise InputError(folder, "", f"the folder exists but is not writable "
                                     f"({error.strerror or error})") from None
    os.close(handle)
    os.unlink(name)


def _requested_frames(scene: CanvasLike, options: ExportOptions) -> tuple[int, ...]:
    first = getattr(scene, "first_frame", None)
    last = getattr(scene, "last_frame", None)
    if options.frames is None:
        if first is None or last is None:
            raise InputError("--frames", "", "name the frames to export")
        return scene_frame_numbers(int(first), int(last))
    frames = tuple(sorted(set(int(frame) for frame in options.frames)))
    if not frames:
        raise InputError("--frames", "", "no frames selected")
    if first is not None and last is not None:
        outside = [frame for frame in frames if not int(first) <= frame <= int(last)]
        if outside:
            raise InputError("--frames", str(outside[0]),
                             f"frame outside the shot ({first}-{last})")
    return frames


def provide_frames(provider: FramesProvider, numbers: Sequence[int],
                   batch_size: int) -> Iterator[tuple[int, Frame | str]]:
    """Ask ``provider`` for ``numbers`` in batches of ``batch_size``; yield ``(number,
    frame)`` in the order asked, or ``(number, message)`` for a frame it could not make (a
    failing batch is retried frame by frame, to name the frames at fault)."""
    for batch in _batches(numbers, batch_size):
        try:
            made = provider(batch)
        except Exception as error:
            if len(batch) == 1:
                yield batch[0], _describe(error)
                continue
            for number in batch:  # alone, to name the frames at fault
                yield from provide_frames(provider, [number], 1)
            continue
        by_number = {frame.number: frame for frame in made}
        for number in batch:
            frame = by_number.get(number)
            yield number, frame if frame is not None else "the engine made no frame for it"


#: Modules the fork server imports once, so that forked workers start with them loaded.
FORKSERVER_PRELOAD = ["dilight_review.export.sequence", "skia", "resvg_py", "PIL.Image",
                      "OpenEXR"]


def worker_context() -> multiprocessing.context.BaseContext:
    """The multiprocessing context of the workers: ``forkserver`` with the export modules
    preloaded where available, else ``spawn``."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(FORKSERVER_PRELOAD)  # a missing module is skipped
        return context
    return multiprocessing.get_context("spawn")


def _export_parallel(provider: FramesProvider, todo: Sequence[int], batch_size: int,
                     settings: _Settings, jobs: int, result: ExportResult,
                     tick: Callable[[], None]) -> None:
    context = worker_context()
    pending: dict[Future[int], int] = {}
    limit = IN_FLIGHT_PER_JOB * jobs

    def collect(block: bool) -> None:
        if not pending:
            return
        finished, _ = wait(list(pending), timeout=None if block else 0,
                           return_when=FIRST_COMPLETED)
        for future in finished:
            number = pending.pop(future)
            error = future.exception()
            if error is None:
                result.written.append(number)
            elif isinstance(error, BrokenProcessPool):
                result.failed.append((number, "the worker process rendering it died"))
            else:
                result.failed.append((number, _describe(error)))
            tick()

    with ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_init_worker,
                             initargs=(settings,)) as pool:
        try:
            for number, frame_or_error in provide_frames(provider, todo, batch_size):
                if isinstance(frame_or_error, str):
                    result.failed.append((number, frame_or_error))
                    tick()
                    continue
                while len(pending) >= limit:
                    collect(block=True)
                try:
                    future = pool.submit(_worker_write, frame_or_error, result.paths[number])
                except BrokenProcessPool:
                    result.failed.append((number, "the worker process rendering it died"))
                    tick()
                    continue
                pending[future] = number
                collect(block=False)
            while pending:
                collect(block=True)
        except BaseException:
            for future in pending:
                future.cancel()
            raise
