"""Name patterns, frame selections and where files may go."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from dilight_review.errors import InputError
from dilight_review.export.patterns import (
    format_frames,
    format_name,
    parse_frames,
    parse_pattern,
    resolve_output,
)


@pytest.mark.parametrize(("pattern", "frame", "name"), [
    ("shot.####.png", 7, "shot.0007.png"),
    ("shot.####.png", 12345, "shot.12345.png"),
    ("shot.#.png", 42, "shot.42.png"),
    ("shot.%04d.png", 7, "shot.0007.png"),
    ("shot.%d.png", 7, "shot.7.png"),
    ("shot.{frame:04d}.png", 7, "shot.0007.png"),
    ("shot.{frame}.png", 7, "shot.7.png"),
    ("renders/shot_####.svg", 3, "renders/shot_0003.svg"),
    ("100%%.%03d.png", 5, "100%.005.png"),
    ("{{a}}.{frame:02d}.png", 5, "{a}.05.png"),
])
def test_patterns_name_frames(pattern: str, frame: int, name: str):
    assert format_name(pattern, frame) == name


def test_stem_names_the_sequence():
    assert parse_pattern("out/shot.####.png").stem == "shot"
    assert parse_pattern("walk_%04d.png").stem == "walk"
    assert parse_pattern("frame.png").stem == "frame"
    assert not parse_pattern("frame.png").has_frame


@pytest.mark.parametrize(("pattern", "problem"), [
    ("", "empty"),
    ("shot.##.%04d.png", "more than one"),
    ("shot.{frame}.####.png", "more than one"),
    ("50%.png", "write %% for a literal %"),
    ("shot.%s.png", "no %d"),
    ("shot.{n}.png", "no {frame}"),
    ("shot}.####.png", "closes no {frame}"),
])
def test_bad_patterns_are_named(pattern: str, problem: str):
    with pytest.raises(InputError, match=re.escape(problem)):
        parse_pattern(pattern)


def test_frame_selections():
    assert parse_frames("1-48,60") == (*range(1, 49), 60)
    assert parse_frames(" 5 , 3-4, 4 ") == (3, 4, 5)
    assert parse_frames("7") == (7,)
    assert format_frames([1, 2, 3, 7, 9, 10]) == "1-3,7,9-10"
    assert parse_frames(format_frames([1, 2, 3, 7, 9, 10])) == (1, 2, 3, 7, 9, 10)


@pytest.mark.parametrize(("spec", "problem"), [
    ("", "no frames given"),
    ("1,,3", "empty entry"),
    ("1-", "not a frame number or range"),
    ("a-b", "not a frame number or range"),
    ("-3", "outside the shot"),  # a negative frame, before this shot
    ("1.5", "not a frame number or range"),
    ("9-3", "runs backwards"),
    ("0-4", "outside the shot"),
    ("40-49", "outside the shot"),
])
def test_bad_frame_selections_are_named(spec: str, problem: str):
    with pytest.raises(InputError, match=problem) as caught:
        parse_frames(spec, first=1, last=48)
    assert caught.value.one_line().startswith("--frames")
    assert "\n" not in caught.value.one_line()


def test_too_many_frames_is_caught():
    with pytest.raises(InputError, match="more than"):
        parse_frames("1-100000000")


def test_outputs_resolve_against_the_base(tmp_path: Path):
    assert resolve_output("a/shot.####.png", 3, tmp_path) == tmp_path / "a/shot.0003.png"
    absolute = tmp_path / "elsewhere" / "x.####.png"
    assert resolve_output(str(absolute), 1, Path("/nowhere")) == tmp_path / "elsewhere/x.0001.png"


def test_confined_outputs_stay_inside(tmp_path: Path):
    base = tmp_path / "project"
    base.mkdir()
    assert resolve_output("renders/s.####.png", 1, base, confine=True) == \
        base / "renders/s.0001.png"
    with pytest.raises(InputError, match="absolute"):
        resolve_output(str(tmp_path / "s.####.png"), 1, base, confine=True)
    with pytest.raises(InputError, match=r"\.\."):
        resolve_output("../s.####.png", 1, base, confine=True)
    with pytest.raises(InputError, match=r"\.\."):
        resolve_output("renders/../../s.####.png", 1, base, confine=True)
    outside = tmp_path / "outside"
    outside.mkdir()
    os.symlink(outside, base / "link")
    with pytest.raises(InputError, match="symbolic link"):
        resolve_output("link/s.####.png", 1, base, confine=True)
    # Not confined, the user's own choice goes where it says.
    assert resolve_output("../s.####.png", 1, base) == base / "../s.0001.png"


@pytest.mark.parametrize(("spec", "frames"), [
    ("1-25x2", tuple(range(1, 26, 2))),
    ("1-10x4", (1, 5, 9)),
    ("-3--1", (-3, -2, -1)),
    ("-3", (-3,)),
    ("-5-5x5", (-5, 0, 5)),
    ("-2-1, 7", (-2, -1, 0, 1, 7)),
])
def test_frame_ranges_as_compositors_write_them(spec: str, frames: tuple[int, ...]):
    assert parse_frames(spec) == frames


@pytest.mark.parametrize(("spec", "problem"), [("1-9x0", "step"), ("-1--3", "backwards"),
                                                ("1-9x", "not a frame")])
def test_bad_steps_and_negative_ranges_are_named(spec: str, problem: str):
    with pytest.raises(InputError, match=problem):
        parse_frames(spec)


def test_negative_frames_keep_the_minus_before_the_padding():
    assert format_name("arm.####.png", -3) == "arm.-003.png"
    assert format_name("arm.%04d.png", -12) == "arm.-012.png"


@pytest.mark.parametrize(("pattern", "hint"), [("shot.%4d.png", "%04d"),
                                                ("shot.{frame:4d}.png", "{frame:04d}")])
def test_space_padding_is_refused_with_a_hint(pattern: str, hint: str):
    with pytest.raises(InputError, match=re.escape(hint)) as caught:
        parse_pattern(pattern)
    assert "####" in str(caught.value) and "spaces" in str(caught.value)


def test_an_existing_folder_that_cannot_be_written_says_not_writable(tmp_path: Path):
    from dilight_review.export.sequence import prepare_folder

    with pytest.raises(InputError, match="not writable"):
        prepare_folder(Path("/proc"))
    prepare_folder(tmp_path / "new" / "deeper")
    assert (tmp_path / "new" / "deeper").is_dir()
    assert list((tmp_path / "new" / "deeper").iterdir()) == []
