"""The benchmark figures in one run: the paper's Table 1, interactivity, scale and export.

Run from the repository root::

    python -m benchmarks.run            # a table per section
    python -m benchmarks.run --json     # the same figures as one JSON document
    python -m benchmarks.run --quick    # fewer repeats, no export section
    python -m benchmarks.run --quick --scale-sizes 3000 10000   # the scale section alone

What is measured (``benchmarks/README.md`` explains each figure):

1. **Table 1.** For each row of the paper's Table 1 a generated scene with its counts
   (:func:`table_scene`), and the time to compute all its inbetweens in this process:
   every key pair corresponded (``correspond_pair``) and every frame built
   (``scene_frames``), split by stage. Warm: one untimed run first; every timed run
   prepares every layer again (no cache of prepared layers is passed), so each run does all
   the work.
   Median of ``--repeat`` runs, beside the paper's time.
2. **Interactivity.** Re-solving a 100-curve layer after a threshold change (on its
   prepared layer, and through the session as the reviewer does), and recomputing a span's
   frames after a fix (through the session).
3. **Scale.** One layer with 1,000, 3,000 and 10,000 curves per key, each size in a fresh
   subprocess: correspondence and the inbetweens of one span (8 frames), time, peak
   resident memory and peak traced allocations, and the growth exponent between sizes.
4. **Export.** ``benchmarks.export``'s 1920×1080 PNG figures (1 and 2 jobs, and the bare
   skia loop) on the same frames in the same run.
5. **Machine.** CPU, cores, load average before and after, Python and library versions.

Not part of the test run: nothing here asserts anything.
"""

from __future__ import annotations

import argparse
import gc
import itertools
import json
import math
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numba
import numpy as np
import scipy

from benchmarks.scenes import GroundTruth, generate_scene
from dilight_review.engine import correspond
from dilight_review.engine.inbetween import scene_frames, span_frames
from dilight_review.engine.prepared import DENSE_LIMIT, PreparedLayers
from dilight_review.engine.types import PairCorrespondence
from dilight_review.scene.model import Key, Layer, LayerKey, Scene
from dilight_review.scene.project import Project
from dilight_review.session import Session

#: Stages reported for Table 1, in order (names of the engines' ``timings`` keys).
STAGES = (correspond.STAGE_GUIDES, correspond.STAGE_WARP, correspond.STAGE_ART,
          "equalisation", "interpolation")

#: The goals the figures are read against.
GOAL_TABLE_RATIO = 0.25
GOAL_RESOLVE_MS = 30.0
GOAL_SCALE_SECONDS = 5.0
GOAL_SCALE_MB = 1024.0

SCALE_SIZES = (1000, 3000, 10000)
SCALE_GUIDES = 12
SCALE_INBETWEENS = 8


@dataclass(frozen=True)
class TableRow:
    """One row of the paper's Table 1 (counts per key frame, summed over layers)."""

    name: str
    layers: int
    guides: int
    curves: int
    keys: int
    inbetweens: int
    paper_ms: float


#: The paper's Table 1: layers, guidelines, curves and regions, key frames, inbetweens of
#: the whole shot, total time to generate all inbetweens (ms).
TABLE_1 = (
    TableRow("Tenzin", 7, 12, 127, 3, 48, 320),
    TableRow("Horse", 3, 18, 50, 9, 40, 189),
    TableRow("Diogo Viegas", 7, 32, 56, 4, 30, 125),
    TableRow("Leandro Araujo", 28, 51, 291, 2, 37, 404),
    TableRow("Edward", 17, 46, 281, 3, 65, 858),
    TableRow("Sneaking man", 5, 22, 56, 3, 78, 193),
    TableRow("Woman", 6, 14, 58, 8, 35, 282),
    TableRow("Screaming", 5, 7, 38, 8, 70, 224),
)


def spread(total: int, parts: int) -> list[int]:
    """``total`` split into ``parts`` whole shares as equal as can be, larger ones first."""
    base, extra = divmod(total, parts)
    return [base + (1 if k < extra else 0) for k in range(parts)]


