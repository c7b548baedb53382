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
    ("-3", "not a frame number or range"),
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
