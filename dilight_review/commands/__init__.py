"""The `dilight` subcommands, one module each; cli.py registers them.

Shared here: opening the files a command names, the guard that keeps its outputs off its
inputs, bounded option types, and printing lines that hold text from files.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import click

from dilight_review.errors import InputError
from dilight_review.output_guard import OutputGuard
from dilight_review.terminal_text import printable
from dilight_review.workspace import Shot, open_shot


def engine_ready(*, inbetweening: bool = False) -> None:
    """Before a command's first shot: on a machine where the engine's loops for what the
    command runs (correspondence; and inbetweening, when ``inbetweening``) are not compiled
    yet, say so on stderr and compile them (once per install)."""
    from dilight_review.engine.warmup import CORRESPONDENCE, INBETWEENING, prepare_compiled_loops

    stages = (CORRESPONDENCE, INBETWEENING) if inbetweening else (CORRESPONDENCE,)
    prepare_compiled_loops(lambda message: say(f"dilight: {message}", err=True), stages)


def say(text: str, err: bool = False) -> None:
    """Print lines for people, each made :func:`~dilight_review.terminal_text.printable`:
    names from files reach the terminal without escape sequences or control characters."""
    click.echo("\n".join(printable(line) for line in text.split("\n")), err=err)


def refuse_folders(inputs: Sequence[Path]) -> None:
    """Refuse a folder named where key files or a project file are wanted.

    Raises:
        InputError: naming the folder.
    """
    for path in inputs:
        if path.is_dir():
            raise InputError(path, "", "this is a folder; name key files (.svg, .json) or a "
                                       "project file")


def open_inputs(inputs: Sequence[Path], canvas_text: str | None = None) -> Shot:
    """Open the shot the command line names (a project file, or key files), with the canvas
    of ``--canvas`` when given; print the shot's messages and the scene's warnings, one line
    each on stderr.

    Raises:
        InputError: for a folder given as a file, a bad ``--canvas``, or anything
            ``open_shot`` refuses.
    """
    from dilight_review.scene.io import parse_canvas

    refuse_folders(inputs)
    canvas = parse_canvas(canvas_text) if canvas_text is not None else None
    shot = open_shot(list(inputs), canvas=canvas)
    for message in shot.messages:
        say(f"dilight: {message}", err=True)
    for warning in shot.scene.warnings:
        say(f"dilight: warning: {warning}", err=True)
    return shot


def input_guard(shot: Shot, inputs: Sequence[Path]) -> OutputGuard:
    """The guard of a shot opened from ``inputs``: its key files, its project and the files
    named on the command line (a JSON scene among them)."""
    return shot.guard(inputs)


class FiniteFloat(click.FloatRange):
    """A float option that is a finite number within its range (``nan``, ``inf`` and
    ``1e999`` are refused)."""

    name = "number"

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> Any:
        if isinstance(value, str) and len(value) > 64:
            self.fail(f"{value[:20]}… is not a number of at most 64 characters", param, ctx)
        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return number


#: Paths a user names as outputs: any name; a folder there is refused by the writer in one line.
OUTPUT_PATH = click.Path(path_type=Path)
#: ``--canvas WxH``, for files that give no size.
CANVAS = click.option("--canvas", "canvas_text", metavar="WxH",
                      help="the canvas size in canvas units, such as 1920x1080 (for files "
                           "that give none, as OpenToonz writes them)")
#: Paths a user names as inputs: folders are refused by :func:`open_inputs` in one line.
INPUT_PATHS = click.argument("inputs", nargs=-1, required=True, type=click.Path(path_type=Path))
