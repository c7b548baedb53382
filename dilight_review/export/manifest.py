"""What made an exported sequence: a recipe per frame, kept so that a sequence never mixes.

A *recipe* is everything a frame's pixels depend on besides the engine's code: the export
settings (kind, pixel size, background, guides, depth, renderer, pass), the SHA-256 of every
key file and the project's settings and fixes. Its digest (SHA-256 of its canonical JSON)
names it. Each export writes, beside its frames, ``STEM.dilight-export.json``::

    {"format": "dilight-export", "version": 1, "pattern": "shot.####.png",
     "recipes": {DIGEST: RECIPE, ...}, "frames": {"1": DIGEST, "2": DIGEST, ...}}

and every frame carries the digest: a PNG its digest and recipe in an ``iTXt`` chunk
(:data:`PNG_TEXT_KEY`), an SVG in a closing comment, an EXR in a header attribute
(:data:`EXR_ATTRIBUTE`), so that frames written by a run that was killed before it could save
the manifest are still known. A rerun compares each frame already there with the current
recipe: equal ones are skipped, others are re-rendered only when asked (``--force``);
otherwise the export is refused in one line saying what differs.
"""

from __future__ import annotations

import hashlib
import json
import re
import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dilight_review.export.patterns import NamePattern
from dilight_review.fsutil import NAME_MAX_BYTES, atomic_write_text, sha256_of
from dilight_review.output_guard import OutputGuard
from dilight_review.scene.model import Scene
from dilight_review.scene.project import Project, project_to_dict

MANIFEST_FORMAT = "dilight-export"
MANIFEST_VERSION = 1
MANIFEST_SUFFIX = ".dilight-export.json"
#: The keyword of the PNG ``iTXt`` chunk that records a frame's recipe.
PNG_TEXT_KEY = "dilight-export"
#: Largest manifest read, in bytes (a million frames of 80 bytes each).
MAX_MANIFEST_BYTES = 80 * 1024 * 1024


