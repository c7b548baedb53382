"""A small shot to put on the farm: the limb-swing sample's keys and a project over them."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from farm_helpers import dilight

SAMPLE = Path(__file__).resolve().parents[2] / "dilight_review" / "samples" / "limb-swing"


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """``shot/arm.dilight.json`` over a copy of the limb-swing keys (frames 1, 13 and 25)."""
    folder = tmp_path / "shot"
    folder.mkdir()
    keys = []
    for key in sorted(SAMPLE.glob("*.svg")):
        keys.append(folder / key.name)
        shutil.copyfile(key, keys[-1])
    path = folder / "arm.dilight.json"
    result = dilight("init", *keys, "-o", path)
    assert result.exit_code == 0, result.output
    return path
