"""``dilight export`` end to end, over a stand-in shot and engine (the frames are built by
hand), so that what is tested is the command: options, files, messages, exit status."""

from __future__ import annotations

import io
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner, Result
from export_helpers import line_art_frame, read_png
from PIL import Image

from dilight_review import api
from dilight_review.api import ShotFrames
from dilight_review.commands import scene as scene_commands
from dilight_review.commands.export import export_command
from dilight_review.engine.types import Frame, PairCorrespondence
from dilight_review.errors import InputError
from dilight_review.export import render
from dilight_review.export.xdts import read_timesheet, timesheet_cells
from dilight_review.scene.model import Key, Layer, Scene
from dilight_review.scene.project import Project
from dilight_review.workspace import Shot

KEY_FRAMES = (1, 5, 9)
REPO = Path(__file__).resolve().parents[2]


@dataclass
class Engine:
    """Records what the command asked of the engine."""

    pairs_computed: list[tuple[int, int]] = field(default_factory=list)
    frames_asked: list[int] = field(default_factory=list)
    calls: list[list[int]] = field(default_factory=list)
    failing: set[int] = field(default_factory=set)


@pytest.fixture
def shot(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, Engine]:
    keys = []
    for frame in KEY_FRAMES:
        source = tmp_path / f"walk.{frame:04d}.svg"
        source.write_text("<svg/>")
        keys.append(Key(frame, str(source)))
    scene = Scene(640, 360, 12.0, tuple(Layer(f"layer{k}", f"layer{k}") for k in range(3)),
                  tuple(keys))
    engine = Engine()

    monkeypatch.setattr(scene_commands, "open_shot", lambda paths, **options: Shot(
        scene, Project(), None,
        messages=["the key walk.0005.svg changed since the project saw it"]))

    def correspond_pair(scene: Scene, key_i: int, key_j: int, project: Any) -> PairCorrespondence:
        engine.pairs_computed.append((key_i, key_j))
        return PairCorrespondence(key_i, key_j)


    def scene_frames(scene: Scene, project: Any, pairs: Sequence[PairCorrespondence],
                     frames: list[int] | None = None) -> list[Frame]:
        assert frames is not None
        engine.calls.append(list(frames))
        engine.frames_asked.extend(frames)
        have = {(pair.key_i, pair.key_j) for pair in pairs}
        for number in frames:
            if number in engine.failing:
                raise RuntimeError(f"no correspondence covers frame {number}")
            pair = ShotFrames(scene, project).pair_of(number)
            assert pair is None or pair in have, "the pair a frame needs was computed first"
        return [line_art_frame(n, number=n, strokes=20, fills=3,
                               key_index=KEY_FRAMES.index(n) if n in KEY_FRAMES else None)
                for n in frames]

    monkeypatch.setattr(api, "correspond_pair", correspond_pair)
    monkeypatch.setattr(api, "scene_frames", scene_frames)
    monkeypatch.chdir(tmp_path)
    return tmp_path, engine


def run(*args: str) -> Result:
    return CliRunner().invoke(export_command, list(args), catch_exceptions=True)


def test_png_sequence_with_timesheet(shot: tuple[Path, Engine]):
    folder, engine = shot
    result = run("walk.0001.svg", "walk.0005.svg", "walk.0009.svg", "--png",
                 "renders/walk.####.png", "--scale", "0.25", "--xdts", "walk.xdts")
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in (folder / "renders").iterdir())
    assert names == [f"walk.{n:04d}.png" for n in range(1, 10)] + ["walk.dilight-export.json"]
    assert "wrote 9 PNG frames" in result.stdout and "160×90" in result.stdout
    assert "walk.0005.svg changed" in result.stderr
    assert engine.pairs_computed == [(0, 1), (1, 2)]
    document = read_timesheet((folder / "walk.xdts").read_text())
    assert timesheet_cells(document) == [str(n) for n in range(1, 10)]
    # the frames, then the key column (keys 1, 5 and 9 held over inbetween marks)
    assert document["timeTables"][0]["timeTableHeaders"][0]["names"] == ["walk", "walk"]
    assert timesheet_cells(document, 1) == ["1"] * 4 + ["5"] * 4 + ["9"]


def test_only_the_pairs_the_frames_need(shot: tuple[Path, Engine]):
    _, engine = shot
    result = run("walk.0001.svg", "--png", "w.####.png", "--scale", "0.1", "--frames", "6-8")
    assert result.exit_code == 0, result.output
    assert engine.pairs_computed == [(1, 2)]
    assert engine.frames_asked == [6, 7, 8]
    assert engine.calls == [[6, 7, 8]], "a span's frames are computed in one call"


