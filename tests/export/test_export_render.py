"""The rasteriser: both back ends agree, alpha is straight, sizes and stroke widths scale,
fill rules and guides behave as SVG says."""

from __future__ import annotations

import numpy as np
import pytest
from export_helpers import (
    SCENE_HEIGHT,
    SCENE_WIDTH,
    line,
    line_art_frame,
    rectangle,
)

from benchmarks.export import mean_abs_error
from dilight_review.engine.types import Drawable, Frame
from dilight_review.errors import InputError
from dilight_review.export import render
from dilight_review.export.paint import parse_color
from dilight_review.export.render import (
    output_size,
    render_frame,
    resolve_renderer,
    unpremultiply,
)

SIZE = (SCENE_WIDTH, SCENE_HEIGHT)
#: The agreement bound: a mean absolute error of 1/255 per channel, in 0–255 units.
AGREEMENT = 1.0


def frame_of(*drawables: Drawable) -> Frame:
    return Frame(1, (0, 1), 0.0, None, tuple(drawables))


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("background", [None, (255, 255, 255, 255)])
def test_back_ends_agree_on_line_art(seed: int, background: tuple[int, int, int, int] | None):
    frame = line_art_frame(seed)
    skia_pixels = render_frame(frame, SIZE, 640, 360, background=background, renderer="skia")
    resvg_pixels = render_frame(frame, SIZE, 640, 360, background=background,
                                renderer="resvg")
    assert skia_pixels.shape == resvg_pixels.shape == (360, 640, 4)
    assert (skia_pixels[..., 3] > 0).mean() > 0.08, "the frame paints too little to test"
    error = mean_abs_error(skia_pixels, resvg_pixels)
    assert error.max() <= AGREEMENT, f"mean absolute error per channel {error}"


@pytest.mark.parametrize(("scale", "strokes", "fills"), [(0.5, 30, 4), (2.0, 60, 8)])
def test_back_ends_agree_at_other_sizes(scale: float, strokes: int, fills: int):
    # The back ends' anti-aliasing differs by about 0.1 pixel of coverage per unit of edge
    # length (skia's analytic coverage against resvg's supersampling), so the error grows
    # with edge length per output pixel: the half-size frame has line art as dense per
    # pixel as the full-size ones, not the same drawing squeezed.
    frame = line_art_frame(5, strokes=strokes, fills=fills)
    width, height = output_size(SIZE, scale=scale)
    a = render_frame(frame, SIZE, width, height, renderer="skia")
    b = render_frame(frame, SIZE, width, height, renderer="resvg")
    assert mean_abs_error(a, b).max() <= AGREEMENT


def test_back_ends_agree_at_16_bits():
    frame = line_art_frame(3)
    a = render_frame(frame, SIZE, 640, 360, depth=16, renderer="skia")
    b = render_frame(frame, SIZE, 640, 360, depth=16, renderer="resvg")
    assert a.dtype == b.dtype == np.uint16
    assert mean_abs_error(a, b).max() <= AGREEMENT


def test_half_red_over_nothing_is_straight_alpha():
    red = Drawable("a", "fill", (rectangle(10, 10, 50, 30),), "#ff0000", opacity=0.5)
    for backend in ("skia", "resvg"):
        pixels = render_frame(frame_of(red), (64, 40), 64, 40, renderer=backend)
        assert tuple(pixels[20, 30]) == (255, 0, 0, 128), backend
        assert tuple(pixels[2, 2]) == (0, 0, 0, 0), backend
        deep = render_frame(frame_of(red), (64, 40), 64, 40, depth=16, renderer=backend)
        assert deep.dtype == np.uint16
        assert tuple(deep[20, 30, :3]) == (65535, 0, 0), backend
        assert abs(int(deep[20, 30, 3]) - 32768) <= 128, backend


def test_16_bit_uses_the_extra_precision():
    # An opacity between two 8-bit steps shows in the 16-bit alpha, not only as v·257.
    grey = Drawable("a", "fill", (rectangle(0, 0, 20, 20),), "#808080", opacity=0.3)
    deep = render_frame(frame_of(grey), (20, 20), 20, 20, depth=16, renderer="skia")
    assert abs(int(deep[10, 10, 3]) - round(0.3 * 65535)) <= 2
    assert int(deep[10, 10, 3]) % 257 != 0


def test_stroke_width_scales_with_the_frame():
    stroke = Drawable("a", "stroke", (line((10, 20), (90, 20)),), "#000000", stroke_width=4.0)
    small = render_frame(frame_of(stroke), (100, 40), 100, 40, renderer="skia")
    large = render_frame(frame_of(stroke), (100, 40), 300, 120, renderer="skia")
    column_small = (small[:, 50, 3] > 127).sum()
    column_large = (large[:, 150, 3] > 127).sum()
    assert column_small == 4
    assert column_large == 12


def test_round_caps_reach_past_the_end_points():
    stroke = Drawable("a", "stroke", (line((20, 20), (60, 20)),), "#000000", stroke_width=10.0)
    for backend in ("skia", "resvg"):
        pixels = render_frame(frame_of(stroke), (80, 40), 80, 40, renderer=backend)
        assert pixels[20, 16, 3] == 255, backend  # inside the round cap
        assert pixels[15, 15, 3] < 32, backend  # a square cap would cover this corner
        assert pixels[20, 66, 3] == 0, backend  # past the far cap


@pytest.mark.parametrize("backend", ["skia", "resvg"])
def test_fill_rules(backend: str):
    outer = rectangle(10, 10, 70, 70)
    inner = rectangle(30, 30, 50, 50)  # same winding: a hole only under evenodd
    for rule, centre_alpha in (("nonzero", 255), ("evenodd", 0)):
        fill = Drawable("a", "fill", (outer, inner), "#0000ff", fill_rule=rule)  # type: ignore[arg-type]
        pixels = render_frame(frame_of(fill), (80, 80), 80, 80, renderer=backend)
        assert pixels[40, 40, 3] == centre_alpha, rule
        assert pixels[20, 20, 3] == 255, rule


