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


#: What Rich/Textual markup reads in plain text: a ``[`` with the backslashes before it,
#: either opening a tag (``[`` then a letter, ``#``, ``/`` or ``@`` … ``]``, as Rich's own
#: pattern) or alone; and backslashes at the end, before whatever markup follows.
_MARKUP = re.compile(r"(\\*)(\[(?:[a-z#/@][^\[]*?\])?)|(\\+)$")


def _escaped(found: re.Match[str]) -> str:
    """One :data:`_MARKUP` match written so that markup shows it as it is: before a tag the
    backslashes are pairs and one more escapes the ``[``; before a lone ``[`` one more
    backslash is taken away with it; at the end they are pairs."""
    backslashes, bracket, trailing = found.group(1), found.group(2), found.group(3)
    if trailing is not None:
        return trailing * 2
    if len(bracket) > 1:
        return backslashes * 2 + "\\" + bracket
    return backslashes + "\\" + bracket


def markup_safe(text: str) -> str:
    """``text`` made :func:`printable` and escaped for Rich/Textual markup, so that a name such
    as ``[/]``, ``[bold]`` or ``\\[`` is shown as written and never parsed."""
    return _MARKUP.sub(_escaped, printable(text))
