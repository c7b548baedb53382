"""load_scene's warnings and canvas choices: keys that share no layer, a layer missing in some
keys, a canvas guessed for SVG without a size, --canvas, sizes in physical units, and frame
numbers with a minus sign (docs/format.md, "Loading a shot")."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from scene_svg_helpers import svg

from dilight_review.cli import cli
from dilight_review.errors import InputError
from dilight_review.scene.io import frame_from_name, load_scene, parse_canvas

STROKE = '<path d="M0 0 L10 10" stroke="#000" fill="none"/>'


def write(folder: Path, name: str, body: str, size: str = 'width="200" height="100"') -> Path:
    path = folder / name
    path.write_text(svg(body, size), encoding="utf-8")
    return path


def inkscape_layer(label: str) -> str:
    return f'<g inkscape:groupmode="layer" inkscape:label="{label}">{STROKE}</g>'


def test_a_plain_key_and_an_inkscape_key_share_no_layer(tmp_path):
    plain = write(tmp_path, "walk.0001.svg", STROKE)
    layered = write(tmp_path, "walk.0009.svg", inkscape_layer("arm"))
    scene = load_scene([plain, layered])
    assert len(scene.warnings) == 1
    (warning,) = scene.warnings
    assert "frame 1" in warning and "frame 9" in warning and "share no layer" in warning


def test_a_layer_missing_in_one_key_is_named(tmp_path):
    first = write(tmp_path, "a.0001.svg", inkscape_layer("arm") + inkscape_layer("leg"))
    second = write(tmp_path, "a.0002.svg", inkscape_layer("arm"))
    scene = load_scene([first, second])
    assert scene.warnings == (f"layer leg is missing in frame 2 ({second}) of 2 keys: it "
                              "appears or vanishes there",)


def test_keys_that_agree_give_no_warning(tmp_path):
    paths = [write(tmp_path, f"a.000{k}.svg", inkscape_layer("arm")) for k in (1, 2)]
    assert load_scene(paths).warnings == ()


def opentoonz(x: float) -> str:
    """An OpenToonz-shaped drawing (no size; moved into its own box) ending at x."""
    return (f'<g transform="translate(0,0)" stroke-width="0" fill="none">'
            f'<path style="stroke:rgb(0,0,0)" stroke-width="2.0 " d="M 0 0 L {x} 50"/></g>')


def test_canvas_of_files_without_a_size_is_the_union_with_a_warning(tmp_path):
    paths = [write(tmp_path, "ot.0001.svg", opentoonz(120), ""),
             write(tmp_path, "ot.0002.svg", opentoonz(240), "")]
    scene = load_scene(paths)
    assert (scene.width, scene.height) == (240.0, 50.0)
    assert any("no width, height or viewBox" in warning and "240×50" in warning
               for warning in scene.warnings)
    chosen = load_scene(paths, canvas=(640.0, 480.0))
    assert (chosen.width, chosen.height) == (640.0, 480.0)
    assert not any("viewBox" in warning for warning in chosen.warnings)


def test_physical_units_warn_once_for_all_files(tmp_path):
    size = 'width="460.8pt" height="259.2pt" viewBox="0 0 460.8 259.2"'
    paths = [write(tmp_path, f"k.000{k}.svg", STROKE, size) for k in (1, 2, 3)]
    warnings = [warning for warning in load_scene(paths).warnings if " pt " in warning]
    assert len(warnings) == 1 and "and 2 more" in warnings[0]


@pytest.mark.parametrize(("name", "frame"), [("arm.-003.svg", -3), ("arm_-12.svg", -12),
                                             ("-5.svg", -5), ("walk-0003.svg", 3),
                                             ("walk.0007.svg", 7)])
def test_frame_numbers_with_a_minus_as_nuke_writes_them(name, frame):
    assert frame_from_name(Path(name)) == frame


@pytest.mark.parametrize("text", ["1920", "0x10", "axb", "10x-5"])
def test_canvas_option_refuses_what_is_no_size(text):
    with pytest.raises(InputError, match="--canvas"):
        parse_canvas(text)


def test_info_prints_warnings_on_stderr_and_in_json(tmp_path):
    plain = write(tmp_path, "walk.0001.svg", STROKE)
    layered = write(tmp_path, "walk.0009.svg", inkscape_layer("arm"))
    result = CliRunner().invoke(cli, ["info", "--format", "json", str(plain), str(layered)])
    assert result.exit_code == 0
    summary = json.loads(result.stdout)
    assert len(summary["warnings"]) == 1 and "share no layer" in summary["warnings"][0]
    assert result.stderr.count("dilight: warning: ") == 1


def test_info_canvas_option_sets_the_canvas(tmp_path):
    paths = [write(tmp_path, "ot.0001.svg", opentoonz(120), "")]
    result = CliRunner().invoke(cli, ["info", "--format", "json", "--canvas", "1920x1080",
                                      str(paths[0])])
    assert result.exit_code == 0
    assert json.loads(result.stdout)["canvas"] == {"width": 1920.0, "height": 1080.0}
    bad = CliRunner().invoke(cli, ["info", "--canvas", "wide", str(paths[0])])
    assert bad.exit_code == 2 and "--canvas" in bad.stderr