def test_guides_only_when_asked():
    guide = Drawable("a", "stroke", (line((0, 10), (40, 10)),), "#4fa3ff", stroke_width=4.0,
                     guide=True)
    art = Drawable("a", "stroke", (line((0, 30), (40, 30)),), "#000000", stroke_width=4.0)
    frame = frame_of(guide, art)
    plain = render_frame(frame, (40, 40), 40, 40, renderer="skia")
    with_guides = render_frame(frame, (40, 40), 40, 40, guides=True, renderer="skia")
    assert plain[10, 20, 3] == 0 and plain[30, 20, 3] == 255
    assert tuple(with_guides[10, 20]) == (0x4F, 0xA3, 0xFF, 255)


def test_background_fills_the_frame():
    pixels = render_frame(frame_of(), (10, 10), 10, 10, background=(10, 20, 30, 255),
                          renderer="skia")
    assert (pixels == np.array([10, 20, 30, 255], dtype=np.uint8)).all()
    veiled = render_frame(frame_of(), (10, 10), 10, 10, background=(10, 20, 30, 128),
                          renderer="resvg")
    assert tuple(veiled[5, 5]) == (10, 20, 30, 128)


def test_paint_order_follows_the_frame():
    below = Drawable("a", "fill", (rectangle(0, 0, 20, 20),), "#ff0000")
    above = Drawable("a", "fill", (rectangle(5, 5, 15, 15),), "#00ff00")
    for backend in ("skia", "resvg"):
        pixels = render_frame(frame_of(below, above), (20, 20), 20, 20, renderer=backend)
        assert tuple(pixels[10, 10]) == (0, 255, 0, 255)
        pixels = render_frame(frame_of(above, below), (20, 20), 20, 20, renderer=backend)
        assert tuple(pixels[10, 10]) == (255, 0, 0, 255)


def test_unpremultiply_rounds_to_nearest():
    pixels = np.array([[[64, 32, 0, 128], [0, 0, 0, 0], [10, 20, 30, 255]]], dtype=np.uint8)
    out = unpremultiply(pixels.copy())
    assert out[0, 0].tolist() == [128, 64, 0, 128]
    assert out[0, 1].tolist() == [0, 0, 0, 0]
    assert out[0, 2].tolist() == [10, 20, 30, 255]


def test_colours_and_sizes_are_checked():
    assert parse_color("#fff") == (255, 255, 255, 255)
    assert parse_color("#11223344") == (0x11, 0x22, 0x33, 0x44)
    assert parse_color("0, 128, 255") == (0, 128, 255, 255)
    assert parse_color("none") == (0, 0, 0, 0)
    with pytest.raises(InputError, match="not a colour"):
        parse_color("#12345")
    with pytest.raises(InputError, match="not a colour"):
        parse_color("300,0,0")
    assert output_size((1920, 1080), width=960) == (960, 540)
    assert output_size((1920, 1080), scale=0.5) == (960, 540)
    with pytest.raises(InputError, match="not both"):
        output_size((1920, 1080), width=960, scale=0.5)
    with pytest.raises(InputError, match="limit"):
        output_size((1920, 1080), scale=100)
    with pytest.raises(InputError, match="8 or 16"):
        render_frame(frame_of(), (10, 10), 10, 10, depth=12)
    with pytest.raises(InputError, match="unknown renderer"):
        render_frame(frame_of(), (10, 10), 10, 10, renderer="cairo")


def test_auto_falls_back_to_resvg_when_skia_cannot_load(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(render, "_skia_state", (None, "ImportError: libEGL.so.1"))
    monkeypatch.setattr(render, "_fallback_notice", None)
    assert render.renderer_notice() is None
    assert resolve_renderer("auto") == "resvg"
    notice = render.renderer_notice()
    assert notice is not None and "libEGL" in notice and "resvg" in notice
    assert render.renderer_notice() == notice
    with pytest.raises(InputError, match="skia-python cannot be loaded"):
        resolve_renderer("skia")
    red = Drawable("a", "fill", (rectangle(0, 0, 10, 10),), "#ff0000")
    assert tuple(render_frame(frame_of(red), (10, 10), 10, 10)[5, 5]) == (255, 0, 0, 255)


def test_bundled_samples_render_alike():
    from pathlib import Path

    samples = Path(__file__).resolve().parents[2] / "dilight_review" / "samples"
    sample_files = sorted(samples.glob("*/*.svg")) if samples.is_dir() else []
    if not sample_files:
        pytest.skip("no bundled samples (dilight_review/samples/*/*.svg) to render")
    try:
        from dilight_review.scene.io import load_scene
    except ImportError as missing:
        pytest.skip(f"the scene loader is not available yet ({missing})")
    from export_helpers import key_frames

    compared = 0
    for folder in sorted({path.parent for path in sample_files}):
        scene = load_scene(sorted(folder.glob("*.svg")))
        for frame in key_frames(scene):
            size = (scene.width, scene.height)
            width, height = output_size(size)
            for background in (None, (255, 255, 255, 255)):
                a = render_frame(frame, size, width, height, background=background,
                                 guides=True, renderer="skia")
                b = render_frame(frame, size, width, height, background=background,
                                 guides=True, renderer="resvg")
                error = mean_abs_error(a, b)
                assert error.max() <= AGREEMENT, f"{folder.name} frame {frame.number}: {error}"
                compared += 1
    assert compared > 0