def test_key_frames_need_no_correspondence(shot: tuple[Path, Engine]):
    _, engine = shot
    result = run("k.svg", "--png", "w.####.png", "--scale", "0.1", "--frames", "1,5,9")
    assert result.exit_code == 0, result.output
    assert engine.pairs_computed == []


def test_rerun_skips_and_says_so(shot: tuple[Path, Engine]):
    folder, _ = shot
    assert run("k.svg", "--png", "w.####.png", "--scale", "0.1", "--frames", "1-3").exit_code == 0
    before = (folder / "w.0002.png").read_bytes()
    result = run("k.svg", "--png", "w.####.png", "--scale", "0.1", "--frames", "1-4",
                 "--jobs", "2")
    assert result.exit_code == 0, result.output
    assert "wrote 1 PNG frame" in result.stdout and "skipped 3 already there (1-3" \
        in result.stdout
    assert (folder / "w.0002.png").read_bytes() == before


def test_svg_frames(shot: tuple[Path, Engine]):
    folder, _ = shot
    result = run("k.svg", "--svg", "svg/walk.{frame:04d}.svg", "--frames", "5",
                 "--background", "white")
    assert result.exit_code == 0, result.output
    text = (folder / "svg/walk.0005.svg").read_text()
    assert 'inkscape:groupmode="layer"' in text and 'data-dilight-key="1"' in text
    assert 'fill="#ffffff"' in text


def test_failed_frames_are_named_and_exit_1(shot: tuple[Path, Engine]):
    folder, engine = shot
    engine.failing.add(3)
    result = run("k.svg", "--png", "w.####.png", "--scale", "0.1", "--frames", "1-4")
    assert result.exit_code == 1
    assert result.stderr.count("failed:") == 1
    assert "frame 3" in result.stderr and "no correspondence covers frame 3" in result.stderr
    assert sorted(p.name for p in folder.glob("w.*.png")) == [
        "w.0001.png", "w.0002.png", "w.0004.png"]


def test_contact_sheet_and_preview(shot: tuple[Path, Engine]):
    folder, _ = shot
    result = run("k.svg", "--png", "w.####.png", "--scale", "0.1", "--contact-sheet",
                 "sheet.png", "--preview", "walk.gif")
    assert result.exit_code == 0, result.output
    with Image.open(folder / "sheet.png") as sheet:
        assert sheet.width > 240
    with Image.open(io.BytesIO((folder / "walk.gif").read_bytes())) as gif:
        assert getattr(gif, "n_frames", 1) == 9 and gif.size == (64, 36)
        assert gif.info["duration"] in (80, 90)  # 12 fps


