"""``dilight freeze`` and ``dilight farm-job``: a shot's export as an Open Job Description job.

``freeze`` corresponds every key pair of a shot once and keeps the result in a frozen-matches
file (``dilight_review.export.frozen``). ``farm-job`` writes a job template
(``jobtemplate-2023-09``) that a render farm runs: one step freezes the matches, one step
renders the frames in chunks from them (``dilight export --matches``), and an optional last
step writes the timesheet, the contact sheet and the preview. See docs/farm.md.
"""

from __future__ import annotations

import json
import os
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click
from click.core import ParameterSource

from dilight_review.commands import engine_ready, open_inputs
from dilight_review.commands.export import export_command
from dilight_review.errors import InputError
from dilight_review.export.frozen import freeze_matches, frozen_is_current, write_frozen
from dilight_review.export.paint import parse_color
from dilight_review.export.patterns import format_frames, parse_frames, parse_pattern
from dilight_review.export.render import output_size
from dilight_review.fsutil import atomic_write_text
from dilight_review.scene.project import PROJECT_SUFFIX
from dilight_review.workspace import is_project_path

#: The job template format written.
TEMPLATE_VERSION = "jobtemplate-2023-09"
#: The extension the render step's chunked frame parameter (``CHUNK[INT]``) needs.
CHUNK_EXTENSION = "TASK_CHUNKING"
#: File name of the template in a job bundle folder.
BUNDLE_TEMPLATE = "template.json"
#: Template file names written as they are; any other ``-o`` is a job bundle folder.
TEMPLATE_SUFFIXES = (".json", ".yaml", ".yml")
#: Suffix of the frozen-matches file written beside the project by default.
FROZEN_SUFFIX = ".matches.json"
#: Frames per render task when ``--chunk`` is not given.
DEFAULT_CHUNK = 10


@dataclass(frozen=True)
class OutputKind:
    """A kind of frame file the export writes.

    Attributes:
        name: the export option without dashes (``png`` writes ``--png PATTERN``).
        own_options: the export options (by parameter name) that apply to this kind and
            not to every kind; one that another kind has and this one lacks is refused.
    """

    name: str
    own_options: frozenset[str] = frozenset()


#: Every kind of frame file ``farm-job`` can hand to the export, one entry each.
OUTPUT_KINDS = (
    OutputKind("png", frozenset({"width", "scale", "depth"})),
    OutputKind("svg"),
    OutputKind("exr", frozenset({"width", "scale"})),
)
#: Export options passed through to every render task when given (by parameter name).
RENDER_OPTIONS = ("width", "scale", "background", "guides", "depth", "renderer", "jobs",
                  "overwrite")
#: Export options whose files the last step writes: (parameter name, job parameter name).
FINISH_OPTIONS = (("xdts_path", "TimesheetFile"), ("contact_path", "ContactSheetFile"),
                  ("preview_path", "PreviewFile"))


def _export_option(name: str) -> click.Parameter:
    """The export command's own option, so that both commands read it alike."""
    for parameter in export_command.params:
        if parameter.name == name:
            return parameter
    raise LookupError(f"dilight export has no option {name}")


def _flag(parameter: click.Parameter) -> str:
    return max(parameter.opts, key=len)


# dilight freeze -----------------------------------------------------------------------------


@click.command()
@click.argument("inputs", nargs=-1, required=True,
                type=click.Path(path_type=Path, dir_okay=False))
@click.option("-o", "--output", "output", required=True,
              type=click.Path(path_type=Path, dir_okay=False),
              help="the frozen-matches file to write (JSON)")
@click.option("--force", is_flag=True,
              help="compute the matches again even when the file still fits the shot")
def freeze_command(inputs: tuple[Path, ...], output: Path, force: bool) -> None:
    """Compute the matches of every key pair once and freeze them in a file, for
    ``dilight export --matches``.

    A file already there that was frozen from the same key files, thresholds and fixes is
    kept (a rerun of a farm job keeps the matches its frames were rendered with), unless
    ``--force``.
    """
    shot = open_inputs(inputs)
    if not shot.scene.keys:
        raise InputError(inputs[0], "", "the shot has no key frames")
    guard = shot.guard(inputs)
    guard.check(output, "--output")
    if not force and output.is_file() and frozen_is_current(output, shot.scene, shot.project):
        click.echo(f"kept {output}: its matches are still those of the shot")
        return
    engine_ready()
    document = freeze_matches(shot.scene, shot.project)
    write_frozen(output, document, guard)
    count = len(document["pairs"])
    click.echo(f"wrote {output}: the matches of {count} key pair{'' if count == 1 else 's'}")


