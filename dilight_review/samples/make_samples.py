#!/usr/bin/env python3
"""Regenerate the bundled sample scenes (key-frame SVGs) beside this script.

    python dilight_review/samples/make_samples.py

Three scenes, each a folder of Inkscape SVGs named ``NAME.####.svg`` where ``####`` is the
key's frame in the shot (24 fps):

    bouncing-ball/ball.0001.svg ...   timing, squash and stretch
    limb-swing/arm.0001.svg ...       a two-joint arm (nested layers, pivots)
    head-turn/head.0001.svg ...       front -> three-quarter -> profile (hidden layers, z changes)

Every stroke is built in the local frame of its body part as a list of anchor points (a
Catmull-Rom spline turned into cubic Bezier segments), then posed per key: rotation about
joint pivots, squash and stretch, bends and a simple 3-D proxy for the head. Each final-art
element carries ``data-dilight-truth``, the identity of the stroke across keys, so the scenes
double as ground truth for stroke correspondence. Guidelines carry it too.

Only the standard library and numpy are used, and the output is deterministic.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

WIDTH, HEIGHT = 1920, 1080
INK = "#1a1a1a"
GUIDE_BLUE = "#4fa3ff"
GUIDE_RED = "#ff5a5a"
PIVOT_STYLE = "fill:none;stroke:#ff00ff;stroke-width:1"

NS_INKSCAPE = "http://www.inkscape.org/namespaces/inkscape"
NS_SODIPODI = "http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"


# ----------------------------------------------------------------------------------------
# Small deterministic helpers
# ----------------------------------------------------------------------------------------


def _hash(*parts: object) -> int:
    """A stable 32-bit hash of ``parts`` (Python's ``hash`` is salted per process)."""
    text = "/".join(str(p) for p in parts)
    return int(hashlib.md5(text.encode("utf-8")).hexdigest()[:8], 16)


def _unit(*parts: object) -> float:
    """A stable pseudo-random number in [-1, 1)."""
    return _hash(*parts) / 2**31 - 1.0


def rot(deg: float) -> np.ndarray:
    """2x2 rotation matrix; positive angles turn clockwise on screen (y points down)."""
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def rotate(points, deg: float, about=(0.0, 0.0)) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    o = np.asarray(about, dtype=float)
    return (p - o) @ rot(deg).T + o


def ellipse_pts(cx, cy, rx, ry, n=8, start=-90.0, tilt=0.0) -> np.ndarray:
    """``n`` anchor points on an ellipse, starting at angle ``start`` (degrees, clockwise)."""
    a = np.radians(start + np.arange(n) * 360.0 / n)
    p = np.stack([rx * np.cos(a), ry * np.sin(a)], axis=1)
    return p @ rot(tilt).T + np.array([cx, cy])


def circle_tension(n: int) -> float:
    """Catmull-Rom tangent factor that makes ``n`` anchors on a circle a near-exact circle."""
    return (4.0 / 3.0) * math.tan(math.pi / (2 * n)) / (2.0 * math.sin(2 * math.pi / n))


def mix_color(a: str, b: str, t: float) -> str:
    """``#rrggbb`` between ``a`` (t = 0) and ``b`` (t = 1)."""
    t = min(1.0, max(0.0, t))
    ca = [int(a[i : i + 2], 16) for i in (1, 3, 5)]
    cb = [int(b[i : i + 2], 16) for i in (1, 3, 5)]
    return "#" + "".join(f"{round((1 - t) * x + t * y):02x}" for x, y in zip(ca, cb, strict=True))


def jitter(points, amp: float, *seed: object) -> np.ndarray:
    """Hand wobble: move each anchor by up to ``amp`` units, the same for the same seed."""
    p = np.array(points, dtype=float)
    for i in range(len(p)):
        p[i, 0] += amp * _unit(*seed, i, "x")
        p[i, 1] += amp * _unit(*seed, i, "y")
    return p


def smooth(points, closed=False, corners=(), tension=1.0 / 6.0) -> np.ndarray:
    """Cubic Bezier control points (3n+1, 2) of the Catmull-Rom spline through ``points``.

    ``corners`` are anchor indices where the curve turns sharply: there each handle points
    at its own neighbour instead of sharing one tangent.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    if n < 2:
        raise ValueError("a stroke needs two anchors")
    if closed:
        prev, nxt = np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)
    else:
        prev = np.vstack([2 * p[0] - p[1], p[:-1]])
        nxt = np.vstack([p[1:], 2 * p[-1] - p[-2]])
    t_out = (nxt - prev) * tension
    t_in = t_out.copy()
    for c in corners:
        c %= n
        t_out[c] = (nxt[c] - p[c]) * 2 * tension
        t_in[c] = (p[c] - prev[c]) * 2 * tension
    segs = n if closed else n - 1
    ctrl = [p[0]]
    for i in range(segs):
        j = (i + 1) % n
        ctrl += [p[i] + t_out[i], p[j] - t_in[j], p[j]]
    return np.array(ctrl)


def fmt(v: float) -> str:
    s = f"{v:.2f}"
    return "0.00" if s == "-0.00" else s


def path_data(ctrl: np.ndarray, closed: bool) -> str:
    parts = [f"M {fmt(ctrl[0, 0])},{fmt(ctrl[0, 1])}"]
    for i in range(1, len(ctrl), 3):
        parts.append("C " + " ".join(f"{fmt(x)},{fmt(y)}" for x, y in ctrl[i : i + 3]))
    if closed:
        parts.append("Z")
    return " ".join(parts)


# ----------------------------------------------------------------------------------------
# Styles
# ----------------------------------------------------------------------------------------


def ink(width: float, color: str = INK, opacity: float | None = None) -> str:
    s = (
        f"fill:none;stroke:{color};stroke-width:{width:g};"
        "stroke-linecap:round;stroke-linejoin:round"
    )
    if opacity is not None:
        s += f";stroke-opacity:{opacity:g}"
    return s


def paint(color: str, opacity: float | None = None) -> str:
    s = f"fill:{color};fill-rule:nonzero;stroke:none"
    if opacity is not None:
        s += f";fill-opacity:{opacity:g}"
    return s


def paint_ink(color: str, width: float, line: str = INK) -> str:
    return (
        f"fill:{color};fill-rule:nonzero;stroke:{line};stroke-width:{width:g};"
        "stroke-linecap:round;stroke-linejoin:round"
    )


def guide_style(color: str = GUIDE_BLUE) -> str:
    return f"fill:none;stroke:{color};stroke-width:2;stroke-linecap:round;opacity:0.7"


# ----------------------------------------------------------------------------------------
# Document model
# ----------------------------------------------------------------------------------------


@dataclass
class Stroke:
    """One ``<path>``: anchor points in canvas units, drawn as a smooth cubic spline."""

    truth: str
    points: np.ndarray | Sequence[Sequence[float]]  # anchors (n, 2)
    style: str
    closed: bool = False
    corners: tuple[int, ...] = ()
    tension: float = 1.0 / 6.0
    stack: int = 5  # paint group inside the layer: lower first; shuffled only within a group

    def ctrl(self) -> np.ndarray:
        if self.points is None:
            raise ValueError(f"{self.truth}: no visible points")
        return smooth(self.points, self.closed, self.corners, self.tension)


@dataclass
class Layer:
    label: str
    z: int | None = None
    hidden: bool = False
    pivot: tuple | None = None  # (name, (x, y))
    guides_on_top: bool = False  # roughs above the clean art (e.g. over an opaque floor)
    guides: list = field(default_factory=list)
    art: list = field(default_factory=list)
    sub: list = field(default_factory=list)


class Writer:
    """Writes one key frame; varies stroke order, direction and ids the way redrawing does."""

    def __init__(self, scene: str, key_index: int):
        self.scene = scene
        self.k = key_index
        self.ids: set[str] = set()
        self.lines: list[str] = []

    def unique(self, base: str) -> str:
        name, n = base, 2
        while name in self.ids:
            name, n = f"{base}-{n}", n + 1
        self.ids.add(name)
        return name

    def element_id(self, truth: str) -> str:
        # The first key uses the artist's names; in later keys some strokes were redrawn and
        # carry Inkscape's automatic ids instead.
        h = _hash(self.scene, truth, "id", self.k)
        if self.k > 0 and h % 4 == 0:
            return self.unique(f"path{1000 + h % 9000}")
        return self.unique(truth)

    def reversed_here(self, truth: str) -> bool:
        return _hash(self.scene, truth, "direction", self.k) % 4 == 0

    def order(self, strokes: list, tag: str) -> list:
        """Stable by paint group; inside a group, neighbours swap now and then."""
        out: list = []
        for stack in sorted({s.stack for s in strokes}):
            group = [s for s in strokes if s.stack == stack]
            if self.k > 0:
                for i in range(len(group) - 1):
                    if _hash(self.scene, tag, stack, "order", self.k, i) % 3 == 0:
                        group[i], group[i + 1] = group[i + 1], group[i]
            out += group
        return out

    def path(self, s: Stroke, indent: str) -> None:
        ctrl = s.ctrl()
        if self.reversed_here(s.truth):
            ctrl = ctrl[::-1]
        self.lines.append(
            f"{indent}<path id={quoteattr(self.element_id(s.truth))} "
            f"data-dilight-truth={quoteattr(s.truth)} style={quoteattr(s.style)} "
            f"d={quoteattr(path_data(ctrl, s.closed))}/>"
        )

    def layer(self, layer: Layer, indent: str) -> None:
        attrs = (
            f'inkscape:groupmode="layer" inkscape:label={quoteattr(layer.label)} '
            f"id={quoteattr(self.unique('layer-' + layer.label))}"
        )
        if layer.z is not None:
            attrs += f' data-dilight-z="{layer.z}"'
        attrs += ' style="display:none"' if layer.hidden else ' style="display:inline"'
        self.lines.append(f"{indent}<g {attrs}>")
        inner = indent + "  "
        if not layer.guides_on_top:
            self.guides(layer, inner)
        for s in self.order(list(layer.art), layer.label):
            self.path(s, inner)
        if layer.guides_on_top:
            self.guides(layer, inner)
        if layer.pivot is not None:
            name, (x, y) = layer.pivot
            self.lines.append(
                f"{inner}<circle id={quoteattr(self.unique('pivot-' + name))} "
                f'data-dilight-role="pivot" inkscape:label="pivot" '
                f'cx="{fmt(x)}" cy="{fmt(y)}" r="6" style="{PIVOT_STYLE}"/>'
            )
        for sub in layer.sub:
            self.layer(sub, inner)
        self.lines.append(f"{indent}</g>")

    def guides(self, layer: Layer, inner: str) -> None:
        if layer.guides:
            gid = self.unique(f"{layer.label}-guides")
            self.lines.append(
                f'{inner}<g inkscape:groupmode="layer" inkscape:label="guides" id="{gid}">'
            )
            for g in self.order(list(layer.guides), layer.label + "/guides"):
                self.path(g, inner + "  ")
            self.lines.append(f"{inner}</g>")

    def document(self, layers: list, title: str) -> str:
        self.lines = [
            '<?xml version="1.0" encoding="UTF-8" standalone="no"?>',
            f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="{NS_INKSCAPE}" '
            f'xmlns:sodipodi="{NS_SODIPODI}" width="{WIDTH}" height="{HEIGHT}" '
            f'viewBox="0 0 {WIDTH} {HEIGHT}" version="1.1" id="svg1">',
            f"  <title id=\"title1\">{title}</title>",
            '  <sodipodi:namedview id="namedview1" pagecolor="#ffffff" bordercolor="#666666" '
            'inkscape:pageopacity="1" inkscape:document-units="px"/>',
        ]
        self.ids.update({"svg1", "title1", "namedview1"})
        # Paint order in the file is the z order (Inkscape draws in document order).
        for layer in sorted(layers, key=lambda l: (l.z if l.z is not None else 0)):
            self.layer(layer, "  ")
        self.lines.append("</svg>")
        return "\n".join(self.lines) + "\n"


def write_scene(folder: str, stem: str, keys: list, title: str) -> list[str]:
    """``keys``: list of (frame, layers). Writes ``folder/stem.####.svg``; returns the paths."""
    out_dir = os.path.join(HERE, folder)
    os.makedirs(out_dir, exist_ok=True)
    for name in os.listdir(out_dir):  # drop keys of an older layout
        if name.startswith(stem + ".") and name.endswith(".svg"):
            os.remove(os.path.join(out_dir, name))
    written = []
    for k, (frame, layers) in enumerate(keys):
        text = Writer(folder, k).document(layers, f"{title}, key {k + 1} (frame {frame})")
        path = os.path.join(out_dir, f"{stem}.{frame:04d}.svg")
        with open(path, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        written.append(path)
    return written


# ----------------------------------------------------------------------------------------
# Scene 1: bouncing ball
# ----------------------------------------------------------------------------------------

BALL_R = 100.0
FLOOR_EDGE = 800.0  # back edge of the floor (the ground line)
CONTACT_Y = 930.0  # where the ball touches the floor

BALL_KEYS = [
    # frame, centre, squash across / along the line of action, the line's angle, spin,
    # taper (the trailing end narrows; trail = +1 when local +y trails, -1 when it leads),
    # flatten (where the ball meets the floor)
    dict(frame=1, c=(400.0, 300.0), sx=1.0, sy=1.0, phi=0.0, spin=0.0, taper=0.0, trail=1,
         flat=None),  # top of the arc
    dict(frame=5, c=(640.0, 443.0), sx=0.94, sy=1.07, phi=-22.0, spin=11.0, taper=0.05,
         trail=-1, flat=None),  # falling: a quarter of the drop, the spacing opens up
    dict(frame=9, c=(880.0, CONTACT_Y - 57.0), sx=1.32, sy=0.7, phi=0.0, spin=22.0, taper=0.0,
         trail=1, flat=(0.45, 0.4)),  # contact: squash
    dict(frame=11, c=(1000.0, 720.0), sx=0.8, sy=1.3, phi=28.0, spin=30.0, taper=0.14,
         trail=1, flat=None),  # rebound: stretch along the way it goes
    dict(frame=15, c=(1240.0, 420.0), sx=0.97, sy=1.04, phi=36.0, spin=44.0, taper=0.03,
         trail=1, flat=None),  # rising, slowing down
    dict(frame=19, c=(1480.0, 330.0), sx=1.0, sy=1.0, phi=0.0, spin=58.0, taper=0.0, trail=1,
         flat=None),  # top of the next arc
]


def ball_map(points, key: dict, spin=True, flatten=True) -> np.ndarray:
    """Ball-local unit coordinates -> canvas, for one key (spin, squash/stretch, flatten)."""
    p = np.asarray(points, dtype=float)
    if spin:
        p = p @ rot(key["spin"]).T
    p = p * BALL_R
    q = p @ rot(-key["phi"]).T  # into the frame of the line of action (local +y trails)
    q[:, 0] *= key["sx"]
    q[:, 1] *= key["sy"]
    if key["taper"]:
        q[:, 0] *= 1.0 - key["taper"] * key["trail"] * q[:, 1] / (BALL_R * key["sy"])
    if flatten and key["flat"]:
        y0 = key["flat"][0] * BALL_R
        k = key["flat"][1]
        m = q[:, 1] > y0
        q[m, 1] = y0 + (q[m, 1] - y0) * k
        # the flattened bottom spreads a little
        q[:, 0] *= 1.0 + 0.06 * np.clip(q[:, 1] / (BALL_R * key["sy"]), 0, None)
    return q @ rot(key["phi"]).T + np.asarray(key["c"])


BALL_POLE = np.array([0.28, -1.0, 0.62]) / np.linalg.norm([0.28, -1.0, 0.62])


def latitude_arc(h: float, n: int = 9) -> np.ndarray:
    """Visible part (towards the viewer) of the ball's latitude circle at height ``h``."""
    pole = BALL_POLE
    u = np.cross(pole, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    v = np.cross(pole, u)
    if v[2] < 0:
        v = -v
    rho = math.sqrt(1 - h * h)
    s0 = max(-1.0, min(1.0, -h * pole[2] / (rho * v[2])))
    t0 = math.asin(s0)
    t = np.linspace(t0, math.pi - t0, n)
    pts = h * pole[None, :] + rho * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)
    return pts[:, :2]


def silhouette_arc(a, b, n: int = 2) -> np.ndarray:
    """``n`` points strictly between ``a`` and ``b`` on the unit circle (the short way)."""
    t0, t1 = math.atan2(a[1], a[0]), math.atan2(b[1], b[0])
    d = (t1 - t0 + math.pi) % (2 * math.pi) - math.pi
    ts = t0 + d * np.arange(1, n + 1) / (n + 1)
    return np.stack([np.cos(ts), np.sin(ts)], axis=1)


def ball_layers(key: dict, ki: int) -> list:
    k = key
    B = lambda p, **kw: ball_map(p, k, **kw)  # noqa: E731
    contact = k["flat"] is not None

    # --- ball --------------------------------------------------------------------------
    ball = Layer("ball", z=2, pivot=("ball", tuple(k["c"])))
    n8 = circle_tension(8)
    ball.guides = [
        Stroke("guide-ball-circle", B(jitter(ellipse_pts(0, 0, 1.02, 1.02, 8, start=-100),
                                             0.03, "bc", ki), spin=False, flatten=False),
               guide_style(), closed=True, tension=n8),
        Stroke("guide-ball-action", B(jitter([[0, -1.5], [0.02, 0], [0, 1.45]], 0.03, "ba", ki),
                                      spin=False, flatten=False), guide_style(GUIDE_RED)),
        Stroke("guide-ball-cross", B(jitter([[-1.3, 0.02], [0, 0], [1.3, -0.02]], 0.03, "bx", ki),
                                     spin=False, flatten=False), guide_style()),
        Stroke("guide-ball-band", B(jitter(latitude_arc(0.0, 5) * 1.0, 0.03, "bb", ki),
                                    flatten=False), guide_style()),
    ]
    n12 = circle_tension(12)
    fill_pts = ellipse_pts(0, 0, 1.0, 1.0, 8, start=200)
    ball.art.append(Stroke("ball-fill", B(fill_pts, spin=False), paint("#e8553d"), True,
                           tension=n8, stack=0))
    # stripe band: between latitudes +-0.2, closed along the silhouette
    top, bot = latitude_arc(0.2, 7), latitude_arc(-0.2, 7)
    band = np.vstack([top, silhouette_arc(top[-1], bot[-1], 1), bot[::-1],
                      silhouette_arc(bot[0], top[0], 1)])
    n_top = len(top)
    band_corners = (0, n_top - 1, n_top + 1, n_top + 1 + len(bot) - 1)
    ball.art.append(Stroke("ball-stripe", B(band), paint("#ffd35c"), True,
                           corners=band_corners, stack=1))
    # shade crescent on the lower right (the light is up-left: it does not spin)
    tip_a, tip_b = -35.0, 145.0
    outer = np.vstack([[0.985 * math.cos(math.radians(a)), 0.985 * math.sin(math.radians(a))]
                       for a in np.linspace(tip_a, tip_b, 7)])
    cc = -0.25 * np.array([math.cos(math.radians(55)), math.sin(math.radians(55))])
    r_in = np.linalg.norm(outer[0] - cc)
    a0 = math.atan2(*(outer[-1] - cc)[::-1])
    a1 = math.atan2(*(outer[0] - cc)[::-1])
    inner = np.stack([cc[0] + r_in * np.cos(np.linspace(a0, a1, 6)[1:-1]),
                      cc[1] + r_in * np.sin(np.linspace(a0, a1, 6)[1:-1])], axis=1)
    shade = np.vstack([outer, inner])
    ball.art.append(Stroke("ball-shade", B(shade, spin=False), paint("#b8372a", 0.55), True,
                           corners=(0, len(outer) - 1), stack=2))
    ball.art.append(Stroke("highlight", B(ellipse_pts(-0.42, -0.47, 0.22, 0.12, 6, tilt=-38),
                                          spin=False), paint("#fff3e6"), True,
                           tension=circle_tension(6), stack=3))
    ball.art.append(Stroke("highlight-glint", B(ellipse_pts(-0.13, -0.72, 0.055, 0.045, 4),
                                                spin=False), paint("#ffffff"), True,
                           tension=circle_tension(4), stack=3))
    ball.art.append(Stroke("seam-top", B(top), ink(3)))
    ball.art.append(Stroke("seam-bottom", B(bot), ink(3)))
    ball.art.append(Stroke("ball-outline", B(ellipse_pts(0, 0, 1.0, 1.0, 12, start=-90),
                                             spin=False), ink(5.5), True, tension=n12))
    if contact:  # creases where the squashed ball bulges over the floor
        ball.art.append(Stroke("squash-crease-left",
                               B([[-0.86, 0.30], [-0.74, 0.46], [-0.58, 0.54]], spin=False),
                               ink(2.5)))
        ball.art.append(Stroke("squash-crease-right",
                               B([[0.86, 0.30], [0.74, 0.46], [0.58, 0.54]], spin=False),
                               ink(2.5)))

    # --- shadow ------------------------------------------------------------------------
    cx = k["c"][0]
    height = CONTACT_Y - (k["c"][1] + BALL_R * k["sy"])  # gap between ball and floor
    f = 1.0 - 0.5 * min(1.0, max(0.0, height) / 520.0)
    if contact:
        f = 1.25
    rx, ry = 118.0 * f, 17.0 * f
    sh = Layer("shadow", z=1, pivot=("shadow", (cx, CONTACT_Y)))
    sh.guides = [
        Stroke("guide-shadow-ellipse",
               jitter(ellipse_pts(cx, CONTACT_Y, rx * 1.06, ry * 1.15, 6, start=180), 2, "se", ki),
               guide_style(), True, tension=circle_tension(6)),
        Stroke("guide-shadow-drop",
               jitter([[cx, CONTACT_Y - 60 - 0.25 * max(height, 0)], [cx, CONTACT_Y + 40]], 2,
                      "sd", ki), guide_style(GUIDE_RED)),
    ]
    near = (f - 0.5) / 0.75  # 0 high up .. 1 on the floor: the shadow darkens as it sharpens
    fill = mix_color("#e3d6c0", "#c2ad8a", near)
    line = mix_color("#d2c3a9", "#a8946f", near)
    sh.art = [Stroke("ball-shadow", ellipse_pts(cx + 6, CONTACT_Y + 2, rx, ry, 8, start=180),
                     paint_ink(fill, 2, line), True, tension=n8)]

    # --- ground ------------------------------------------------------------------------
    g = Layer("ground", z=0, guides_on_top=True)
    low = CONTACT_Y - 57  # the ball's centre at the contact
    path_pts = []
    for t in np.linspace(0, 1, 5):  # fall: parabola from the top to the contact
        path_pts.append([400 + 480 * t, 300 + (low - 300) * t * t])
    for t in np.linspace(0, 1, 5)[1:]:  # rise: from the contact to the next top
        path_pts.append([880 + 600 * t, low - (low - 330) * (1 - (1 - t) ** 2)])
    g.guides = [
        Stroke("guide-floor-edge",
               jitter([[60, FLOOR_EDGE], [960, FLOOR_EDGE + 1], [1860, FLOOR_EDGE]], 2, "fe", ki),
               guide_style()),
        Stroke("guide-contact-line", jitter([[120, CONTACT_Y], [960, CONTACT_Y], [1800, CONTACT_Y]],
                                            2, "cl", ki), guide_style()),
        Stroke("guide-path-of-action", jitter(path_pts, 2, "pa", ki), guide_style(GUIDE_RED),
               corners=(4,)),
    ]
    g.art = [
        Stroke("wall", [[0, 0], [1920, 0], [1920, FLOOR_EDGE], [960, FLOOR_EDGE + 2],
                        [0, FLOOR_EDGE]], paint("#eef2f6"), True, corners=(0, 1, 2, 4), stack=0),
        Stroke("floor", [[0, FLOOR_EDGE], [960, FLOOR_EDGE + 2], [1920, FLOOR_EDGE],
                         [1920, 1080], [0, 1080]], paint("#efe3cf"), True, corners=(0, 2, 3, 4),
               stack=0),
        Stroke("ground-line", [[-10, FLOOR_EDGE + 1], [500, FLOOR_EDGE - 1], [1000, FLOOR_EDGE + 2],
                               [1500, FLOOR_EDGE - 1], [1930, FLOOR_EDGE + 1]], ink(4)),
        Stroke("floor-mark-1", [[160, 1010], [300, 1006], [420, 1011]], ink(2.5, "#b9a788")),
        Stroke("floor-mark-2", [[1330, 870], [1440, 867], [1520, 871]], ink(2.5, "#b9a788")),
        Stroke("floor-mark-3", [[620, 1040], [760, 1036], [850, 1041]], ink(2.5, "#b9a788")),
    ]
    if contact:  # impact lines: only in the contact drawing
        g.art += [
            Stroke("impact-left", [[722, 918], [700, 906], [672, 900]], ink(3)),
            Stroke("impact-left-2", [[730, 944], [702, 946], [676, 952]], ink(3)),
            Stroke("impact-right", [[1038, 918], [1060, 906], [1088, 900]], ink(3)),
            Stroke("impact-right-2", [[1030, 944], [1058, 946], [1084, 952]], ink(3)),
        ]
    return [g, sh, ball]


def bouncing_ball() -> list[str]:
    keys = [(k["frame"], ball_layers(k, i)) for i, k in enumerate(BALL_KEYS)]
    return write_scene("bouncing-ball", "ball", keys, "Bouncing ball")



# ----------------------------------------------------------------------------------------
# A head seen from any side: a simple 3-D proxy for the features, drawn outlines per view
# ----------------------------------------------------------------------------------------
#
# Head units: the cranium is a unit circle around (0, -0.08); x to the character's left on
# screen in the front view, y down, z towards the viewer. The head turns to screen right by
# ``psi`` degrees about the vertical axis through x = z = 0.

FACE_Y = [-0.7, -0.3, 0.0, 0.2, 0.45, 0.7, 0.9, 1.05, 1.2]
FACE_A = [0.90, 0.98, 1.0, 0.97, 0.91, 0.78, 0.62, 0.42, 0.15]  # front half-width
FACE_C = [0.78, 0.93, 0.96, 0.92, 0.97, 0.99, 0.93, 0.96, 0.80]  # depth of the face
NOSE_Y = [0.0, 0.15, 0.3, 0.45, 0.5, 0.56, 0.7]
NOSE_H = [0.0, 0.06, 0.14, 0.24, 0.2, 0.04, 0.0]
CRANIUM = np.array([0.0, -0.08])
SKULL_DEPTH = 1.12  # the skull is longer front to back than it is wide
SKULL_Z = -0.1  # and sits a little behind the face


def skull_ellipse(psi, r=1.0):
    """Centre and radii of the skull's outline (head units) when turned by ``psi``."""
    s, c = math.sin(math.radians(psi)), math.cos(math.radians(psi))
    rx = r * math.hypot(c, SKULL_DEPTH * s)
    return np.array([SKULL_Z * s, CRANIUM[1]]), rx, r


def face_depth(x, y):
    a = np.interp(y, FACE_Y, FACE_A)
    c = np.interp(y, FACE_Y, FACE_C)
    u = np.clip(np.abs(x) / a, 0.0, 1.0)
    return c * (1.0 - u**1.6) ** (1.0 / 1.6)


def nose_height(x, y):
    return np.interp(y, NOSE_Y, NOSE_H) * np.exp(-((np.asarray(x) / 0.1) ** 2))


def on_face(xy, lift=0.0, nose=False):
    """Front-view points (x, y) laid on the face surface -> 3-D points (n, 3)."""
    p = np.asarray(xy, dtype=float)
    z = face_depth(p[:, 0], p[:, 1]) + lift
    if nose:
        z = z + nose_height(p[:, 0], p[:, 1])
    return np.column_stack([p, z])


def on_sphere(xy, r=1.07, back=False):
    """Front-view points laid on the skull (an ellipsoid) -> 3-D points (n, 3)."""
    p = np.asarray(xy, dtype=float)
    d = r * r - p[:, 0] ** 2 - (p[:, 1] - CRANIUM[1]) ** 2
    z = SKULL_DEPTH * np.sqrt(np.clip(d, 0.0, None))
    return np.column_stack([p, SKULL_Z + (-z if back else z)])


class HeadView:
    """Projects head-unit geometry for one view; 2-D head units -> canvas via a similarity."""

    def __init__(self, psi, centre, scale, dip=0.0, tilt=0.0, post=None):
        self.psi = psi
        self.post = post  # an extra canvas map applied last (e.g. the torso carrying the head)
        self.centre = np.asarray(centre, dtype=float)
        self.scale = scale
        self.dip = dip
        self.tilt = tilt
        self.neck = self.centre + np.array([0.0, 0.95 * scale])

    def to_canvas(self, xy) -> np.ndarray:
        p = np.asarray(xy, dtype=float) * self.scale + self.centre
        p = rotate(p, self.tilt, self.neck)
        p = p + np.array([0.0, self.dip * self.scale])
        return self.post(p) if self.post is not None else p

    def turn(self, p3):
        p3 = np.asarray(p3, dtype=float)
        c, s = math.cos(math.radians(self.psi)), math.sin(math.radians(self.psi))
        x = p3[:, 0] * c + p3[:, 2] * s
        zt = -p3[:, 0] * s + p3[:, 2] * c
        return np.column_stack([x, p3[:, 1]]), zt

    def project(self, p3) -> np.ndarray:
        return self.to_canvas(self.turn(p3)[0])

    def visible_run(self, p3, eps=0.0):
        """Canvas points of the longest run of ``p3`` facing the viewer (None: all hidden)."""
        p3 = np.asarray(p3, dtype=float)
        _, zt = self.turn(p3)
        vis = zt >= -eps
        if vis.all():
            return self.project(p3)
        if not vis.any():
            return None
        best = (0, 0)
        i = 0
        while i < len(vis):
            if vis[i]:
                j = i
                while j + 1 < len(vis) and vis[j + 1]:
                    j += 1
                if j - i >= best[1] - best[0]:
                    best = (i, j + 1)
                i = j + 1
            else:
                i += 1
        a, b = best
        pts = [p3[k] for k in range(a, b)]
        if a > 0:  # where the stroke turns away: the crossing of zt = 0
            t = (zt[a] + eps) / (zt[a] - zt[a - 1])
            pts.insert(0, p3[a] + t * (p3[a - 1] - p3[a]))
        if b < len(p3):
            t = (zt[b - 1] + eps) / (zt[b - 1] - zt[b])
            pts.append(p3[b - 1] + t * (p3[b] - p3[b - 1]))
        if len(pts) < 2 or np.linalg.norm(pts[-1] - pts[0]) < 0.03:
            return None
        return self.project(np.array(pts))

    def guide(self, p3, slack=0.15) -> np.ndarray:
        """Canvas points of a guideline, which is drawn on the part of the head that stays
        in view in every key (so that each key has the same guidelines)."""
        if (self.turn(p3)[1] < -slack).any():
            raise ValueError("a guideline turns out of view")
        return self.project(p3)

    def facing(self, p3, eps=0.02) -> bool:
        return bool((self.turn(p3)[1] >= -eps).all())


# Front-view shapes of one eye (the screen-right one; the other is its mirror image).
EYE_CENTRE = np.array([0.36, 0.10])
EYE_SIZE = 1.15
EYE_UPPER = (np.array([[-0.15, 0.025], [-0.1, -0.05], [0.0, -0.085], [0.1, -0.065],
                       [0.165, 0.0]]) * EYE_SIZE).tolist()
EYE_LOWER = (np.array([[0.125, 0.05], [0.03, 0.088], [-0.08, 0.075], [-0.125, 0.05]])
             * EYE_SIZE).tolist()
EYE_WHITE = EYE_UPPER + (np.array([[0.11, 0.062], [0.0, 0.09], [-0.1, 0.07]])
                         * EYE_SIZE).tolist()
EYE_BROW = [[-0.17, -0.22], [-0.05, -0.275], [0.1, -0.265], [0.21, -0.205]]
EYE_LASH = (np.array([[0.15, 0.0], [0.205, -0.028], [0.25, -0.025]]) * EYE_SIZE).tolist()

EAR_FILL = [[0.0, -0.2], [0.12, -0.27], [0.25, -0.21], [0.3, -0.03], [0.25, 0.14],
            [0.15, 0.24], [0.05, 0.23], [0.0, 0.12]]
EAR_RIM = [[0.02, -0.21], [0.12, -0.27], [0.25, -0.21], [0.3, -0.03], [0.25, 0.14],
           [0.15, 0.24], [0.06, 0.22]]
EAR_INNER = [[0.07, -0.13], [0.17, -0.16], [0.21, -0.04], [0.16, 0.07], [0.1, 0.06]]
EAR_FLARE = 42.0

# Hairline as a closed 3-D loop: the front hairline (left sideburn -> bangs -> right
# sideburn) then the rear hairline (right side -> behind the ears -> nape -> left side).
HAIRLINE = np.array([
    [-1.0, 0.16, 0.08], [-0.99, -0.1, 0.24], [-0.9, -0.36, 0.42], [-0.66, -0.5, 0.74],
    [-0.38, -0.56, 0.9], [-0.12, -0.63, 0.95], [0.06, -0.5, 1.0], [0.3, -0.6, 0.93],
    [0.58, -0.52, 0.8], [0.86, -0.42, 0.45], [0.99, -0.1, 0.24], [1.0, 0.16, 0.08],
    [1.03, -0.12, -0.15], [1.0, -0.06, -0.5], [0.94, 0.32, -0.6], [0.62, 0.74, -0.92],
    [0.0, 0.82, -1.1], [-0.62, 0.74, -0.92], [-0.94, 0.32, -0.6], [-1.0, -0.06, -0.5],
    [-1.03, -0.12, -0.15],
])
HAIR_CORNERS = (0, 6, 11)  # sideburn tips and the tip of the bangs


SKIN = "#f6cfa8"
HAIR = "#6b4226"
HAIR_LINE = "#3b2414"
IRIS = "#4a7f5b"
CHEEK = "#f29a8e"
LIP = "#c0574d"


def over_the_top(a, b, centre, rx, ry, n):
    """``n`` points on an ellipse from the direction of ``a`` to that of ``b`` over the top."""
    ta = math.degrees(math.atan2((a[1] - centre[1]) / ry, (a[0] - centre[0]) / rx))
    tb = math.degrees(math.atan2((b[1] - centre[1]) / ry, (b[0] - centre[0]) / rx))
    d = (tb - ta) % 360.0  # increasing angle (clockwise on screen)
    mid = ta + d / 2
    if math.sin(math.radians(mid)) > 0:  # that way passes below: go the other way
        d -= 360.0
    t = np.radians(np.linspace(ta + d * 0.1, ta + d * 0.9, n))
    return np.column_stack([centre[0] + rx * np.cos(t), centre[1] + ry * np.sin(t)])


def head_outline(psi):
    """The drawn face contour for a view (head units), near side first, and the back of the
    skull to close the skin region. Front, three-quarter and profile are drawn poses."""
    if psi < 20:
        face = [[-0.97, -0.4], [-1.0, 0.02], [-0.96, 0.4], [-0.82, 0.72], [-0.52, 1.03],
                [0.0, 1.2], [0.52, 1.03], [0.82, 0.72], [0.96, 0.4], [1.0, 0.02], [0.97, -0.4]]
        back = []
        corners: tuple[int, ...] = ()
    elif psi < 70:
        face = [[-0.74, 0.5], [-0.7, 0.78], [-0.45, 1.0], [0.05, 1.15], [0.45, 1.2],
                [0.68, 1.11], [0.8, 0.95], [0.86, 0.72], [0.9, 0.45], [0.87, 0.25], [0.92, 0.07],
                [0.9, -0.12], [0.9, -0.36], [0.94, -0.52]]
        back = [[-1.08, 0.2], [-1.0, 0.5]]
        corners = ()
    else:
        face = [[-0.12, 0.5], [-0.02, 0.86], [0.35, 1.07], [0.72, 1.19], [0.95, 1.1],
                [0.93, 0.94], [1.0, 0.83], [0.965, 0.75], [1.01, 0.665], [0.985, 0.565],
                [1.2, 0.46], [1.09, 0.28], [0.94, 0.12], [0.975, -0.04], [0.93, -0.33],
                [0.84, -0.58]]
        back = [[-1.22, 0.2], [-1.02, 0.66], [-0.7, 0.9], [-0.25, 0.98]]
        corners = (9,)
    c, rx, ry = skull_ellipse(psi)
    top = over_the_top(face[-1], back[0] if back else face[0], c, rx, ry, 7)
    return np.array(face), np.vstack([face, top] + ([back] if back else [])), corners


def hair_outline(view: HeadView):
    """Hair mass: the visible part of the hairline loop closed over the back of the skull."""
    pts, zt = view.turn(HAIRLINE)
    vis = zt >= -0.01
    n = len(HAIRLINE)
    if vis.all():
        raise ValueError("the hairline loop cannot face the viewer all round")
    # rotate the loop to start at the first visible point after a hidden one
    start = next(i for i in range(n) if vis[i] and not vis[i - 1])
    order = [(start + k) % n for k in range(n)]
    run = []
    for idx in order:
        if not vis[idx]:
            break
        run.append(idx)
    first, last = run[0], run[-1]
    before, after = (first - 1) % n, (last + 1) % n

    def cross(i, j):
        t = zt[i] / (zt[i] - zt[j])
        return pts[i] + t * (pts[j] - pts[i])

    line = [cross(first, before)] + [pts[i] for i in run] + [cross(last, after)]
    corners = [k + 1 for k, i in enumerate(run) if i in HAIR_CORNERS]
    c, rx, ry = skull_ellipse(view.psi, 1.1)
    top = over_the_top(line[-1], line[0], c + np.array([0.0, -0.02]), rx, ry, 6)
    return np.vstack([line, top]), tuple(corners), len(line)


def head_layers(view: HeadView, ki: int, scene: str, hidden=()) -> dict:
    """All layers of the head for one view, keyed by label."""
    V = view
    T = V.to_canvas
    layers = {}
    jit = lambda p, tag, a=0.012: jitter(p, a, scene, tag, ki)  # noqa: E731

    # --- head: skin, contour, cheeks ----------------------------------------------------
    face, skin_loop, corners = head_outline(V.psi)
    neck_pivot = V.neck + np.array([0.0, V.dip * V.scale])
    if V.post is not None:
        neck_pivot = V.post(neck_pivot[None, :])[0]
    head = Layer("head", pivot=("neck", tuple(neck_pivot)))
    c, rx, ry = skull_ellipse(V.psi)
    head.guides = [
        Stroke("guide-head-circle", T(jit(ellipse_pts(c[0], c[1], rx, ry, 8, start=-110),
                                          "hc", 0.02)),
               guide_style(), True, tension=circle_tension(8)),
    ]
    # Guidelines run from the near side to just past the centre line: that part of the face
    # stays in view from front to profile, so every key has the same ones.
    centre_line = on_face([[0.0, y] for y in np.linspace(-0.85, 1.15, 6)], nose=True)
    eye_line = on_face([[x, 0.1] for x in np.linspace(-0.97, 0.12, 6)])
    nose_line = on_face([[x, 0.5] for x in np.linspace(-0.9, 0.12, 5)])
    jaw_line = on_face([[-0.93, 0.42], [-0.74, 0.8], [-0.42, 1.06], [0.0, 1.16], [0.1, 1.15]],
                       lift=0.03)
    for truth, p3, col in [("guide-head-centre", centre_line, GUIDE_RED),
                           ("guide-eye-line", eye_line, GUIDE_BLUE),
                           ("guide-nose-line", nose_line, GUIDE_BLUE),
                           ("guide-jaw", jaw_line, GUIDE_BLUE)]:
        head.guides.append(Stroke(truth, V.guide(jitter(p3, 0.01, scene, truth, ki)),
                                  guide_style(col)))
    head.art.append(Stroke("skin", T(skin_loop), paint(SKIN), True, corners=(0, len(face) - 1),
                           stack=0))
    for side, sx in (("near", -1.0), ("far", 1.0)):
        p3 = on_face(ellipse_pts(0.56 * sx, 0.52, 0.13, 0.075, 6), lift=0.01)
        if V.facing(p3):
            head.art.append(Stroke(f"cheek-{side}", V.project(p3), paint(CHEEK, 0.55), True,
                                   tension=circle_tension(6), stack=1))
    head.art.append(Stroke("face-outline", T(face), ink(4.5), corners=corners))
    layers["head"] = head

    # --- hair ---------------------------------------------------------------------------
    hair_pts, hair_corners, n_line = hair_outline(V)
    hair = Layer("hair")
    c, rx, ry = skull_ellipse(V.psi, 1.12)
    hair.guides = [
        Stroke("guide-hair-mass", T(jit(ellipse_pts(c[0], c[1] - 0.02, rx, ry, 6, start=-120),
                                        "hm", 0.02)), guide_style(), True,
               tension=circle_tension(6)),
    ]
    hl = V.guide(jit(HAIRLINE[0:7], "hl"))  # sideburn to the bangs, near side
    hair.guides.append(Stroke("guide-hairline", hl, guide_style()))
    flow = V.guide(on_sphere(jit([[-0.08, -1.12], [-0.28, -0.88], [-0.44, -0.6]], "hf"), 1.09))
    hair.guides.append(Stroke("guide-hair-flow", flow, guide_style(GUIDE_RED)))
    # the face's centre line carried on over the skull
    centre = V.guide(on_sphere(jit([[0.0, y] for y in np.linspace(-0.5, -1.14, 5)], "hc"), 1.07))
    hair.guides.append(Stroke("guide-hair-centre", centre, guide_style(GUIDE_RED)))
    hair.art.append(Stroke("hair-mass", T(hair_pts), paint_ink(HAIR, 4), True,
                           corners=(*hair_corners, 0, n_line - 1), stack=0))
    strands = {
        "hair-strand-crown": on_sphere([[-0.05, -1.09], [-0.14, -0.9], [-0.2, -0.7]], 1.06),
        "hair-strand-side": on_sphere([[-0.5, -0.96], [-0.64, -0.8], [-0.75, -0.6]], 1.06),
        "hair-strand-far": on_sphere([[0.48, -0.97], [0.6, -0.82], [0.68, -0.66]], 1.06),
        "hair-strand-back": on_sphere([[-0.62, -0.82], [-0.78, -0.52], [-0.82, -0.2]], 1.06,
                                      back=True),
    }
    for truth, p3 in strands.items():
        run = V.visible_run(p3, eps=-0.06)
        if run is not None:
            hair.art.append(Stroke(truth, run, ink(2.5, HAIR_LINE)))
    layers["hair"] = hair

    # --- eyes ---------------------------------------------------------------------------
    gaze = [0.0, 0.035, 0.045][min(ki, 2)]
    for side, sx in (("near", -1.0), ("far", 1.0)):
        label = f"eye_{side}"
        lay = Layer(label, hidden=label in hidden)

        def P(pts, lift=0.02, sx=sx):
            q = np.array(pts, dtype=float)
            q[:, 0] = q[:, 0] * sx + EYE_CENTRE[0] * sx
            q[:, 1] += EYE_CENTRE[1]
            return on_face(q, lift)

        ic = np.array([EYE_CENTRE[0] * sx + gaze, EYE_CENTRE[1] + 0.005])
        iris3 = on_face(ellipse_pts(ic[0], ic[1], 0.068, 0.076, 6), 0.025)
        pupil3 = on_face(ellipse_pts(ic[0], ic[1], 0.034, 0.04, 4), 0.03)
        glint3 = on_face(ellipse_pts(ic[0] - 0.03, ic[1] - 0.034, 0.017, 0.017, 4), 0.035)
        lay.guides = [
            Stroke(f"guide-{label}-line", V.project(P(jit([[-0.24, 0.0], [0.0, 0.0], [0.26, 0.0]],
                                                              label + "l"), 0.0)),
                   guide_style()),
            Stroke(f"guide-{label}-oval", V.project(on_face(jit(
                ellipse_pts(EYE_CENTRE[0] * sx, EYE_CENTRE[1], 0.18, 0.11, 6), label + "o"), 0.0)),
                guide_style(), True, tension=circle_tension(6)),
            Stroke(f"guide-{label}-axis", V.project(on_face(jit(
                [[ic[0], ic[1] - 0.16], [ic[0], ic[1] + 0.15]], label + "a"), 0.0)),
                guide_style(GUIDE_RED)),
            Stroke(f"guide-{label}-iris", V.project(on_face(jit(
                ellipse_pts(ic[0], ic[1], 0.075, 0.08, 4), label + "i", 0.006), 0.02)),
                guide_style(), True, tension=circle_tension(4)),
        ]
        lay.art = [
            Stroke(f"{label}-white", V.project(P(EYE_WHITE)), paint("#ffffff"), True,
                   corners=(0, 4), stack=0),
            Stroke(f"{label}-iris", V.project(iris3), paint_ink(IRIS, 2), True,
                   tension=circle_tension(6), stack=1),
            Stroke(f"{label}-pupil", V.project(pupil3), paint(INK), True,
                   tension=circle_tension(4), stack=2),
            Stroke(f"{label}-glint", V.project(glint3), paint("#ffffff"), True,
                   tension=circle_tension(4), stack=3),
            Stroke(f"{label}-lid", V.project(P(EYE_UPPER, 0.03)), ink(5)),
            Stroke(f"{label}-lower-lid", V.project(P(EYE_LOWER, 0.03)), ink(2)),
            Stroke(f"{label}-lash", V.project(P(EYE_LASH, 0.03)), ink(3.5)),
            Stroke(f"{label}-brow", V.project(P(EYE_BROW, 0.05)), ink(6, HAIR_LINE)),
        ]
        layers[label] = lay

    # --- nose ---------------------------------------------------------------------------
    nose = Layer("nose")
    ridge = on_face([[0.0, 0.02], [0.0, 0.2], [0.0, 0.36], [0.0, 0.47]], nose=True)
    base = on_face([[-0.17, 0.5], [-0.08, 0.545], [0.0, 0.56], [0.06, 0.55]], lift=0.04,
                   nose=True)
    ball = on_face(ellipse_pts(0.0, 0.44, 0.075, 0.07, 6), nose=True)
    nose.guides = [
        Stroke("guide-nose-ridge", V.guide(jit(ridge, "nr", 0.008)), guide_style(GUIDE_RED)),
        Stroke("guide-nose-base", V.guide(jit(base, "nb", 0.008)), guide_style()),
        Stroke("guide-nose-ball", V.project(jit(ball, "nball", 0.008)), guide_style(), True,
               tension=circle_tension(6)),
    ]
    wing = [[0.085, 0.4], [0.125, 0.44], [0.132, 0.49], [0.1, 0.53]]
    for side, sx in (("near", -1.0), ("far", 1.0)):
        p3 = on_face(np.array(wing) * [sx, 1.0], lift=0.04, nose=True)
        if side == "near" or V.psi < 20:  # the far wing hides behind the tip once turned
            nose.art.append(Stroke(f"nose-wing-{side}", V.project(p3), ink(3.5)))
    if V.psi < 70:
        tip = on_face([[-0.055, 0.54], [0.0, 0.556], [0.055, 0.54]], lift=0.02, nose=True)
        nose.art.append(Stroke("nose-tip", V.project(tip), ink(3)))
    if 20 < V.psi < 70:  # the far side of the bridge shows against the cheek
        bridge = on_face([[0.05, 0.06], [0.06, 0.2], [0.065, 0.34], [0.05, 0.45]], nose=True)
        nose.art.append(Stroke("nose-bridge", V.project(bridge), ink(3)))
    layers["nose"] = nose

    # --- mouth --------------------------------------------------------------------------
    mouth = Layer("mouth")
    mline = on_face([[-0.21, 0.745], [-0.1, 0.776], [0.0, 0.786], [0.1, 0.776], [0.21, 0.745]],
                    lift=0.03)
    mouth.guides = [
        Stroke("guide-mouth-line", V.guide(jit(on_face(
            [[-0.27, 0.76], [-0.12, 0.775], [0.05, 0.78]], 0.02), "ml", 0.008)),
            guide_style()),
        Stroke("guide-mouth-centre", V.project(jit(on_face([[0.0, 0.66], [0.0, 0.9]], 0.02),
                                                   "mc", 0.008)), guide_style(GUIDE_RED)),
        Stroke("guide-lower-lip", V.guide(jit(on_face(
            [[-0.12, 0.84], [-0.05, 0.885], [0.04, 0.895]], 0.02), "mlip", 0.008)),
            guide_style()),
    ]
    mouth.art.append(Stroke("mouth-line", V.visible_run(mline), ink(4, "#5a2a22")))
    for side, sx in (("near", -1.0), ("far", 1.0)):
        p3 = on_face([[0.2 * sx, 0.75], [0.235 * sx, 0.728], [0.25 * sx, 0.71]], lift=0.03)
        if V.facing(p3):
            mouth.art.append(Stroke(f"mouth-corner-{side}", V.project(p3), ink(3, "#5a2a22")))
    if V.psi < 70:
        lip = on_face([[-0.07, 0.865], [0.0, 0.882], [0.07, 0.865]], lift=0.03)
        lip_run = V.visible_run(lip)
        if lip_run is not None:
            mouth.art.append(Stroke("lower-lip", lip_run, ink(2.5, LIP)))
    layers["mouth"] = mouth

    # --- ears ---------------------------------------------------------------------------
    for side, sx in (("near", -1.0), ("far", 1.0)):
        label = f"{side}_ear"
        lay = Layer(label, hidden=label in hidden)

        def E(pts, sx=sx):
            q = np.asarray(pts, dtype=float)
            e, h = q[:, 0], q[:, 1]
            fl = math.radians(EAR_FLARE)
            x = sx * (0.94 + e * math.sin(fl))
            return np.column_stack([x, 0.2 + h, -0.02 - e * math.cos(fl)])

        lay.guides = [
            Stroke(f"guide-{label}-oval", V.project(E(jit(ellipse_pts(0.15, -0.01, 0.16, 0.27, 6),
                                                          label + "o", 0.01))),
                   guide_style(), True, tension=circle_tension(6)),
            Stroke(f"guide-{label}-axis", V.project(E(jit([[0.04, -0.32], [0.1, 0.0], [0.13, 0.3]],
                                                          label + "a", 0.01))),
                   guide_style(GUIDE_RED)),
        ]
        lay.art = [
            Stroke(f"{label}-fill", V.project(E(EAR_FILL)), paint(SKIN), True, stack=0),
            Stroke(f"{label}-rim", V.project(E(EAR_RIM)), ink(4)),
            Stroke(f"{label}-inner", V.project(E(EAR_INNER)), ink(2.5)),
        ]
        layers[label] = lay
    return layers


# ----------------------------------------------------------------------------------------
# Scene 3: head turn
# ----------------------------------------------------------------------------------------

HEAD_CENTRE = (960.0, 392.0)
HEAD_SCALE = 205.0

HEAD_KEYS = [
    dict(frame=1, psi=0.0, dip=0.0, tilt=0.0),
    dict(frame=7, psi=45.0, dip=0.06, tilt=-3.0),
    dict(frame=13, psi=90.0, dip=0.0, tilt=1.5),
]


def body_layer(ki: int, psi: float) -> Layer:
    """Neck and shoulders: the body stays, the neck turns with the head a little."""
    T = lambda p: np.asarray(p, dtype=float) * HEAD_SCALE + np.asarray(HEAD_CENTRE)  # noqa: E731
    body = Layer("body", z=0, pivot=("body", tuple(T([[0.0, 2.4]])[0])))
    jit = lambda p, tag: jitter(p, 0.015, "head-turn", tag, ki)  # noqa: E731
    if psi < 20:
        near, far = [[-0.42, 0.9], [-0.44, 1.3], [-0.47, 1.7]], [[0.42, 0.9], [0.44, 1.3],
                                                                  [0.47, 1.7]]
    elif psi < 70:
        near, far = [[-0.98, 0.56], [-0.68, 1.15], [-0.52, 1.7]], [[0.5, 1.02], [0.49, 1.35],
                                                                   [0.49, 1.7]]
    else:
        near, far = [[-0.84, 0.72], [-0.68, 1.2], [-0.58, 1.7]], [[0.42, 1.05], [0.47, 1.38],
                                                                  [0.52, 1.72]]
    body.guides = [
        Stroke("guide-shoulder-line", T(jit([[-2.3, 2.0], [0.0, 1.82], [2.3, 2.0]], "sl")),
               guide_style()),
        Stroke("guide-body-centre", T(jit([[0.0, 1.3], [0.0, 2.4], [0.0, 3.4]], "bc")),
               guide_style(GUIDE_RED)),
        Stroke("guide-neck-near", T(jit(near, "nn")), guide_style()),
        Stroke("guide-neck-far", T(jit(far, "nf")), guide_style()),
    ]
    shirt = [[-2.6, 3.7], [-2.45, 2.6], [-2.1, 2.08], [-1.3, 1.8], [-0.56, 1.64], [0.0, 1.86],
             [0.56, 1.64], [1.3, 1.8], [2.1, 2.08], [2.45, 2.6], [2.6, 3.7]]
    neck = [*near, [near[-1][0], 1.9], [far[-1][0], 1.9], *far[::-1], [0.0, 0.4]]
    body.art = [
        Stroke("neck-fill", T(neck), paint(SKIN), True, stack=0,
               corners=(0, len(near) - 1, len(near), len(near) + 1, len(near) + 2,
                        2 * len(near) + 1)),
        Stroke("neck-shade", T([[near[1][0] + 0.03, 1.2], [0.0, 1.36], [far[1][0] - 0.03, 1.2],
                                [far[-1][0] - 0.02, 1.66], [0.0, 1.86],
                                [near[-1][0] + 0.02, 1.66]]),
               paint("#e3ad86", 0.6), True, corners=(0, 2, 3, 5), stack=1),
        Stroke("shirt", T(shirt), paint_ink("#3f7fbf", 4.5), True, stack=2),
        Stroke("neck-near", T(near), ink(4)),
        Stroke("neck-far", T(far), ink(4)),
        Stroke("collar", T([[-0.62, 1.64], [-0.3, 1.84], [0.0, 1.9], [0.3, 1.84],
                            [0.62, 1.64]]), ink(4)),
        Stroke("shirt-fold-left", T([[-1.35, 2.45], [-1.2, 2.75], [-1.18, 3.05]]), ink(2.5)),
        Stroke("shirt-fold-right", T([[1.4, 2.5], [1.28, 2.8], [1.26, 3.1]]), ink(2.5)),
    ]
    return body


HEAD_Z = {"body": 0, "far_ear": 1, "near_ear": 2, "head": 3, "hair": 4, "eye_far": 5,
          "eye_near": 6, "nose": 7, "mouth": 8}


def head_turn() -> list[str]:
    keys = []
    for ki, k in enumerate(HEAD_KEYS):
        view = HeadView(k["psi"], HEAD_CENTRE, HEAD_SCALE, k["dip"], k["tilt"])
        hidden = set()
        if k["psi"] > 20:
            hidden.add("far_ear")
        if k["psi"] > 70:
            hidden.add("eye_far")
        layers = head_layers(view, ki, "head-turn", hidden)
        for label, lay in layers.items():
            lay.z = HEAD_Z[label]
        if k["psi"] > 20:  # once turned, the near ear sits on the side of the head
            layers["near_ear"].z = 9
        keys.append((k["frame"], [body_layer(ki, k["psi"]), *layers.values()]))
    return write_scene("head-turn", "head", keys, "Head turn")



# ----------------------------------------------------------------------------------------
# Scene 2: limb swing
# ----------------------------------------------------------------------------------------

WAIST = np.array([900.0, 1000.0])  # torso pivot
SHOULDER = np.array([886.0, 412.0])  # rest position of the shoulder joint
UPPER_ARM_LEN = 230.0
FOREARM_LEN = 205.0
SHIRT = "#3f7fbf"
PANTS = "#3b4058"

ARM_KEYS = [
    # torso lean, head nod, shoulder lift, upper arm angle (0 = hanging, + = forward),
    # elbow bend, wrist bend, finger curl (degrees)
    dict(frame=1, lean=2.0, nod=0.0, lift=0.0, arm=-40.0, elbow=20.0, wrist=-12.0, curl=14.0),
    dict(frame=13, lean=0.0, nod=-2.0, lift=-3.0, arm=15.0, elbow=45.0, wrist=-22.0, curl=24.0),
    dict(frame=25, lean=-3.0, nod=-9.0, lift=-12.0, arm=100.0, elbow=62.0, wrist=12.0, curl=6.0),
]


def bone_frame(origin, theta):
    """Local (x forward, y along the bone) -> canvas, for a bone at ``theta`` (0 = down)."""
    t = math.radians(theta)
    d = np.array([math.sin(t), math.cos(t)])
    n = np.array([math.cos(t), -math.sin(t)])
    o = np.asarray(origin, dtype=float)

    def f(pts):
        p = np.asarray(pts, dtype=float).reshape(-1, 2)
        return o + p[:, :1] * n + p[:, 1:] * d

    return f


def bend(points, pivot_y, deg, span):
    """Curl the part of a stroke beyond ``pivot_y`` forward, more the further it is."""
    p = np.array(points, dtype=float)
    for i, (x, y) in enumerate(p):
        if y > pivot_y:
            a = -deg * min(1.0, (y - pivot_y) / span)
            p[i] = rotate([[x, y]], a, (0.0, pivot_y))[0]
    return p


def arm_layers(k: dict, ki: int) -> list:
    scene = "limb-swing"
    jit = lambda p, tag, a=2.0: jitter(p, a, scene, tag, ki)  # noqa: E731
    lean = lambda p: rotate(p, k["lean"], WAIST)  # noqa: E731

    # --- torso --------------------------------------------------------------------------
    torso = Layer("torso", z=1, pivot=("waist", tuple(WAIST)))
    torso.guides = [
        Stroke("guide-spine", lean(jit([[850, 300], [818, 520], [826, 760], [852, 1000]], "sp")),
               guide_style(GUIDE_RED)),
        Stroke("guide-ribcage", lean(jit(ellipse_pts(908, 540, 110, 150, 8, start=-80, tilt=-6),
                                         "rc")), guide_style(), True, tension=circle_tension(8)),
        Stroke("guide-pelvis", lean(jit(ellipse_pts(912, 975, 104, 62, 6, start=-90), "pv")),
               guide_style(), True, tension=circle_tension(6)),
        Stroke("guide-chest-line", lean(jit([[968, 350], [1022, 520], [1008, 760]], "cl")),
               guide_style()),
    ]
    back = [[842, 342], [806, 392], [790, 490], [796, 640], [812, 800], [822, 930]]
    front = [[1004, 930], [1010, 810], [1002, 690], [1024, 570], [1018, 455], [990, 378],
             [962, 346]]
    shirt = [*back, [824, 934], [1004, 934], *front]
    torso.art = [
        Stroke("neck", lean([[812, 230], [830, 292], [841, 360], [962, 360], [957, 312],
                             [951, 262], [890, 200]]), paint(SKIN), True, corners=(2, 3),
               stack=0),
        Stroke("pants", lean([[818, 925], [1010, 925], [1016, 1100], [812, 1100]]),
               paint(PANTS), True, corners=(0, 1, 2, 3), stack=0),
        Stroke("shirt", lean(shirt), paint(SHIRT), True, corners=(0, len(back) - 1, len(back),
                                                                   len(back) + 1, len(back) + 2,
                                                                   len(shirt) - 1), stack=1),
        Stroke("back-line", lean(back), ink(5)),
        Stroke("chest-line", lean(front[::-1]), ink(5)),
        Stroke("collar", lean([[840, 342], [878, 362], [925, 366], [962, 346]]), ink(4)),
        Stroke("neck-back", lean([[822, 262], [832, 300], [841, 344]]), ink(4)),
        Stroke("neck-front", lean([[951, 272], [956, 310], [961, 346]]), ink(4)),
        Stroke("belt", lean([[818, 928], [912, 936], [1006, 928]]), ink(4.5)),
        Stroke("pants-line", lean([[820, 960], [816, 1030], [814, 1090]]), ink(4)),
        Stroke("pants-front", lean([[1004, 960], [1010, 1030], [1014, 1090]]), ink(4)),
        Stroke("shirt-fold", lean([[985, 760], [962, 800], [958, 850]]), ink(2.5)),
        Stroke("shirt-fold-back", lean([[806, 700], [822, 740], [824, 790]]), ink(2.5)),
    ]

    # --- head (a sub-layer of the torso: it nods on its own) -------------------------------
    view = HeadView(90.0, (905.0, 160.0), 110.0, 0.0, k["nod"], post=lean)
    parts = head_layers(view, ki, scene, hidden={"eye_far", "far_ear"})
    head = parts["head"]
    head.z = 2
    head.guides = [g for g in head.guides if g.truth in ("guide-head-circle", "guide-head-centre",
                                                          "guide-eye-line", "guide-jaw")]
    head.guides += [g for g in parts["hair"].guides if g.truth == "guide-hair-mass"]
    base = {"head": 0, "hair": 6, "near_ear": 12, "eye_near": 18, "nose": 24, "mouth": 24}
    merged = []
    for label, off in base.items():
        for st in parts[label].art:
            st.stack += off
            merged.append(st)
    head.art = merged
    torso.sub = [head]

    # --- upper arm ------------------------------------------------------------------------
    shoulder = lean((SHOULDER + np.array([0.0, k["lift"]]))[None, :])[0]
    U = bone_frame(shoulder, k["arm"] + k["lean"])
    bulge = 7.0 * k["elbow"] / 60.0
    arm = Layer("upper_arm", z=3, pivot=("shoulder", tuple(shoulder)))
    arm.guides = [
        Stroke("guide-upper-arm-bone", U(jit([[0, -20], [1, 115], [0, 250]], "ub")),
               guide_style(GUIDE_RED)),
        Stroke("guide-shoulder-joint", U(jit(ellipse_pts(0, 0, 46, 46, 6), "sj")), guide_style(),
               True, tension=circle_tension(6)),
        Stroke("guide-upper-arm-front", U(jit([[34, 10], [34, 120], [27, 230]], "uf")),
               guide_style()),
        Stroke("guide-upper-arm-back", U(jit([[-34, 10], [-34, 120], [-27, 230]], "ubk")),
               guide_style()),
    ]
    skin_pts = [[30, 10], [32 + bulge * 0.5, 80], [31 + bulge, 150], [26, 215], [17, 243],
                [0, 252], [-17, 243], [-26, 215], [-31, 150], [-33, 80], [-32, 10],
                [-22, -28], [0, -36], [22, -28]]
    fold = k["arm"] / 100.0  # the sleeve bunches up at the armpit as the arm rises
    sleeve = [[-44, 10], [-41, -16], [-26, -36], [0, -44], [26, -36], [41, -16], [44, 10],
              [44, 60], [43, 104], [20, 111], [-5, 109 + 3 * fold], [-25, 111],
              [-45, 104 - 6 * fold], [-46, 60]]
    arm.art = [
        Stroke("upper-arm-skin", U(skin_pts), paint(SKIN), True, stack=0),
        Stroke("upper-arm-front", U([[30, 104], [31 + bulge * 0.8, 150], [29 + bulge * 0.5, 195],
                                     [24, 236]]), ink(4.5)),
        Stroke("upper-arm-back", U([[-31, 104], [-32, 160], [-29, 205], [-21, 240]]), ink(4.5)),
        Stroke("sleeve", U(sleeve), paint_ink(SHIRT, 4.5), True, corners=(8, 12), stack=6),
        Stroke("sleeve-fold-1", U([[-42, 40 - 8 * fold], [-28, 56 - 4 * fold],
                                   [-12, 60 - 2 * fold]]), ink(2.5), stack=7),
        Stroke("sleeve-fold-2", U([[-43, 80 - 6 * fold], [-30, 88 - 2 * fold],
                                   [-18, 88 + 4 * fold]]), ink(2.5), stack=7),
        Stroke("sleeve-hem-fold", U([[12, 112], [18, 98], [26, 92]]), ink(2.5), stack=7),
    ]

    # --- forearm and hand ---------------------------------------------------------------
    elbow = U([[0, UPPER_ARM_LEN]])[0]
    fa_theta = k["arm"] + k["lean"] + k["elbow"]
    F = bone_frame(elbow, fa_theta)
    wrist = F([[0, FOREARM_LEN]])[0]
    H = bone_frame(wrist, fa_theta + k["wrist"])
    fore = Layer("forearm", z=4, pivot=("elbow", tuple(elbow)))
    hand_outline = [[18, -6], [24, 20], [25, 45], [22, 68], [16, 88], [6, 100], [-6, 101],
                    [-15, 94], [-20, 75], [-22, 50], [-22, 25], [-18, -6]]
    c = k["curl"]
    hand_curled = bend(hand_outline, 50.0, c, 50.0)
    fore.guides = [
        Stroke("guide-forearm-bone", F(jit([[0, -15], [0, 100], [0, 215]], "fb")),
               guide_style(GUIDE_RED)),
        Stroke("guide-elbow-joint", F(jit(ellipse_pts(0, 0, 28, 28, 6), "ej")), guide_style(),
               True, tension=circle_tension(6)),
        Stroke("guide-hand-line", H(bend(jit([[0, -10], [2, 50], [0, 108]], "hl"), 50, c, 50)),
               guide_style(GUIDE_RED)),
        Stroke("guide-hand-oval", H(bend(jit(ellipse_pts(0, 48, 27, 56, 6), "ho"), 50, c, 50)),
               guide_style(), True, tension=circle_tension(6)),
    ]
    fore_skin = [[26, 0], [25, 60], [22, 130], [19, 200], [10, 212], [-10, 212], [-18, 200],
                 [-24, 120], [-29, 55], [-27, 0], [-20, -18], [0, -27], [20, -18]]
    fore.art = [
        Stroke("forearm-skin", F(fore_skin), paint(SKIN), True, corners=(3, 6), stack=0),
        Stroke("forearm-top", F([[25, 6], [25, 60], [22, 130], [19, 198]]), ink(4.5)),
        Stroke("forearm-bottom", F([[-6, -26], [-18, -19], [-27, 0], [-29, 55], [-24, 120],
                                    [-18, 198]]), ink(4.5)),
        Stroke("hand-fill", H(hand_curled), paint(SKIN), True, stack=6),
        Stroke("hand-outline", H(hand_curled), ink(4), stack=7),
        Stroke("finger-line-1", H(bend([[10, 56], [9, 78], [6, 94]], 50, c, 50)), ink(2.5),
               stack=7),
        Stroke("finger-line-2", H(bend([[-5, 58], [-7, 80], [-9, 95]], 50, c, 50)), ink(2.5),
               stack=7),
        Stroke("knuckle", H([[-21, 40], [-25, 48], [-22, 56]]), ink(2.5), stack=7),
        Stroke("thumb", H([[14, 6], [30, 13], [41, 29], [44, 45], [38, 55], [29, 50],
                           [21, 36]]), paint_ink(SKIN, 3.5), True, stack=8),
    ]
    if k["elbow"] > 55:  # a crease at the inside of the elbow once it bends hard
        fore.art.append(Stroke("elbow-crease", F([[30, -4], [20, 3], [9, 1]]), ink(3), stack=7))
    arm.sub = [fore]
    return [torso, arm]


def limb_swing() -> list[str]:
    keys = [(k["frame"], arm_layers(k, i)) for i, k in enumerate(ARM_KEYS)]
    return write_scene("limb-swing", "arm", keys, "Limb swing")


def main() -> None:
    written = bouncing_ball() + limb_swing() + head_turn()
    for p in written:
        print(os.path.relpath(p, os.path.dirname(HERE)))


if __name__ == "__main__":
    main()
