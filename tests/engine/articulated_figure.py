"""A figure drawn in one layer whose legs turn about their own hips: the scenes of the
articulation tests (two keys, curves ``s0``, ``s1``, … in document order)."""

from __future__ import annotations

import math

import numpy as np

from dilight_review.engine.types import Similarity
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Region, Scene

HIP_LEFT = (225.0, 262.0)
HIP_RIGHT = (287.0, 262.0)


def stroke(start: tuple[float, float], end: tuple[float, float], bend: float) -> np.ndarray:
    """One cubic from ``start`` to ``end``, its handles pushed sideways by ``bend``."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    d = b - a
    side = np.array([-d[1], d[0]]) * bend
    return np.array([a, a + d / 3 + side, a + 2 * d / 3 + side, b])


def turn_about(centre: tuple[float, float], degrees: float) -> Similarity:
    turn = Similarity(1.0, math.radians(degrees))
    shift = np.asarray(centre) - turn.apply(np.asarray(centre))
    return Similarity(1.0, math.radians(degrees), float(shift[0]), float(shift[1]))


def leg(hip: tuple[float, float], side: float) -> list[np.ndarray]:
    """A leg hanging from ``hip``: two sides of a shin and two of a foot (four strokes)."""
    x, y = hip
    return [stroke((x - 8, y), (x - 8 + 4 * side, y + 80), 0.05),
            stroke((x + 8, y), (x + 8 + 4 * side, y + 80), -0.05),
            stroke((x - 8 + 4 * side, y + 80), (x + 25 * side, y + 92), 0.1),
            stroke((x + 8 + 4 * side, y + 80), (x + 25 * side, y + 92), -0.1)]


BODY = [stroke((200, 150), (312, 150), 0.1), stroke((200, 150), (200, 260), -0.1),
        stroke((312, 150), (312, 260), 0.1), stroke((200, 260), (312, 260), -0.1)]


def posed(left: float, right: float, body: bool = True) -> list[np.ndarray]:
    """The figure with the left leg turned by ``left`` degrees about its hip, the right by
    ``right`` about its own."""
    return ([*BODY] if body else []) + [
        *(turn_about(HIP_LEFT, left).apply(curve) for curve in leg(HIP_LEFT, -1.0)),
        *(turn_about(HIP_RIGHT, right).apply(curve) for curve in leg(HIP_RIGHT, 1.0))]


def scene_of(art_a: list[np.ndarray], art_b: list[np.ndarray],
             regions: tuple[Region, ...] = (), source: str = "") -> Scene:
    """Key i (frame 1) and key j (frame 9) of one layer ``figure``, each read from
    ``source``."""
    def key(frame: int, art: list[np.ndarray]) -> Key:
        curves = tuple(Curve(f"s{k}", points) for k, points in enumerate(art))
        return Key(frame, source, {"figure": LayerKey(curves=curves, regions=regions)})
    return Scene(512.0, 512.0, 24.0, (Layer("figure", "figure"),),
                 (key(1, art_a), key(9, art_b)))