# dilight farm-job ---------------------------------------------------------------------------


def _path_parameter(name: str, default: Path, object_type: str, data_flow: str,
                    description: str) -> dict[str, Any]:
    return {"name": name, "type": "PATH", "objectType": object_type, "dataFlow": data_flow,
            "default": default.as_posix(), "description": description}


def _script(command: list[str], args: list[str]) -> dict[str, Any]:
    return {"actions": {"onRun": {"command": command[0], "args": [*command[1:], *args]}}}


def _literal(text: str, what: str) -> str:
    """``text`` for a template field where ``{{`` would start an expression."""
    if "{{" in text or "}}" in text:
        raise InputError(what, text, "a job template cannot hold {{ or }} here")
    return text


def job_template(*, name: str, project: Path, shot_folder: Path, frozen: Path, kind: str,
                 output_folder: Path, output_name: str, frames: str, chunk: int,
                 command: list[str], render_args: list[str],
                 finish_files: dict[str, tuple[str, Path]]) -> dict[str, Any]:
    """The Open Job Description job template (``jobtemplate-2023-09``) of a shot's export.

    Args:
        name: the job's name.
        project: the project file (absolute).
        shot_folder: a folder holding the project and every key file (absolute).
        frozen: where the first step freezes the matches (absolute).
        kind: the output kind (``png``, ``svg``, ...): the export option of the pattern.
        output_folder: the folder the frames go to (absolute).
        output_name: the frame file name pattern inside it.
        frames: the frame selection (``1-48,60``).
        chunk: frames per render task.
        command: how a worker runs dilight (``["dilight"]``).
        render_args: export options for every render task, as command-line words.
        finish_files: for the last step, ``option → (job parameter name, default path)``;
            no last step when empty.
    """
    parameters: list[dict[str, Any]] = [
        _path_parameter("Project", project, "FILE", "IN", "The shot's project file "
                        "(NAME.dilight.json)."),
        _path_parameter("ShotFolder", shot_folder, "DIRECTORY", "IN", "A folder holding the "
                        "project and its key files (what a farm without shared storage "
                        "uploads)."),
        _path_parameter("Matches", frozen, "FILE", "OUT", "The frozen-matches file the "
                        "first step writes and every render task reads."),
        _path_parameter("OutputFolder", output_folder, "DIRECTORY", "OUT", "The folder the "
                        "frames are written to."),
        {"name": "OutputPattern", "type": "STRING", "default": output_name, "minLength": 1,
         "description": "The frame file name pattern (####, %04d or {frame:04d})."},
        {"name": "Frames", "type": "STRING", "default": frames, "minLength": 1,
         "description": "The frames to render, such as 1-48,60."},
        {"name": "ChunkSize", "type": "INT", "default": chunk, "minValue": 1,
         "description": "Frames per render task."},
    ]
    for option, (parameter, default) in finish_files.items():
        parameters.append(_path_parameter(parameter, default, "FILE", "OUT",
                                          f"The file dilight export {option} writes."))
    export = ["export", "{{Param.Project}}", f"--{kind}",
              "{{Param.OutputFolder}}/{{Param.OutputPattern}}", "--matches",
              "{{Param.Matches}}"]
    steps: list[dict[str, Any]] = [
        {"name": "Match",
         "description": "Correspond every key pair once and freeze the matches.",
         "script": _script(command, ["freeze", "{{Param.Project}}", "-o",
                                     "{{Param.Matches}}"])},
        {"name": "Render",
         "description": "Render the frames, a chunk per task, from the frozen matches.",
         "dependencies": [{"dependsOn": "Match"}],
         "parameterSpace": {"taskParameterDefinitions": [
             {"name": "Frame", "type": "CHUNK[INT]", "range": "{{Param.Frames}}",
              "chunks": {"defaultTaskCount": "{{Param.ChunkSize}}",
                         "rangeConstraint": "CONTIGUOUS"}}]},
         "script": _script(command, [*export, "--frames", "{{Task.Param.Frame}}",
                                     *render_args])},
    ]
    if finish_files:
        finish_args = [word for option, (parameter, _) in finish_files.items()
                       for word in (option, f"{{{{Param.{parameter}}}}}")]
        kept = [word for word in render_args if word != "--overwrite"]
        steps.append({
            "name": "Finish",
            "description": "Write the timesheet, contact sheet and preview of the frames.",
            "dependencies": [{"dependsOn": "Render"}],
            "script": _script(command, [*export, "--frames", "{{Param.Frames}}", *kept,
                                        *finish_args])})
    return {"specificationVersion": TEMPLATE_VERSION, "extensions": [CHUNK_EXTENSION],
            "name": name, "parameterDefinitions": parameters, "steps": steps}


