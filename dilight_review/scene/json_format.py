"""The JSON scene format (``"format": "dilight-scene"``, version 1; docs/format.md).

A JSON scene carries exactly what :class:`~dilight_review.scene.model.Scene` holds, so that other
tools can write scenes without SVG and a scene read from SVG can be stored and read back
unchanged: floats are written with ``repr`` precision, so SVG → JSON → scene gives arrays equal
to SVG → scene, bit for bit.

Every document read is checked against ``dilight_review/schemas/scene.schema.json``, then for
what a schema cannot say (``3n+1`` control points, layer parents, contour ids, unique frames).
Curve point arrays, nearly all of a scene's numbers, are checked against the schema's rule for
them (``[[x, y], …]``, numbers within ±1e9) by vectorised code first and reach the schema
validator as one placeholder point each: the same rule, a hundred times faster. Each problem is
an :class:`~dilight_review.errors.InputError` naming the field path
(``keys[0].layers[2].curves[5].points``).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from dilight_review.errors import InputError
from dilight_review.scene.model import (
    DEFAULT_FPS,
    DEFAULT_MITER_LIMIT,
    Curve,
    Key,
    Layer,
    LayerKey,
    Region,
    Scene,
)
from dilight_review.scene.validation import parse_json, validate_document

SCENE_FORMAT = "dilight-scene"
SCENE_VERSION = 1
SCENE_SCHEMA = "scene.schema.json"
COORDINATE_LIMIT = 1e9
"""Largest absolute coordinate in a scene file (the schema's bound)."""

_POINT_PLACEHOLDER: list[list[float]] = [[0.0, 0.0]]
_LONE_SURROGATE = re.compile("[\ud800-\udfff]")
_NUMBER_TYPES = (int, float)


# --------------------------------------------------------------------------------------------
# Writing


def _curve_document(curve: Curve) -> dict[str, Any]:
    return {
        "id": curve.id,
        "points": curve.points.tolist(),
        "stroke": curve.stroke,
        "stroke_width": float(curve.stroke_width),
        "opacity": float(curve.opacity),
        "closed": bool(curve.closed),
        **_curve_style_document(curve),
    }


def _curve_style_document(curve: Curve) -> dict[str, Any]:
    """The stroke style fields that differ from the format's defaults (round caps and joins,
    miter limit 4, the curve's own element at opacity 1), so that scenes drawn as before
    write the same files as before."""
    document: dict[str, Any] = {}
    if curve.linecap != "round":
        document["linecap"] = curve.linecap
    if curve.linejoin != "round":
        document["linejoin"] = curve.linejoin
    if curve.miterlimit != DEFAULT_MITER_LIMIT:
        document["miterlimit"] = float(curve.miterlimit)
    if curve.element and curve.element != curve.id:
        document["element"] = curve.element
    if curve.element_opacity != 1.0:
        document["element_opacity"] = float(curve.element_opacity)
    if curve.label:
        document["label"] = curve.label
    return document


def _region_document(region: Region) -> dict[str, Any]:
    return {
        "id": region.id,
        "contour": list(region.contour),
        "fill": region.fill,
        "opacity": float(region.opacity),
        "fill_rule": region.fill_rule,
        **({"element_opacity": float(region.element_opacity)}
           if region.element_opacity != 1.0 else {}),
        **({"element": region.element} if region.element and region.element != region.id
           else {}),
    }


def scene_to_document(scene: Scene) -> dict[str, Any]:
    """The JSON document (plain dicts, lists, floats) of ``scene``."""
    return {
        "format": SCENE_FORMAT,
        "version": SCENE_VERSION,
        "canvas": {"width": float(scene.width), "height": float(scene.height)},
        "fps": float(scene.fps),
        "layers": [
            {"path": layer.path, "name": layer.name, "parent": layer.parent,
             "hidden": bool(layer.hidden)}
            for layer in scene.layers
        ],
        "keys": [
            {
                "frame": int(key.frame),
                "source": key.source,
                "layers": [
                    {
                        "path": path,
                        "z": float(layer_key.z),
                        "hidden": bool(layer_key.hidden),
                        "pivot": None if layer_key.pivot is None
                        else [float(layer_key.pivot[0]), float(layer_key.pivot[1])],
                        "guides": [_curve_document(curve) for curve in layer_key.guides],
                        "curves": [_curve_document(curve) for curve in layer_key.curves],
                        "regions": [_region_document(region) for region in layer_key.regions],
                    }
                    for path, layer_key in key.layers.items()
                ],
            }
            for key in scene.keys
        ],
    }


def _is_flat(value: Any) -> bool:
    """Numbers, strings, or lists of them: written on one line."""
    if isinstance(value, list):
        return all(not isinstance(item, (list, dict)) or (isinstance(item, list) and all(
            not isinstance(inner, (list, dict)) for inner in item)) for item in value)
    return not isinstance(value, dict)


def _dump(value: Any, indent: int, out: list[str]) -> None:
    """Indented JSON, with arrays of numbers and of points kept on one line each."""
    if _is_flat(value):
        out.append(json.dumps(value, ensure_ascii=False, allow_nan=False, separators=(",", ":")))
        return
    pad = " " * (indent + 1)
    if isinstance(value, dict):
        if not value:
            out.append("{}")
            return
        out.append("{\n")
        for number, (name, item) in enumerate(value.items()):
            out.append(f"{pad}{json.dumps(name, ensure_ascii=False)}: ")
            _dump(item, indent + 1, out)
            out.append(",\n" if number < len(value) - 1 else "\n")
        out.append(" " * indent + "}")
        return
    out.append("[\n")
    for number, item in enumerate(value):
        out.append(pad)
        _dump(item, indent + 1, out)
        out.append(",\n" if number < len(value) - 1 else "\n")
    out.append(" " * indent + "]")


def escape_lone_surrogates(json_text: str) -> str:
    """JSON text written with ``ensure_ascii=False``, its lone surrogates (``"\\ud800"`` read
    from a file: valid JSON, not encodable as UTF-8) written back as ``\\uXXXX`` escapes, so
    the text encodes as UTF-8 and reads back to the same strings."""
    return _LONE_SURROGATE.sub(lambda found: f"\\u{ord(found.group()):04x}", json_text)


def dumps_scene(scene: Scene) -> str:
    """``scene`` as JSON text (UTF-8 safe, newline-terminated, floats at ``repr`` precision;
    every string as it was read, a lone surrogate as its ``\\uXXXX`` escape)."""
    out: list[str] = []
    _dump(scene_to_document(scene), 0, out)
    out.append("\n")
    return escape_lone_surrogates("".join(out))


# --------------------------------------------------------------------------------------------
# Reading


def loads_scene(data: bytes | str, source: object = "") -> Scene:
    """Read a scene from JSON text or UTF-8 bytes.

    Raises:
        InputError: when the text is not JSON, not a version-1 scene, or not a valid one.
    """
    document = parse_json(data, source)
    return scene_from_document(document, source)


def _check_header(document: Any, source: object) -> None:
    if not isinstance(document, dict):
        raise InputError(source, "(document)", "a scene is a JSON object")
    if document.get("format") != SCENE_FORMAT:
        found = document.get("format")
        raise InputError(source, "format", f"not a DiLight scene: format is {found!r}, expected "
                                           f"{SCENE_FORMAT!r}")
    version = document.get("version")
    if version != SCENE_VERSION or isinstance(version, bool):
        raise InputError(source, "version", f"version {version!r} is not supported; this program "
                                            f"reads version {SCENE_VERSION}")


def _points_array(value: Any, where: str, source: object) -> npt.NDArray[np.float64]:
    """A curve's ``points`` checked as the schema says and converted: shape ``(m, 2)``."""
    if type(value) is not list or not value:
        raise InputError(source, where, "expected a non-empty array of [x, y] points")
    for index, pair in enumerate(value):
        if (type(pair) is not list or len(pair) != 2 or type(pair[0]) not in _NUMBER_TYPES
                or type(pair[1]) not in _NUMBER_TYPES):
            raise InputError(source, f"{where}[{index}]",
                             f"{json.dumps(pair)[:40]} is not a point [x, y] of two numbers")
    try:
        array = np.array(value, dtype=np.float64)
    except OverflowError:  # an integer beyond the float range
        array = np.array([[float(x) if abs(x) < 1e308 else math.inf for x in pair]
                          for pair in value], dtype=np.float64)
    outside = ~(np.abs(array) <= COORDINATE_LIMIT)
    if outside.any():
        row, column = (int(index) for index in np.argwhere(outside)[0])
        raise InputError(source, f"{where}[{row}][{column}]",
                         f"{str(value[row][column])[:40]} is beyond ±{COORDINATE_LIMIT:g}")
    return array


def _skeleton(document: dict[str, Any],
              source: object) -> tuple[dict[str, Any], dict[int, npt.NDArray[np.float64]]]:
    """A shallow copy of ``document`` whose curve point arrays are checked, converted (by the
    id of the copied curve object) and replaced by a placeholder; malformed parts are left for
    the schema to report."""
    arrays: dict[int, npt.NDArray[np.float64]] = {}
    keys = document.get("keys")
    if type(keys) is not list:
        return document, arrays
    copied_keys: list[Any] = []
    for key_number, key in enumerate(keys):
        if type(key) is not dict or type(key.get("layers")) is not list:
            copied_keys.append(key)
            continue
        copied_layers: list[Any] = []
        for layer_number, layer in enumerate(key["layers"]):
            if type(layer) is not dict:
                copied_layers.append(layer)
                continue
            layer = dict(layer)
            for kind in ("guides", "curves"):
                items = layer.get(kind)
                if type(items) is not list:
                    continue
                copied_items: list[Any] = []
                for number, item in enumerate(items):
                    if type(item) is dict and "points" in item:
                        where = f"keys[{key_number}].layers[{layer_number}].{kind}[{number}].points"
                        array = _points_array(item["points"], where, source)
                        item = {**item, "points": _POINT_PLACEHOLDER}
                        arrays[id(item)] = array
                    copied_items.append(item)
                layer[kind] = copied_items
            copied_layers.append(layer)
        copied_keys.append({**key, "layers": copied_layers})
    return {**document, "keys": copied_keys}, arrays


def _curves(items: Iterable[dict[str, Any]], where: str, source: object,
            arrays: dict[int, npt.NDArray[np.float64]]) -> tuple[Curve, ...]:
    curves = []
    seen: set[str] = set()
    for number, item in enumerate(items):
        field = f"{where}[{number}]"
        points = arrays[id(item)]
        if (points.shape[0] - 1) % 3 != 0:
            raise InputError(source, f"{field}.points",
                             f"a curve needs 3n+1 control points, got {points.shape[0]}")
        if item["id"] in seen:
            raise InputError(source, f"{field}.id", f"the id {item['id']!r} is used twice")
        seen.add(item["id"])
        stroke = item.get("stroke", "#000000")
        curves.append(Curve(
            item["id"], points, None if stroke is None else stroke.lower(),
            float(item.get("stroke_width", 1.0)), float(item.get("opacity", 1.0)),
            bool(item.get("closed", False)), item.get("linecap", "round"),
            item.get("linejoin", "round"), float(item.get("miterlimit", DEFAULT_MITER_LIMIT)),
            item.get("element", ""), float(item.get("element_opacity", 1.0)),
            item.get("label", ""),
        ))
    return tuple(curves)


def _regions(items: Iterable[dict[str, Any]], curve_ids: set[str], where: str,
             source: object) -> tuple[Region, ...]:
    regions = []
    seen: set[str] = set()
    for number, item in enumerate(items):
        field = f"{where}[{number}]"
        if item["id"] in seen:
            raise InputError(source, f"{field}.id", f"the id {item['id']!r} is used twice")
        seen.add(item["id"])
        for position, curve_id in enumerate(item["contour"]):
            if curve_id not in curve_ids:
                raise InputError(source, f"{field}.contour[{position}]",
                                 f"no curve of this layer and key has the id {curve_id!r}")
        regions.append(Region(item["id"], tuple(item["contour"]),
                              item.get("fill", "#808080").lower(),
                              float(item.get("opacity", 1.0)), item.get("fill_rule", "nonzero"),
                              float(item.get("element_opacity", 1.0)),
                              item.get("element", "")))
    return tuple(regions)


def _layers(items: list[dict[str, Any]], source: object) -> tuple[Layer, ...]:
    layers = []
    seen: set[str] = set()
    for number, item in enumerate(items):
        field = f"layers[{number}]"
        path = item["path"]
        parent, _, name = path.rpartition("/")
        parent_path = parent or None
        if path in seen:
            raise InputError(source, f"{field}.path", f"the layer {path!r} is listed twice")
        if "name" in item and item["name"] != name:
            raise InputError(source, f"{field}.name",
                             f"the name {item['name']!r} is not the last part of the path {path!r}")
        if "parent" in item and item["parent"] != parent_path:
            raise InputError(source, f"{field}.parent", f"the parent of {path!r} is "
                                                        f"{parent_path!r}, not {item['parent']!r}")
        if parent_path is not None and parent_path not in seen:
            raise InputError(source, f"{field}.path", f"the parent layer {parent_path!r} must be "
                                                      "listed before its sub-layer")
        seen.add(path)
        layers.append(Layer(path, name, parent_path, bool(item.get("hidden", False))))
    return tuple(layers)


def scene_from_document(document: Any, source: object = "") -> Scene:
    """The scene a parsed JSON document describes.

    Raises:
        InputError: naming the first field at fault.
    """
    _check_header(document, source)
    document, arrays = _skeleton(document, source)
    validate_document(document, SCENE_SCHEMA, source)
    layers = _layers(document["layers"], source)
    known = {layer.path for layer in layers}
    keys = []
    frames: dict[int, int] = {}
    for key_number, key_item in enumerate(document["keys"]):
        frame = key_item["frame"]
        if frame in frames:
            raise InputError(source, f"keys[{key_number}].frame",
                             f"frame {frame} is also the frame of keys[{frames[frame]}]")
        frames[frame] = key_number
        layer_keys: dict[str, LayerKey] = {}
        for layer_number, item in enumerate(key_item["layers"]):
            where = f"keys[{key_number}].layers[{layer_number}]"
            path = item["path"]
            if path not in known:
                raise InputError(source, f"{where}.path", f"no layer {path!r} is listed in layers")
            if path in layer_keys:
                raise InputError(source, f"{where}.path", f"the layer {path!r} appears twice in "
                                                          "this key")
            guides = _curves(item.get("guides", []), f"{where}.guides", source, arrays)
            curves = _curves(item.get("curves", []), f"{where}.curves", source, arrays)
            regions = _regions(item.get("regions", []), {curve.id for curve in curves},
                               f"{where}.regions", source)
            pivot = item.get("pivot")
            layer_keys[path] = LayerKey(
                guides, curves, regions,
                None if pivot is None else (float(pivot[0]), float(pivot[1])),
                float(item.get("z", 0.0)), bool(item.get("hidden", False)),
            )
        keys.append(Key(frame, key_item.get("source", str(source)), layer_keys))
    keys.sort(key=lambda key: key.frame)
    canvas = document["canvas"]
    return Scene(float(canvas["width"]), float(canvas["height"]),
                 float(document.get("fps", DEFAULT_FPS)), layers, tuple(keys))
