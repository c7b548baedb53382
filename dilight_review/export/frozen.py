"""Frozen matches: a shot's correspondences computed once and kept in a file.

A render farm renders one shot in chunks on many machines. Were each chunk to correspond the
keys itself, nodes with other CPUs or library builds could choose differently and the chunks
would not agree. So one node freezes the correspondence of every key pair
(:func:`write_frozen`), and every chunk exports from that file (:func:`read_frozen`) instead
of computing it: the frames are byte-identical to an export that computed the matches.

The file (format ``dilight-frozen-matches``, version 1, see docs/farm.md) holds what the
matches were computed from — the SHA-256 and frame of each key file, each layer's threshold
and the project's fixes — and, per key pair and layer, everything the inbetweening uses:
the similarities A and A_p, the MFFD warp M (its lattice), the guideline, curve and region
matches. Floats are written as JSON numbers with Python's shortest round-trip repr, so every
value reads back bit for bit; the four non-finite values JSON lacks are written as strings.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dilight_review.engine.correspond import correspond_pair
from dilight_review.engine.mffd import MFFDWarp
from dilight_review.engine.types import (
    ArticulatedGroup,
    LayerCorrespondence,
    Match,
    PairCorrespondence,
    RegionMatch,
    RunMatch,
    Similarity,
)
from dilight_review.errors import InputError
from dilight_review.fsutil import atomic_write_text, sha256_of
from dilight_review.output_guard import OutputGuard
from dilight_review.scene.model import Scene
from dilight_review.scene.project import Fix, Project
from dilight_review.scene.validation import parse_json, validate_document

FROZEN_FORMAT = "dilight-frozen-matches"
FROZEN_VERSION = 1
FROZEN_SCHEMA = "frozen-matches.schema.json"
#: Largest frozen file read (the lattices of a few hundred layers fit many times over).
MAX_FROZEN_BYTES = 256 * 1024 * 1024
#: How the non-finite floats are spelled (JSON has no numbers for them).
_NON_FINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}

Pairs = dict[tuple[int, int], PairCorrespondence]


@dataclass(frozen=True)
class MatchInputs:
    """What a shot's matches are computed from, as the frozen file records it.

    Attributes:
        keys: ``(frame, file name, sha256)`` per key, in frame order.
        thresholds: each layer's threshold in percent, ``None`` for the automatic one, in
            the scene's layer order.
        fixes: the project's fixes, in the order they were made.
        span_thresholds: the thresholds set for one layer in one span, as
            ``(layer path, from_frame, to_frame, percent or None for automatic)``, sorted.
    """

    keys: tuple[tuple[int, str, str], ...]
    thresholds: tuple[tuple[str, float | None], ...]
    fixes: tuple[Fix, ...]
    span_thresholds: tuple[tuple[str, int, int, float | None], ...] = ()


def match_inputs(scene: Scene, project: Project) -> MatchInputs:
    """The inputs of a shot's matches now: the key files' hashes as they are on disk."""
    keys = tuple((key.frame, Path(key.source).name, sha256_of(Path(key.source)))
                 for key in scene.keys)
    thresholds = tuple((layer.path, project.layer_settings(layer.path).threshold)
                       for layer in scene.layers)
    span_thresholds = tuple(sorted((layer, first, last, value) for (layer, first, last), value
                                   in project.pair_thresholds.items()))
    return MatchInputs(keys, thresholds, tuple(project.fixes), span_thresholds)


# Writing ------------------------------------------------------------------------------------


def _number(value: float) -> float | str:
    value = float(value)
    if math.isfinite(value):
        return value
    return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")


def _similarity_document(similarity: Similarity) -> dict[str, Any]:
    return {"scale": _number(similarity.scale), "angle": _number(similarity.angle),
            "tx": _number(similarity.tx), "ty": _number(similarity.ty)}


def _warp_document(warp: object) -> dict[str, Any] | None:
    if warp is None:
        return None
    if not isinstance(warp, MFFDWarp):
        raise TypeError(f"cannot freeze a warp of type {type(warp).__name__}")
    return {"origin": [_number(warp.origin[0]), _number(warp.origin[1])],
            "spacing": _number(warp.spacing), "shape": list(warp.control.shape),
            "control": [_number(value) for value in warp.control.ravel().tolist()],
            "levels": warp.levels, "residual": _number(warp.residual)}


def _match_document(match: Match) -> dict[str, Any]:
    return {"a": match.a, "b": match.b, "distance": _number(match.distance),
            "confidence": _number(match.confidence), "reversed": match.reversed,
            "source": match.source}


def _run_document(run: RunMatch) -> dict[str, Any]:
    return {"kind": run.kind, "a": list(run.a), "b": list(run.b),
            "distance": _number(run.distance), "cuts": [_number(cut) for cut in run.cuts],
            "reversed": list(run.reversed)}


def _layer_document(found: LayerCorrespondence) -> dict[str, Any]:
    return {
        "layer": found.layer,
        "similarity": _similarity_document(found.similarity),
        "parent_similarity": _similarity_document(found.parent_similarity),
        "warp": _warp_document(found.warp),
        "guides": [_match_document(match) for match in found.guides],
        "matches": [_match_document(match) for match in found.matches],
        "runs": [_run_document(run) for run in found.runs],
        "unmatched_a": list(found.unmatched_a),
        "unmatched_b": list(found.unmatched_b),
        "regions": [{"a": region.a, "b": region.b, "distance": _number(region.distance)}
                    for region in found.regions],
        "threshold": _number(found.threshold),
        "threshold_auto": found.threshold_auto,
        "max_distance": _number(found.max_distance),
        "guides_from_art": found.guides_from_art,
        "groups": [_group_document(group) for group in found.groups],
    }


def _group_document(group: ArticulatedGroup) -> dict[str, Any]:
    return {"members": list(group.members), "partners": list(group.partners),
            "similarity": _similarity_document(group.similarity),
            "centre": [_number(group.centre[0]), _number(group.centre[1])],
            "attached": group.attached, "parent": group.parent,
            "cost": _number(group.cost), "layer_cost": _number(group.layer_cost)}


def _fix_document(fix: Fix) -> dict[str, Any]:
    return {"layer": fix.layer, "from_frame": fix.from_frame, "to_frame": fix.to_frame,
            "kind": fix.kind, "a": fix.a, "b": fix.b}


def frozen_document(inputs: MatchInputs, pairs: Sequence[PairCorrespondence]) -> dict[str, Any]:
    """The frozen-matches document of a shot's correspondences."""
    return {
        "format": FROZEN_FORMAT,
        "version": FROZEN_VERSION,
        "keys": [{"frame": frame, "file": name, "sha256": digest}
                 for frame, name, digest in inputs.keys],
        "thresholds": [{"layer": layer, "threshold": threshold}
                       for layer, threshold in inputs.thresholds],
        "fixes": [_fix_document(fix) for fix in inputs.fixes],
        "span_thresholds": [{"layer": layer, "from_frame": first, "to_frame": last,
                             "threshold": value}
                            for layer, first, last, value in inputs.span_thresholds],
        "pairs": [{"key_i": pair.key_i, "key_j": pair.key_j,
                   "layers": [_layer_document(found) for found in pair.layers.values()]}
                  for pair in pairs],
    }


