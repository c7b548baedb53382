"""Memory and time of ``dilight match`` on a long shot: many curves, many keys.

Builds a generated scene (default 10,000 curves per key in 10 layers, 50 keys), writes each
key as a JSON scene file of its own (as drawings come, one file per key), then runs ``dilight
match --format json`` on them under ``/usr/bin/time -v`` and prints the peak resident memory
and the wall time. ``match`` computes and prints one key pair
at a time and drops it, so memory holds the scene and one span, not the whole shot.

    python -m benchmarks.long_shot [--curves 10000] [--keys 50] [--layers 10] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from benchmarks.scenes import generate_scene
from dilight_review.scene.io import write_scene_json

REPO = Path(__file__).resolve().parents[1]


def measure(key_files: list[Path]) -> dict[str, float]:
    """Peak resident memory (MiB) and wall time (s) of ``dilight match --format json``."""
    environment = {**os.environ, "PYTHONPATH": str(REPO)}
    command = ["/usr/bin/time", "-v", sys.executable, "-m", "dilight_review.cli", "match",
               "--format", "json", *map(str, key_files)]
    started = time.perf_counter()
    done = subprocess.run(command, env=environment, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True, check=False)
    wall = time.perf_counter() - started
    peak = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    if done.returncode != 0 or peak is None:
        raise SystemExit(f"match failed (status {done.returncode}):\n{done.stderr[-2000:]}")
    return {"peak_mib": int(peak.group(1)) / 1024, "wall_s": wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--curves", type=int, default=10_000, help="curves per key")
    parser.add_argument("--keys", type=int, default=50)
    parser.add_argument("--layers", type=int, default=10)
    parser.add_argument("--keep", type=Path, help="write the scene here and keep it")
    arguments = parser.parse_args()
    folder = arguments.keep or Path(tempfile.mkdtemp(prefix="dilight-long-shot-"))
    folder.mkdir(parents=True, exist_ok=True)
    key_files = [folder / f"long.{number:04d}.json" for number in range(arguments.keys)]
    if not all(path.exists() for path in key_files):
        started = time.perf_counter()
        scene, _ = generate_scene(arguments.layers, 4, arguments.curves // arguments.layers,
                                  arguments.keys, 3)
        for key, path in zip(scene.keys, key_files, strict=True):
            write_scene_json(replace(scene, keys=(key,)), path)
        size = sum(path.stat().st_size for path in key_files)
        print(f"scene: {arguments.curves:,} curves x {arguments.keys} keys in "
              f"{arguments.layers} layers, {size / 2**20:.0f} MiB of JSON, made in "
              f"{time.perf_counter() - started:.0f} s")
    figures = measure(key_files)
    print(f"dilight match --format json: peak RSS {figures['peak_mib']:.0f} MiB, "
          f"wall {figures['wall_s']:.0f} s (load average {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
