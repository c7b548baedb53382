"""No output may replace a file the shot was read from.

Every writer (frames, timesheets, contact sheets, previews, light tables, JSON scenes,
project files) checks its target against an :class:`OutputGuard` before it writes: the
target is refused when it is one of the shot's inputs (a key file, the project, a JSON scene
named on the command line) under any name. Two names are the same file when they resolve to
the same path (symbolic links followed, ``..`` removed) or when they are the same inode on
the same device (hard links, bind mounts, a case-insensitive file system).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from dilight_review.errors import InputError


@dataclass(frozen=True)
class _Identity:
    """Where a name leads: its resolved path, and its ``(st_dev, st_ino)`` when it exists."""

    real: str
    inode: tuple[int, int] | None


def _identity(path: Path | str) -> _Identity | None:
    """The identity of ``path``, or ``None`` when the name cannot be resolved at all."""
    try:
        real = os.path.realpath(path)
    except (OSError, ValueError):
        return None
    try:
        info = os.stat(path)
    except (OSError, ValueError):
        return _Identity(real, None)
    return _Identity(real, (info.st_dev, info.st_ino))


class OutputGuard:
    """The inputs of a shot, and the check that no output replaces one of them.

    Args:
        inputs: every file the shot was read from (missing files are protected by name).
    """

    def __init__(self, inputs: Iterable[Path | str] = ()) -> None:
        self._reals: set[str] = set()
        self._inodes: set[tuple[int, int]] = set()
        for path in inputs:
            if not str(path):
                continue
            found = _identity(path)
            if found is None:
                continue
            self._reals.add(found.real)
            if found.inode is not None:
                self._inodes.add(found.inode)

    @classmethod
    def for_shot(cls, scene: object = None, project_keys: Iterable[Path | str] = (),
                 project_path: Path | None = None,
                 given: Iterable[Path | str] = ()) -> OutputGuard:
        """The guard of a shot: each key's source file, the project file and the key files
        it lists, and the files named on the command line (a JSON scene among them).

        Args:
            scene: the loaded :class:`~dilight_review.scene.model.Scene` (its keys'
                ``source`` files), or ``None``.
            project_keys: the key files the project lists (``scene.project.key_paths``).
            project_path: where the project file is, or ``None``.
            given: the paths the user named as inputs.
        """
        inputs: list[Path | str] = list(given)
        for key in getattr(scene, "keys", None) or ():
            source = getattr(key, "source", "")
            if source:
                inputs.append(source)
        if project_path is not None:
            inputs.append(project_path)
        inputs += project_keys
        return cls(inputs)

    def joined(self, other: OutputGuard | None) -> OutputGuard:
        """A guard protecting the inputs of both guards."""
        merged = OutputGuard()
        merged._reals = self._reals | (other._reals if other is not None else set())
        merged._inodes = self._inodes | (other._inodes if other is not None else set())
        return merged

    def is_input(self, output: Path | str) -> bool:
        """Whether writing ``output`` would replace (or write through a link into) an
        input."""
        found = _identity(output)
        if found is None:
            return False
        if found.real in self._reals:
            return True
        return found.inode is not None and found.inode in self._inodes

    def check(self, output: Path | str, option: str = "") -> None:
        """Refuse ``output`` when it is an input of the shot.

        Raises:
            InputError: naming the output and the option that gave it.
        """
        if self.is_input(output):
            raise InputError(output, option, "this is an input of the shot (a key file, the "
                                             "project or a scene it reads); input files are "
                                             "never written")

    def check_all(self, outputs: Iterable[Path | str], option: str = "") -> None:
        """:meth:`check` for each output."""
        for output in outputs:
            self.check(output, option)
