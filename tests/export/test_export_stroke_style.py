"""Strokes as drawn through both exports: caps, joins and miter limits, an element's opacity
over its fill and stroke together; keys keep their own style at α = 0 and 1."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import resvg_py
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from dilight_review.engine.inbetween import key_frame, span_frames
from dilight_review.engine.types import LayerCorrespondence, Match, PairCorrespondence
from dilight_review.export.render import render_frame
from dilight_review.export.svg import frame_to_svg
from dilight_review.scene.io import load_scene
from dilight_review.scene.model import LINE_CAPS, LINE_JOINS, Curve, Key, Layer, LayerKey, Scene
from dilight_review.scene.project import Project

#: Pixels of skia's PNG and resvg's rendering of our SVG, compared premultiplied (a colour
#: under alpha 2 is noise), may differ by this much per channel: the two anti-alias a
#: diagonal edge differently by up to 0.17 of a pixel's coverage (the miter's sides here);
#: a cap or join drawn otherwise differs by 255. Only this share of the pixels may differ by
#: more than 2, and the mean absolute difference stays within 1 (in 0–255 units).
MAX_CHANNEL_ERROR = 48
MAX_SHARE_BEYOND_2 = 0.02
MAX_MEAN_ERROR = 1.0

KEY = """<svg xmlns="http://www.w3.org/2000/svg" width="200" height="120">
  <path id="butt" d="M20,20 L80,20" stroke="#000000" stroke-width="12" fill="none"
        stroke-linecap="butt"/>
  <path id="square" d="M20,50 L80,50" stroke="#000000" stroke-width="12" fill="none"
        stroke-linecap="square"/>
  <path id="miter" d="M110,40 L140,10 L170,40" stroke="#0000ff" stroke-width="10"
        fill="none" stroke-linejoin="miter" stroke-miterlimit="10"/>
  <path id="bevel" d="M110,80 L140,50 L170,80" stroke="#0000ff" stroke-width="10"
        fill="none" stroke-linejoin="bevel"/>
  <rect id="box" x="20" y="75" width="60" height="30" fill="#ff0000" stroke="#00ff00"
        stroke-width="10" opacity="0.5"/>
</svg>
"""


def key_scene(tmp_path: Path) -> Scene:
    path = tmp_path / "key.0001.svg"
    path.write_text(KEY, encoding="utf-8")
    return load_scene([path])


def resvg_pixels(document: str) -> np.ndarray:
    encoded = bytes(resvg_py.svg_to_bytes(svg_string=document))
    with Image.open(io.BytesIO(encoded)) as image:
        return np.asarray(image.convert("RGBA"), dtype=np.int32)


def premultiplied(pixels: np.ndarray) -> np.ndarray:
    """Straight RGBA ``(H, W, 4)`` in 0–255 to premultiplied, rounded, ``int32``."""
    alpha = pixels[..., 3:4]
    return np.concatenate([(pixels[..., :3] * alpha + 127) // 255, alpha], axis=2)


def test_png_export_matches_resvg_on_the_exported_svg(tmp_path: Path):
    scene = key_scene(tmp_path)
    frame = key_frame(scene, Project(), 0)
    ours = render_frame(frame, (200, 120), 200, 120, renderer="skia").astype(np.int32)
    theirs = resvg_pixels(frame_to_svg(frame, scene))
    assert theirs.shape == ours.shape
    difference = np.abs(premultiplied(ours) - premultiplied(theirs))
    assert difference.max() <= MAX_CHANNEL_ERROR
    assert np.mean(difference.max(axis=2) > 2) <= MAX_SHARE_BEYOND_2
    assert difference.mean() <= MAX_MEAN_ERROR
    # the caps and joins are drawn as the file says, not round
    assert ours[20, 15, 3] == 0  # a butt end stops at x = 20
    assert tuple(ours[44, 15]) == (0, 0, 0, 255)  # a square end reaches x = 14
    assert tuple(ours[13, 140]) == (0, 0, 255, 255)  # the miter's tip, beyond a round join
    assert ours[45, 140, 3] == 0  # the bevel is cut off there
    # the box's stroke over its fill, composited as one: the stroke at half opacity, with no
    # red showing through it; straight RGBA, so the colour is pure green at alpha ≈ 128
    r, g, b, a = ours[75, 50]
    assert (r, g, b) == (0, 255, 0) and abs(a - 128) <= 1
    r, g, b, a = ours[90, 50]
    assert (r, g, b) == (255, 0, 0) and abs(a - 128) <= 1


def test_svg_export_writes_the_styles_and_the_element_opacity(tmp_path: Path):
    scene = key_scene(tmp_path)
    document = frame_to_svg(key_frame(scene, Project(), 0), scene)
    assert 'stroke-linecap="butt"' in document and 'stroke-linecap="square"' in document
    assert 'stroke-linejoin="bevel"' in document
    assert 'stroke-linejoin="miter" stroke-miterlimit="10"' in document
    group = document.split('<g opacity="0.5"', 1)[1].split("</g>", 1)[0]
    assert 'id="box"' in group and 'stroke="#00ff00"' in group
    assert "fill-opacity" not in group and "stroke-opacity" not in group


line = np.array([[0.0, 0.0], [10.0, 20.0], [30.0, 20.0], [40.0, 0.0]])


@given(st.sampled_from(LINE_CAPS), st.sampled_from(LINE_JOINS), st.floats(1.0, 20.0),
       st.sampled_from(LINE_CAPS), st.sampled_from(LINE_JOINS), st.floats(1.0, 20.0))
@settings(max_examples=40, deadline=None)
def test_keys_keep_their_caps_and_joins(cap_i: str, join_i: str, limit_i: float,
                                        cap_j: str, join_j: str, limit_j: float):
    curve_i = Curve("c", line, linecap=cap_i, linejoin=join_i,  # type: ignore[arg-type]
                    miterlimit=limit_i)
    curve_j = Curve("c", line + 30.0, linecap=cap_j, linejoin=join_j,  # type: ignore[arg-type]
                    miterlimit=limit_j)
    scene = Scene(200.0, 100.0, layers=(Layer("art", "art"),),
                  keys=(Key(1, layers={"art": LayerKey(curves=(curve_i,))}),
                        Key(5, layers={"art": LayerKey(curves=(curve_j,))})))
    pair = PairCorrespondence(0, 1, {"art": LayerCorrespondence(
        "art", 0, 1, matches=(Match("c", "c", 0.0),))})
    frames = span_frames(scene, Project(), pair)
    styles = [(d.linecap, d.linejoin, d.miterlimit) for frame in frames
              for d in frame.drawables]
    assert styles[0] == (cap_i, join_i, limit_i)
    assert styles[-1] == (cap_j, join_j, limit_j)
    middle = frames[2]  # α = 0.5 with linear timing
    assert middle.alpha == 0.5
    # a matched pair keeps key i's caps and joins; the miter limit blends linearly
    assert styles[2][:2] == (cap_i, join_i)
    assert abs(styles[2][2] - (limit_i + limit_j) / 2) <= 1e-9 * max(limit_i, limit_j)
