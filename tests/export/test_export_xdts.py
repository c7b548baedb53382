"""XDTS timesheets as OpenToonz reads them."""

from __future__ import annotations

import json

import pytest

from dilight_review.errors import InputError
from dilight_review.export.xdts import (
    XDTS_IDENTIFIER,
    read_timesheet,
    timesheet_cells,
    timesheet_text,
)


def test_header_line_then_json():
    text = timesheet_text(range(1, 7), name="shot")
    first_line, _, rest = text.partition("\n")
    assert first_line == "exchangeDigitalTimeSheet Save Data" == XDTS_IDENTIFIER
    document = json.loads(rest)
    assert document["version"] == 5
    assert document["header"] == {"cut": "1", "scene": "1"}
    (table,) = document["timeTables"]
    assert table["name"] == "shot"
    assert table["duration"] == 6
    assert table["timeTableHeaders"] == [{"fieldId": 0, "names": ["shot"]}]
    (field,) = table["fields"]
    assert field["fieldId"] == 0
    (track,) = field["tracks"]
    assert track["trackNo"] == 0
    frames = track["frames"]
    assert [entry["frame"] for entry in frames] == [0, 1, 2, 3, 4, 5, 6]
    assert [entry["data"][0]["values"] for entry in frames] == [
        ["1"], ["2"], ["3"], ["4"], ["5"], ["6"], ["SYMBOL_NULL_CELL"]]
    assert all(entry["data"][0]["id"] == 0 for entry in frames)


def test_one_cell_per_frame_and_gaps_left_empty():
    document = read_timesheet(timesheet_text([3, 4, 7], name="walk", first_frame=1))
    assert timesheet_cells(document) == [None, None, "3", "4", None, None, "7"]
    assert document["timeTables"][0]["duration"] == 7


def test_bad_input_is_refused():
    with pytest.raises(InputError, match="no frames"):
        timesheet_text([], name="x")
    with pytest.raises(InputError, match="1 to 4 digits"):
        timesheet_text([1], name="x", cut="12345")
    with pytest.raises(InputError, match="first frame"):
        timesheet_text([1, 2], name="x", first_frame=5)
    with pytest.raises(InputError, match="not an XDTS file"):
        read_timesheet('{"version": 5}')
