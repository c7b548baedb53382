"""No invented fills: every filled region of an inbetween lies where a key has that fill.

A layer drawn without guidelines changes expression between two keys (eyes close, the mouth
is redrawn, a tuft of hair is drawn in the first key only). Whatever is matched or carried,
no fill of an inbetween may stray from both keys' fills: a fill far from both is a blob the
artist never drew.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_sampling import sample_uniform
from scipy.spatial import cKDTree

from dilight_review import api
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Region, Scene
from dilight_review.scene.project import Project


def circle(cx: float, cy: float, rx: float, ry: float | None = None) -> np.ndarray:
    ry = rx if ry is None else ry
    k = 0.5522847498
    unit = np.array([(1, 0), (1, k), (k, 1), (0, 1), (-k, 1), (-1, k), (-1, 0), (-1, -k),
                     (-k, -1), (0, -1), (k, -1), (1, -k), (1, 0)], float)
    return unit * np.array([rx, ry]) + np.array([cx, cy])


def face(frame: int, eyes_open: float, smile: float, tuft: bool, shift: np.ndarray) -> Key:
    """A face: head, two eyes (filled, ``eyes_open`` their height share), a mouth stroke and
    optionally a filled tuft of hair; everything moved by ``shift``."""
    curves = [Curve("head", circle(256, 256, 120), closed=True),
              Curve("eye-l", circle(210, 230, 18, 18 * eyes_open + 1), closed=True),
              Curve("eye-r", circle(302, 230, 18, 18 * eyes_open + 1), closed=True),
              Curve("mouth", np.array([(200, 320), (230, 320 + smile), (282, 320 + smile),
                                       (312, 320)], float))]
    regions = [Region("skin", ("head",), "#f0c8a0"), Region("pupil-l", ("eye-l",), "#202020"),
               Region("pupil-r", ("eye-r",), "#202020")]
    if tuft:
        curves.append(Curve("tuft", circle(330, 150, 30, 15), stroke=None, closed=True))
        regions.append(Region("hair", ("tuft",), "#101010"))
    moved = tuple(curve.with_points(curve.points + shift) for curve in curves)
    return Key(frame, "", {"face": LayerKey(curves=moved, regions=tuple(regions))})


def fill_points(outlines: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([sample_uniform(path, 200) for path in outlines])


@given(st.floats(0.0, 0.3), st.floats(-30.0, 30.0), st.floats(-25.0, 25.0),
       st.floats(-25.0, 25.0))
@settings(max_examples=8, deadline=None)
def test_every_inbetween_fill_lies_on_a_fill_of_a_key(closed: float, smile: float,
                                                      dx: float, dy: float) -> None:
    shift = np.array([dx, dy])
    scene = Scene(512.0, 512.0, 24.0, (Layer("face", "face"),),
                  (face(1, 1.0, 10.0, True, np.zeros(2)), face(9, closed, smile, False, shift)))
    frames = api.inbetween(scene, Project())
    key_fills = [path for frame in (frames[0], frames[-1]) for drawable in frame.drawables
                 if drawable.kind == "fill" for path in drawable.paths]
    tree = cKDTree(fill_points(key_fills))
    move = math.hypot(dx, dy)
    for frame in frames[1:-1]:
        for drawable in frame.drawables:
            if drawable.kind != "fill":
                continue
            gaps, _ = tree.query(fill_points(list(drawable.paths)))
            # between the keys a fill may be on its way from one to the other, never farther
            # from both than the layer's whole move and the eyes' closing
            assert float(np.median(gaps)) <= move + 20.0, (frame.number, drawable.source_a,
                                                           drawable.source_b)
