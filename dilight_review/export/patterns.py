"""Output file names and frame selections.

Name patterns, with the frame number as the scene numbers it:

- ``shot.####.png``: a run of ``#`` (its length is the zero padding: ``shot.0007.png``), the
  compositing convention that Nuke, Natron, OpenToonz and Krita read;
- ``shot.%04d.png``: printf style (``%d``, ``%04d``; ``%%`` is a literal ``%``);
- ``shot.{frame:04d}.png``: Python format style (``{frame}``, ``{frame:04d}``; ``{{`` and
  ``}}`` are literal braces).

A space-padded field (``%4d``, ``{frame:4d}``) is refused with a hint: ``shot.   7.png`` is
read as a sequence by no compositor. Negative frames keep the minus before the zero padding,
as Nuke writes them: ``shot.####.png`` names frame −3 ``shot.-003.png``.

A pattern holds at most one placeholder; one without any names a single file.

Frame selections (``--frames``): comma-separated frame numbers and inclusive ranges with an
optional step, as compositors write them: ``1-48,60``, ``1-25x2`` (1, 3, … 25), negative
frames ``-3--1`` (−3, −2, −1) and ``-5-5x5``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from dilight_review.errors import InputError

#: The most frames one selection may name (a typo such as ``1-100000000`` is caught).
MAX_FRAMES = 1_000_000

_PRINTF = re.compile(r"%(0?)(\d*)d")
_FORMAT = re.compile(r"\{frame(?::(0?)(\d*)d)?\}")
_RANGE = re.compile(r"(-?\d+)(?:\s*-\s*(-?\d+)(?:\s*[xX]\s*(\d+))?)?")


@dataclass(frozen=True)
class NamePattern:
    """A parsed name pattern: literal text around one optional frame-number field.

    Attributes:
        text: the pattern as written.
        prefix: the literal text before the frame number.
        suffix: the literal text after it (all of the name when there is no placeholder).
        width: the field width (0: as many digits as needed).
        zero_pad: pad with zeros (else spaces) up to ``width``.
        has_frame: whether the pattern has a frame-number placeholder.
    """

    text: str
    prefix: str
    suffix: str
    width: int = 0
    zero_pad: bool = True
    has_frame: bool = True

    def name(self, frame: int) -> str:
        """The file name (or relative path) of ``frame``."""
        if not self.has_frame:
            return self.suffix
        digits = f"{frame:0{self.width}d}" if self.zero_pad else f"{frame:{self.width}d}"
        return f"{self.prefix}{digits}{self.suffix}"

    @property
    def stem(self) -> str:
        """The sequence's name: the file name's literal part before the frame number, with
        trailing separators removed (``shot`` for ``out/shot.####.png``)."""
        base = self.prefix if self.has_frame else Path(self.suffix).stem
        base = base.replace("\\", "/").rsplit("/", 1)[-1]
        return base.rstrip("._- ") or "frames"


def parse_pattern(pattern: str) -> NamePattern:
    """Parse an output name pattern (module doc).

    Raises:
        InputError: for an empty pattern, more than one placeholder, or a ``%`` or brace
            that is neither a field nor escaped.
    """
    if not pattern or not pattern.strip():
        raise InputError("", "pattern", "the output pattern is empty")
    pieces: list[str] = []  # literal text before the field, then after it
    literal: list[str] = []
    field: tuple[int, bool] | None = None  # (width, zero_pad)
    index = 0
    while index < len(pattern):
        ch = pattern[index]
        field_here: tuple[int, bool] | None = None
        if pattern.startswith("%%", index):
            literal.append("%")
            index += 2
            continue
        if pattern.startswith("{{", index) or pattern.startswith("}}", index):
            literal.append(ch)
            index += 2
            continue
        if ch == "#":
            end = index
            while end < len(pattern) and pattern[end] == "#":
                end += 1
            field_here, index = (end - index, True), end
        elif ch == "%":
            match = _PRINTF.match(pattern, index)
            if not match:
                raise InputError("", pattern, "a % that is no %d or %04d field; write %% for "
                                              "a literal %")
            _refuse_space_padding(pattern, match.group(1), match.group(2), "%0{}d")
            width = match.group(2)
            field_here = (int(width) if width else 0, True)
            index = match.end()
        elif ch == "{":
            match = _FORMAT.match(pattern, index)
            if not match:
                raise InputError("", pattern, "a brace that is no {frame} or {frame:04d} field;"
                                              " write {{ and }} for literal braces")
            _refuse_space_padding(pattern, match.group(1), match.group(2), "{{frame:0{}d}}")
            width = match.group(2)
            field_here = (int(width) if width else 0, True)
            index = match.end()
        elif ch == "}":
            raise InputError("", pattern, "a } that closes no {frame} field; write }} for a "
                                          "literal brace")
        else:
            literal.append(ch)
            index += 1
            continue
        if field is not None:
            raise InputError("", pattern, "the pattern has more than one frame-number "
                                          "placeholder (use one of ####, %04d or {frame:04d})")
        field = field_here
        pieces.append("".join(literal))
        literal = []
    pieces.append("".join(literal))
    if field is None:
        return NamePattern(pattern, "", pieces[0], width=0, zero_pad=True, has_frame=False)
    return NamePattern(pattern, pieces[0], pieces[1], width=field[0], zero_pad=field[1])


def _refuse_space_padding(pattern: str, zero: str | None, width: str | None,
                          zero_padded: str) -> None:
    if width and not zero:
        raise InputError("", pattern, f"the field pads frame numbers with spaces (frame 7 "
                                      f"would be '{' ' * (int(width) - 1)}7'), which no "
                                      f"compositor reads as a sequence; write "
                                      f"{zero_padded.format(width)} or {'#' * int(width)}")


def format_name(pattern: str, frame: int) -> str:
    """The file name of ``frame`` under ``pattern`` (``format_name("a.####.png", 7)`` is
    ``"a.0007.png"``)."""
    return parse_pattern(pattern).name(frame)


def parse_frames(spec: str, *, first: int | None = None, last: int | None = None,
                 source: str = "--frames") -> tuple[int, ...]:
    """Parse a frame selection such as ``1-48,60``.

    Args:
        spec: comma-separated whole numbers ``N`` (negative ones too) and inclusive ranges
            ``A-B`` (``A <= B``) with an optional step ``A-BxS`` (``S >= 1``; ``B`` is
            included when the steps land on it); spaces are allowed around the parts.
        first: the shot's first frame: a frame before it is an error (when given).
        last: the shot's last frame: a frame after it is an error (when given).
        source: what to name in error messages.

    Returns:
        The selected frame numbers, ascending, each once.

    Raises:
        InputError: for an empty part, something that is not a number or range, a range
            that runs backwards, a frame outside ``first``–``last``, or too many frames.
    """
    if not spec or not spec.strip():
        raise InputError(source, spec, "no frames given; write numbers and ranges such as "
                                       "1-48,60")
    frames: set[int] = set()
    for raw in spec.split(","):
        part = raw.strip()
        if not part:
            raise InputError(source, spec, "an empty entry between commas")
        match = _RANGE.fullmatch(part)
        if not match:
            raise InputError(source, part, "not a frame number or range; write numbers and "
                                           "ranges such as 1-48,60, 1-25x2 or -3--1")
        start = int(match.group(1))
        stop = int(match.group(2)) if match.group(2) is not None else start
        step = int(match.group(3)) if match.group(3) is not None else 1
        if stop < start:
            raise InputError(source, part, f"the range runs backwards ({start} > {stop})")
        if step < 1:
            raise InputError(source, part, "the step must be at least 1")
        if (stop - start) // step + 1 + len(frames) > MAX_FRAMES:
            raise InputError(source, part, f"more than {MAX_FRAMES} frames selected")
        for frame in (start, stop):
            if first is not None and last is not None and not first <= frame <= last:
                raise InputError(source, part, f"frame {frame} is outside the shot "
                                               f"({first}-{last})")
            if first is not None and frame < first:
                raise InputError(source, part, f"frame {frame} is before the shot's first "
                                               f"frame {first}")
            if last is not None and frame > last:
                raise InputError(source, part, f"frame {frame} is after the shot's last "
                                               f"frame {last}")
        frames.update(range(start, stop + 1, step))
    return tuple(sorted(frames))


def format_frames(frames: tuple[int, ...] | list[int]) -> str:
    """Frame numbers as a compact selection (``1-3,7``), the inverse of ``parse_frames``."""
    numbers = sorted(set(frames))
    parts: list[str] = []
    index = 0
    while index < len(numbers):
        end = index
        while end + 1 < len(numbers) and numbers[end + 1] == numbers[end] + 1:
            end += 1
        parts.append(str(numbers[index]) if end == index
                     else f"{numbers[index]}-{numbers[end]}")
        index = end + 1
    return ",".join(parts)


def resolve_output(pattern: str | NamePattern, frame: int, base_dir: Path, *,
                   confine: bool = False) -> Path:
    """Where ``frame`` is written: the pattern's name for it, relative to ``base_dir``
    (an absolute pattern stands on its own).

    Args:
        pattern: the name pattern (text or parsed).
        frame: the scene's frame number.
        base_dir: the folder relative names start from.
        confine: refuse a name that leaves ``base_dir``: an absolute path, a ``..`` part, or
            a folder on the way that is a symlink out of it. Use it for patterns that come
            from files (a project, a pipeline config); a pattern the user types is their own
            choice and may go anywhere.

    Returns:
        The output path. A symlink at the final name is not followed by the writers: the
        atomic rename replaces the link itself.

    Raises:
        InputError: when ``confine`` and the name leaves ``base_dir``.
    """
    parsed = pattern if isinstance(pattern, NamePattern) else parse_pattern(pattern)
    name = parsed.name(frame)
    relative = Path(name)
    if not confine:
        return relative if relative.is_absolute() else Path(base_dir) / relative
    if relative.is_absolute() or relative.drive or name.startswith(("/", "\\")):
        raise InputError("", parsed.text, "the output pattern is an absolute path; only names "
                                          "inside the output folder are allowed here")
    parts = re.split(r"[\\/]", name)
    if any(part == ".." for part in parts):
        raise InputError("", parsed.text, "the output pattern climbs out of the output folder "
                                          "with ..")
    base = Path(base_dir)
    target = base / relative
    real_base = os.path.realpath(base)
    real_parent = os.path.realpath(target.parent)
    if os.path.commonpath([real_base, real_parent]) != real_base:
        raise InputError("", parsed.text, "the output pattern leads out of the output folder "
                                          "through a symbolic link")
    return target