def table_scene(row: TableRow, seed: int = 0) -> tuple[Scene, GroundTruth]:
    """A generated scene with a Table 1 row's counts, and its ground truth.

    The row's guidelines and curves per key are spread over its layers as evenly as whole
    numbers allow (:func:`spread`; a layer left with fewer than two guidelines has its final
    art stand in for them, as the engine does for any such layer); its inbetweens likewise
    over the key pairs. Each layer is one generated body part (``generate_scene`` with one
    layer, its own seed), placed on the canvas on its own; the generator draws no regions,
    so the row's "curves and regions" are all curves.
    """
    guides = spread(row.guides, row.layers)
    curves = spread(row.curves, row.layers)
    gaps = spread(row.inbetweens, row.keys - 1)
    frames = [1]
    for gap in gaps:
        frames.append(frames[-1] + gap + 1)
    contents: list[dict[str, LayerKey]] = [{} for _ in range(row.keys)]
    layers: list[Layer] = []
    truth: dict[tuple[str, int, int], frozenset[tuple[str, str]]] = {}
    guide_truth: dict[tuple[str, int, int], frozenset[tuple[str, str]]] = {}
    width = height = 0.0
    for index in range(row.layers):
        part, part_truth = generate_scene(1, guides[index], curves[index], row.keys, 1,
                                          seed=1000 * seed + index)
        width, height = max(width, part.width), max(height, part.height)
        path = f"layer{index:02d}"
        layers.append(Layer(path, path))
        for key in range(row.keys):
            contents[key][path] = replace(part.keys[key].layers["part0"], z=float(index))
        for key in range(row.keys - 1):
            truth[(path, key, key + 1)] = part_truth.for_pair("part0", key, key + 1)
            guide_truth[(path, key, key + 1)] = part_truth.guide_pairs.get(
                ("part0", key, key + 1), frozenset())
    keys = tuple(Key(frames[k], f"generated key {k}", contents[k]) for k in range(row.keys))
    return Scene(width, height, layers=tuple(layers), keys=keys), GroundTruth(truth, guide_truth)


# Timing helpers ------------------------------------------------------------------------------


def _median(values: Sequence[float]) -> float:
    return float(statistics.median(values)) if values else math.nan


def correspond_all(scene: Scene, project: Project,
                   timings: dict[str, float] | None = None) -> list[PairCorrespondence]:
    """Every consecutive key pair corresponded (one new cache of prepared layers for them
    all, as ``api.correspond`` does); stages added to ``timings`` when given."""
    cache = PreparedLayers(scene)
    return [correspond.correspond_pair(scene, key_i, key_j, project, timings=timings,
                                       cache=cache)
            for key_i, key_j in scene.pairs]


def _stage_split(raw: dict[str, float]) -> dict[str, float]:
    """Engine timings (seconds) as the reported stages (ms): the span set-up other than
    equalisation ("preparation": motions, blend batches, carried curves) counts as
    interpolation."""
    stages = {name: 1e3 * raw.get(name, 0.0) for name in STAGES}
    stages["interpolation"] += 1e3 * raw.get("preparation", 0.0)
    return stages


def _accuracy(pairs: Sequence[PairCorrespondence], truth: GroundTruth) -> tuple[float, float]:
    """Recall (true pairs found) and precision (matches that are true) of the final art."""
    true_total = found = matched = 0
    for pair in pairs:
        for path, layer in pair.layers.items():
            expected = truth.for_pair(path, pair.key_i, pair.key_j)
            true_total += len(expected)
            matched += len(layer.matches)
            found += sum((match.a, match.b) in expected for match in layer.matches)
    return found / max(true_total, 1), found / max(matched, 1)


def _timed_row(scene: Scene, project: Project, truth: GroundTruth,
               ) -> tuple[float, dict[str, float], int, tuple[float, float]]:
    """One run of a row from the same state (nothing prepared, no earlier results alive):
    milliseconds, stages, frame count, and recall and precision."""
    gc.collect()
    raw: dict[str, float] = {}
    start = time.perf_counter()
    pairs = correspond_all(scene, project, raw)
    frames = scene_frames(scene, project, pairs, timings=raw)
    elapsed = time.perf_counter() - start
    return 1e3 * elapsed, _stage_split(raw), len(frames), _accuracy(pairs, truth)