def freeze_matches(scene: Scene, project: Project) -> dict[str, Any]:
    """Correspond every key pair of the shot and return the frozen-matches document."""
    inputs = match_inputs(scene, project)
    pairs = [correspond_pair(scene, key_i, key_j, project) for key_i, key_j in scene.pairs]
    return frozen_document(inputs, pairs)


def write_frozen(path: Path, document: Mapping[str, Any],
                 guard: OutputGuard | None = None) -> None:
    """Write a frozen-matches document to ``path`` atomically (a temporary file renamed),
    never over one of ``guard``'s inputs."""
    atomic_write_text(Path(path), json.dumps(document, ensure_ascii=False, allow_nan=False,
                                             separators=(",", ":")) + "\n",
                      guard=guard, option="--output")


# Reading ------------------------------------------------------------------------------------


def _float(value: float | str) -> float:
    return _NON_FINITE[value] if isinstance(value, str) else float(value)


def _similarity(document: Mapping[str, Any]) -> Similarity:
    return Similarity(_float(document["scale"]), _float(document["angle"]),
                      _float(document["tx"]), _float(document["ty"]))


def _warp(document: Mapping[str, Any] | None, source: Path, where: str) -> MFFDWarp | None:
    if document is None:
        return None
    shape = tuple(int(size) for size in document["shape"])
    values = np.array([_float(value) for value in document["control"]], dtype=np.float64)
    if values.size != math.prod(shape):
        raise InputError(source, f"{where}.control", f"{values.size} values do not fill a "
                                                     f"lattice of shape {list(shape)}")
    return MFFDWarp((_float(document["origin"][0]), _float(document["origin"][1])),
                    _float(document["spacing"]), values.reshape(shape),
                    int(document["levels"]), _float(document["residual"]))


def _match(document: Mapping[str, Any]) -> Match:
    return Match(document["a"], document["b"], _float(document["distance"]),
                 _float(document["confidence"]), bool(document["reversed"]),
                 document["source"])


