"""Sequence export: atomic files, resumable runs, byte-identical results whatever the split or
job count, failures named."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Sequence
from pathlib import Path

import pytest
from export_helpers import line_art_frame, line_art_provider, make_scene, read_png

from dilight_review.engine.types import Frame
from dilight_review.errors import InputError
from dilight_review.export.sequence import ExportOptions, export_sequence

REPO = Path(__file__).resolve().parents[2]
#: Small frames keep the tests quick; the drawing is the usual line art.
SMALL = {"width": 640.0, "height": 360.0}


def png_options(tmp: Path, **changes: object) -> ExportOptions:
    base: dict[str, object] = {"kind": "png", "pattern": "out/shot.####.png", "scale": 0.25,
                               "base_dir": tmp, "renderer": "skia"}
    base.update(changes)
    return ExportOptions(**base)  # type: ignore[arg-type]


def files_of(folder: Path) -> dict[str, bytes]:
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir())}


def test_writes_every_frame_of_the_shot(tmp_path: Path):
    scene = make_scene(1, 6)
    seen: list[tuple[int, int]] = []
    result = export_sequence(scene, line_art_provider(), png_options(tmp_path),
                             progress=lambda done, total: seen.append((done, total)))
    assert result.ok and result.written == [1, 2, 3, 4, 5, 6] and result.skipped == []
    assert result.size == (160, 90) and result.renderer == "skia"
    names = sorted(path.name for path in (tmp_path / "out").iterdir())
    assert names == [f"shot.{n:04d}.png" for n in range(1, 7)]
    pixels, info = read_png((tmp_path / "out/shot.0003.png").read_bytes())
    assert pixels.shape == (90, 160, 4) and info["bit_depth"] == 8
    assert seen[-1] == (6, 6) and [done for done, _ in seen] == list(range(1, 7))


def test_chunked_runs_equal_a_single_run(tmp_path: Path):
    scene = make_scene(1, 6)
    single, chunked = tmp_path / "single", tmp_path / "chunked"
    export_sequence(scene, line_art_provider(), png_options(single))
    first = export_sequence(scene, line_art_provider(), png_options(chunked, frames=(1, 2, 3)))
    second = export_sequence(scene, line_art_provider(),
                             png_options(chunked, frames=(4, 5, 6), batch_size=1))
    assert first.written == [1, 2, 3] and second.written == [4, 5, 6]
    assert files_of(chunked / "out") == files_of(single / "out")


def test_two_jobs_equal_one_job(tmp_path: Path):
    scene = make_scene(1, 8)
    one, two = tmp_path / "one", tmp_path / "two"
    a = export_sequence(scene, line_art_provider(), png_options(one, depth=16))
    b = export_sequence(scene, line_art_provider(), png_options(two, depth=16, jobs=2))
    assert a.written == b.written == list(range(1, 9)) and b.ok
    assert files_of(two / "out") == files_of(one / "out")
    svg_one = export_sequence(scene, line_art_provider(),
                              ExportOptions("svg", "svg/s.####.svg", base_dir=one))
    svg_two = export_sequence(scene, line_art_provider(),
                              ExportOptions("svg", "svg/s.####.svg", base_dir=two, jobs=2))
    assert svg_one.ok and svg_two.ok
    assert files_of(two / "svg") == files_of(one / "svg")


def test_rerun_skips_complete_frames_unless_overwrite(tmp_path: Path):
    scene = make_scene(1, 4)
    export_sequence(scene, line_art_provider(), png_options(tmp_path, frames=(1, 2)))
    marker = tmp_path / "out/shot.0002.png"
    marker.write_bytes(b"kept")  # an existing final name counts as complete
    asked: list[int] = []

    def provider(numbers: Sequence[int]) -> list[Frame]:
        asked.extend(numbers)
        return line_art_provider()(numbers)

    result = export_sequence(scene, provider, png_options(tmp_path))
    assert result.skipped == [1, 2] and result.written == [3, 4]
    assert asked == [3, 4], "skipped frames are not even computed"
    assert marker.read_bytes() == b"kept"
    again = export_sequence(scene, provider, png_options(tmp_path, overwrite=True))
    assert again.written == [1, 2, 3, 4] and again.skipped == []
    assert marker.read_bytes().startswith(b"\x89PNG")


def test_a_symlink_at_the_final_name_is_replaced_not_followed(tmp_path: Path):
    scene = make_scene(1, 1)
    elsewhere = tmp_path / "elsewhere.png"
    elsewhere.write_bytes(b"precious")
    (tmp_path / "out").mkdir()
    os.symlink(elsewhere, tmp_path / "out/shot.0001.png")
    result = export_sequence(scene, line_art_provider(), png_options(tmp_path))
    assert result.written == [1]
    final = tmp_path / "out/shot.0001.png"
    assert not final.is_symlink() and final.read_bytes().startswith(b"\x89PNG")
    assert elsewhere.read_bytes() == b"precious"


def test_failures_are_named_and_the_rest_written(tmp_path: Path):
    scene = make_scene(1, 5)

    def provider(numbers: Sequence[int]) -> list[Frame]:
        if 3 in numbers:
            raise RuntimeError("cannot interpolate frame 3")
        return line_art_provider()(numbers)

    for jobs in (1, 2):
        folder = tmp_path / f"jobs{jobs}"
        result = export_sequence(scene, provider, png_options(folder, jobs=jobs))
        assert not result.ok
        assert result.written == [1, 2, 4, 5]
        assert result.failed == [(3, "RuntimeError: cannot interpolate frame 3")]
        assert not (folder / "out/shot.0003.png").exists()
        assert not [p for p in (folder / "out").iterdir() if p.name.endswith(".tmp")]


def test_a_frame_the_provider_leaves_out_fails(tmp_path: Path):
    scene = make_scene(1, 3)
    result = export_sequence(
        scene, lambda numbers: [line_art_frame(n, number=n) for n in numbers if n != 2],
        png_options(tmp_path))
    assert result.written == [1, 3] and [frame for frame, _ in result.failed] == [2]


def test_bad_options_are_input_errors(tmp_path: Path):
    scene = make_scene(1, 3)
    provider = line_art_provider()
    with pytest.raises(InputError, match="no frame number"):
        export_sequence(scene, provider, png_options(tmp_path, pattern="one.png"))
    with pytest.raises(InputError, match="outside the shot"):
        export_sequence(scene, provider, png_options(tmp_path, frames=(2, 9)))
    with pytest.raises(InputError, match="8 or 16"):
        export_sequence(scene, provider, png_options(tmp_path, depth=10))
    with pytest.raises(InputError, match="at least 1"):
        export_sequence(scene, provider, png_options(tmp_path, jobs=0))
    with pytest.raises(InputError, match=r"\.\."):
        export_sequence(scene, provider, png_options(tmp_path, pattern="../x.####.png",
                                                     confine=True))
    single = export_sequence(scene, provider, png_options(tmp_path, pattern="one.png",
                                                          frames=(2,)))
    assert single.written == [2] and (tmp_path / "one.png").is_file()


SLOW_EXPORT = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {helpers!r})
    from pathlib import Path
    from export_helpers import line_art_frame, make_scene
    from dilight_review.export.sequence import ExportOptions, export_sequence

    def provider(numbers):
        time.sleep(0.15)  # a slow engine: the run is killed in the middle
        return [line_art_frame(n, number=n) for n in numbers]

    options = ExportOptions("png", "out/shot.####.png", scale=1.0, base_dir=Path({base!r}),
                            renderer="skia", batch_size=1, jobs={jobs})
    export_sequence(make_scene(1, 40), provider, options,
                    progress=lambda done, total: print(done, flush=True))
""")


