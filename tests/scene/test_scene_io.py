"""load_scene: frame numbers, layer merging, canvas and frame rate (docs/format.md,
"Loading a shot")."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from scene_svg_helpers import svg

from dilight_review.errors import InputError
from dilight_review.scene.io import frame_from_name, load_scene, write_scene_json

STROKE = '<path d="M0 0 L1 1" stroke="#000" fill="none"/>'


def layer(label: str, body: str = STROKE, attributes: str = "") -> str:
    return (f'<g inkscape:groupmode="layer" inkscape:label="{label}" {attributes}>'
            f"{body}</g>")


def write(folder: Path, name: str, body: str, size: str = 'width="200" height="100"') -> Path:
    path = folder / name
    path.write_text(svg(body, size), encoding="utf-8")
    return path


@pytest.mark.parametrize(("name", "frame"), [
    ("walk.0007.svg", 7), ("arm_v2.final.svg", 2), ("12-take3.svg", 3), ("key.svg", None),
    ("0000.json", 0),
])
def test_frame_from_name(name, frame):
    assert frame_from_name(Path(name)) == frame


def test_frames_from_names_sort_the_keys(tmp_path: Path):
    paths = [write(tmp_path, name, layer("a")) for name in ("s.0010.svg", "s.0002.svg")]
    scene = load_scene(paths)
    assert [key.frame for key in scene.keys] == [2, 10]
    assert [key.source for key in scene.keys] == [str(paths[1]), str(paths[0])]


def test_names_without_digits_take_their_position(tmp_path: Path):
    paths = [write(tmp_path, name, layer("a")) for name in ("first.svg", "second.svg", "x9.svg")]
    assert [key.frame for key in load_scene(paths).keys] == [1, 2, 9]


def test_explicit_frames_override_names(tmp_path: Path):
    paths = [write(tmp_path, name, layer("a")) for name in ("s.0001.svg", "s.0002.svg")]
    scene = load_scene(paths, frames=[20, 10])
    assert [(key.frame, key.source) for key in scene.keys] == [(10, str(paths[1])),
                                                               (20, str(paths[0]))]


def test_duplicate_frames_name_both_files(tmp_path: Path):
    first = write(tmp_path, "a.0003.svg", layer("a"))
    second = write(tmp_path, "b.3.svg", layer("a"))
    with pytest.raises(InputError) as caught:
        load_scene([first, second])
    assert str(first) in str(caught.value) and str(second) in str(caught.value)
    assert "frame 3" in str(caught.value)


def test_layers_are_merged_first_seen_parents_first_hidden_only_if_hidden_everywhere(
        tmp_path: Path):
    one = write(tmp_path, "k.1.svg", layer("body", layer("arm")) + layer("legs", attributes=
                                                                         'style="display:none"'))
    two = write(tmp_path, "k.2.svg", layer("head") + layer("body", layer("tail") + layer("arm"))
                + layer("legs", attributes='style="display:none"'))
    three = write(tmp_path, "k.3.svg", layer("body", layer("arm", attributes='display="none"')))
    scene = load_scene([three, one, two])
    assert [layer.path for layer in scene.layers] == [
        "body", "body/arm", "legs", "head", "body/tail"]
    hidden = {layer.path: layer.hidden for layer in scene.layers}
    assert hidden == {"body": False, "body/arm": False, "legs": True, "head": False,
                      "body/tail": False}
    assert scene.keys[2].layer("body/arm").hidden
    assert scene.keys[0].layer("head").curves == ()  # absent in key 1: empty


def test_canvas_from_first_key_fps_default_and_override(tmp_path: Path):
    late = write(tmp_path, "k.5.svg", layer("a"), 'width="640" height="480"')
    early = write(tmp_path, "k.4.svg", layer("a"), 'width="10mm" height="20mm"')
    scene = load_scene([late, early])
    assert (scene.width, scene.height) == pytest.approx((96 / 2.54, 2 * 96 / 2.54))
    assert scene.fps == 24.0
    assert load_scene([late], fps=12).fps == 12.0


def test_json_and_svg_keys_mix(tmp_path: Path):
    svg_path = write(tmp_path, "k.1.svg", layer("a"))
    json_path = tmp_path / "rest.json"
    write_scene_json(load_scene([write(tmp_path, "k.2.svg", layer("b")),
                                 write(tmp_path, "k.3.svg", layer("a"))], fps=8), json_path)
    scene = load_scene([json_path, svg_path])
    assert [key.frame for key in scene.keys] == [1, 2, 3]
    assert [layer.path for layer in scene.layers] == ["a", "b"]
    assert scene.fps == 8.0
    single = tmp_path / "one.json"
    write_scene_json(load_scene([svg_path]), single)
    assert [key.frame for key in load_scene([single], frames=[40]).keys] == [40]
    with pytest.raises(InputError, match="exactly one key; this one has 2"):
        load_scene([json_path], frames=[5])


@pytest.mark.parametrize(("arguments", "match"), [
    ({"paths": []}, "no key-frame files"),
    ({"paths": ["a.svg"], "frames": [1, 2]}, "2 frame numbers for 1 files"),
    ({"paths": ["a.svg"], "frames": ["1"]}, r"frames\[0\]: '1' is not a frame number"),
    ({"paths": ["a.svg"], "fps": 0}, "fps: 0 is not a frame rate"),
    ({"paths": ["a.svg"], "fps": float("nan")}, "fps: nan is not a frame rate"),
    ({"paths": ["a.svg"], "fps": True}, "fps: True is not a frame rate"),
])
def test_bad_arguments(arguments, match):
    with pytest.raises(InputError, match=match):
        load_scene(**arguments)


def test_missing_file_unknown_suffix_and_directory(tmp_path: Path):
    with pytest.raises(InputError, match="cannot read the file"):
        load_scene([tmp_path / "missing.svg"])
    other = tmp_path / "drawing.png"
    other.write_bytes(b"\x89PNG")
    with pytest.raises(InputError, match=r"unsupported file type '\.png'"):
        load_scene([other])
    folder = tmp_path / "folder.svg"
    folder.mkdir()
    with pytest.raises(InputError, match="cannot read the file"):
        load_scene([folder])


def test_scene_reading_does_not_import_the_terminal_interface():
    code = ("import sys, dilight_review.scene.io, dilight_review.scene.svg, "
            "dilight_review.scene.json_format; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('textual', 'rich')))")
    root = Path(__file__).resolve().parents[2]
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=root, env={"PYTHONPATH": str(root)}, check=True)
    assert result.stdout.strip() == "[]"
