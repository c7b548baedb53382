"""XDTS timesheets: the exchange digital time sheet that OpenToonz, Tahoma2D and Clip Studio
Paint read, so that a PNG sequence comes in with its timing.

The file is one identifier line, ``exchangeDigitalTimeSheet Save Data``, then a JSON
document. The fields written here are the ones OpenToonz's reader looks for
(``toonz/sources/toonz/xdtsio.cpp``)::

    {
      "header": {"cut": "1", "scene": "1"},           # each 1–4 digits
      "timeTables": [{
        "duration": 48,                                # rows of the sheet
        "name": "shot",
        "fields": [{
          "fieldId": 0,                                # 0: the cell field
          "tracks": [{
            "trackNo": 0,                              # column 0, the bottom one
            "frames": [                                # rows where the cell changes
              {"frame": 0, "data": [{"id": 0, "values": ["1"]}]},
              ...
              {"frame": 48, "data": [{"id": 0, "values": ["SYMBOL_NULL_CELL"]}]}
            ]
          }]
        }],
        "timeTableHeaders": [{"fieldId": 0, "names": ["shot"]}]   # column names
      }],
      "version": 5
    }

One column, named as the sequence (the pattern's stem, ``shot`` for ``shot.####.png``),
holds one cell per frame, the cell's value being the frame number in the PNG file names.
Row 0 is the shot's first frame; a frame left out of the export leaves its row empty
(``SYMBOL_NULL_CELL``), and the column ends with an empty cell after the last frame, as
OpenToonz writes it.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable
from typing import Any

from dilight_review.errors import InputError
from dilight_review.scene.json_format import escape_lone_surrogates

XDTS_IDENTIFIER = "exchangeDigitalTimeSheet Save Data"
XDTS_VERSION = 5
NULL_CELL = "SYMBOL_NULL_CELL"
CELL_FIELD_ID = 0
_HEADER_NUMBER = re.compile(r"\d{1,4}")


def timesheet_document(frames: Iterable[int], *, name: str, first_frame: int | None = None,
                       cut: str = "1", scene: str = "1") -> dict[str, Any]:
    """The XDTS JSON document (the part after the identifier line).

    Args:
        frames: the exported frame numbers (the numbers in the PNG names).
        name: the column's and the time table's name, as OpenToonz will name the level.
        first_frame: the frame number on row 0 (default: the smallest of ``frames``).
        cut: the cut number, 1–4 digits.
        scene: the scene number, 1–4 digits.

    Raises:
        InputError: when there are no frames, a frame lies before ``first_frame``, or the
            cut or scene number is not 1–4 digits.
    """
    numbers = sorted(set(int(frame) for frame in frames))
    if not numbers:
        raise InputError("--xdts", "", "no frames to put on the timesheet")
    for label, value in (("cut", cut), ("scene", scene)):
        if not _HEADER_NUMBER.fullmatch(value):
            raise InputError("--xdts", label, f"{value!r} is not a number of 1 to 4 digits")
    start = numbers[0] if first_frame is None else int(first_frame)
    if numbers[0] < start:
        raise InputError("--xdts", str(numbers[0]), f"frame before the sheet's first frame "
                                                    f"{start}")
    entries: list[dict[str, Any]] = []
    previous_row: int | None = None
    for frame in numbers:
        row = frame - start
        expected = 0 if previous_row is None else previous_row + 1
        if row > expected:  # rows not exported: an empty cell where the gap starts
            entries.append(_cell(expected, NULL_CELL))
        entries.append(_cell(row, str(frame)))
        previous_row = row
    assert previous_row is not None
    duration = previous_row + 1
    entries.append(_cell(duration, NULL_CELL))
    return {
        "header": {"cut": cut, "scene": scene},
        "timeTables": [{
            "duration": duration,
            "fields": [{
                "fieldId": CELL_FIELD_ID,
                "tracks": [{"frames": entries, "trackNo": 0}],
            }],
            "name": name,
            "timeTableHeaders": [{"fieldId": CELL_FIELD_ID, "names": [name]}],
        }],
        "version": XDTS_VERSION,
    }


def _cell(row: int, value: str) -> dict[str, Any]:
    return {"data": [{"id": 0, "values": [value]}], "frame": row}


def timesheet_text(frames: Iterable[int], *, name: str, first_frame: int | None = None,
                   cut: str = "1", scene: str = "1") -> str:
    """The whole XDTS file: the identifier line, then the JSON document (keys sorted and
    four-space indented, as OpenToonz writes it). See :func:`timesheet_document`."""
    document = timesheet_document(frames, name=name, first_frame=first_frame, cut=cut,
                                  scene=scene)
    return (XDTS_IDENTIFIER + "\n" + escape_lone_surrogates(
        json.dumps(document, indent=4, sort_keys=True, ensure_ascii=False)) + "\n")


def read_timesheet(text: str) -> dict[str, Any]:
    """Parse an XDTS file's text into its JSON document.

    Raises:
        InputError: when the identifier line is missing or the rest is not a JSON object.
    """
    if not text.startswith(XDTS_IDENTIFIER):
        raise InputError("", "", f"not an XDTS file: the first line is not "
                                 f"{XDTS_IDENTIFIER!r}")
    try:
        document = json.loads(text[len(XDTS_IDENTIFIER):])
    except json.JSONDecodeError as error:
        raise InputError("", f"line {error.lineno}", f"not JSON: {error.msg}") from None
    if not isinstance(document, dict):
        raise InputError("", "", "the XDTS document is not a JSON object")
    return document


def timesheet_cells(document: dict[str, Any]) -> list[str | None]:
    """The first column of an XDTS document as one value per row (``None`` for an empty
    cell), held cells repeated as OpenToonz expands them; rows ``0 … duration-1``."""
    table = document["timeTables"][0]
    duration = int(table["duration"])
    field = next(item for item in table["fields"] if item["fieldId"] == CELL_FIELD_ID)
    track = min(field["tracks"], key=lambda item: item["trackNo"])
    changes = sorted((int(entry["frame"]), entry["data"][0]["values"][0])
                     for entry in track["frames"])
    cells: list[str | None] = []
    current: str | None = None
    index = 0
    for row in range(duration):
        while index < len(changes) and changes[index][0] <= row:
            value = changes[index][1]
            current = None if value == NULL_CELL else value
            index += 1
        cells.append(current)
    return cells
