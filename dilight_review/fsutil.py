"""Writing files so that a crash never leaves a half-written one under its final name."""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import stat
import tempfile
from pathlib import Path

from dilight_review.errors import InputError
from dilight_review.output_guard import OutputGuard


def _process_umask() -> int:
    """The process's umask, read without changing it where the system allows."""
    with contextlib.suppress(OSError, ValueError), open("/proc/self/status",
                                                         encoding="ascii") as status:
        for line in status:
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _mode_for(path: Path) -> int:
    """Permission bits for a new version of ``path``: the old file's when there is one (not
    through a symlink), else what ``open`` would give a new file under the umask."""
    with contextlib.suppress(OSError):
        existing = os.lstat(path)
        if stat.S_ISREG(existing.st_mode):
            return stat.S_IMODE(existing.st_mode)
    return 0o666 & ~_process_umask()


#: Longest file name most file systems allow, in bytes (``NAME_MAX``).
NAME_MAX_BYTES = 255
#: What ``mkstemp`` adds to the prefix: eight random characters.
_RANDOM_PART = 8
_TEMPORARY_SUFFIX = ".tmp"
_LONE_SURROGATE = re.compile("[\ud800-\udfff]")


def temporary_prefix(name: str) -> str:
    """``.NAME.`` for the temporary file of ``name``, the name shortened (by whole
    characters) so that ``.NAME.XXXXXXXX.tmp`` stays within :data:`NAME_MAX_BYTES`."""
    room = NAME_MAX_BYTES - 2 - _RANDOM_PART - len(_TEMPORARY_SUFFIX)
    while len(os.fsencode(name)) > room:
        name = name[:-1]
    return f".{name}."


def make_folder(folder: Path, output: Path) -> None:
    """Create ``folder`` (and its parents) for ``output`` when it is missing.

    Raises:
        InputError: naming ``output`` when the folder cannot be made (a file in the way, no
            permission).
    """
    if folder.is_dir():
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InputError(output, "", f"cannot make the folder {folder}: "
                                     f"{error.strerror or error}") from None


def atomic_write_bytes(path: Path, data: bytes, *, guard: OutputGuard | None = None,
                       option: str = "") -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, fsync, rename.

    Readers see either the old file or the new one, never a mix. A symlink at ``path`` is
    replaced by a regular file rather than followed. The file gets the permissions of the
    file it replaces, or those the umask gives a new file. A missing folder is made.

    Args:
        guard: the shot's inputs; ``path`` is refused when it is one of them.
        option: the option that named ``path``, for messages.

    Raises:
        InputError: naming ``path`` when it is an input of the shot, a folder, or its folder
            cannot be made or written.
        OSError: naming ``path`` when the system refuses the write (a full disk).
    """
    path = Path(path)
    if guard is not None:
        guard.check(path, option)
    if path.is_dir() and not path.is_symlink():
        raise InputError(path, option, "a folder has this name; name a file")
    folder = path.parent if str(path.parent) else Path(".")
    make_folder(folder, path)
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=temporary_prefix(path.name),
                                                 suffix=_TEMPORARY_SUFFIX, dir=folder)
    except (FileNotFoundError, NotADirectoryError):
        raise InputError(path, option, f"cannot write here: the folder {folder} does not "
                                       "exist") from None
    except OSError as error:
        raise InputError(path, option, f"cannot write here: {error.strerror or error}"
                         ) from None
    try:
        with os.fdopen(descriptor, "wb") as handle:
            os.fchmod(handle.fileno(), _mode_for(path))
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except BaseException as error:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        if isinstance(error, OSError):
            raise OSError(error.errno, error.strerror or str(error), str(path)) from None
        raise
    with contextlib.suppress(OSError):
        directory = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(directory)
        finally:
            os.close(directory)


def utf8_bytes(text: str) -> bytes:
    """``text`` as UTF-8. A lone surrogate (a JSON file may hold ``"\\ud800"``), which UTF-8
    cannot encode, becomes U+FFFD; JSON writers escape them as ``\\uXXXX`` before this, so
    their strings stay exact."""
    try:
        return text.encode("utf-8")
    except UnicodeEncodeError:
        return _LONE_SURROGATE.sub("\ufffd", text).encode("utf-8")


def atomic_write_text(path: Path, text: str, *, guard: OutputGuard | None = None,
                      option: str = "") -> None:
    """``atomic_write_bytes`` of :func:`utf8_bytes` (options as there)."""
    atomic_write_bytes(path, utf8_bytes(text), guard=guard, option=option)


def sha256_of(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
