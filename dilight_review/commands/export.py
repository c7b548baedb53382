"""``dilight export``: write the shot's frames as a PNG sequence or SVG files, with an
OpenToonz timesheet, a contact sheet and an animated preview if asked."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import click

from dilight_review.api import ShotFrames
from dilight_review.commands import engine_ready
from dilight_review.commands.scene import CANVAS, open_with_canvas
from dilight_review.engine.types import Frame
from dilight_review.errors import InputError
from dilight_review.export.exr import channel_prefixes
from dilight_review.export.frozen import read_frozen
from dilight_review.export.manifest import Recipe, key_records, project_digest
from dilight_review.export.paint import parse_color
from dilight_review.export.patterns import (
    format_frames,
    parse_frames,
    parse_pattern,
    resolve_output,
)
from dilight_review.export.preview import PREVIEW_WIDTH, write_contact_sheet, write_preview_gif
from dilight_review.export.render import output_size, renderer_notice, resolve_renderer
from dilight_review.export.sequence import (
    ExportKind,
    ExportOptions,
    ExportResult,
    Progress,
    export_sequence,
    provide_frames,
)
from dilight_review.export.xdts import Track, opentoonz_sequence_warnings, timesheet_text
from dilight_review.fsutil import atomic_write_text
from dilight_review.scene.model import Scene

#: Exit status when some frames could not be written.
EXIT_SOME_FAILED = 1


@contextmanager
def _progress_bar(label: str) -> Iterator[Progress | None]:
    """A rich progress bar on stderr when it is a terminal; nothing otherwise."""
    if not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    with Progress("[progress.description]{task.description}", BarColumn(),
                  MofNCompleteColumn(), TimeRemainingColumn(),
                  console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(label, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


def _summary(result: ExportResult, kind: str) -> str:
    parts = [f"wrote {len(result.written)} {kind.upper()} frame"
             f"{'' if len(result.written) == 1 else 's'}"]
    if result.skipped:
        parts.append(f"skipped {len(result.skipped)} already there "
                     f"({format_frames(result.skipped)}; --overwrite rewrites them)")
    if result.failed:
        parts.append(f"{len(result.failed)} failed")
    line = ", ".join(parts)
    if result.paths:
        frames = sorted(result.paths)
        first, last = result.paths[frames[0]], result.paths[frames[-1]]
        line += f": {first}" if first == last else f": {first} … {last}"
    if result.size is not None:
        line += f" ({result.size[0]}×{result.size[1]}, {result.renderer})"
    return line


@click.command()
@click.argument("inputs", nargs=-1, required=True,
                type=click.Path(path_type=Path, dir_okay=False))
@click.option("--png", "png_pattern", metavar="PATTERN",
              help="write PNG frames: shot.####.png, shot.%04d.png or shot.{frame:04d}.png")
@click.option("--svg", "svg_pattern", metavar="PATTERN", help="write SVG frames instead")
@click.option("--exr", "exr_pattern", metavar="PATTERN",
              help="write OpenEXR frames instead: half float, linear, premultiplied, one "
                   "layer per animation layer")
@click.option("--per-layer", "per_layer", type=click.Choice(["names", "folders"]),
              help="also write one pass per layer: shot.arm.forearm.####.png (names) or "
                   "arm.forearm/shot.####.png (folders)")
@click.option("--frames", "frames_spec", metavar="SPEC",
              help="which frames, such as 1-48,60 (default: all)")
@click.option("--width", type=int, help="PNG width in pixels (height follows the canvas)")
@click.option("--scale", type=float, help="PNG size as a factor of the canvas size")
@click.option("--background", metavar="COLOR",
              help="paint under the frame: #rrggbb, #rrggbbaa, r,g,b[,a] or a name "
                   "(default: transparent)")
@click.option("--guides", is_flag=True, help="draw the guidelines too")
@click.option("--depth", type=click.Choice(["8", "16"]), default="8", show_default=True,
              help="PNG bits per channel")
@click.option("--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="render in this many processes")
@click.option("--renderer", type=click.Choice(["auto", "skia", "resvg"]), default="auto",
              show_default=True, help="rasteriser (auto: skia, else resvg)")
@click.option("--xdts", "xdts_path", type=click.Path(path_type=Path, dir_okay=False),
              help="also write an XDTS timesheet (OpenToonz) for the sequence")
@click.option("--cut", default="1", show_default=True, help="the XDTS cut number (1-4 digits)")
@click.option("--scene", "scene_number", default="1", show_default=True,
              help="the XDTS scene number (1-4 digits)")
@click.option("--xdts-per-layer", is_flag=True,
              help="one timesheet column per layer pass (with --per-layer)")
@click.option("--overwrite", is_flag=True, help="rewrite every frame whose file exists")
@click.option("--force", is_flag=True,
              help="re-render the frames already there that other settings or keys made")
@click.option("--contact-sheet", "contact_path", type=click.Path(path_type=Path,
                                                                 dir_okay=False),
              help="also write every frame tiled on one PNG")
@click.option("--preview", "preview_path", type=click.Path(path_type=Path, dir_okay=False),
              help="also write an animated GIF at the scene's frame rate")
@click.option("--matches", "matches_path", type=click.Path(path_type=Path, dir_okay=False),
              help="use the matches frozen in this file (dilight freeze) instead of "
                   "computing them")
@CANVAS
def export_command(inputs: tuple[Path, ...], png_pattern: str | None, svg_pattern: str | None,
                   exr_pattern: str | None, per_layer: str | None,
                   frames_spec: str | None, width: int | None, scale: float | None,
                   background: str | None, guides: bool, depth: str, jobs: int, renderer: str,
                   xdts_path: Path | None, cut: str, scene_number: str, xdts_per_layer: bool,
                   overwrite: bool, force: bool, contact_path: Path | None,
                   preview_path: Path | None, matches_path: Path | None,
                   canvas_text: str | None) -> None:
    """Write the frames of the shot (key frames and inbetweens) as PNG, OpenEXR or SVG files.

    Frames already written with the same settings and keys are skipped on a rerun (an
    interrupted export resumes); frames made otherwise refuse the export unless --force;
    every file is written whole or not at all. Exit status 1 when some frames failed or the
    sequence mixes settings.
    """
    patterns: tuple[tuple[ExportKind, str | None], ...] = (
        ("png", png_pattern), ("svg", svg_pattern), ("exr", exr_pattern))
    chosen = [(kind_name, text) for kind_name, text in patterns if text]
    if len(chosen) != 1:
        raise click.UsageError("give one of --png PATTERN, --svg PATTERN or --exr PATTERN")
    kind, pattern = chosen[0]
    if width is not None and scale is not None:
        raise click.UsageError("give --width or --scale, not both")
    if xdts_per_layer and per_layer is None:
        raise click.UsageError("--xdts-per-layer needs --per-layer")
    if kind == "svg":
        for name, given in (("--width", width is not None), ("--scale", scale is not None),
                            ("--depth", depth != "8")):
            if given:
                raise click.UsageError(f"{name} applies to --png; SVG frames keep the canvas "
                                       "size")
    parse_pattern(pattern)
    fill = parse_color(background) if background is not None else None

    shot = open_with_canvas(inputs, canvas_text)
    scene = shot.scene
    if not scene.keys:
        raise InputError(inputs[0], "", "the shot has no key frames")
    frames = None
    if frames_spec is not None:
        frames = parse_frames(frames_spec, first=scene.first_frame, last=scene.last_frame)
    pixel_size = None
    if kind in ("png", "exr"):
        pixel_size = output_size((scene.width, scene.height), width=width, scale=scale)
    for label, value in (("--cut", cut), ("--scene", scene_number)):
        if not (value.isdigit() and 1 <= len(value) <= 4):
            raise InputError(label, value, "not a number of 1 to 4 digits")

    passes: list[tuple[str | None, str]] = [(None, pattern)]
    if per_layer is not None:
        passes += [(layer.path, pass_pattern(pattern, layer.path, per_layer))
                   for layer in scene.layers]
    wanted = frames if frames is not None else tuple(range(scene.first_frame,
                                                           scene.last_frame + 1))
    for _, text in passes:
        shot.refuse_overwrite([resolve_output(text, frame, Path.cwd()) for frame in wanted],
                              f"--{kind}")
    for option, extra in (("--xdts", xdts_path), ("--contact-sheet", contact_path),
                          ("--preview", preview_path)):
        if extra is not None:
            shot.refuse_overwrite([extra], option)
    keys = key_records(scene)
    project = project_digest(shot.project)
    frozen = read_frozen(matches_path, scene, shot.project) if matches_path else {}
    engine_ready()
    provider = ShotFrames(scene, shot.project)
    provider.pairs.update(frozen)
    results: list[tuple[str | None, str, ExportResult]] = []
    for layer, text in passes:
        settings = {
            "kind": kind, "size": list(pixel_size) if pixel_size else None,
            "background": list(fill) if fill else None, "guides": guides,
            "depth": {"png": int(depth), "exr": 16, "svg": None}[kind],
            "renderer": resolve_renderer(renderer) if kind != "svg" else None,
            "canvas": [scene.width, scene.height], "pass": layer,
        }
        options = ExportOptions(kind=kind, pattern=text, frames=frames, width=width,
                                scale=scale, background=fill, guides=guides, depth=int(depth),
                                jobs=jobs, renderer=renderer, overwrite=overwrite,
                                recipe=Recipe(settings, keys, project), force=force,
                                layer_pass=layer)
        with _progress_bar(f"export {kind}" + (f" {layer}" if layer else "")) as progress:
            result = export_sequence(scene, provider, options, progress)
        results.append((layer, text, result))
        click.echo(_summary(result, kind))
        for frame, message in result.failed:
            click.echo(f"dilight: frame {frame} ({result.paths.get(frame, '?')}) failed: "
                       f"{message}", err=True)
        if result.rerendered:
            click.echo(f"dilight: re-rendered {len(result.rerendered)} frames made with other "
                       f"settings or keys ({format_frames(result.rerendered)})", err=True)
        if result.mixed:
            click.echo(f"dilight: {text}: the sequence mixes settings: frames "
                       f"{format_frames(result.mixed)} were made with other settings or keys; "
                       "export them again with --force", err=True)
    notice = renderer_notice()
    if notice:
        click.echo(f"dilight: {notice}", err=True)
    result = results[0][2]

    if xdts_path is not None:
        _write_timesheet(xdts_path, scene, results, xdts_per_layer, cut, scene_number)

    if contact_path is not None or preview_path is not None:
        provider.prepare(wanted)
        shown = [frame for _, frame in provide_frames(provider, wanted, 16)
                 if isinstance(frame, Frame)]
        canvas = (float(scene.width), float(scene.height))
        if not shown:
            click.echo("dilight: no frames to preview", err=True)
        else:
            if contact_path is not None:
                write_contact_sheet(contact_path, shown, canvas, background=fill,
                                    guides=guides, renderer=renderer)
                click.echo(f"wrote {contact_path}: contact sheet of {len(shown)} frames")
            if preview_path is not None:
                size = output_size(canvas, width=width, scale=scale)
                write_preview_gif(preview_path, shown, canvas, scene.fps,
                                  width=min(PREVIEW_WIDTH, size[0]), background=fill,
                                  guides=guides, renderer=renderer)
                click.echo(f"wrote {preview_path}: {len(shown)} frames at {scene.fps:g} fps")

    if not all(item.ok for _, _, item in results):
        click.get_current_context().exit(EXIT_SOME_FAILED)


def pass_pattern(pattern: str, layer_path: str, style: str) -> str:
    """The pattern of a layer's pass: the layer's path (``/`` as ``.``) after the sequence's
    stem (``names``: ``out/shot.arm.forearm.####.png``) or as a folder (``folders``:
    ``out/arm.forearm/shot.####.png``)."""
    dotted = ".".join(channel_prefixes([layer_path]))
    folder, slash, name = pattern.replace("\\", "/").rpartition("/")
    parsed = parse_pattern(name)
    if style == "folders":
        return f"{folder}{slash}{dotted}/{name}"
    stem = parsed.stem
    if not parsed.prefix.rstrip("._- "):
        return f"{folder}{slash}{dotted}.{name}"
    index = name.find(stem) + len(stem)
    return f"{folder}{slash}{name[:index]}.{dotted}{name[index:]}"


def _write_timesheet(xdts_path: Path, scene: Scene,
                     results: list[tuple[str | None, str, ExportResult]], per_layer: bool,
                     cut: str, scene_number: str) -> None:
    _, pattern, main = results[0]
    present = sorted(set(main.written) | set(main.skipped))
    if not present:
        click.echo("dilight: no frames were written, so no timesheet either", err=True)
        return
    parsed = parse_pattern(pattern)
    tracks: list[Track] = []
    if per_layer:
        tracks = [Track(parse_pattern(text).stem if layer else parsed.stem,
                        tuple(sorted(set(result.written) | set(result.skipped))))
                  for layer, text, result in results[1:]]
    key_frames = [key.frame for key in scene.keys if key.frame in set(present)]
    atomic_write_text(xdts_path, timesheet_text(present, name=parsed.stem,
                                                first_frame=scene.first_frame, cut=cut,
                                                scene=scene_number, key_frames=key_frames,
                                                tracks=tracks))
    click.echo(f"wrote {xdts_path}: timesheet of {len(present)} frames")
    for line in opentoonz_sequence_warnings(parsed, present, scene.first_frame):
        click.echo(f"dilight: warning: {xdts_path}: {line}", err=True)
