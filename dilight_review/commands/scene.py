"""``dilight info``, ``dilight init`` and ``dilight convert``: look at and convert key files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from dilight_review.errors import InputError
from dilight_review.scene.io import parse_canvas, write_scene_json
from dilight_review.scene.model import Scene
from dilight_review.scene.project import PROJECT_SUFFIX, save_project
from dilight_review.terminal_text import printable
from dilight_review.workspace import Shot, new_project, open_shot

INPUTS = click.argument("inputs", nargs=-1, required=True,
                        type=click.Path(path_type=Path, dir_okay=False))
CANVAS = click.option("--canvas", "canvas_text", metavar="WxH",
                      help="the canvas size in canvas units, such as 1920x1080 (for files "
                           "that give none, as OpenToonz writes them)")


def open_with_canvas(inputs: tuple[Path, ...], canvas_text: str | None) -> Shot:
    """``open_shot`` with ``--canvas``; prints the shot's messages and the scene's warnings,
    one line each on stderr."""
    canvas = parse_canvas(canvas_text) if canvas_text is not None else None
    shot = open_shot(inputs, canvas=canvas)
    for message in shot.messages:
        click.echo(f"dilight: {message}", err=True)
    for warning in shot.scene.warnings:
        click.echo(f"dilight: warning: {printable(warning)}", err=True)
    return shot


def scene_summary(scene: Scene) -> dict[str, Any]:
    """The JSON document ``dilight info --format json`` prints.

    Shape: ``{"version": 1, "canvas": {"width", "height"}, "fps", "warnings": [str], "keys":
    [{"file", "frame", "layers": [{"name", "path", "parent", "hidden", "guides", "curves",
    "regions", "pivot"}]}]}``; ``pivot`` is ``[x, y]`` in canvas units or ``null``.
    """
    keys = []
    for key in scene.keys:
        layers = []
        for layer in scene.layers:
            if layer.path not in key.layers:
                continue
            content = key.layers[layer.path]
            layers.append({
                "name": layer.name,
                "path": layer.path,
                "parent": layer.parent,
                "hidden": content.hidden,
                "guides": len(content.guides),
                "curves": len(content.curves),
                "regions": len(content.regions),
                "pivot": None if content.pivot is None else [content.pivot[0], content.pivot[1]],
                "z": content.z,
            })
        keys.append({"file": key.source, "frame": key.frame, "layers": layers})
    return {
        "version": 1,
        "canvas": {"width": scene.width, "height": scene.height},
        "fps": scene.fps,
        "warnings": list(scene.warnings),
        "keys": keys,
    }


def _summary_text(summary: dict[str, Any]) -> str:
    canvas = summary["canvas"]
    lines = [f"canvas {canvas['width']:g} x {canvas['height']:g}, {summary['fps']:g} fps, "
             f"{len(summary['keys'])} key frames"]
    for key in summary["keys"]:
        lines.append(f"\n{key['file']}  frame {key['frame']}")
        for layer in key["layers"]:
            depth = layer["path"].count("/")
            pivot = ("no pivot" if layer["pivot"] is None
                     else f"pivot ({layer['pivot'][0]:.1f}, {layer['pivot'][1]:.1f})")
            hidden = "  [hidden]" if layer["hidden"] else ""
            lines.append(
                f"  {'  ' * depth}{layer['name']:<{max(4, 24 - 2 * depth)}} "
                f"{layer['guides']:>3} guides {layer['curves']:>4} curves "
                f"{layer['regions']:>3} regions  z {layer['z']:g}  {pivot}{hidden}"
            )
    return "\n".join(lines)


@click.command()
@INPUTS
@click.option("--format", "output_format", type=click.Choice(["text", "json"]), default="text",
              show_default=True, help="text for people, json for pipelines")
@CANVAS
def info_command(inputs: tuple[Path, ...], output_format: str, canvas_text: str | None) -> None:
    """Show the layers, guidelines, curves, regions and pivots of key files or a project."""
    shot = open_with_canvas(inputs, canvas_text)
    summary = scene_summary(shot.scene)
    if output_format == "json":
        click.echo(json.dumps(summary, indent=2))
    else:
        click.echo(_summary_text(summary))


@click.command()
@INPUTS
@click.option("-o", "--output", type=click.Path(path_type=Path, dir_okay=False), required=True,
              help=f"the project file to write (NAME{PROJECT_SUFFIX})")
@click.option("--force", is_flag=True, help="replace an existing project file")
def init_command(inputs: tuple[Path, ...], output: Path, force: bool) -> None:
    """Create a project file over key files (their paths relative to it, with checksums)."""
    if not str(output).endswith(PROJECT_SUFFIX):
        raise InputError(output, "", f"a project file's name ends in {PROJECT_SUFFIX}")
    if output.exists() and not force:
        raise InputError(output, "", "the file exists; pass --force to replace it")
    shot = open_shot(inputs)
    project = new_project(inputs, output, shot.scene)
    save_project(project, output)
    click.echo(f"wrote {output}: {len(project.keys)} key frames")


@click.command()
@INPUTS
@click.option("-o", "--output", type=click.Path(path_type=Path, dir_okay=False), required=True,
              help="the JSON scene file to write")
@CANVAS
def convert_command(inputs: tuple[Path, ...], output: Path, canvas_text: str | None) -> None:
    """Convert key files (SVG or JSON) or a project into one JSON scene file."""
    shot = open_with_canvas(inputs, canvas_text)
    shot.refuse_overwrite([output], "-o")
    write_scene_json(shot.scene, output)
    click.echo(f"wrote {output}: {len(shot.scene.keys)} key frames, "
               f"{len(shot.scene.layers)} layers")
