"""``dilight farm-job``: the job template the OpenJD tools accept, its parameters and its
chunks, and the one-line refusals."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from farm_helpers import dilight
from openjd.model import (
    DecodeValidationError,
    StepParameterSpaceIterator,
    create_job,
    decode_job_template,
    preprocess_job_parameters,
)

EXTENSIONS = ["TASK_CHUNKING"]


def _job(template_path: Path, values: dict[str, str] | None = None) -> Any:
    """The job the OpenJD model makes of a template with its defaults (or ``values``)."""
    template = decode_job_template(template=json.loads(template_path.read_text()),
                                   supported_extensions=EXTENSIONS)
    parameters = preprocess_job_parameters(
        job_template=template, job_parameter_values=values or {},
        job_template_dir=template_path.parent, current_working_dir=template_path.parent)
    return create_job(job_template=template, job_parameter_values=parameters)


def _chunks(job: Any) -> list[str]:
    render = next(step for step in job.steps if step.name == "Render")
    return [str(task["Frame"].value) for task in StepParameterSpaceIterator(
        space=render.parameterSpace)]


def test_the_template_validates_and_its_defaults_are_what_was_given(project: Path) -> None:
    folder = project.parent
    result = dilight("farm-job", project, "--png", folder / "out" / "arm.####.png",
                     "--frames", "3-14,20", "--chunk", "5", "--width", "320",
                     "--xdts", folder / "out" / "arm.xdts", "-o", folder / "job.yaml")
    assert result.exit_code == 0, result.output
    job = _job(folder / "job.yaml")
    assert [step.name for step in job.steps] == ["Match", "Render", "Finish"]
    values = {name: value.value for name, value in job.parameters.items()}
    assert values["Project"] == str(project)
    assert values["OutputFolder"] == str(folder / "out")
    assert values["OutputPattern"] == "arm.####.png"
    assert values["Matches"] == str(folder / "arm.matches.json")
    assert values["TimesheetFile"] == str(folder / "out" / "arm.xdts")
    template = json.loads((folder / "job.yaml").read_text())
    kinds = {parameter["name"]: (parameter["type"], parameter.get("dataFlow"))
             for parameter in template["parameterDefinitions"]}
    assert kinds["Project"] == ("PATH", "IN") and kinds["OutputFolder"] == ("PATH", "OUT")
    # chunks of at most 5 frames, never across the gap, covering the frames once
    chunks = _chunks(job)
    frames = [frame for chunk in chunks for frame in _expand(chunk)]
    assert frames == [*range(3, 15), 20]
    assert all(len(_expand(chunk)) <= 5 for chunk in chunks)
    assert _expand(chunks[-1]) == [20]
    render = next(step for step in job.steps if step.name == "Render")
    words = [str(word) for word in render.script.actions.onRun.args]
    assert words[words.index("--width") + 1] == "320"
    assert "{{Task.Param.Frame}}" in " ".join(
        template["steps"][1]["script"]["actions"]["onRun"]["args"])


def _expand(chunk: str) -> list[int]:
    frames: list[int] = []
    for part in chunk.split(","):
        start, _, stop = part.partition("-")
        frames.extend(range(int(start), int(stop or start) + 1))
    return frames


def test_a_changed_chunk_size_or_frames_at_submission_reshapes_the_tasks(
        project: Path) -> None:
    result = dilight("farm-job", project, "--svg", project.parent / "svg" / "arm.%04d.svg",
                     "-o", project.parent)  # the shot's folder becomes a job bundle
    assert result.exit_code == 0, result.output
    template = project.parent / "template.json"
    assert len(_chunks(_job(template))) == 3  # 25 frames, 10 a task by default
    assert _chunks(_job(template, {"Frames": "1-4", "ChunkSize": "2"})) == ["1-2", "3-4"]
    assert [step.name for step in _job(template).steps] == ["Match", "Render"]


def test_the_openjd_model_refuses_the_template_without_its_chunking_extension(
        project: Path) -> None:
    result = dilight("farm-job", project, "--png", project.parent / "arm.####.png",
                     "-o", project.parent / "job.json")
    assert result.exit_code == 0, result.output
    with pytest.raises(DecodeValidationError, match="TASK_CHUNKING"):
        decode_job_template(template=json.loads((project.parent / "job.json").read_text()))


@pytest.mark.parametrize(("extra", "expected"), [
    (["--png", "{folder}/../out/arm.####.png"], "--png: {tmp}/out: outside "),
    (["--svg", "{folder}/a.####.svg", "--width", "20"], "--width applies to --png"),
    (["--png", "{folder}/a.####.png", "--svg", "{folder}/a.####.svg"], "give one of"),
    (["--png", "{folder}/####/a.png"], "the frame number must be in the file name"),
    (["--png", "{folder}/a.####.png", "--frames", "30"], "frame 30 is outside the shot"),
])
def test_bad_requests_are_refused_in_one_line(project: Path, extra: list[str],
                                              expected: str) -> None:
    folder, tmp = project.parent, project.parent.parent
    words = [word.format(folder=folder) for word in extra]
    result = dilight("farm-job", project, *words, "-o", folder / "job.yaml")
    assert result.exit_code == 2
    assert expected.format(tmp=tmp) in result.stderr
    assert not (folder / "job.yaml").exists()


def test_key_files_are_refused_for_a_project(project: Path) -> None:
    key = project.parent / "arm.0001.svg"
    result = dilight("farm-job", key, "--png", project.parent / "a.####.png", "-o",
                     project.parent / "job.yaml")
    assert result.exit_code == 2
    assert result.stderr.strip() == (f"dilight: {key}: a farm job renders a project file "
                                     "(NAME.dilight.json); make one with dilight init")


def test_render_options_the_tasks_would_refuse_are_refused_here(project: Path) -> None:
    folder = project.parent
    result = dilight("farm-job", project, "--png", folder / "a.####.png", "--background",
                     "not-a-colour", "-o", folder / "job.yaml")
    assert result.exit_code == 2
    assert result.stderr.startswith("dilight: ") and "not-a-colour" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (folder / "job.yaml").exists()
