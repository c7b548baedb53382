"""Opening a shot from what a user names on the command line: a project file or key files.

Every front end (the CLI commands, the reviewer, pipelines) opens shots through ``open_shot``
so that they all read the same files the same way.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene
from dilight_review.scene.model import Scene
from dilight_review.scene.project import (
    PROJECT_SUFFIX,
    Project,
    check_project,
    default_project_path,
    key_paths,
    project_for_keys,
    read_project,
    save_project,
)

#: The bundled sample scenes, installed inside the package: a folder of key files per sample.
SAMPLES_FOLDER: Traversable = resources.files("dilight_review") / "samples"
DEFAULT_SAMPLE = "limb-swing"


@dataclass
class Shot:
    """A scene and the project that goes with it.

    Attributes:
        scene: the key frames as loaded.
        project: the user's settings and fixes (a fresh one for bare key files).
        project_path: where the project lives on disk, or ``None`` when it was not saved.
        messages: warnings for the user (changed key files, fixes that no longer apply,
            a project created), one line each.
    """

    scene: Scene
    project: Project
    project_path: Path | None
    messages: list[str] = field(default_factory=list)

    def input_paths(self) -> set[Path]:
        """Every file the shot was read from (key files and project), resolved."""
        paths = {Path(key.source).resolve() for key in self.scene.keys if key.source}
        if self.project_path is not None:
            paths.add(Path(self.project_path).resolve())
        return paths

    def refuse_overwrite(self, outputs: Iterable[Path], option: str = "") -> None:
        """Refuse outputs that would replace a file the shot was read from.

        Raises:
            InputError: naming the output and the option that gave it.
        """
        inputs = self.input_paths()
        for output in outputs:
            if Path(output).resolve() in inputs:
                raise InputError(output, option, "this is an input of the shot; input files "
                                                 "are never written")


def is_project_path(path: Path) -> bool:
    """True when the path names a project file (``NAME.dilight.json``)."""
    return str(path).endswith(PROJECT_SUFFIX)


def open_shot(paths: Sequence[Path], *, create_project: bool = False,
              canvas: tuple[float, float] | None = None) -> Shot:
    """Open a project file, or key files (SVG or JSON scenes).

    Args:
        paths: one project file, or one or more key files in any order.
        create_project: for key files, write ``NAME.dilight.json`` beside the first one (or
            reuse the one already there when it lists the same files) and say so.
        canvas: the canvas size to use instead of the keys' (``--canvas``).

    Raises:
        InputError: when a file is missing or not a valid key or project file.
    """
    paths = [Path(path) for path in paths]
    if not paths:
        raise InputError("", "", "name a project file or at least one key file")
    projects = [path for path in paths if is_project_path(path)]
    if projects:
        if len(paths) != 1:
            raise InputError(projects[0], "", "a project file is opened on its own, without "
                                              "key files beside it on the command line")
        return _open_project(projects[0], canvas)
    for path in paths:
        if not path.is_file():
            raise InputError(path, "", "no such file")
    scene = load_scene(paths, canvas=canvas)
    if not create_project:
        return Shot(scene, Project(), None)
    project_path = default_project_path(paths)
    if project_path.exists():
        existing = _open_project(project_path, canvas)
        wanted = {path.resolve() for path in paths}
        if {path.resolve() for path in key_paths(existing.project, project_path)} == wanted:
            existing.messages.insert(0, f"opened the existing project {project_path}")
            return existing
        raise InputError(project_path, "", "a project for other key files is already here; "
                                           "open it, or move it away to start a new one")
    project = new_project(paths, project_path, scene)
    save_project(project, project_path)
    return Shot(scene, project, project_path, [f"created the project {project_path}"])


def _open_project(project_path: Path, canvas: tuple[float, float] | None = None) -> Shot:
    if not project_path.is_file():
        raise InputError(project_path, "", "no such file")
    if project_path.is_symlink():
        # saves go to the file the link names, so the link and the key paths stay valid
        project_path = project_path.resolve()
    project = read_project(project_path)
    if not project.keys:
        raise InputError(project_path, "keys", "the project lists no key files")
    files = key_paths(project, project_path)
    for index, path in enumerate(files):
        if not path.is_file():
            raise InputError(project_path, f"keys[{index}].path",
                             f"the key file {project.keys[index].path} is missing")
    frames = [key.frame for key in project.keys if key.frame is not None]
    scene = load_scene(files, frames=frames if len(frames) == len(files) else None,
                       fps=project.fps, canvas=canvas)
    report = check_project(project, project_path, scene)
    return Shot(scene, project, project_path, report.messages(project_path))


def new_project(paths: Sequence[Path], project_path: Path, scene: Scene) -> Project:
    """A project over key files already loaded as ``scene``: their paths relative to
    ``project_path``, their checksums and frame numbers, in frame order."""
    project = project_for_keys(paths, project_path)
    by_source = {Path(key.source).resolve(): key.frame for key in scene.keys}
    keys = sorted(
        (replace(entry, frame=by_source.get(Path(path).resolve()))
         for entry, path in zip(project.keys, paths, strict=True)),
        key=lambda entry: (entry.frame is None, entry.frame or 0),
    )
    return replace(project, keys=tuple(keys))


def _key_resources(folder: Traversable) -> list[Traversable]:
    """The ``*.svg`` files of a bundled sample folder, in name order."""
    if not folder.is_dir():
        return []
    return sorted((entry for entry in folder.iterdir()
                   if entry.is_file() and entry.name.endswith(".svg")),
                  key=lambda entry: entry.name)


def sample_folders() -> list[Traversable]:
    """The bundled sample scenes, each a folder of ``NAME.####.svg`` key files, in name order."""
    if not SAMPLES_FOLDER.is_dir():
        return []
    return sorted((folder for folder in SAMPLES_FOLDER.iterdir() if _key_resources(folder)),
                  key=lambda folder: folder.name)


def sample_resources(name: str = DEFAULT_SAMPLE) -> list[Traversable]:
    """The key files of a bundled sample as package resources, in name order (read them with
    ``read_bytes``; they may not be files on disk).

    Raises:
        InputError: when no bundled sample has that name.
    """
    files = _key_resources(SAMPLES_FOLDER / name) if name and "/" not in name else []
    if not files:
        known = ", ".join(folder.name for folder in sample_folders()) or "none"
        raise InputError("--sample", name, f"no bundled sample of that name (bundled: {known})")
    return files


def sample_key_files(name: str = DEFAULT_SAMPLE) -> list[Path]:
    """The key files of a bundled sample where they are installed, in name order. They are
    read, never written: the reviewer works on a copy.

    Raises:
        InputError: when no bundled sample has that name, or the package is installed in an
            archive rather than as files.
    """
    files = sample_resources(name)
    if not all(isinstance(entry, Path) for entry in files):
        raise InputError("--sample", name, "the bundled samples are inside an archive here, "
                                           "not files; `dilight review --sample NAME` opens "
                                           "a copy")
    return [Path(str(entry)) for entry in files]