def run_table(repeat: int) -> list[dict[str, Any]]:
    """Table 1: every row timed (median of ``repeat`` warm runs), split by stage.

    The runs go round the rows (row 1, row 2, …, row 8, row 1, …) after one untimed run
    of each, so that a slow spell of a shared machine falls on every row a little rather
    than on one row entirely.
    """
    scenes = [table_scene(row) for row in TABLE_1]
    project = Project()
    results: list[list[tuple[float, dict[str, float], int, tuple[float, float]]]] = [
        [] for _ in TABLE_1]
    for (scene, truth) in scenes:
        _timed_row(scene, project, truth)  # warm-up
    for _ in range(repeat):
        for index, (scene, truth) in enumerate(scenes):
            results[index].append(_timed_row(scene, project, truth))
    rows = []
    for row, runs in zip(TABLE_1, results, strict=True):
        totals = [total for total, _, _, _ in runs]
        splits = [split for _, split, _, _ in runs]
        ours = _median(totals)
        stages = {name: _median([split[name] for split in splits]) for name in splits[0]}
        recall, precision = runs[-1][3]
        rows.append({
            "name": row.name, "layers": row.layers, "guides": row.guides,
            "curves": row.curves, "keys": row.keys, "inbetweens": row.inbetweens,
            "frames": runs[-1][2], "ours_ms": ours, "paper_ms": row.paper_ms,
            "ratio": ours / row.paper_ms, "stages": stages,
            "runs_ms": totals, "recall": recall, "precision": precision,
        })
    return rows


# Interactivity -------------------------------------------------------------------------------


def _timed_runs(action: Callable[[int], object], count: int) -> list[float]:
    """Milliseconds of ``action(k)`` for ``k`` in ``range(count)``."""
    times = []
    for k in range(count):
        start = time.perf_counter()
        action(k)
        times.append(1e3 * (time.perf_counter() - start))
    return times


def run_interactivity(repeat: int) -> dict[str, Any]:
    """Threshold change on a 100-curve layer; fix then a span's frames recomputed."""
    thresholds = [None, 35.0, 45.0, 55.0, 65.0, 75.0, 85.0, 95.0]
    presses = 8 * max(repeat, 3)
    scene, _ = generate_scene(1, 6, 100, 2, 8, seed=11)
    start = time.perf_counter()
    prepared = correspond.prepare_layer(scene, "part0", 0, 1)
    prepare_ms = 1e3 * (time.perf_counter() - start)
    correspond.solve_layer(prepared)
    solve = _timed_runs(
        lambda k: correspond.solve_layer(prepared, thresholds[k % len(thresholds)]), presses)

    session = Session(scene, Project())
    session.layer_correspondence(0, "part0")

    def press(k: int) -> None:
        session.set_threshold("part0", thresholds[(k + 1) % len(thresholds)])
        session.layer_correspondence(0, "part0")

    reviewer = _timed_runs(press, presses)

    tenzin = TABLE_1[0]
    span_scene, _ = table_scene(tenzin)
    span_session = Session(span_scene, Project())
    span_session.span_frames(0)
    layer_paths = [layer.path for layer in span_scene.layers]
    matches = [(path, match.a, match.b) for path in layer_paths
               for match in span_session.layer_correspondence(0, path).matches]

    def fix(k: int) -> None:
        path, a, b = matches[(7 * k) % len(matches)]
        span_session.forbid(0, path, a, b)
        span_session.span_frames(0)

    fixes = _timed_runs(fix, max(repeat, 3) * 3)
    key_i, key_j = span_scene.keys[0].frame, span_scene.keys[1].frame
    return {
        "resolve_layer": {
            "curves": 100, "guides": 6, "prepare_ms": prepare_ms,
            "solve_layer_median_ms": _median(solve), "solve_layer_max_ms": max(solve),
            "session_median_ms": _median(reviewer), "session_max_ms": max(reviewer),
            "runs": len(solve),
        },
        "span_after_fix": {
            "scene": tenzin.name, "layers": tenzin.layers, "curves": tenzin.curves,
            "inbetweens": key_j - key_i - 1, "median_ms": _median(fixes),
            "max_ms": max(fixes), "runs": len(fixes),
        },
    }


# Scale ---------------------------------------------------------------------------------------