def _run(document: Mapping[str, Any], source: Path, where: str) -> RunMatch:
    run = RunMatch(document["kind"], tuple(document["a"]), tuple(document["b"]),
                   _float(document["distance"]),
                   tuple(float(cut) for cut in document["cuts"]),
                   tuple(bool(flag) for flag in document["reversed"]))
    single, members = (run.a, run.b) if run.kind == "split" else (run.b, run.a)
    if len(single) != 1 or len(members) < 2:
        raise InputError(source, where, f"a {run.kind} joins one stroke to two or more, "
                                        f"not {len(run.a)} to {len(run.b)}")
    if len(run.cuts) != len(members) - 1 or len(run.reversed) != len(members):
        raise InputError(source, where, f"{len(members)} strokes need {len(members) - 1} "
                                        f"cuts and {len(members)} reversed flags")
    return run


def _layer(document: Mapping[str, Any], key_i: int, key_j: int, source: Path,
           where: str) -> LayerCorrespondence:
    return LayerCorrespondence(
        layer=document["layer"], key_i=key_i, key_j=key_j,
        similarity=_similarity(document["similarity"]),
        parent_similarity=_similarity(document["parent_similarity"]),
        warp=_warp(document["warp"], source, f"{where}.warp"),
        guides=tuple(_match(match) for match in document["guides"]),
        matches=tuple(_match(match) for match in document["matches"]),
        runs=tuple(_run(run, source, f"{where}.runs[{number}]")
                   for number, run in enumerate(document.get("runs", []))),
        unmatched_a=tuple(document["unmatched_a"]),
        unmatched_b=tuple(document["unmatched_b"]),
        regions=tuple(RegionMatch(region["a"], region["b"], _float(region["distance"]))
                      for region in document["regions"]),
        threshold=_float(document["threshold"]),
        threshold_auto=bool(document["threshold_auto"]),
        max_distance=_float(document["max_distance"]),
        guides_from_art=bool(document["guides_from_art"]),
        groups=tuple(_group(group, k, source, f"{where}.groups[{k}]")
                     for k, group in enumerate(document.get("groups", ()))),
    )


def _group(document: Mapping[str, Any], index: int, source: Path,
           where: str) -> ArticulatedGroup:
    members, partners = tuple(document["members"]), tuple(document["partners"])
    if len(members) != len(partners):
        raise InputError(source, where, f"{len(members)} members but {len(partners)} "
                                        "partners")
    parent = document.get("parent")
    if parent is not None and not 0 <= parent < index:
        raise InputError(source, f"{where}.parent", f"group {parent} is not one of the "
                                                    "groups listed before this one")
    return ArticulatedGroup(members, partners, _similarity(document["similarity"]),
                            (_float(document["centre"][0]), _float(document["centre"][1])),
                            bool(document["attached"]), _float(document["cost"]),
                            _float(document["layer_cost"]),
                            None if parent is None else int(parent))


def _fix(document: Mapping[str, Any]) -> Fix:
    return Fix(document["layer"], int(document["from_frame"]), int(document["to_frame"]),
               document["kind"], document["a"], document["b"])


def _refuse_other_inputs(document: Mapping[str, Any], inputs: MatchInputs,
                         source: Path) -> None:
    """Raise unless the document was frozen from exactly these keys, thresholds and fixes."""
    again = "freeze the matches again (dilight freeze)"
    keys = document["keys"]
    frames = [key["frame"] for key in keys]
    if frames != [frame for frame, _, _ in inputs.keys]:
        raise InputError(source, "keys", f"frozen for key frames {frames}, but the shot's are "
                                         f"{[frame for frame, _, _ in inputs.keys]}; {again}")
    for index, (key, (frame, name, digest)) in enumerate(zip(keys, inputs.keys, strict=True)):
        if key["sha256"] != digest:
            raise InputError(source, f"keys[{index}].sha256",
                             f"the key file {name} (frame {frame}) changed since the matches "
                             f"were frozen; {again}")
    frozen_thresholds = {entry["layer"]: (None if entry["threshold"] is None
                                          else _float(entry["threshold"]))
                         for entry in document["thresholds"]}
    current = dict(inputs.thresholds)
    for layer in dict.fromkeys([*current, *frozen_thresholds]):
        if layer not in current or layer not in frozen_thresholds:
            only = "the frozen file" if layer not in current else "the shot"
            raise InputError(source, "thresholds", f"the layer {layer} is in {only} only; "
                                                   f"{again}")
        if frozen_thresholds[layer] != current[layer]:
            raise InputError(source, "thresholds", f"the threshold of layer {layer} changed "
                                                   f"since the matches were frozen; {again}")
    span_thresholds = tuple(sorted(
        (entry["layer"], entry["from_frame"], entry["to_frame"],
         None if entry["threshold"] is None else _float(entry["threshold"]))
        for entry in document.get("span_thresholds", [])))
    if span_thresholds != inputs.span_thresholds:
        raise InputError(source, "span_thresholds", "the thresholds set for single spans "
                                                    f"changed since the matches were frozen; "
                                                    f"{again}")
    fixes = tuple(_fix(fix) for fix in document["fixes"])
    if fixes != inputs.fixes:
        raise InputError(source, "fixes", f"the project's fixes changed since the matches were "
                                          f"frozen ({len(fixes)} then, {len(inputs.fixes)} "
                                          f"now); {again}")


