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


def test_drawings_are_numbered_from_one_whatever_the_frame_numbers():
    """Frames −3 … 3 once gave the cell values −2 and −1, which OpenToonz reads as a hold and
    an empty cell (xdtsio.cpp, XdtsFrameDataItem::getFrameId)."""
    document = read_timesheet(timesheet_text(range(-3, 4), name="arm"))
    assert timesheet_cells(document) == [str(n) for n in range(1, 8)]
    values = [entry["data"][0]["values"][0]
              for entry in document["timeTables"][0]["fields"][0]["tracks"][0]["frames"]]
    assert "-1" not in values and "-2" not in values


def test_key_frames_are_marked_with_inbetween_ticks_in_their_own_column():
    from dilight_review.export.xdts import timesheet_marks

    document = read_timesheet(timesheet_text(range(1, 10), name="shot", key_frames=[1, 5, 9]))
    table = document["timeTables"][0]
    assert table["timeTableHeaders"][0]["names"] == ["shot", "shot"]  # the same level
    # OpenToonz holds each key over its inbetweens and marks the inbetween rows
    assert timesheet_cells(document, 1) == ["1"] * 4 + ["5"] * 4 + ["9"]
    assert timesheet_marks(document, 1) == [1, 2, 3, 5, 6, 7]
    assert timesheet_cells(document, 0) == [str(n) for n in range(1, 10)]


def test_one_track_per_layer():
    from dilight_review.export.xdts import Track

    tracks = [Track("shot.arm", (1, 2, 3)), Track("shot.arm.forearm", (1, 2, 3))]
    document = read_timesheet(timesheet_text([1, 2, 3], name="shot", tracks=tracks,
                                             cut="12", scene="3"))
    assert document["header"] == {"cut": "12", "scene": "3"}
    table = document["timeTables"][0]
    assert table["timeTableHeaders"][0]["names"] == ["shot.arm", "shot.arm.forearm"]
    assert [track["trackNo"] for track in table["fields"][0]["tracks"]] == [0, 1]
    assert timesheet_cells(document, 1) == ["1", "2", "3"]


def test_opentoonz_sequence_warnings():
    from dilight_review.export.patterns import parse_pattern
    from dilight_review.export.xdts import opentoonz_sequence_warnings

    assert opentoonz_sequence_warnings(parse_pattern("shot.####.png"), [1, 2], 1) == []
    negative = opentoonz_sequence_warnings(parse_pattern("arm.####.png"), [-3, 3], -3)
    assert any("arm.-003.png" in line for line in negative)
    assert any("numbered from -3" in line for line in negative)
    glued = opentoonz_sequence_warnings(parse_pattern("shot####.png"), [1], 1)
    assert len(glued) == 1 and "NAME.####.png" in glued[0]
