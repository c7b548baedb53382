"""Inputs that once crashed, hung or failed quietly are refused in one line with exit status
2 (or, for a refusal of the system such as a full disk, status 1 naming the file), and work
is bounded before it starts."""

from __future__ import annotations

import errno
import json
import os
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from dilight_review import fsutil
from dilight_review.cli import cli
from dilight_review.errors import InputError
from dilight_review.scene import svg as svg_module
from dilight_review.scene.io import load_scene
from dilight_review.scene.svg import parse_svg
from dilight_review.scene.svg_xml import MAX_SEGMENTS, least_segments

REPO = Path(__file__).resolve().parents[2]
SAMPLE = sorted((REPO / "dilight_review" / "samples" / "limb-swing").glob("arm.*.svg"))


def run(*arguments: object) -> Result:
    return CliRunner().invoke(cli, [str(argument) for argument in arguments],
                              catch_exceptions=True)


def one_line_refusal(result: Result, *words: str, status: int = 2) -> str:
    assert result.exit_code == status, (result.output, repr(result.exception))
    assert "Traceback" not in result.output
    lines = result.output.strip().splitlines()
    assert lines and lines[-1].startswith("dilight: "), result.output
    assert all(word in lines[-1] for word in words), lines[-1]
    return lines[-1]


@pytest.fixture
def shot(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The sample's key files in ``tmp_path`` (the current folder) and ``arm.dilight.json``."""
    monkeypatch.chdir(tmp_path)
    for key in SAMPLE:
        shutil.copy2(key, tmp_path / key.name)
    assert run("init", *(key.name for key in SAMPLE), "-o", "arm.dilight.json").exit_code == 0
    return tmp_path


def svg_with_transform(transform: str) -> bytes:
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100">'
            f'<path id="arm" transform="{transform}" d="M0 0 L10 10" stroke="#000"/>'
            f"</svg>").encode()


@pytest.mark.parametrize("transform", ["scale(NaN)", "rotate(NaN)", "translate(inf, 0)",
                                       "skewX(-Infinity)", "matrix(1 0 0 1 0 nan)",
                                       "scale(1e999)", "rotate(1e308)", "scale(2, NaN)"])
def test_transforms_with_non_finite_numbers_are_refused(transform: str) -> None:
    with pytest.raises(InputError) as caught:
        parse_svg(svg_with_transform(transform), "k.svg")
    assert caught.value.where == "path#arm", caught.value.one_line()
    assert "list index" not in caught.value.problem


def test_finite_transforms_still_read() -> None:
    drawing = parse_svg(svg_with_transform("translate(5px, 2) rotate(90 1 1) scale(2)"),
                        "k.svg")
    assert drawing.layer_keys


def test_an_invalid_easing_is_refused_when_the_project_loads(shot: Path) -> None:
    document = json.loads((shot / "arm.dilight.json").read_text(encoding="utf-8"))
    document["spans"] = [{"from_frame": 1, "to_frame": 13, "easing": "bouncy"}]
    (shot / "arm.dilight.json").write_text(json.dumps(document), encoding="utf-8")
    for command in (["info"], ["export", "--svg", "o/f.####.svg"]):
        result = run(command[0], "arm.dilight.json", *command[1:])
        one_line_refusal(result, "arm.dilight.json", "spans[0].easing", "bouncy")
    assert not (shot / "o").exists()


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e999", "9" * 5000, "-1", "101"])
def test_threshold_must_be_a_finite_percentage(shot: Path, value: str) -> None:
    one_line_refusal(run("match", "arm.dilight.json", "--threshold", value), "--threshold")


@pytest.mark.parametrize("option", [["--scale", "1e308"], ["--scale", "inf"],
                                    ["--scale", "nan"], ["--scale", "-2"],
                                    ["--width", "9" * 400], ["--width", "9" * 5000],
                                    ["--frames", "9" * 5000], ["--frames", "1-" + "9" * 30],
                                    ["--jobs", "9" * 30], ["--max-frames", "0"]])
def test_export_options_at_the_limits_are_one_line(shot: Path, option: list[str]) -> None:
    one_line_refusal(run("export", "arm.dilight.json", "--png", "o/f.####.png", *option),
                     option[0])


def test_a_frame_rate_a_gif_cannot_show_is_refused_before_any_work(shot: Path) -> None:
    document = json.loads((shot / "arm.dilight.json").read_text(encoding="utf-8"))
    document["fps"] = 0.001
    (shot / "arm.dilight.json").write_text(json.dumps(document), encoding="utf-8")
    one_line_refusal(run("export", "arm.dilight.json", "--svg", "o/f.####.svg", "--frames",
                         "1-2", "--preview", "p.gif"), "arm.dilight.json", "fps", "GIF")
    assert not (shot / "o").exists()


def test_a_folder_given_as_a_key_is_one_line(shot: Path) -> None:
    (shot / "folder.svg").mkdir()
    for command in ("info", "match"):
        one_line_refusal(run(command, "folder.svg"), "folder.svg", "folder")
    one_line_refusal(run("convert", SAMPLE[0].name, "-o", "folder.svg"), "folder.svg",
                     "folder")