def test_renderer_fallback_is_reported_once(shot: tuple[Path, Engine],
                                            monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(render, "_skia_state", (None, "OSError: libEGL.so.1: cannot open"))
    monkeypatch.setattr(render, "_fallback_notice", None)
    result = run("k.svg", "--png", "w.####.png", "--scale", "0.1", "--frames", "1-3")
    assert result.exit_code == 0, result.output
    assert result.stderr.count("rendering with resvg-py") == 1
    assert "resvg" in result.stdout


@pytest.mark.parametrize(("args", "problem"), [
    (["--frames", "1-3"], "give one of --png PATTERN, --svg PATTERN or --exr PATTERN"),
    (["--png", "a.####.png", "--svg", "a.####.svg"], "give one of"),
    (["--png", "a.####.png", "--width", "100", "--scale", "2"], "not both"),
    (["--svg", "a.####.svg", "--depth", "16"], "--depth applies to --png"),
    (["--png", "a.####.png", "--depth", "12"], "12"),
])
def test_usage_errors_exit_2(shot: tuple[Path, Engine], args: list[str], problem: str):
    result = run("k.svg", *args)
    assert result.exit_code == 2
    assert problem in result.output


@pytest.mark.parametrize(("args", "problem"), [
    (["--png", "a.####.png", "--frames", "0-3"], "outside the shot"),
    (["--png", "a.####.png", "--frames", "3-1"], "runs backwards"),
    (["--png", "a.##.%d.png"], "more than one"),
    (["--png", "a.####.png", "--background", "mauve-ish"], "not a colour"),
    (["--png", "a.####.png", "--width", "0"], "positive"),
    (["--svg", "walk.####.svg", "--overwrite"], "input files are never written"),
])
def test_bad_input_is_one_input_error(shot: tuple[Path, Engine], args: list[str],
                                      problem: str):
    result = run("k.svg", *args)
    assert isinstance(result.exception, InputError), result.output
    assert problem in result.exception.one_line()
    assert not any(Path().glob("a.*"))


def test_pair_of_each_frame():
    scene = Scene(10, 10, 24.0, (), tuple(Key(n) for n in KEY_FRAMES))
    frames = ShotFrames(scene, None)
    assert [frames.pair_of(n) for n in (1, 2, 5, 6, 9)] == [None, (0, 1), None, (1, 2), None]
    assert [frames.span_of(n) for n in (1, 2, 5, 6, 9)] == [0, 0, 0, 1, 1]
    assert ShotFrames(Scene(10, 10, 24.0, (), (Key(3),)), None).pair_of(3) is None


def test_export_package_imports_no_terminal_ui():
    code = ("import sys; import dilight_review.export.render, dilight_review.export.png, "
            "dilight_review.export.svg, dilight_review.export.xdts, "
            "dilight_review.export.sequence, dilight_review.export.preview, "
            "dilight_review.export.patterns; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('textual', 'rich')))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True, cwd=REPO).stdout
    assert out.strip() == "[]"


def test_real_engine_on_a_bundled_sample(tmp_path: Path):
    samples = sorted((REPO / "dilight_review" / "samples" / "bouncing-ball").glob("*.svg"))
    if not samples:
        pytest.skip("the bouncing-ball sample is not bundled")
    try:
        import dilight_review.engine.correspond
        import dilight_review.engine.inbetween
        import dilight_review.workspace  # noqa: F401
    except ImportError as missing:
        pytest.skip(f"the engine or the workspace is not available yet ({missing})")
    result = subprocess.run(
        [sys.executable, "-m", "dilight_review.cli", "export", *map(str, samples), "--png",
         str(tmp_path / "ball.####.png"), "--frames", "1-4", "--scale", "0.25", "--jobs", "2",
         "--xdts", str(tmp_path / "ball.xdts")],
        capture_output=True, text=True, cwd=REPO, timeout=600)
    assert result.returncode == 0, result.stderr
    names = sorted(path.name for path in tmp_path.glob("ball.*.png"))
    assert names == ["ball.0001.png", "ball.0002.png", "ball.0003.png", "ball.0004.png"]
    assert read_timesheet((tmp_path / "ball.xdts").read_text())["timeTables"][0][
        "duration"] == 4


KEYS = ("walk.0001.svg", "walk.0005.svg", "walk.0009.svg")


def test_a_rerun_with_other_settings_refuses_in_one_line_then_force_rerenders(
        shot: tuple[Path, Engine]):
    folder, _ = shot
    first = run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.25", "--frames", "1-4")
    assert first.exit_code == 0, first.output
    other = run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.5")
    assert isinstance(other.exception, InputError)
    line = other.exception.one_line()
    assert "4 frames already there (1-4)" in line and "160×90 → 320×180" in line
    assert "--force" in line and "\n" not in line
    assert not (folder / "out" / "walk.0005.png").exists(), "refused before writing"
    forced = run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.5", "--force")
    assert forced.exit_code == 0, forced.output
    sizes = {Image.open(path).size for path in (folder / "out").glob("*.png")}
    assert sizes == {(320, 180)}


def test_a_partial_rerun_leaving_a_mixed_sequence_exits_1(shot: tuple[Path, Engine]):
    assert run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.25").exit_code == 0
    mixed = run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.5", "--frames", "5-9",
                "--force")
    assert mixed.exit_code == 1
    assert "mixes settings: frames 1-4" in mixed.stderr


def test_same_settings_skip_and_a_changed_key_is_detected(shot: tuple[Path, Engine]):
    folder, _ = shot
    assert run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.25").exit_code == 0
    again = run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.25")
    assert again.exit_code == 0 and "skipped 9 already there" in again.stdout
    (folder / "walk.0005.svg").write_text("<svg><!-- redrawn --></svg>")
    changed = run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.25")
    assert isinstance(changed.exception, InputError)
    assert "walk.0005.svg changed" in changed.exception.one_line()


def test_png_frames_record_their_recipe_in_a_text_chunk(shot: tuple[Path, Engine]):
    import json

    from dilight_review.export.manifest import PNG_TEXT_KEY, png_recipe_digest

    folder, _ = shot
    assert run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.25").exit_code == 0
    frame = folder / "out" / "walk.0003.png"
    with Image.open(frame) as image:
        record = json.loads(image.text[PNG_TEXT_KEY])
    assert record["frame"] == 3 and record["settings"]["size"] == [160, 90]
    assert [key["file"].rsplit("/", 1)[-1] for key in record["keys"]] == list(KEYS)
    manifest = json.loads((folder / "out" / "walk.dilight-export.json").read_text())
    assert manifest["frames"]["3"] == record["digest"] == png_recipe_digest(frame)
    # a run killed before it saved the manifest: the frames' own records still count
    (folder / "out" / "walk.dilight-export.json").unlink()
    again = run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.25")
    assert again.exit_code == 0 and "skipped 9 already there" in again.stdout


def test_exr_frames_hold_one_layer_per_animation_layer(shot: tuple[Path, Engine]):
    import numpy as np
    import OpenEXR

    from dilight_review.export.exr import srgb_to_linear

    folder, _ = shot
    result = run(*KEYS, "--exr", "out/walk.####.exr", "--scale", "0.25", "--frames", "1-2",
                 "--depth", "16")
    assert result.exit_code == 0, result.output
    png = run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.25", "--frames", "1",
              "--depth", "16")
    assert png.exit_code == 0, png.output
    with OpenEXR.File(str(folder / "out" / "walk.0001.exr"), separate_channels=True) as exr:
        channels = exr.channels()
        names = set(channels)
        assert {"R", "G", "B", "A"} <= names
        for layer in ("layer0", "layer1", "layer2"):
            assert {f"{layer}.{c}" for c in "RGBA"} <= names
        assert all(channel.pixels.dtype == np.float16 for channel in channels.values())
        alpha = channels["A"].pixels.astype(np.float64)
        red = channels["R"].pixels.astype(np.float64)
    pixels, info = read_png((folder / "out" / "walk.0001.png").read_bytes())
    assert info["bit_depth"] == 16
    straight = pixels.astype(np.float64) / 65535.0
    expected_red = srgb_to_linear(straight[:, :, 0]) * straight[:, :, 3]
    assert np.abs(alpha - straight[:, :, 3]).max() < 1e-3  # half precision near 1
    assert np.abs(red - expected_red).max() < 2e-3
    assert alpha.max() == 1.0 and red.max() > 0