def _max_rss_mb() -> float:
    """Peak resident memory of this process so far, MB (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def scale_child(curves: int, traced: bool) -> dict[str, Any]:
    """One scale size, measured in this (fresh) process; see :func:`run_scale`."""
    for warm_curves in (20, DENSE_LIMIT + 50):  # the dense and the sparse path
        warm, _ = generate_scene(1, 4, warm_curves, 2, 2, seed=3)
        span_frames(warm, Project(), correspond.correspond_pair(warm, 0, 1, Project()))
    scene, truth = generate_scene(1, SCALE_GUIDES, curves, 2, SCALE_INBETWEENS, seed=5)
    project = Project()
    gc.collect()
    baseline = _max_rss_mb()
    start = time.perf_counter()
    pair = correspond.correspond_pair(scene, 0, 1, project)
    correspond_s = time.perf_counter() - start
    after_correspond = _max_rss_mb()
    start = time.perf_counter()
    frames = span_frames(scene, project, pair, include_keys=False)
    inbetween_s = time.perf_counter() - start
    after_inbetween = _max_rss_mb()
    recall, precision = _accuracy([pair], truth)
    result: dict[str, Any] = {
        "curves": curves, "frames": len(frames), "correspond_s": correspond_s,
        "inbetween_s": inbetween_s, "rss_baseline_mb": baseline,
        "rss_after_correspond_mb": after_correspond, "rss_after_inbetween_mb": after_inbetween,
        "recall": recall, "precision": precision,
    }
    if traced:
        del frames
        gc.collect()
        tracemalloc.start()
        pair = correspond.correspond_pair(scene, 0, 1, project)
        result["traced_correspond_mb"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.reset_peak()
        span_frames(scene, project, pair, include_keys=False)
        result["traced_inbetween_mb"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    return result


def _growth(sizes: Sequence[dict[str, Any]], key: str) -> list[float | None]:
    """``log(t2/t1) / log(n2/n1)`` between consecutive sizes (``None`` for the first)."""
    result: list[float | None] = [None]
    for before, after in itertools.pairwise(sizes):
        ratio = after[key] / before[key] if before[key] > 0 else math.nan
        result.append(math.log(ratio) / math.log(after["curves"] / before["curves"]))
    return result


def run_scale(traced: bool, sizes: Sequence[int] = SCALE_SIZES) -> list[dict[str, Any]]:
    """Each size in its own subprocess (``--scale-child``), so peak memory is its own."""
    results = []
    root = Path(__file__).resolve().parent.parent
    for curves in sizes:
        command = [sys.executable, "-m", "benchmarks.run", "--scale-child", str(curves)]
        if traced:
            command.append("--traced")
        done = subprocess.run(command, cwd=root, capture_output=True, text=True, check=True)
        results.append(json.loads(done.stdout.strip().splitlines()[-1]))
    for key, name in (("correspond_s", "correspond_growth"), ("inbetween_s", "inbetween_growth")):
        for entry, growth in zip(results, _growth(results, key), strict=True):
            entry[name] = growth
    return results


# Export --------------------------------------------------------------------------------------


def run_export(repeats: int = 2) -> dict[str, Any]:
    """``benchmarks.export``'s figures: 1 and 2 jobs and the bare skia loop, same frames."""
    from benchmarks import export as bench
    from dilight_review.export.render import resolve_renderer
    from dilight_review.export.sequence import ExportOptions, export_sequence

    source = bench.sample_frames()
    label, scene, frames = source if source is not None else bench.generated_frames(24)
    provided = {frame.number: frame for frame in frames}
    numbers = tuple(sorted(provided))
    scene_size = (float(scene.width), float(scene.height))
    renderer = resolve_renderer("auto")

    def provider(wanted: Sequence[int]) -> list[Any]:
        return [provided[n] for n in wanted]

    folder = Path(tempfile.mkdtemp(prefix="dilight-bench-"))
    figures: dict[str, float] = {}
    try:
        for jobs in (1, 2):
            options = ExportOptions("png", "shot.####.png", frames=numbers, width=bench.WIDTH,
                                    base_dir=folder, jobs=jobs, overwrite=True,
                                    renderer=renderer)

            def write(options: ExportOptions = options) -> None:
                result = export_sequence(scene, provider, options)
                assert result.ok, result.failed

            figures[f"export_sequence_{jobs}_job{'s' if jobs > 1 else ''}"] = bench.timed(
                write, repeats)
        figures["bare_skia"] = bench.timed(lambda: bench.bare_skia(frames, scene_size),
                                           repeats)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    count = len(frames)
    bare = figures["bare_skia"]
    return {
        "source": label, "frames": count, "width": bench.WIDTH, "renderer": renderer,
        "best_of": repeats,
        "figures": {name: {"seconds": seconds, "fps": count / seconds,
                           "ms_per_frame": 1e3 * seconds / count, "vs_bare": seconds / bare}
                    for name, seconds in figures.items()},
    }