def test_a_250_byte_output_name_is_written(shot: Path) -> None:
    name = "x" * 241 + ".####.svg"  # 250 bytes once numbered
    result = run("export", "arm.dilight.json", "--svg", f"o/{name}", "--frames", "1-2")
    assert result.exit_code == 0, result.output
    assert len((shot / "o").glob("x*.svg").__next__().name.encode()) == 250
    assert not list((shot / "o").glob(".*.tmp"))
    assert len(fsutil.temporary_prefix("é" * 250).encode()) + 8 + 4 <= fsutil.NAME_MAX_BYTES


@pytest.mark.parametrize("command", [["init", "*", "-o", "new.dilight.json"],
                                     ["convert", "*", "-o", "scene.json"],
                                     ["export", "*", "--svg", "o/f.####.svg", "--frames", "1",
                                      "--xdts", "sheet.xdts"],
                                     ["lighttable", "*", "-o", "light.svg", "--pair", "1"]])
def test_a_full_disk_is_one_line_naming_the_file(shot: Path, monkeypatch: pytest.MonkeyPatch,
                                                 command: list[str]) -> None:
    target = command[command.index("-o") + 1] if "-o" in command else "sheet.xdts"
    real_fsync = os.fsync

    def full(descriptor: int) -> None:
        if Path(os.readlink(f"/proc/self/fd/{descriptor}")).name.startswith(f".{target}."):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(descriptor)

    monkeypatch.setattr(fsutil.os, "fsync", full)
    arguments = [argument if argument != "*" else "arm.dilight.json" for argument in command]
    line = one_line_refusal(run(*arguments), target, "No space left", status=1)
    assert target in line
    assert not (shot / target).exists()
    assert not list(shot.glob(".*.tmp"))


def test_a_missing_output_folder_is_made_for_every_output(shot: Path) -> None:
    """The rule docs/robustness.md states: a missing folder is made, for frames and for
    every other output alike."""
    assert run("convert", "arm.dilight.json", "-o", "new/a/scene.json").exit_code == 0
    assert run("init", *(key.name for key in SAMPLE), "-o", "new/b/x.dilight.json"
               ).exit_code == 0
    assert run("export", "arm.dilight.json", "--svg", "new/c/f.####.svg", "--frames", "1",
               "--xdts", "new/d/x.xdts").exit_code == 0
    for path in ("new/a/scene.json", "new/b/x.dilight.json", "new/c/f.0001.svg",
                 "new/d/x.xdts"):
        assert (shot / path).is_file(), path


# Bounded work -------------------------------------------------------------------------------


def test_a_shot_longer_than_the_frame_limit_is_refused_unless_asked_for(shot: Path) -> None:
    """Keys at frames 1 and 20240105 (a date in a file name) once ran for minutes."""
    shutil.copy2(SAMPLE[0], shot / "walk.0001.svg")
    shutil.copy2(SAMPLE[1], shot / "walk.20240105.svg")
    keys = ["walk.0001.svg", "walk.20240105.svg"]
    line = one_line_refusal(run("export", *keys, "--svg", "o/f.####.svg"), "20,240,105",
                            "--max-frames")
    assert "10,000" in line
    assert not (shot / "o").exists()
    result = run("export", *keys, "--svg", "o/f.####.svg", "--frames", "1,20240105")
    assert result.exit_code == 0, result.output
    result = run("export", *keys, "--svg", "o/f.####.svg", "--frames", "1-20000")
    one_line_refusal(result, "20,000 frames", "--max-frames")


def test_a_long_span_is_refused_by_the_reviewer_before_it_opens(shot: Path) -> None:
    shutil.copy2(SAMPLE[0], shot / "walk.0001.svg")
    shutil.copy2(SAMPLE[1], shot / "walk.20240105.svg")
    one_line_refusal(run("review", "walk.0001.svg", "walk.20240105.svg"), "keys 1 -> 20240105",
                     "--max-frames")


def test_an_oversized_drawing_is_refused_before_its_paths_are_parsed(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Two 1.9 MB paths once took 38 s to refuse: the segment count is now known from the
    text before any path is parsed."""
    data = "M0 0" + "h1" * 600_000
    svg = tmp_path / "big.svg"
    svg.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10">'
                   f'<path id="a" d="{data}" stroke="#000"/><path id="b" d="{data}" '
                   f'stroke="#000"/></svg>', encoding="utf-8")

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("a path was parsed before the file was refused")

    monkeypatch.setattr(svg_module.svgelements.Path, "parse", never)
    with pytest.raises(InputError, match=f"more than {MAX_SEGMENTS:,} curve segments"):
        load_scene([svg])


@pytest.mark.parametrize(("data", "least"), [
    ("M0 0 L1 1 2 2", 2), ("M0 0 1 1 2 2", 2), ("m0 0h1v1h1z", 3), ("M0 0 C1 1 2 2 3 3", 1),
    ("M0 0 A1 1 0 0 1 2 2", 0), ("M0 0 L1 1 junk 2 2", 0), ("M0 0 Q1 1 2 2 T3 3 4 4", 3),
])
def test_the_segment_count_read_from_the_text_never_exceeds_what_is_drawn(
        data: str, least: int) -> None:
    assert least_segments(data) == least
