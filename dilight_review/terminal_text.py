"""Strings read from a user's files, made safe to show in a terminal.

Ids, labels, layer names and paths come from files anyone can write. Shown raw they can
retitle a terminal, move its cursor or hide text (ESC, CSI and OSC sequences, other C0 and C1
controls), and in the reviewer a ``[`` can be taken for Rich markup. JSON output keeps the
strings exact; only what reaches a terminal goes through here.
"""

from __future__ import annotations

import re

#: ESC-introduced sequences: CSI (``ESC [`` … final byte), OSC/DCS/APC/PM/SOS strings up to
#: their terminator (BEL or ``ESC \``), and two-byte escapes.
_ESCAPE_SEQUENCE = re.compile(
    r"\x1b\[[0-?]*[ -/]*[@-~]"
    r"|\x1b[\]P^_X][^\x07\x1b]*(?:\x07|\x1b\\)?"
    r"|\x1b[@-Z\\-_]?"
)
#: C1 control sequences written as single code points (U+009B is CSI, U+009D is OSC, …).
_C1_SEQUENCE = re.compile(r"\x9b[0-?]*[ -/]*[@-~]|[\x90\x9d\x9e\x9f][^\x07\x9c]*[\x07\x9c]?")
#: Every remaining C0 and C1 control, DEL, and unpaired surrogates (not encodable as UTF-8).
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\ud800-\udfff]")


def printable(text: str) -> str:
    """``text`` with terminal escape sequences removed and every other control character
    (C0, DEL, C1) and unpaired surrogate shown as ``?``: safe to write to a terminal."""
    text = _ESCAPE_SEQUENCE.sub("", text)
    text = _C1_SEQUENCE.sub("", text)
    return _CONTROL.sub("?", text)


def markup_safe(text: str) -> str:
    """``text`` made :func:`printable` and escaped for Rich/Textual markup, so that a name such
    as ``[/]`` or ``[bold]`` is shown as written and never parsed."""
    from rich.markup import escape

    return escape(printable(text))
