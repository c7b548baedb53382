"""The one error type that reaches a user: a one-line message naming the file, the element or
field, and what is wrong. The CLI prints it and exits with status 2."""

from __future__ import annotations

#: Longest field or element name kept in a message; a huge value typed or read (a 2 MB
#: pattern, a 5,000-digit number) is cut, so the line stays readable.
MAX_WHERE_CHARS = 300
#: Longest file name and problem kept (room for a path of 4,096 characters).
MAX_TEXT_CHARS = 5000


def _clipped(text: str, limit: int = MAX_TEXT_CHARS) -> str:
    return text if len(text) <= limit else text[:limit - 1] + "…"


class InputError(ValueError):
    """Bad input the user can fix.

    Attributes:
        source: the file (or other input) at fault, as the user named it; may be empty.
        where: the element or field at fault (``path#arm``, ``layers[2].threshold``); may be empty.
        problem: what is wrong, in a few words.
    """

    def __init__(self, source: object, where: str, problem: str) -> None:
        self.source = _clipped(str(source)) if source is not None else ""
        self.where = _clipped(str(where), MAX_WHERE_CHARS)
        self.problem = _clipped(" ".join(str(problem).split()))
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """``file: element: problem`` with empty parts left out, on a single line."""
        parts = [part for part in (self.source, self.where, self.problem) if part]
        return ": ".join(parts).replace("\r\n", " ").replace("\n", " ").replace("\r", " ")
