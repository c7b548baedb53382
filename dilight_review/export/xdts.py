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

One column (track 0), named as the sequence (the pattern's stem, ``shot`` for
``shot.####.png``), holds one cell per frame. Row 0 is the shot's first frame; drawings are
numbered from 1 on it (row ``r`` shows drawing ``r + 1``), whatever the scene's frame numbers:
OpenToonz reads a cell value ``-1`` as an empty cell and ``-2`` as "hold the previous one"
(``XdtsFrameDataItem::getFrameId``), so a sheet that used frame numbers −3 … 3 would lose two
drawings. A frame left out of the export leaves its row empty (``SYMBOL_NULL_CELL``), and each
column ends with an empty cell after its last frame, as OpenToonz writes it.

With ``tracks``, each animation layer's pass gets its own column (tracks 0, 1, … named as the
passes). With ``key_frames``, a further column with the sequence's name marks the keys as a
key animator's sheet does and as OpenToonz's reader takes it: the key drawing on its row and
``SYMBOL_TICK_1`` (the inbetween mark, ○) on each inbetween row up to the next key, which
OpenToonz reads as "hold the key, mark the cell".
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from dilight_review.errors import InputError
from dilight_review.export.patterns import NamePattern

XDTS_IDENTIFIER = "exchangeDigitalTimeSheet Save Data"
XDTS_VERSION = 5
NULL_CELL = "SYMBOL_NULL_CELL"
TICK_INBETWEEN = "SYMBOL_TICK_1"
"""The inbetween mark (○ on a paper sheet): OpenToonz holds the cell above and marks it."""
TICK_KEY = "SYMBOL_TICK_2"
CELL_FIELD_ID = 0
_HEADER_NUMBER = re.compile(r"\d{1,4}")


@dataclass(frozen=True)
class Track:
    """One column of the sheet: its name (the level OpenToonz loads) and its frames."""

    name: str
    frames: tuple[int, ...]


def timesheet_document(frames: Iterable[int], *, name: str, first_frame: int | None = None,
                       cut: str = "1", scene: str = "1", key_frames: Iterable[int] = (),
                       tracks: Sequence[Track] = ()) -> dict[str, Any]:
    """The XDTS JSON document (the part after the identifier line).

    Args:
        frames: the exported frame numbers (the numbers in the PNG names).
        name: the time table's name, and the column's when ``tracks`` is empty.
        first_frame: the frame number on row 0 (default: the smallest frame).
        cut: the cut number, 1–4 digits.
        scene: the scene number, 1–4 digits.
        key_frames: frames that are key frames: a column marking them is added.
        tracks: one column per animation layer instead of the one column of ``frames``.

    Raises:
        InputError: when there are no frames, a frame lies before ``first_frame``, or the
            cut or scene number is not 1–4 digits.
    """
    numbers = sorted(set(int(frame) for frame in frames))
    columns = list(tracks) or [Track(name, tuple(numbers))]
    every = sorted({frame for column in columns for frame in column.frames} | set(numbers))
    if not every:
        raise InputError("--xdts", "", "no frames to put on the timesheet")
    for label, value in (("--cut", cut), ("--scene", scene)):
        if not _HEADER_NUMBER.fullmatch(value):
            raise InputError(label, value, "not a number of 1 to 4 digits")
    start = every[0] if first_frame is None else int(first_frame)
    if every[0] < start:
        raise InputError("--xdts", str(every[0]), f"frame before the sheet's first frame "
                                                  f"{start}")
    keys = sorted(frame for frame in set(int(frame) for frame in key_frames) if frame >= start)
    sheet_tracks = [{"frames": _column_cells(column.frames, start), "trackNo": number}
                    for number, column in enumerate(columns) if column.frames]
    names = [column.name for column in columns]
    if keys:
        sheet_tracks.append({"frames": _key_cells(keys, every, start),
                             "trackNo": len(columns)})
        names.append(name)
    duration = every[-1] - start + 1
    return {
        "header": {"cut": cut, "scene": scene},
        "timeTables": [{
            "duration": duration,
            "fields": [{"fieldId": CELL_FIELD_ID, "tracks": sheet_tracks}],
            "name": name,
            "timeTableHeaders": [{"fieldId": CELL_FIELD_ID, "names": names}],
        }],
        "version": XDTS_VERSION,
    }


def drawing_number(frame: int, first_frame: int) -> int:
    """The drawing a frame shows on the sheet: 1 on the first frame's row."""
    return frame - first_frame + 1


def _column_cells(frames: Iterable[int], start: int) -> list[dict[str, Any]]:
    """A column's changes: a cell per frame, an empty cell where a gap starts and after the
    last frame."""
    entries: list[dict[str, Any]] = []
    previous_row: int | None = None
    for frame in sorted(set(frames)):
        row = frame - start
        expected = 0 if previous_row is None else previous_row + 1
        if row > expected:
            entries.append(_cell(expected, NULL_CELL))
        entries.append(_cell(row, str(drawing_number(frame, start))))
        previous_row = row
    if previous_row is not None:
        entries.append(_cell(previous_row + 1, NULL_CELL))
    return entries


