"""``dilight review``: what it opens, what it creates and says, and where the sample copy
goes (never into the bundled samples)."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner
from tui_helpers import copy_sample

from dilight_review.commands.review import data_home, review_command, sample_working_copy
from dilight_review.errors import InputError
from dilight_review.tui.app import ReviewApp
from dilight_review.workspace import SAMPLES_FOLDER


@pytest.fixture
def opened(monkeypatch: pytest.MonkeyPatch) -> list[ReviewApp]:
    """The apps the command would have run (run is replaced: no terminal here)."""
    apps: list[ReviewApp] = []
    monkeypatch.setattr(ReviewApp, "run", lambda self, *args, **kwargs: apps.append(self))
    return apps


def test_key_files_get_a_project_and_the_command_says_so(tmp_path: Path,
                                                         opened: list[ReviewApp]) -> None:
    files = copy_sample(tmp_path)
    result = CliRunner().invoke(review_command, [str(path) for path in files])
    assert result.exit_code == 0, result.output
    project = files[0].parent / "arm.dilight.json"
    assert project.is_file()
    assert f"created the project {project}" in result.output
    assert len(opened) == 1 and opened[0].session.project_path == project
    again = CliRunner().invoke(review_command, [str(project)])
    assert again.exit_code == 0 and len(opened) == 2


def test_no_argument_opens_a_working_copy_of_the_sample(tmp_path: Path,
                                                        opened: list[ReviewApp]) -> None:
    bundled = sorted(path.stat().st_mtime_ns for path in (SAMPLES_FOLDER / "limb-swing").iterdir())
    result = CliRunner().invoke(review_command, [])
    assert result.exit_code == 0, result.output
    copy = tmp_path / "data" / "dilight-review" / "samples" / "limb-swing"
    assert f"copied the limb-swing sample in {copy}" in result.output
    assert (copy / "arm.dilight.json").is_file()
    assert opened[0].session.project_path == copy / "arm.dilight.json"
    second = CliRunner().invoke(review_command, [])
    assert "using the limb-swing sample" in second.output
    assert not (SAMPLES_FOLDER / "limb-swing" / "arm.dilight.json").exists()
    assert sorted(path.stat().st_mtime_ns
                  for path in (SAMPLES_FOLDER / "limb-swing").iterdir()) == bundled


def test_bad_input_is_an_input_error(tmp_path: Path, opened: list[ReviewApp]) -> None:
    result = CliRunner().invoke(review_command, [str(tmp_path / "missing.0001.svg")])
    assert isinstance(result.exception, InputError)
    assert opened == []
    with pytest.raises(InputError, match="no bundled sample"):
        sample_working_copy("no-such-sample")


def test_data_home_respects_xdg(tmp_path: Path) -> None:
    assert data_home({"XDG_DATA_HOME": str(tmp_path)}) == tmp_path
    assert data_home({}) == Path.home() / ".local" / "share"