# Start-up ------------------------------------------------------------------------------------

_STARTUP_CHILD = """
import time
started = time.perf_counter()
from dilight_review.engine.warmup import warm_up
imported = time.perf_counter()
warm_up()
print(imported - started, time.perf_counter() - imported)
"""


def run_startup(repeat: int) -> dict[str, Any]:
    """A fresh process's fixed cost before its first correspondence: importing the engine,
    and loading its compiled loops from the cache (:func:`warm_up`, a two-layer shot),
    median of ``repeat`` processes. The first process after an install or a change to a
    kernel module compiles them instead (about a minute on this machine), once."""
    subprocess.run([sys.executable, "-c", _STARTUP_CHILD], check=True, capture_output=True)
    imports, loads = [], []
    for _ in range(repeat):
        done = subprocess.run([sys.executable, "-c", _STARTUP_CHILD], check=True,
                              capture_output=True, text=True)
        imported, loaded = (float(value) for value in done.stdout.split())
        imports.append(1e3 * imported)
        loads.append(1e3 * loaded)
    return {"import_ms": _median(imports), "first_correspondence_ms": _median(loads)}


# Machine -------------------------------------------------------------------------------------


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine(load_before: tuple[float, float, float]) -> dict[str, Any]:
    """The machine line: CPU, cores, load average (at the start and now), versions."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    return {
        "cpu": _cpu_model(), "cores": os.cpu_count(), "usable_cores": usable,
        "load_before": list(load_before), "load_after": list(os.getloadavg()),
        "python": platform.python_version(), "numpy": np.__version__,
        "scipy": scipy.__version__, "numba": numba.__version__,
        "platform": platform.platform(),
    }


# Report --------------------------------------------------------------------------------------


def _print_table(rows: Sequence[dict[str, Any]], repeat: int) -> None:
    names = list(rows[0]["stages"])
    print(f"Table 1 (generated scenes with the paper's counts; median of {repeat} warm runs, ms)")
    header = (f"{'scene':<15} {'L':>3} {'G':>3} {'C':>4} {'K':>2} {'IB':>3} {'ours':>7} "
              f"{'paper':>6} {'ratio':>6}  " + " ".join(f"{name[:7]:>7}" for name in names)
              + f" {'recall':>7}")
    print(header)
    print("-" * len(header))
    for row in rows:
        stages = " ".join(f"{row['stages'][name]:7.1f}" for name in names)
        print(f"{row['name']:<15} {row['layers']:>3} {row['guides']:>3} {row['curves']:>4} "
              f"{row['keys']:>2} {row['inbetweens']:>3} {row['ours_ms']:7.1f} "
              f"{row['paper_ms']:6.0f} {row['ratio']:6.2f}  {stages} "
              f"{100 * row['recall']:6.1f}%")
    met = sum(row["ratio"] <= GOAL_TABLE_RATIO for row in rows)
    print(f"rows at most {GOAL_TABLE_RATIO:.0%} of the paper's time: {met} of {len(rows)}")


def _print_interactivity(figures: dict[str, Any]) -> None:
    resolve, span = figures["resolve_layer"], figures["span_after_fix"]
    print("\nInteractivity (ms)")
    print(f"re-solve a {resolve['curves']}-curve layer after a threshold change: "
          f"solve_layer on the prepared layer median {resolve['solve_layer_median_ms']:.2f} "
          f"(worst {resolve['solve_layer_max_ms']:.2f}); through the session (the reviewer's "
          f"path, prepared-layer cache warm) median {resolve['session_median_ms']:.2f} "
          f"(worst {resolve['session_max_ms']:.2f}); preparing it cold "
          f"{resolve['prepare_ms']:.1f}")
    print(f"recompute a span after a fix ({span['scene']}: {span['layers']} layers, "
          f"{span['curves']} curves, {span['inbetweens']} inbetweens; Session.forbid then "
          f"Session.span_frames): median {span['median_ms']:.1f} (worst {span['max_ms']:.1f})")


def _print_scale(sizes: Sequence[dict[str, Any]]) -> None:
    print(f"\nScale (one layer, {SCALE_GUIDES} guidelines, 2 keys; each size in its own "
          f"process; {SCALE_INBETWEENS} inbetweens)")
    print(f"{'curves':>7} {'corr s':>7} {'growth':>6} {'inb s':>6} {'growth':>6} "
          f"{'RSS MB':>7} {'corr MB':>8} {'inb MB':>7} {'recall':>7}")
    for entry in sizes:
        def growth(value: float | None) -> str:
            return f"{value:6.2f}" if value is not None else f"{'':>6}"

        traced_c = entry.get("traced_correspond_mb")
        traced_i = entry.get("traced_inbetween_mb")
        print(f"{entry['curves']:>7} {entry['correspond_s']:7.2f} "
              f"{growth(entry['correspond_growth'])} {entry['inbetween_s']:6.2f} "
              f"{growth(entry['inbetween_growth'])} {entry['rss_after_inbetween_mb']:7.0f} "
              f"{(f'{traced_c:8.0f}' if traced_c is not None else f'{chr(45):>8}')} "
              f"{(f'{traced_i:7.0f}' if traced_i is not None else f'{chr(45):>7}')} "
              f"{100 * entry['recall']:6.1f}%")
    print("RSS: peak resident memory of the process (scene included); corr/inb MB: peak "
          "traced allocations of that step alone")


def _print_export(figures: dict[str, Any]) -> None:
    print(f"\nExport ({figures['frames']} frames at {figures['width']} px wide, "
          f"{figures['source']}; renderer {figures['renderer']}; best of {figures['best_of']})")
    print(f"{'what':<24} {'seconds':>8} {'frames/s':>9} {'ms/frame':>9} {'vs bare':>8}")
    for name, entry in figures["figures"].items():
        print(f"{name:<24} {entry['seconds']:8.2f} {entry['fps']:9.2f} "
              f"{entry['ms_per_frame']:9.1f} {entry['vs_bare']:7.2f}×")


def _print_startup(figures: dict[str, Any]) -> None:
    print(f"\nStart-up of a fresh process (compiled loops cached): importing the engine "
          f"{figures['import_ms']:.0f} ms, then a first tiny correspondence and inbetweening "
          f"(loading the compiled loops) {figures['first_correspondence_ms']:.0f} ms")


def _print_machine(info: dict[str, Any]) -> None:
    before = ", ".join(f"{value:.2f}" for value in info["load_before"])
    after = ", ".join(f"{value:.2f}" for value in info["load_after"])
    print(f"\nmachine: {info['cpu']}, {info['cores']} cores ({info['usable_cores']} usable); "
          f"load average {before} before, {after} after; Python {info['python']}, "
          f"numpy {info['numpy']}, scipy {info['scipy']}, numba {info['numba']}")


def main(argv: Sequence[str] | None = None) -> None:
    """Run every section and print it (or the JSON document)."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.run",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.add_argument("--quick", action="store_true",
                        help="3 runs per figure, no traced-memory pass, no export section")
    parser.add_argument("--repeat", type=int, default=None,
                        help="timed runs per Table 1 row (default 15, 3 with --quick)")
    parser.add_argument("--scale-sizes", type=int, nargs="+", default=None, metavar="CURVES",
                        help="run only the scale section, at these curves per key")
    parser.add_argument("--scale-child", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--traced", action="store_true", help=argparse.SUPPRESS)
    arguments = parser.parse_args(argv)
    if arguments.scale_child is not None:
        print(json.dumps(scale_child(arguments.scale_child, arguments.traced)))
        return
    if arguments.scale_sizes is not None:
        sizes = run_scale(traced=not arguments.quick, sizes=arguments.scale_sizes)
        if arguments.json:
            print(json.dumps({"scale": sizes}, indent=2))
        else:
            _print_scale(sizes)
        return
    repeat = arguments.repeat or (3 if arguments.quick else 15)
    load_before = os.getloadavg()
    report: dict[str, Any] = {"repeat": repeat}
    report["rows"] = run_table(repeat)
    report["interactivity"] = run_interactivity(repeat)
    report["scale"] = run_scale(traced=not arguments.quick)
    report["export"] = None if arguments.quick else run_export()
    report["startup"] = run_startup(3)
    report["machine"] = machine(load_before)
    if arguments.json:
        print(json.dumps(report, indent=2))
        return
    _print_table(report["rows"], repeat)
    _print_interactivity(report["interactivity"])
    _print_scale(report["scale"])
    if report["export"] is not None:
        _print_export(report["export"])
    _print_startup(report["startup"])
    _print_machine(report["machine"])


if __name__ == "__main__":
    main()
