"""The engine and the importer under random and degenerate input.

Random scenes (zero-length curves, single points, coincident control points, huge and tiny
coordinates, one to many segments, empty layers, layers present in one key only, no
guidelines, guidelines on one side only, regions, nested and hidden layers) go through
``correspond_pair`` and ``scene_frames``: nothing raises, every number that comes out is
finite, and every key frame is exactly the key's drawing. Random damage to the bundled
sample SVGs goes through ``load_scene``: only an ``InputError`` ever escapes.
"""

from __future__ import annotations

import math
import re
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

from dilight_review.engine.correspond import correspond_pair
from dilight_review.engine.inbetween import scene_frames, span_frames
from dilight_review.engine.regions import region_loops
from dilight_review.engine.types import (
    Frame,
    LayerCorrespondence,
    Match,
    PairCorrespondence,
    Similarity,
)
from dilight_review.errors import InputError
from dilight_review.scene.io import load_scene
from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Region, Scene
from dilight_review.scene.project import Project
from dilight_review.scene.svg import MAX_COORDINATE

REPO = Path(__file__).resolve().parents[2]
SAMPLE_FILES = sorted((REPO / "dilight_review" / "samples").glob("*/*.svg"))

#: Bounded and repeatable; no shrinking, so that a failure is reported in seconds (the
#: failing example is printed as generated).
FUZZ = settings(max_examples=60, deadline=None, derandomize=True, print_blob=True,
                phases=(Phase.explicit, Phase.reuse, Phase.generate),
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# Scenes -------------------------------------------------------------------------------------

#: Where a drawing sits and how big it is: from a thousandth of a unit to a million units,
#: anywhere within a million units of the origin (well inside the importer's bounds).
OFFSETS = st.sampled_from([0.0, 1.0, -250.0, 1e3, -4e4, 1e6])
SPREADS = st.sampled_from([1e-6, 1e-3, 1.0, 50.0, 400.0, 1e4, 1e6])
CURVE_SHAPES = ("random", "random", "random", "zero-length", "single-point", "coincident",
                "line", "closed")


@st.composite
def control_points(draw: st.DrawFn, origin: tuple[float, float], spread: float) -> np.ndarray:
    """``(3n+1, 2)`` control points of one of the degenerate or ordinary shapes."""
    shape = draw(st.sampled_from(CURVE_SHAPES))
    segments = draw(st.sampled_from([1, 1, 2, 3, 5, 12, 40]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    centre = np.array(origin) + rng.uniform(-1.0, 1.0, 2) * spread
    if shape == "single-point":
        return centre[None, :].copy()
    if shape == "zero-length":
        return np.repeat(centre[None, :], 3 * segments + 1, axis=0)
    points = centre + rng.uniform(-1.0, 1.0, (3 * segments + 1, 2)) * spread
    if shape == "coincident":
        # handles on their anchors, and repeated anchors
        for k in range(segments):
            points[3 * k + 1] = points[3 * k]
            points[3 * k + 2] = points[3 * k + 3]
        if segments > 1:
            points[3:7] = points[3]
    elif shape == "line":
        end = centre + rng.uniform(-1.0, 1.0, 2) * spread
        t = np.linspace(0.0, 1.0, 3 * segments + 1)[:, None]
        points = centre + t * (end - centre)
    elif shape == "closed":
        points[-1] = points[0]
    return points


@st.composite
def curves(draw: st.DrawFn, prefix: str, count: int, origin: tuple[float, float],
           spread: float, guide: bool) -> tuple[Curve, ...]:
    made = []
    for k in range(count):
        points = draw(control_points(origin, spread))
        stroke = "#3366ff" if guide else draw(st.sampled_from(["#000000", "#a05020", None]))
        closed = bool(points.shape[0] > 1 and np.array_equal(points[0], points[-1])
                      and draw(st.booleans()))
        made.append(Curve(f"{prefix}{k}", points, stroke=stroke,
                          stroke_width=draw(st.sampled_from([0.0, 0.5, 2.0, 30.0])),
                          opacity=draw(st.sampled_from([0.0, 0.4, 1.0])), closed=closed))
    return tuple(made)


@st.composite
def layer_keys(draw: st.DrawFn, guides_wanted: int | None) -> LayerKey:
    """What one layer draws in one key: possibly nothing at all."""
    origin = (draw(OFFSETS), draw(OFFSETS))
    spread = draw(SPREADS)
    guide_count = guides_wanted if guides_wanted is not None else draw(st.integers(0, 4))
    art = draw(curves("c", draw(st.sampled_from([0, 1, 2, 3, 6])), origin, spread, False))
    guides = draw(curves("g", guide_count, origin, spread, True))
    regions = []
    if art:
        for r in range(draw(st.integers(0, 2))):
            contour = draw(st.lists(st.sampled_from([curve.id for curve in art]),
                                    min_size=1, max_size=3, unique=True))
            regions.append(Region(f"r{r}", tuple(contour),
                                  fill=draw(st.sampled_from(["#ff0000", "#00ff00"])),
                                  fill_rule=draw(st.sampled_from(["nonzero", "evenodd"]))))
    pivot = draw(st.one_of(st.none(), st.tuples(st.just(origin[0]), st.just(origin[1]))))
    return LayerKey(guides=guides, curves=art, regions=tuple(regions), pivot=pivot,
                    z=draw(st.sampled_from([0.0, 1.0, -3.0])),
                    hidden=draw(st.sampled_from([False, False, False, True])))


@st.composite
def scenes(draw: st.DrawFn) -> Scene:
    """Two or three keys a few frames apart, one to three layers (maybe nested)."""
    key_count = draw(st.integers(2, 3))
    frames = [1]
    for _ in range(key_count - 1):
        frames.append(frames[-1] + draw(st.integers(1, 4)))
    layer_count = draw(st.integers(1, 3))
    layers = []
    for n in range(layer_count):
        parent = layers[0].path if n == 2 and draw(st.booleans()) else None
        name = f"L{n}"
        layers.append(Layer(f"{parent}/{name}" if parent else name, name, parent))
    # guidelines: none anywhere, on one side only, or random per key
    guide_mode = draw(st.sampled_from(["none", "one side", "random"]))
    contents: list[dict[str, LayerKey]] = []
    for k in range(key_count):
        present: dict[str, LayerKey] = {}
        for layer in layers:
            if draw(st.integers(0, 4)) == 0:
                continue  # the layer is absent from this key
            wanted = {"none": 0, "one side": 3 if k == 0 else 0}.get(guide_mode)
            present[layer.path] = draw(layer_keys(wanted))
        contents.append(present)
    hidden_everywhere = {
        layer.path: all(content[layer.path].hidden for content in contents
                        if layer.path in content) and any(layer.path in content
                                                          for content in contents)
        for layer in layers}
    scene_layers = tuple(Layer(layer.path, layer.name, layer.parent,
                               hidden_everywhere[layer.path]) for layer in layers)
    keys = tuple(Key(frame, f"key{frame}.svg", content)
                 for frame, content in zip(frames, contents, strict=True))
    return Scene(draw(st.sampled_from([320.0, 1920.0, 1e-3])), 240.0, 24.0, scene_layers, keys)


# Checks -------------------------------------------------------------------------------------


def finite(value: float) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def check_similarity(similarity: Similarity, where: str) -> None:
    values = (similarity.scale, similarity.angle, similarity.tx, similarity.ty)
    assert all(finite(value) for value in values), f"{where}: {similarity}"
    assert similarity.scale > 0.0, f"{where}: {similarity}"


def check_match(match: Match, where: str, confidence: bool) -> None:
    assert finite(match.distance) and match.distance >= 0.0, f"{where}: {match}"
    if confidence:
        assert finite(match.confidence) and 0.0 <= match.confidence <= 1.0, f"{where}: {match}"


def check_layer(scene: Scene, result: LayerCorrespondence) -> None:
    where = f"layer {result.layer}, keys {result.key_i}-{result.key_j}"
    check_similarity(result.similarity, where)
    check_similarity(result.parent_similarity, f"{where} (parent)")
    check_similarity(result.full_similarity, f"{where} (full)")
    for match in result.guides:
        check_match(match, f"{where} guide", False)
    for match in result.matches:
        check_match(match, where, True)
    assert finite(result.threshold), where
    assert finite(result.max_distance) and result.max_distance >= 0.0, where
    content_i = scene.keys[result.key_i].layer(result.layer)
    content_j = scene.keys[result.key_j].layer(result.layer)
    ids_a = {curve.id for curve in content_i.curves}
    ids_b = {curve.id for curve in content_j.curves}
    assert {match.a for match in result.matches} <= ids_a, where
    assert {match.b for match in result.matches} <= ids_b, where
    for curve in (*content_i.curves, *content_i.guides):
        moved = result.transform_points(curve.points)
        assert moved.shape == curve.points.shape, where
        assert np.all(np.isfinite(moved)), f"{where}: {curve.id} carried to non-finite points"


def check_frames(frames: Iterable[Frame]) -> None:
    for frame in frames:
        # an easing such as cubic-bezier(0.9, -0.5, 0.1, 1.5) overshoots: α may leave [0, 1]
        assert finite(frame.alpha), frame.number
        for drawable in frame.drawables:
            where = f"frame {frame.number} {drawable.layer} {drawable.source_a}/{drawable.source_b}"
            assert drawable.paths, where
            for path in drawable.paths:
                assert path.ndim == 2 and path.shape[1] == 2, where
                assert path.shape[0] >= 1 and (path.shape[0] - 1) % 3 == 0, where
                assert np.all(np.isfinite(path)), f"{where}: non-finite point"
            assert finite(drawable.opacity) and 0.0 <= drawable.opacity <= 1.0, where
            assert finite(drawable.stroke_width) and drawable.stroke_width >= 0.0, where
            assert finite(drawable.z), where
            assert re.fullmatch(r"#[0-9a-fA-F]{6}", drawable.color), where
        for _, z in frame.layer_order:
            assert finite(z), frame.number


def hidden_in(scene: Scene, key: Key, path: str) -> bool:
    current: str | None = path
    while current is not None:
        layer = scene.layer(current)
        if layer.hidden or key.layer(current).hidden:
            return True
        current = layer.parent
    return False


def key_drawing(scene: Scene, key_index: int) -> list[tuple[str, str, bool, str, bytes]]:
    """What a key frame must paint, from the scene alone: (layer, kind, guide, id, geometry)."""
    key = scene.keys[key_index]
    expected = []
    for layer in scene.layers:
        if layer.path not in key.layers or hidden_in(scene, key, layer.path):
            continue
        content = key.layers[layer.path]
        for region in content.regions:
            loops = region_loops(content, region)
            if loops:
                expected.append((layer.path, "fill", False, region.id,
                                 b"|".join(loop.tobytes() for loop in loops)))
        for curve in content.curves:
            if curve.stroke is not None:
                expected.append((layer.path, "stroke", False, curve.id, curve.points.tobytes()))
        for curve in content.guides:
            expected.append((layer.path, "stroke", True, curve.id, curve.points.tobytes()))
    return sorted(expected)


def painted(frame: Frame) -> list[tuple[str, str, bool, str, bytes]]:
    return sorted((drawable.layer, drawable.kind, drawable.guide,
                   drawable.source_a or drawable.source_b or "",
                   b"|".join(np.ascontiguousarray(path).tobytes() for path in drawable.paths))
                  for drawable in frame.drawables)


def assert_is_key(frame: Frame, scene: Scene, key_index: int, alpha: float) -> None:
    assert frame.number == scene.keys[key_index].frame
    assert frame.key_index == key_index
    assert frame.alpha == alpha
    assert painted(frame) == key_drawing(scene, key_index), f"key {key_index} is not exact"


def correspond_all(scene: Scene, project: Project) -> list[PairCorrespondence]:
    pairs = []
    for key_i, key_j in scene.pairs:
        pair = correspond_pair(scene, key_i, key_j, project)
        assert (pair.key_i, pair.key_j) == (key_i, key_j)
        for result in pair.layers.values():
            check_layer(scene, result)
        pairs.append(pair)
    return pairs


# Engine tests -------------------------------------------------------------------------------


@FUZZ
@given(scenes())
def test_random_scenes_correspond_and_inbetween_to_finite_frames(scene: Scene):
    project = Project()
    pairs = correspond_all(scene, project)
    frames = scene_frames(scene, project, pairs)
    assert [frame.number for frame in frames] == list(range(scene.first_frame,
                                                           scene.last_frame + 1))
    check_frames(frames)
    by_number = {frame.number: frame for frame in frames}
    for index, key in enumerate(scene.keys):
        assert_is_key(by_number[key.frame], scene, index, 0.0 if index == 0 else 1.0)
    for pair in pairs:
        span = span_frames(scene, project, pair)
        check_frames(span)
        assert_is_key(span[0], scene, pair.key_i, 0.0)
        assert_is_key(span[-1], scene, pair.key_j, 1.0)


@FUZZ
@given(scenes(), st.sampled_from(["carry", "drop"]), st.sampled_from([0.0, 0.1, 35.0, 100.0]),
       st.sampled_from(["linear", "ease-in-out", "cubic-bezier(0.9, 0.0, 0.1, 1.0)"]))
def test_random_scenes_with_settings_and_fixes_stay_finite(scene: Scene, policy: str,
                                                           threshold: float, easing: str):
    project = Project()
    for layer in scene.layers:
        project = project.with_layer_settings(layer.path, unmatched=policy, threshold=threshold)
    for key_i, key_j in scene.pairs:
        frame_i, frame_j = scene.keys[key_i].frame, scene.keys[key_j].frame
        project = project.with_easing(frame_i, frame_j, easing)
        for layer in scene.layers:
            ids_a = [curve.id for curve in scene.keys[key_i].layer(layer.path).curves]
            ids_b = [curve.id for curve in scene.keys[key_j].layer(layer.path).curves]
            if ids_a and ids_b:  # force the first pair, forbid the last one
                project = project.with_fix(_fix(layer.path, frame_i, frame_j, "force",
                                                ids_a[0], ids_b[-1]))
                project = project.with_fix(_fix(layer.path, frame_i, frame_j, "forbid",
                                                ids_a[-1], ids_b[0]))
            # a fix naming curves the keys do not have is kept and ignored
            project = project.with_fix(_fix(layer.path, frame_i, frame_j, "force", "gone",
                                            "missing"))
        # pivots and z overrides on the first key
    if scene.layers:
        project = project.with_key_layer_settings(scene.keys[0].frame, scene.layers[0].path,
                                                  pivot=(1e5, -1e5), z=2.5)
    pairs = correspond_all(scene, project)
    for pair in pairs:
        for result in pair.layers.values():
            for fix in project.fixes_for(result.layer, scene.keys[pair.key_i].frame,
                                         scene.keys[pair.key_j].frame):
                if fix.kind == "forbid":
                    assert (fix.a, fix.b) not in {(m.a, m.b) for m in result.matches}
    frames = scene_frames(scene, project, pairs)
    check_frames(frames)
    by_number = {frame.number: frame for frame in frames}
    for index, key in enumerate(scene.keys):
        assert_is_key(by_number[key.frame], scene, index, 0.0 if index == 0 else 1.0)


@pytest.mark.parametrize("easing", ["cubic-bezier(0.9, -0.5, 0.1, 1.5)",
                                    "cubic-bezier(0.5, -1.0, 0.5, 2.0)"])
def test_an_overshooting_easing_keeps_opacity_and_width_in_range(easing: str):
    """A back-style easing takes α below 0 and above 1 (the motion overshoots, as CSS's
    does); the styles must not: opacity stays in [0, 1] and a stroke width never goes below
    0."""
    points = np.array([[0.0, 0.0], [10.0, 5.0], [20.0, 5.0], [30.0, 0.0]])
    fading = Curve("c", points, stroke_width=2.0, opacity=1.0)
    gone = Curve("c", points + 3.0, stroke_width=0.0, opacity=0.0)
    scene = Scene(100.0, 100.0, layers=(Layer("art", "art"),),
                  keys=(Key(1, layers={"art": LayerKey(curves=(fading,))}),
                        Key(9, layers={"art": LayerKey(curves=(gone,))})))
    project = Project().with_easing(1, 9, easing)
    pair = correspond_pair(scene, 0, 1, project)
    assert [(m.a, m.b) for m in pair.layers["art"].matches] == [("c", "c")]
    frames = scene_frames(scene, project, [pair])
    alphas = [frame.alpha for frame in frames]
    assert min(alphas) < 0.0 or max(alphas) > 1.0, "the easing overshoots"
    styles = [(frame.number, frame.alpha, d.opacity, d.stroke_width)
              for frame in frames for d in frame.drawables]
    assert all(0.0 <= opacity <= 1.0 and width >= 0.0 for _, _, opacity, width in styles), \
        styles


def _fix(layer: str, frame_i: int, frame_j: int, kind: str, a: str, b: str):
    from dilight_review.scene.project import Fix

    return Fix(layer, frame_i, frame_j, kind, a, b)  # type: ignore[arg-type]


@FUZZ
@given(st.data())
def test_a_key_moved_far_or_shrunk_to_a_point_gives_finite_frames(data: st.DataObject):
    """Key j is key i scaled by a huge or tiny factor, or collapsed onto one point."""
    base = data.draw(layer_keys(data.draw(st.sampled_from([0, 2, 4]))))
    factor = data.draw(st.sampled_from([0.0, 1e-9, 1e-3, 1.0, 1e3, 1e6]))
    shift = data.draw(st.sampled_from([0.0, 5e5, -1e6]))

    def moved(curve: Curve) -> Curve:
        return curve.with_points(curve.points * factor + shift)

    assume(all(np.max(np.abs(curve.points)) * factor + abs(shift) <= MAX_COORDINATE
               for curve in (*base.guides, *base.curves)))

    other = LayerKey(tuple(moved(c) for c in base.guides), tuple(moved(c) for c in base.curves),
                     base.regions, base.pivot, base.z, False)
    scene = Scene(640.0, 480.0, 24.0, (Layer("art", "art"),),
                  (Key(1, "a.svg", {"art": LayerKey(base.guides, base.curves, base.regions,
                                                    base.pivot, base.z, False)}),
                   Key(4, "b.svg", {"art": other})))
    project = Project()
    pairs = correspond_all(scene, project)
    frames = scene_frames(scene, project, pairs)
    check_frames(frames)
    assert_is_key(frames[0], scene, 0, 0.0)
    assert_is_key(frames[-1], scene, 1, 1.0)


# Non-finite numbers in a project file -------------------------------------------------------

NAN_FIELDS = {
    "threshold": lambda d: d.update(layers={"ball": {"threshold": float("nan")}}),
    "pivot": lambda d: d.update(key_layers=[{"frame": 1, "layer": "ball",
                                             "pivot": [float("nan"), 3.0]}]),
    "z": lambda d: d.update(key_layers=[{"frame": 5, "layer": "ball", "z": float("nan")}]),
    "fps": lambda d: d.update(fps=float("nan")),
}


@pytest.mark.parametrize("field", sorted(NAN_FIELDS))
def test_a_project_with_a_nan_setting_is_refused_naming_the_file(tmp_path: Path, field: str):
    """``NaN`` is not JSON, but Python's reader takes it: a project file holding one must be
    refused (as ``Infinity`` is) rather than reach the engine and the exported files."""
    import json

    from dilight_review.scene.project import project_for_keys, project_to_dict
    from dilight_review.workspace import open_shot

    keys = []
    for sample in sorted((REPO / "dilight_review" / "samples" / "bouncing-ball").glob("*.svg"))[:2]:
        (tmp_path / sample.name).write_bytes(sample.read_bytes())
        keys.append(tmp_path / sample.name)
    path = tmp_path / "shot.dilight.json"
    document = project_to_dict(project_for_keys(keys, path))
    NAN_FIELDS[field](document)
    path.write_text(json.dumps(document), encoding="utf-8")
    assert "NaN" in path.read_text(encoding="utf-8")
    try:
        shot = open_shot([path])
    except InputError as error:
        assert error.one_line().startswith(str(path)), error.one_line()
        return
    frames = scene_frames(shot.scene, shot.project,
                          [correspond_pair(shot.scene, 0, 1, shot.project)])
    check_frames(frames)
    pytest.fail(f"a project with {field} NaN was opened: {shot.project}")


# Importer tests -----------------------------------------------------------------------------

JUNK_VALUES = ["", " ", "NaN", "nan", "inf", "-inf", "1e999", "-1e309", "1e308", "0", "-0",
               "999999999999999999999999", "M", "M 0 0 L", "M nan nan", "C 1 2 3", "#zzz",
               "url(#nowhere)", "url(#", "rgb(300,-1,nan)", "matrix(1 2)", "rotate(",
               "translate(1e400)", "scale(0)", "none", "inherit", "-", ".", "e5", "1.2.3",
               "\u00a0", "\u202e", "&amp;", "\t\n", "x" * 5000, "0 0 0 0", "-1 -1 -1 -1",
               "0 0 1e-320 1e-320", "1e9 1e9 1e9 1e9"]

ATTRIBUTE = re.compile(rb'="[^"]*"')
CLOSING_TAG = re.compile(rb"</[^>]*>")


def _mutate(data: bytes, draw: st.DrawFn) -> bytes:
    kind = draw(st.sampled_from(["flip", "truncate", "swap", "close", "swap", "mixed"]))
    out = bytearray(data)
    if kind in ("flip", "mixed"):
        for _ in range(draw(st.integers(1, 12))):
            position = draw(st.integers(0, len(out) - 1))
            out[position] ^= 1 << draw(st.integers(0, 7))
    if kind in ("swap", "mixed"):
        spans = [m.span() for m in ATTRIBUTE.finditer(bytes(out))]
        for _ in range(draw(st.integers(1, 6))):
            if not spans:
                break
            start, end = spans[draw(st.integers(0, len(spans) - 1))]
            junk = draw(st.sampled_from(JUNK_VALUES)).encode("utf-8")
            if end - start - 3 >= 0:
                replaced = bytes(out[:start]) + b'="' + junk + b'"' + bytes(out[end:])
                out = bytearray(replaced)
                spans = [m.span() for m in ATTRIBUTE.finditer(bytes(out))]
    if kind == "close":
        spans = [m.span() for m in CLOSING_TAG.finditer(bytes(out))]
        for _ in range(draw(st.integers(1, 4))):
            if not spans:
                break
            start, end = spans[draw(st.integers(0, len(spans) - 1))]
            out = bytearray(bytes(out[:start]) + bytes(out[end:]))
            spans = [m.span() for m in CLOSING_TAG.finditer(bytes(out))]
    if kind in ("truncate", "mixed") or draw(st.integers(0, 5)) == 0:
        out = out[:draw(st.integers(0, len(out)))]
    return bytes(out)


def _check_loaded(scene: Scene) -> None:
    for key in scene.keys:
        for content in key.layers.values():
            for curve in (*content.curves, *content.guides):
                assert np.all(np.isfinite(curve.points))
                assert float(np.max(np.abs(curve.points))) <= MAX_COORDINATE
                assert finite(curve.stroke_width) and 0.0 <= curve.opacity <= 1.0
            ids = {curve.id for curve in content.curves}
            for region in content.regions:
                assert set(region.contour) <= ids
            if content.pivot is not None:
                assert all(finite(value) for value in content.pivot)
    assert finite(scene.width) and finite(scene.height)


@FUZZ
@given(st.sampled_from(SAMPLE_FILES), st.data())
def test_damaged_sample_svgs_load_or_raise_input_error(sample: Path, data: st.DataObject):
    damaged = _mutate(sample.read_bytes(), data.draw)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / sample.name
        path.write_bytes(damaged)
        try:
            scene = load_scene([path])
        except InputError as error:
            message = str(error)
            assert message.startswith(str(path)) and "\n" not in message
            return
        _check_loaded(scene)


def test_the_samples_are_there():
    assert len(SAMPLE_FILES) >= 3
    assert load_scene(SAMPLE_FILES[:1]).keys
