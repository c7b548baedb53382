"""``dilight review``: open the terminal reviewer on a project, on key files, or on a sample."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import click

from dilight_review.commands import refuse_folders, say
from dilight_review.errors import InputError
from dilight_review.export.sequence import DEFAULT_MAX_FRAMES
from dilight_review.fsutil import atomic_write_bytes
from dilight_review.scene.model import Scene
from dilight_review.workspace import DEFAULT_SAMPLE, sample_resources

DATA_FOLDER_NAME = "dilight-review"


def data_home(environ: Mapping[str, str] | None = None) -> Path:
    """``$XDG_DATA_HOME`` (an absolute path), else ``~/.local/share``."""
    environ = os.environ if environ is None else environ
    base = environ.get("XDG_DATA_HOME") or ""
    return Path(base) if base and Path(base).is_absolute() else Path.home() / ".local" / "share"


def sample_working_copy(name: str = DEFAULT_SAMPLE,
                        environ: Mapping[str, str] | None = None) -> tuple[list[Path], bool]:
    """The key files of a working copy of a bundled sample, made on first use.

    The copy lives in ``$XDG_DATA_HOME/dilight-review/samples/<name>/``, so edits never touch
    the bundled files; files already there are kept (the user's project with them).

    Returns:
        The copied key files in name order, and whether the copy was made now.

    Raises:
        InputError: when no bundled sample has that name, or the copy cannot be made.
    """
    bundled = sample_resources(name)
    folder = data_home(environ) / DATA_FOLDER_NAME / "samples" / name
    made = not folder.is_dir()
    copies = []
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for resource in bundled:
            target = folder / resource.name
            if not target.exists():
                atomic_write_bytes(target, resource.read_bytes())
            copies.append(target)
    except OSError as error:
        raise InputError(folder, "", f"cannot make a working copy of the sample: "
                                     f"{error.strerror or error}") from None
    return copies, made


def check_span_lengths(scene: Scene, limit: int, source: object) -> None:
    """Refuse a shot with a span (key to key, both included) longer than ``limit`` frames:
    the reviewer plays a span's frames, and a date read as a frame number (keys at 1 and
    20240105) would make millions.

    Raises:
        InputError: naming the span and the limit.
    """
    for key_i, key_j in scene.pairs:
        first, last = scene.keys[key_i].frame, scene.keys[key_j].frame
        if last - first + 1 > limit:
            raise InputError(source, f"keys {first} -> {last}",
                             f"the span runs {last - first + 1:,} frames, more than the limit "
                             f"of {limit:,}; raise it with --max-frames")


@click.command("review")
@click.argument("paths", nargs=-1, type=click.Path(path_type=Path))
@click.option("--sample", "sample", default=DEFAULT_SAMPLE, show_default=True,
              help="Bundled sample to open when no file is named.")
@click.option("--max-frames", type=click.IntRange(min=1), default=DEFAULT_MAX_FRAMES,
              show_default=True, help="refuse a span of more frames than this")
def review_command(paths: tuple[Path, ...], sample: str, max_frames: int) -> None:
    """Review and fix the stroke matches of a shot in the terminal.

    PATHS is a project file (NAME.dilight.json) or key files; key files alone get a
    NAME.dilight.json beside them. With no PATHS a working copy of a bundled sample opens.
    Every edit is saved at once; q quits.
    """
    from dilight_review.session import Session
    from dilight_review.tui.app import make_app

    if not paths:
        files, made = sample_working_copy(sample)
        folder = files[0].parent
        say(f"{'copied' if made else 'using'} the {sample} sample in {folder}")
        paths = tuple(files)
    refuse_folders(paths)
    session = Session.open(list(paths), create_project=True)
    check_span_lengths(session.scene, max_frames, session.project_path or paths[0])
    for line in session.messages:
        say(line)
    make_app(session).run()