@pytest.mark.parametrize("jobs", [1, 2])
def test_killed_export_leaves_only_whole_files_and_resumes(tmp_path: Path, jobs: int):
    script = SLOW_EXPORT.format(helpers=str(Path(__file__).parent), base=str(tmp_path),
                                jobs=jobs)
    process = subprocess.Popen([sys.executable, "-c", script], cwd=REPO,
                               stdout=subprocess.PIPE, start_new_session=True)
    assert process.stdout is not None
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # wait until a few frames are out
        line_text = process.stdout.readline()
        if not line_text or int(line_text) >= 4:
            break
    os.killpg(process.pid, signal.SIGKILL)  # the export and any workers, mid-run
    process.wait(timeout=30)
    process.stdout.close()

    out = tmp_path / "out"
    finals = sorted(p for p in out.iterdir() if not p.name.startswith("."))
    assert 4 <= len(finals) < 40, "the run was killed in the middle"
    for path in finals:  # every file under a final name decodes whole
        pixels, _ = read_png(path.read_bytes())
        assert pixels.shape == (360, 640, 4)
    leftovers = [p.name for p in out.iterdir() if p.name.startswith(".")]
    assert all(name.endswith(".tmp") for name in leftovers)

    done = {int(p.name.split(".")[1]) for p in finals}
    result = export_sequence(make_scene(1, 40), line_art_provider(),
                             ExportOptions("png", "out/shot.####.png", base_dir=tmp_path,
                                           renderer="skia"))
    assert set(result.skipped) == done
    assert sorted(result.skipped + result.written) == list(range(1, 41)) and result.ok
    reference = tmp_path / "reference"
    export_sequence(make_scene(1, 40), line_art_provider(),
                    ExportOptions("png", "shot.####.png", base_dir=reference, renderer="skia"))
    assert {name: data for name, data in files_of(out).items() if not name.startswith(".")} \
        == files_of(reference)