def _refuse_unknown_ids(scene: Scene, found: LayerCorrespondence, source: Path,
                       where: str) -> None:
    """Raise when a frozen layer names a layer, curve, guideline or region the keys lack."""
    if found.layer not in {layer.path for layer in scene.layers}:
        raise InputError(source, f"{where}.layer", f"the shot has no layer {found.layer!r}")
    content_i = scene.keys[found.key_i].layer(found.layer)
    content_j = scene.keys[found.key_j].layer(found.layer)
    named: tuple[tuple[str, Sequence[tuple[str, str]], set[str], set[str]], ...] = (
        ("guides", [(pair.a, pair.b) for pair in found.guides],
         {item.id for item in content_i.guides}, {item.id for item in content_j.guides}),
        ("matches", [(pair.a, pair.b) for pair in found.matches],
         {item.id for item in content_i.curves}, {item.id for item in content_j.curves}),
        ("regions", [(pair.a, pair.b) for pair in found.regions],
         {item.id for item in content_i.regions}, {item.id for item in content_j.regions}))
    for field, pairs, ids_i, ids_j in named:
        for number, (a, b) in enumerate(pairs):
            for side, name, ids, key in (("a", a, ids_i, found.key_i),
                                         ("b", b, ids_j, found.key_j)):
                if name not in ids:
                    raise InputError(source, f"{where}.{field}[{number}].{side}",
                                     f"layer {found.layer} has no {name!r} in key "
                                     f"{scene.keys[key].frame}")
    curves_i = {item.id for item in content_i.curves}
    curves_j = {item.id for item in content_j.curves}
    for number, run in enumerate(found.runs):
        for side, names, ids, key in (("a", run.a, curves_i, found.key_i),
                                      ("b", run.b, curves_j, found.key_j)):
            for name in names:
                if name not in ids:
                    raise InputError(source, f"{where}.runs[{number}].{side}",
                                     f"layer {found.layer} has no {name!r} in key "
                                     f"{scene.keys[key].frame}")


def read_frozen(path: Path, scene: Scene, project: Project) -> Pairs:
    """The frozen correspondences of a shot, by key-index pair.

    Raises:
        InputError: when the file is missing, too big, not a frozen-matches document, or was
            frozen from other key files (by SHA-256), other thresholds or other fixes.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError:
        raise InputError(path, "", "no such file") from None
    if size > MAX_FROZEN_BYTES:
        raise InputError(path, "", f"{size} bytes is more than a frozen-matches file may "
                                   f"have ({MAX_FROZEN_BYTES})")
    document = parse_json(path.read_bytes(), path)
    if not isinstance(document, dict) or document.get("format") != FROZEN_FORMAT:
        raise InputError(path, "format", f"not a frozen-matches file (format "
                                         f"{FROZEN_FORMAT!r}); write one with dilight freeze")
    if document.get("version") != FROZEN_VERSION:
        raise InputError(path, "version", f"version {document.get('version')!r} is not one "
                                          f"this dilight reads ({FROZEN_VERSION}); freeze "
                                          "the matches again")
    validate_document(document, FROZEN_SCHEMA, path)
    _refuse_other_inputs(document, match_inputs(scene, project), path)
    pairs: Pairs = {}
    expected = set(scene.pairs)
    for index, entry in enumerate(document["pairs"]):
        key_i, key_j = int(entry["key_i"]), int(entry["key_j"])
        if (key_i, key_j) not in expected:
            raise InputError(path, f"pairs[{index}]", f"the shot has no key pair "
                                                      f"({key_i}, {key_j})")
        layers = {}
        for position, layer in enumerate(entry["layers"]):
            where = f"pairs[{index}].layers[{position}]"
            found = _layer(layer, key_i, key_j, path, where)
            _refuse_unknown_ids(scene, found, path, where)
            layers[found.layer] = found
        pairs[(key_i, key_j)] = PairCorrespondence(key_i, key_j, layers)
    missing = sorted(expected - set(pairs))
    if missing:
        raise InputError(path, "pairs", f"no matches for key pair {missing[0]}")
    return pairs


def frozen_is_current(path: Path, scene: Scene, project: Project) -> bool:
    """Whether ``path`` holds frozen matches of this shot as it is now."""
    try:
        read_frozen(path, scene, project)
    except InputError:
        return False
    return True