def _key_cells(keys: Sequence[int], frames: Sequence[int], start: int) -> list[dict[str, Any]]:
    """The key column: each key's drawing on its row, the inbetween mark on every exported
    inbetween row up to the next key, an empty cell after the last key."""
    entries: list[dict[str, Any]] = []
    if keys[0] > start:
        entries.append(_cell(0, NULL_CELL))
    key_set = set(keys)
    for frame in frames:
        if frame < keys[0] or frame > keys[-1]:
            continue
        value = str(drawing_number(frame, start)) if frame in key_set else TICK_INBETWEEN
        entries.append(_cell(frame - start, value))
    entries.append(_cell(keys[-1] - start + 1, NULL_CELL))
    return entries


def _cell(row: int, value: str) -> dict[str, Any]:
    return {"data": [{"id": 0, "values": [value]}], "frame": row}


def timesheet_text(frames: Iterable[int], *, name: str, first_frame: int | None = None,
                   cut: str = "1", scene: str = "1", key_frames: Iterable[int] = (),
                   tracks: Sequence[Track] = ()) -> str:
    """The whole XDTS file: the identifier line, then the JSON document (keys sorted and
    four-space indented, as OpenToonz writes it). See :func:`timesheet_document`."""
    document = timesheet_document(frames, name=name, first_frame=first_frame, cut=cut,
                                  scene=scene, key_frames=key_frames, tracks=tracks)
    return (XDTS_IDENTIFIER + "\n" + json.dumps(document, indent=4, sort_keys=True,
                                                ensure_ascii=False) + "\n")


def opentoonz_sequence_warnings(pattern: NamePattern, frames: Sequence[int],
                                first_frame: int) -> list[str]:
    """Why OpenToonz would not load the files as the sheet's level, one line each.

    OpenToonz takes ``NAME.0001.png`` or ``NAME_0001.png`` as frame 1 of level ``NAME`` (a
    run of digits, no sign) and finds drawing ``n`` of the sheet in the file numbered ``n``.
    """
    lines = []
    if not pattern.has_frame:
        return ["the output pattern has no frame number, so OpenToonz sees one image, not a "
                "sequence"]
    if not pattern.prefix or pattern.prefix[-1] not in "._":
        lines.append(f"OpenToonz reads a sequence as NAME.####.png or NAME_####.png; "
                     f"{pattern.text} has no . or _ before the frame number, so it will not "
                     "see the files as one sequence")
    if frames and min(frames) < 0:
        lines.append(f"files with negative frame numbers ({pattern.name(min(frames))}) are no "
                     "sequence for OpenToonz, whose frame numbers have no sign")
    if frames and first_frame != 1:
        lines.append(f"the timesheet numbers the drawings from 1 but the files are numbered "
                     f"from {first_frame} ({pattern.name(first_frame)}); OpenToonz looks up "
                     "drawing n in the file numbered n, so export the shot with frames that "
                     "start at 1 or renumber the files")
    return lines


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


def timesheet_cells(document: dict[str, Any], track_no: int = 0) -> list[str | None]:
    """One column of an XDTS document as OpenToonz's reader expands it
    (``XdtsFieldTrackItem::getCellFrameIdTrack`` and ``loadXdtsScene``): one value per row
    ``0 … duration-1``, ``None`` for an empty cell. ``SYMBOL_NULL_CELL`` and the value ``-1``
    are empty; ``SYMBOL_HYPHEN``, ``-2`` and the inbetween marks hold the cell above; a column
    whose last change is not empty holds it to the end of the sheet."""
    table = document["timeTables"][0]
    duration = int(table["duration"])
    field = next(item for item in table["fields"] if item["fieldId"] == CELL_FIELD_ID)
    track = next(item for item in field["tracks"] if item["trackNo"] == track_no)
    changes = sorted(((int(entry["frame"]), entry["data"][0]["values"][0])
                      for entry in track["frames"]), key=lambda change: change[0])
    cells: list[str | None] = []
    for row, value in changes:
        while len(cells) < row:
            cells.append(cells[-1] if cells else None)
        if row < 0:
            continue
        if value in (NULL_CELL, "-1"):
            cells.append(None)
        elif value in ("SYMBOL_HYPHEN", "-2", TICK_INBETWEEN, TICK_KEY):
            cells.append(cells[-1] if cells else None)
        else:
            cells.append(value)
    last = cells[-1] if cells else None
    while len(cells) < duration:
        cells.append(last)
    return cells[:duration]


def timesheet_marks(document: dict[str, Any], track_no: int) -> list[int]:
    """The rows of a column that carry an inbetween mark (``SYMBOL_TICK_1``)."""
    field = next(item for item in document["timeTables"][0]["fields"]
                 if item["fieldId"] == CELL_FIELD_ID)
    track = next(item for item in field["tracks"] if item["trackNo"] == track_no)
    return sorted(int(entry["frame"]) for entry in track["frames"]
                  if entry["data"][0]["values"][0] == TICK_INBETWEEN)
