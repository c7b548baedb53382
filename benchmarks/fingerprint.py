"""A fingerprint of the engine's results, to show that a change of code left them unchanged.

    python -m benchmarks.fingerprint --save before.npz > before.txt
    python -m benchmarks.fingerprint --compare before.npz > after.txt

For every bundled sample, every row of the paper's Table 1 (``benchmarks.run.table_scene``)
and a few generated scenes of ``benchmarks.scenes`` (broad and extreme motion, a layer on the
sparse path), every key pair is corresponded and every frame built. Printed per scene and
layer: the guideline and final-art matches (ids; a digest of the sorted list and its size),
the threshold, and per scene a digest of the frames' coordinates rounded to 1e-6 canvas
units. ``--save`` keeps the matches and every drawable's points; ``--compare`` reads such a
file and prints, per scene, whether the matches are identical and the largest deviation of
any point of any frame (canvas units), with the drawable it is in.

Not part of the test run.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from benchmarks.run import TABLE_1, table_scene
from benchmarks.scenes import generate_scene
from dilight_review import api
from dilight_review.scene.model import Scene
from dilight_review.scene.project import Project

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def scenes() -> list[tuple[str, Scene]]:
    """Every scene fingerprinted, by name."""
    named: list[tuple[str, Scene]] = []
    for folder in sorted(SAMPLES.iterdir()):
        paths = sorted(folder.glob("*.svg"))
        if folder.is_dir() and paths:
            named.append((f"sample {folder.name}", api.load(paths).scene))
    for row in TABLE_1:
        named.append((f"table {row.name}", table_scene(row)[0]))
    for seed in range(3):
        named.append((f"broad seed {seed}", generate_scene(
            4, 6, 60, 3, 4, rotation_deg=45.0 + 22.5 * seed, warp=0.1, extra_fraction=0.08,
            seed=1000 + seed)[0]))
        named.append((f"extreme seed {seed}", generate_scene(
            4, 6, 60, 3, 4, rotation_deg=120.0 + 30.0 * seed, warp=0.2, extra_fraction=0.08,
            seed=1000 + seed)[0]))
    named.append(("large 1500", generate_scene(1, 12, 1500, 2, 4, rotation_deg=60.0, warp=0.1,
                                               extra_fraction=0.05, seed=7)[0]))
    return named


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def fingerprint(name: str, scene: Scene) -> tuple[list[str], dict[str, object]]:
    """Printed lines and saved arrays of one scene."""
    project = Project()
    pairs = api.correspond(scene, project)
    frames = api.inbetween(scene, project, pairs)
    lines: list[str] = []
    saved: dict[str, object] = {}
    for pair in pairs:
        for path, layer in sorted(pair.layers.items()):
            art = sorted(f"{m.a}>{m.b}{'~' if m.reversed else ''}" for m in layer.matches)
            guides = sorted(f"{m.a}>{m.b}{'~' if m.reversed else ''}" for m in layer.guides)
            lines.append(f"  {pair.key_i}-{pair.key_j} {path}: art {len(art)} "
                         f"{_digest(' '.join(art))} guides {len(guides)} "
                         f"{_digest(' '.join(guides))}"
                         f" threshold {layer.threshold:.6g}")
            saved[f"{name}|match|{pair.key_i}-{pair.key_j}|{path}"] = np.array(
                [*art, "|", *guides])
    rounded = hashlib.sha256()
    for frame in frames:
        for index, drawable in enumerate(frame.drawables):
            for part, points in enumerate(drawable.paths):
                label = (f"{name}|points|{frame.number}|{index}|{drawable.layer}|"
                         f"{drawable.source_a}>{drawable.source_b}|{part}")
                saved[label] = np.asarray(points, dtype=np.float64)
                rounded.update(np.round(np.asarray(points, dtype=np.float64), 6).tobytes())
    lines.append(f"  frames {len(frames)} drawables {sum(len(f.drawables) for f in frames)}"
                 f" coordinates {rounded.hexdigest()[:16]}")
    return lines, saved


def compare(name: str, saved: dict[str, object], before: dict[str, np.ndarray]) -> str:
    """One line: matches identical or not, and the largest point deviation."""
    ours = {key for key in saved if key.startswith(f"{name}|")}
    theirs = {key for key in before if key.startswith(f"{name}|")}
    match_keys = {key for key in ours | theirs if "|match|" in key}
    differing = [key for key in sorted(match_keys)
                 if key not in ours or key not in theirs
                 or list(np.asarray(saved[key])) != list(before[key])]
    worst, where = 0.0, ""
    missing = 0
    for key in sorted((ours | theirs) - match_keys):
        if key not in ours or key not in theirs:
            missing += 1
            continue
        a, b = np.asarray(saved[key]), before[key]
        if a.shape != b.shape:
            missing += 1
            continue
        deviation = float(np.max(np.abs(a - b))) if a.size else 0.0
        if deviation > worst:
            worst, where = deviation, key.split("|", 2)[2]
    verdict = "matches identical" if not differing else f"MATCHES DIFFER in {differing}"
    shapes = f", {missing} drawables missing or reshaped" if missing else ""
    return f"  {verdict}; max point deviation {worst:.3g}{shapes}" + (
        f" (at {where})" if worst else "")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.fingerprint",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--save", type=Path, help="write matches and points to this .npz")
    parser.add_argument("--compare", type=Path, help="compare with a file --save wrote")
    arguments = parser.parse_args(argv)
    before = dict(np.load(arguments.compare)) if arguments.compare else None
    everything: dict[str, object] = {}
    for name, scene in scenes():
        lines, saved = fingerprint(name, scene)
        print(name)
        print("\n".join(lines))
        if before is not None:
            print(compare(name, saved, before))
        everything.update(saved)
        sys.stdout.flush()
    if arguments.save:
        np.savez_compressed(arguments.save, **everything)  # type: ignore[arg-type]
    return 0


if __name__ == "__main__":
    sys.exit(main())