def _absolute(path: Path) -> Path:
    """``path`` made absolute with ``..`` folded (symbolic links kept, for path mapping)."""
    return Path(os.path.abspath(path))


def _inside(base: Path, path: Path, what: str) -> Path:
    """``path`` relative to ``base``, the job template's folder: OpenJD joins the default of a
    PATH parameter to the template's folder and refuses one that leads out of it."""
    try:
        return _absolute(path).relative_to(base)
    except ValueError:
        raise InputError(what, str(path), f"outside {base}, the job template's folder; job "
                                          "path defaults must lie inside it: write the job "
                                          "to a folder that holds the shot and its outputs"
                         ) from None


def _common_folder(paths: list[Path]) -> Path:
    folder = paths[0].parent
    for path in paths[1:]:
        while folder not in path.parents and folder != folder.parent:
            folder = folder.parent
    return folder


def _farm_job(project_input: Path, kind: OutputKind, pattern: str, frames_spec: str | None,
              chunk: int, output: Path, matches: Path | None, dilight_command: str,
              export_values: dict[str, Any], given: set[str]) -> None:
    if not is_project_path(project_input):
        raise InputError(project_input, "", "a farm job renders a project file "
                                            "(NAME.dilight.json); make one with dilight init")
    for other in OUTPUT_KINDS:
        for option in sorted(other.own_options - kind.own_options):
            if option in given:
                raise click.UsageError(f"{_flag(_export_option(option))} applies to "
                                       f"--{other.name}, not --{kind.name}")
    if {"width", "scale"} <= given:
        raise click.UsageError("give --width or --scale, not both")
    parse_pattern(pattern)
    shot = open_inputs([project_input])
    scene = shot.scene
    if not scene.keys:
        raise InputError(project_input, "", "the shot has no key frames")
    assert shot.project_path is not None
    project = _absolute(shot.project_path)
    frames = (parse_frames(frames_spec, first=scene.first_frame, last=scene.last_frame)
              if frames_spec is not None else tuple(range(scene.first_frame,
                                                          scene.last_frame + 1)))
    if "background" in given:
        parse_color(export_values["background"])
    if kind.name == "png":
        output_size((scene.width, scene.height), width=export_values.get("width"),
                    scale=export_values.get("scale"))
    target = _absolute(Path(pattern))
    output_name = target.name
    if parse_pattern(output_name).has_frame != parse_pattern(pattern).has_frame:
        raise InputError(f"--{kind.name}", pattern, "the frame number must be in the file "
                                                    "name, not in a folder name")
    if not parse_pattern(output_name).has_frame and len(frames) > 1:
        raise InputError(f"--{kind.name}", pattern, "the pattern has no frame number "
                                                    "(####, %04d or {frame:04d})")
    _literal(output_name, f"--{kind.name}")
    frozen = _absolute(matches if matches is not None
                       else project.with_name(project.name.removesuffix(PROJECT_SUFFIX)
                                              + FROZEN_SUFFIX))
    shot.refuse_overwrite([frozen], "--matches")
    command = [_literal(word, "--dilight-command") for word in shlex.split(dilight_command)]
    if not command:
        raise InputError("--dilight-command", dilight_command, "no command given")

    render_args: list[str] = []
    for name in RENDER_OPTIONS:
        parameter = _export_option(name)
        value = export_values.get(name)
        if name not in given or value is None or value is False:
            continue
        render_args += [_flag(parameter)] if value is True else [
            _flag(parameter), _literal(str(value), _flag(parameter))]
    finish_files: dict[str, tuple[str, Path]] = {}
    for name, parameter_name in FINISH_OPTIONS:
        value = export_values.get(name)
        if value is not None:
            finish_files[_flag(_export_option(name))] = (parameter_name, _absolute(Path(value)))
            shot.refuse_overwrite([Path(value)], _flag(_export_option(name)))
    if output.suffix.lower() in TEMPLATE_SUFFIXES:
        written = output
    else:
        if output.exists() and not output.is_dir():
            raise InputError(output, "", "not a folder: name a job bundle folder or a "
                                         f"template file ({', '.join(TEMPLATE_SUFFIXES)})")
        written = output / BUNDLE_TEMPLATE
    shot.refuse_overwrite([written], "--output")
    base = _absolute(written).parent
    key_files = [_absolute(Path(key.source)) for key in scene.keys if key.source]
    stem = project.name.removesuffix(PROJECT_SUFFIX)
    template = job_template(
        name=_literal(f"DiLight {stem}"[:128], "the project name"),
        project=_inside(base, project, "the project"),
        shot_folder=_inside(base, _common_folder([project, *key_files]), "the key files"),
        frozen=_inside(base, frozen, "--matches"), kind=kind.name,
        output_folder=_inside(base, target.parent, f"--{kind.name}"), output_name=output_name,
        frames=format_frames(frames), chunk=chunk, command=command, render_args=render_args,
        finish_files={option: (parameter, _inside(base, path, option))
                      for option, (parameter, path) in finish_files.items()})
    written.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(written, json.dumps(template, indent=2, ensure_ascii=False) + "\n",
                      guard=shot.guard([project_input]), option="--output")
    tasks = -(-len(frames) // chunk)
    click.echo(f"wrote {written}: {len(frames)} frames in about {tasks} render "
               f"task{'' if tasks == 1 else 's'} of up to {chunk} frames")


def _farm_job_command() -> click.Command:
    """``dilight farm-job``, its pattern and render options those of ``dilight export``."""

    def farm_job(**values: Any) -> None:
        """Write an Open Job Description job template that renders the shot on a farm:
        one step freezes the matches, then tasks of --chunk frames render from them (and a
        last step writes the timesheet, contact sheet and preview when asked).

        Job parameters default to what was given here, so `openjd run JOB` renders the
        shot as written. See docs/farm.md.
        """
        given = [kind for kind in OUTPUT_KINDS if values.get(f"{kind.name}_pattern")]
        if len(given) != 1:
            raise click.UsageError("give one of " + " or ".join(
                f"--{kind.name} PATTERN" for kind in OUTPUT_KINDS))
        kind = given[0]
        context = click.get_current_context()
        given_options = {name for name in values
                         if context.get_parameter_source(name) not in (
                             ParameterSource.DEFAULT, ParameterSource.DEFAULT_MAP, None)}
        _farm_job(values["project"], kind, values[f"{kind.name}_pattern"], values["frames_spec"],
                  values["chunk"], values["output"], values["matches"],
                  values["dilight_command"], values, given_options)

    parameters: list[click.Parameter] = [
        click.Argument(["project"], type=click.Path(path_type=Path, dir_okay=False)),
        *(_export_option(f"{kind.name}_pattern") for kind in OUTPUT_KINDS),
        _export_option("frames_spec"),
        click.Option(["--chunk"], type=click.IntRange(min=1), default=DEFAULT_CHUNK,
                     show_default=True, help="frames per render task"),
        click.Option(["-o", "--output"], required=True, type=click.Path(path_type=Path),
                     help="the job template (.json, .yaml) or a job bundle folder "
                          f"(gets {BUNDLE_TEMPLATE})"),
        click.Option(["--matches"], type=click.Path(path_type=Path, dir_okay=False),
                     help=f"where the job freezes the matches (default: NAME{FROZEN_SUFFIX} "
                          "beside the project)"),
        click.Option(["--dilight-command"], default="dilight", show_default=True,
                     help="how the workers run dilight (split like a shell command)"),
        *(_export_option(name) for name in RENDER_OPTIONS),
        *(_export_option(name) for name, _ in FINISH_OPTIONS),
    ]
    return click.Command("farm-job", callback=farm_job, params=parameters,
                         help=farm_job.__doc__,
                         short_help="Write the shot's export as an Open Job Description job "
                                    "for a render farm.")


farm_job_command = _farm_job_command()
