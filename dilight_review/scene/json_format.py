"""The JSON scene format (``"format": "dilight-scene"``, version 1; docs/format.md).

A JSON scene carries exactly what :class:`~dilight_review.scene.model.Scene` holds, so that other
tools can write scenes without SVG and a scene read from SVG can be stored and read back
unchanged: floats are written with ``repr`` precision, so SVG → JSON → scene gives arrays equal
to SVG → scene, bit for bit.

Every document read is checked against ``dilight_review/schemas/scene.schema.json`` first, then
for what a schema cannot say (``3n+1`` control points, layer parents, contour ids, unique frames).
Each problem is an :class:`~dilight_review.errors.InputError` naming the field path
(``keys[0].layers[2].curves[5].points``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

import numpy as np

from dilight_review.errors import InputError
from dilight_review.scene.model import DEFAULT_FPS, Curve, Key, Layer, LayerKey, Region, Scene
from dilight_review.scene.validation import validate_document

SCENE_FORMAT = "dilight-scene"
SCENE_VERSION = 1
SCENE_SCHEMA = "scene.schema.json"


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
    }


def _region_document(region: Region) -> dict[str, Any]:
    return {
        "id": region.id,
        "contour": list(region.contour),
        "fill": region.fill,
        "opacity": float(region.opacity),
        "fill_rule": region.fill_rule,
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


def dumps_scene(scene: Scene) -> str:
    """``scene`` as JSON text (UTF-8 safe, newline-terminated, floats at ``repr`` precision)."""
    out: list[str] = []
    _dump(scene_to_document(scene), 0, out)
    out.append("\n")
    return "".join(out)


# --------------------------------------------------------------------------------------------
# Reading


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def loads_scene(data: bytes | str, source: object = "") -> Scene:
    """Read a scene from JSON text or UTF-8 bytes.

    Raises:
        InputError: when the text is not JSON, not a version-1 scene, or not a valid one.
    """
    if isinstance(data, bytes):
        try:
            data = data.decode("utf-8-sig")
        except UnicodeDecodeError as error:
            raise InputError(source, "", f"the file is not UTF-8 text (byte {error.start})"
                             ) from None
    if not data.strip():
        raise InputError(source, "", "the file is empty")
    try:
        document = json.loads(data, parse_constant=_refuse_constant)
    except json.JSONDecodeError as error:
        raise InputError(source, f"line {error.lineno}, column {error.colno}",
                         f"not valid JSON: {error.msg}") from None
    except ValueError as error:
        raise InputError(source, "", f"not valid JSON: {error}") from None
    except RecursionError:
        raise InputError(source, "", "not valid JSON: nested too deeply") from None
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


def _curves(items: Iterable[dict[str, Any]], where: str, source: object) -> tuple[Curve, ...]:
    curves = []
    seen: set[str] = set()
    for number, item in enumerate(items):
        field = f"{where}[{number}]"
        points = np.array(item["points"], dtype=np.float64)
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
            bool(item.get("closed", False)),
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
                              float(item.get("opacity", 1.0)), item.get("fill_rule", "nonzero")))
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
            guides = _curves(item.get("guides", []), f"{where}.guides", source)
            curves = _curves(item.get("curves", []), f"{where}.curves", source)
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