def test_per_layer_passes_and_a_timesheet_column_each(shot: tuple[Path, Engine]):
    folder, _ = shot
    result = run(*KEYS, "--png", "out/walk.####.png", "--scale", "0.25", "--per-layer",
                 "names", "--xdts", "walk.xdts", "--xdts-per-layer", "--cut", "7",
                 "--scene", "12")
    assert result.exit_code == 0, result.output
    for layer in ("layer0", "layer1", "layer2"):
        assert len(list((folder / "out").glob(f"walk.{layer}.*.png"))) == 9
    document = read_timesheet((folder / "walk.xdts").read_text())
    assert document["header"] == {"cut": "7", "scene": "12"}
    names = document["timeTables"][0]["timeTableHeaders"][0]["names"]
    assert names == ["walk.layer0", "walk.layer1", "walk.layer2", "walk"]
    # the passes add up to the composite where they do not overlap: each is one layer only
    with Image.open(folder / "out" / "walk.layer1.0001.png") as image:
        alpha = sum(pixel[3] > 0 for pixel in image.getdata())
    with Image.open(folder / "out" / "walk.0001.png") as image:
        total = sum(pixel[3] > 0 for pixel in image.getdata())
    assert 0 < alpha < total


def test_opentoonz_sequence_warning_for_frames_not_from_one(shot: tuple[Path, Engine]):
    result = run(*KEYS, "--png", "out/walk####.png", "--scale", "0.25", "--xdts", "w.xdts")
    assert result.exit_code == 0
    assert "NAME.####.png" in result.stderr


@pytest.mark.parametrize(("option", "suffix"), [("--svg", "svg"), ("--exr", "exr")])
def test_svg_and_exr_frames_record_their_recipe_too(shot: tuple[Path, Engine], option: str,
                                                    suffix: str):
    from dilight_review.export.manifest import recorded_digest

    folder, _ = shot
    extra = ["--scale", "0.25"] if suffix == "exr" else []
    pattern = f"out/walk.####.{suffix}"
    assert run(*KEYS, option, pattern, "--frames", "1-3", *extra).exit_code == 0
    manifest = folder / "out" / "walk.dilight-export.json"
    digests = {recorded_digest(folder / "out" / f"walk.000{n}.{suffix}") for n in (1, 2, 3)}
    assert len(digests) == 1 and None not in digests
    manifest.unlink()  # as after a killed run
    again = run(*KEYS, option, pattern, "--frames", "1-3", *extra)
    assert again.exit_code == 0 and "skipped 3 already there" in again.stdout
    other = run(*KEYS, option, pattern, "--frames", "1-3", "--guides", *extra)
    assert isinstance(other.exception, InputError)
    assert "guides false → true" in other.exception.one_line()