@dataclass(frozen=True)
class Recipe:
    """What a frame's content depends on.

    Attributes:
        settings: the export settings, JSON values only.
        keys: ``{"frame", "file", "sha256"}`` of every key, in frame order.
        project: SHA-256 of the project's settings and fixes (what the user decided).
    """

    settings: Mapping[str, Any]
    keys: tuple[Mapping[str, Any], ...]
    project: str

    def as_dict(self) -> dict[str, Any]:
        return {"settings": dict(self.settings), "keys": [dict(key) for key in self.keys],
                "project": self.project}

    @property
    def digest(self) -> str:
        """SHA-256 of the canonical JSON of the recipe."""
        text = json.dumps(self.as_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


def key_records(scene: Scene) -> tuple[dict[str, Any], ...]:
    """Each key's frame, file and the SHA-256 of the file's bytes (of the key's own values
    when the file cannot be read)."""
    records = []
    for key in scene.keys:
        try:
            digest = sha256_of(Path(key.source))
        except OSError:
            digest = hashlib.sha256(repr(sorted(key.layers)).encode("utf-8")).hexdigest()
        records.append({"frame": key.frame, "file": key.source, "sha256": digest})
    return tuple(records)


def project_digest(project: Project) -> str:
    """SHA-256 of the project's thresholds, easing, fixes and frame rate (not its key list,
    hashed separately, nor the reviewer's key bindings)."""
    document = project_to_dict(project)
    for name in ("keys", "keymap"):
        document.pop(name, None)
    text = json.dumps(document, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def manifest_path(pattern: NamePattern, first_path: Path) -> Path:
    """Where a sequence's manifest lives: beside its first frame, named after its stem.

    A stem too long for a file name once the suffix is added is cut, and a digest of the
    whole stem keeps sequences that share the cut part apart."""
    name = f"{pattern.stem}{MANIFEST_SUFFIX}"
    if len(name.encode("utf-8")) > NAME_MAX_BYTES:
        digest = hashlib.sha256(pattern.stem.encode("utf-8", "surrogatepass")).hexdigest()[:12]
        room = NAME_MAX_BYTES - len(MANIFEST_SUFFIX.encode("utf-8")) - len(digest) - 1
        cut = pattern.stem.encode("utf-8")[:room].decode("utf-8", "ignore")
        name = f"{cut}-{digest}{MANIFEST_SUFFIX}"
    return Path(first_path).parent / name


@dataclass
class Manifest:
    """A sequence's manifest: the recipes used and each frame's recipe digest."""

    pattern: str
    recipes: dict[str, dict[str, Any]]
    frames: dict[int, str]

    def record(self, recipe: Recipe, frames: Sequence[int]) -> None:
        self.recipes[recipe.digest] = recipe.as_dict()
        for frame in frames:
            self.frames[int(frame)] = recipe.digest
        used = set(self.frames.values())
        self.recipes = {digest: value for digest, value in self.recipes.items()
                        if digest in used}

    def to_text(self) -> str:
        return json.dumps({
            "format": MANIFEST_FORMAT, "version": MANIFEST_VERSION, "pattern": self.pattern,
            "recipes": self.recipes,
            "frames": {str(frame): self.frames[frame] for frame in sorted(self.frames)},
        }, indent=1, sort_keys=True) + "\n"


def read_manifest(path: Path, pattern: str) -> Manifest:
    """The manifest at ``path``; an empty one when there is none or it cannot be read (its
    frames then count as unrecorded, which refuses a rerun unless forced)."""
    try:
        if path.stat().st_size > MAX_MANIFEST_BYTES:
            return Manifest(pattern, {}, {})
        document = json.loads(path.read_text(encoding="utf-8"))
        frames = {int(frame): str(digest) for frame, digest in document["frames"].items()}
        recipes = {str(digest): dict(value) for digest, value in document["recipes"].items()}
        if document.get("format") != MANIFEST_FORMAT:
            return Manifest(pattern, {}, {})
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return Manifest(pattern, {}, {})
    return Manifest(pattern, recipes, frames)


def write_manifest(path: Path, manifest: Manifest, guard: OutputGuard | None = None) -> None:
    atomic_write_text(path, manifest.to_text(), guard=guard, option="manifest")


def png_text(recipe: Recipe, frame: int) -> dict[str, str]:
    """The ``iTXt`` text of a PNG frame: its frame number, recipe digest and recipe."""
    return {PNG_TEXT_KEY: json.dumps({"frame": frame, "digest": recipe.digest,
                                      **recipe.as_dict()}, sort_keys=True,
                                     separators=(",", ":"))}


SVG_COMMENT_RE = re.compile(rb"<!-- " + PNG_TEXT_KEY.encode() + rb" frame=(-?\d+) "
                            rb"digest=([0-9a-f]{64}) -->\s*$")
#: The EXR header attribute (a string) that records a frame's recipe digest.
EXR_ATTRIBUTE = "dilightExportDigest"


def svg_comment(recipe: Recipe, frame: int) -> str:
    """The comment that ends an SVG frame, recording its recipe digest (the recipe itself
    is in the manifest; a comment cannot hold every file name safely)."""
    return f"<!-- {PNG_TEXT_KEY} frame={int(frame)} digest={recipe.digest} -->\n"


def recorded_digest(path: Path) -> str | None:
    """The recipe digest a frame file records about itself (PNG chunk, SVG comment or EXR
    header attribute); ``None`` when it records none."""
    suffix = Path(path).suffix.lower()
    if suffix == ".png":
        return png_recipe_digest(path)
    if suffix == ".svg":
        try:
            with open(path, "rb") as handle:
                handle.seek(max(0, Path(path).stat().st_size - 512))
                match = SVG_COMMENT_RE.search(handle.read())
        except OSError:
            return None
        return match.group(2).decode() if match else None
    if suffix == ".exr":
        try:
            import OpenEXR

            with OpenEXR.File(str(path), header_only=True) as image:
                value = image.header().get(EXR_ATTRIBUTE)
        except Exception:  # OpenEXR raises its own types for unreadable files
            return None
        return str(value) if value else None
    return None


def png_recipe_digest(path: Path) -> str | None:
    """The recipe digest a PNG frame records, ``None`` when it records none or is no PNG."""
    try:
        with open(path, "rb") as handle:
            data = handle.read(8)
            if data != b"\x89PNG\r\n\x1a\n":
                return None
            while True:
                header = handle.read(8)
                if len(header) < 8:
                    return None
                length, kind = struct.unpack(">I4s", header)
                if kind in (b"IDAT", b"IEND"):
                    return None
                payload = handle.read(length)
                handle.read(4)
                if kind == b"iTXt":
                    keyword, _, rest = payload.partition(b"\0")
                    if keyword.decode("latin-1") != PNG_TEXT_KEY or len(rest) < 2:
                        continue
                    compressed = rest[0] == 1
                    _language, _, rest = rest[2:].partition(b"\0")
                    _translated, _, text = rest.partition(b"\0")
                    if compressed:
                        text = zlib.decompress(text)
                    digest = json.loads(text.decode("utf-8")).get("digest")
                    return str(digest) if digest else None
    except (OSError, ValueError, zlib.error, struct.error):
        return None


def differences(old: Mapping[str, Any] | None, new: Recipe) -> str:
    """What changed between a recorded recipe and the current one, in a few words."""
    if old is None:
        return "by an export that recorded no settings"
    parts = []
    old_settings = dict(old.get("settings", {}))
    for name, value in new.settings.items():
        if old_settings.get(name) != value:
            parts.append(f"{name} {_shown(old_settings.get(name))} → {_shown(value)}")
    old_keys = {str(key.get("file")): key.get("sha256") for key in old.get("keys", [])}
    for key in new.keys:
        if old_keys.get(str(key["file"])) != key["sha256"]:
            parts.append(f"key {key['file']} changed")
    if old.get("project") != new.project:
        parts.append("the project's settings or fixes changed")
    return "with other settings (" + "; ".join(parts[:4]) + ")" if parts else \
        "with other settings"


def _shown(value: Any) -> str:
    if isinstance(value, list) and len(value) == 2 and all(isinstance(v, int) for v in value):
        return f"{value[0]}×{value[1]}"
    return json.dumps(value)
