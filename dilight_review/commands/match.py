"""``dilight match`` (what matched what, for people and pipelines) and ``dilight lighttable``
(key i warped onto key j, for an artist drawing key j)."""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from dilight_review.commands import (
    CANVAS,
    INPUT_PATHS,
    OUTPUT_PATH,
    FiniteFloat,
    engine_ready,
    input_guard,
    open_inputs,
    say,
)
from dilight_review.errors import InputError
from dilight_review.fsutil import atomic_write_text
from dilight_review.scene.model import Scene
from dilight_review.terminal_text import printable
from dilight_review.workspace import Shot

if TYPE_CHECKING:
    from dilight_review.engine.types import ArticulatedGroup, Frame, LayerCorrespondence, Match

MATCH_JSON_VERSION = 1
LIGHT_TABLE_COLOR = "#d62728"
LIGHT_TABLE_OPACITY = 0.6


def _layer_filter(scene: Scene, name: str | None) -> list[str] | None:
    """Layer paths selected by ``--layer`` (a path, or a name when it is unambiguous)."""
    if name is None:
        return None
    by_path = [layer.path for layer in scene.layers if layer.path == name]
    by_name = [layer.path for layer in scene.layers if layer.name == name]
    chosen = by_path or by_name
    if not chosen:
        known = ", ".join(layer.path for layer in scene.layers) or "none"
        raise InputError("--layer", name, f"no such layer (layers: {known})")
    if len(chosen) > 1:
        raise InputError("--layer", name, f"several layers have that name: {', '.join(chosen)}; "
                                          "give the layer's path")
    return chosen


def _match_dict(match: Match, with_confidence: bool) -> dict[str, Any]:
    entry: dict[str, Any] = {"a": match.a, "b": match.b, "distance": match.distance}
    if with_confidence:
        entry["confidence"] = match.confidence
    entry["reversed"] = match.reversed
    if with_confidence:
        entry["source"] = match.source
    return entry


def group_document(group: ArticulatedGroup) -> dict[str, Any]:
    """One articulated group of a layer in ``dilight match --format json``."""
    similarity = group.similarity
    return {"members": list(group.members), "partners": list(group.partners),
            "similarity": {"scale": similarity.scale, "angle_deg": similarity.angle_deg,
                           "tx": similarity.tx, "ty": similarity.ty},
            "centre": [group.centre[0], group.centre[1]], "attached": group.attached,
            "parent": group.parent, "cost": group.cost, "layer_cost": group.layer_cost}


def layer_document(correspondence: LayerCorrespondence) -> dict[str, Any]:
    """One layer of ``dilight match --format json``."""
    similarity = correspondence.similarity
    return {
        "layer": correspondence.layer,
        "threshold": correspondence.threshold,
        "threshold_auto": correspondence.threshold_auto,
        "guides_from_art": correspondence.guides_from_art,
        "similarity": {"scale": similarity.scale, "angle_deg": similarity.angle_deg,
                       "tx": similarity.tx, "ty": similarity.ty},
        "guides": [_match_dict(match, False) for match in correspondence.guides],
        "matches": [_match_dict(match, True) for match in correspondence.matches],
        "runs": [{"kind": run.kind, "a": list(run.a), "b": list(run.b),
                  "distance": run.distance, "cuts": list(run.cuts),
                  "reversed": list(run.reversed)} for run in correspondence.runs],
        "unmatched_a": list(correspondence.unmatched_a),
        "unmatched_b": list(correspondence.unmatched_b),
        "regions": [{"a": region.a, "b": region.b} for region in correspondence.regions],
        "groups": [group_document(group) for group in correspondence.groups],
    }


def match_document(shot: Shot, layers: list[str] | None,
                   threshold: float | None) -> dict[str, Any]:
    """The whole ``dilight match --format json`` document (every key pair)."""
    return {"version": MATCH_JSON_VERSION, "warnings": list(shot.scene.warnings),
            "pairs": list(match_pairs(shot, layers, threshold))}


def match_pairs(shot: Shot, layers: list[str] | None,
                threshold: float | None) -> Iterator[dict[str, Any]]:
    """The ``pairs`` entries of :func:`match_document`, one key pair at a time: each is
    computed when asked for, so a caller that prints and drops it keeps one span in memory."""
    from dilight_review.engine.correspond import correspond_pair

    scene = shot.scene
    for key_i, key_j in scene.pairs:
        thresholds = None
        if threshold is not None:
            thresholds = {layer.path: threshold for layer in scene.layers}
        pair = correspond_pair(scene, key_i, key_j, shot.project, layers=layers,
                               thresholds=thresholds)
        chosen = [path for path in pair.layers if layers is None or path in layers]
        yield {
            "from_index": key_i,
            "to_index": key_j,
            "from_frame": scene.keys[key_i].frame,
            "to_frame": scene.keys[key_j].frame,
            "layers": [layer_document(pair.layers[path]) for path in chosen],
        }


def match_table(document: dict[str, Any]) -> str:
    """The human-readable form of a match document."""
    lines: list[str] = []
    for pair in document["pairs"]:
        lines.append(f"keys {pair['from_frame']} -> {pair['to_frame']}")
        lines.extend(_pair_table(pair))
    if not document["pairs"]:
        lines.append("one key frame only: nothing to match")
    return "\n".join(lines)


def _pair_table(pair: dict[str, Any]) -> list[str]:
    """The lines of one key pair in :func:`match_table`, names made printable."""
    lines: list[str] = []
    for layer in pair["layers"]:
        similarity = layer["similarity"]
        threshold = f"{layer['threshold']:.1f}%" + (" auto" if layer["threshold_auto"]
                                                      else "")
        source = "final art as guides" if layer["guides_from_art"] else (
            f"{len(layer['guides'])} guide pairs")
        lines.append(
            f"  layer {printable(layer['layer'])}  threshold {threshold}  {source}  "
            f"scale {similarity['scale']:.3f} angle {similarity['angle_deg']:.1f} "
            f"move ({similarity['tx']:.1f}, {similarity['ty']:.1f})")
        if layer["matches"]:
            names = [(printable(match["a"]), printable(match["b"]))
                     for match in layer["matches"]]
            width_a = max(len(a) for a, _ in names)
            width_b = max(len(b) for _, b in names)
            lines.append(f"    {'key i':<{width_a}}    {'key j':<{width_b}}  distance  "
                         "confidence  fixed")
            for match, (name_a, name_b) in zip(layer["matches"], names, strict=True):
                fixed = "fixed" if match["source"] == "forced" else "auto"
                turn = " (reversed)" if match["reversed"] else ""
                lines.append(
                    f"    {name_a:<{width_a}} -> {name_b:<{width_b}}  "
                    f"{match['distance']:8.2f}  {match['confidence']:10.2f}  {fixed}{turn}")
        for run in layer.get("runs", []):
            joined_a = " + ".join(map(printable, run["a"]))
            joined_b = " + ".join(map(printable, run["b"]))
            what = (f"split: drawn as {len(run['b'])} strokes in key j"
                    if run["kind"] == "split"
                    else f"merge: {len(run['a'])} strokes drawn as one in key j")
            lines.append(f"    {joined_a} -> {joined_b}  distance {run['distance']:.2f}  "
                         f"{what}")
        for number, group in enumerate(layer.get("groups", ()), start=1):
            lines.append(f"    {_group_line(number, group)}")
        if layer["unmatched_a"]:
            lines.append("    unmatched in key i: "
                         + ", ".join(map(printable, layer["unmatched_a"])))
        if layer["unmatched_b"]:
            lines.append("    unmatched in key j: "
                         + ", ".join(map(printable, layer["unmatched_b"])))
    return lines


def _group_line(number: int, group: dict[str, Any]) -> str:
    """One articulated group of a layer in :func:`match_table`, names made printable."""
    similarity = group["similarity"]
    centre_x, centre_y = group["centre"]
    parent = group.get("parent")
    how = ("moves on its own" if not group["attached"] else "hangs from the layer"
           if parent is None else f"hangs from group {parent + 1}")
    strokes = ", ".join(map(printable, group["members"]))
    return (f"group {number} ({len(group['members'])} strokes: {strokes}): "
            f"scale {similarity['scale']:.3f} angle {similarity['angle_deg']:.1f} "
            f"about ({centre_x:.1f}, {centre_y:.1f}), {how}; residual "
            f"{group['cost']:.2f} (the layer's similarity: {group['layer_cost']:.2f})")


def _print_pairs_json(warnings: Sequence[str], pairs: Iterator[dict[str, Any]]) -> None:
    """Print ``{"version": …, "warnings": [...], "pairs": [...]}`` exactly as
    ``json.dumps(document, indent=2)`` would, a pair at a time as each is computed."""
    head = json.dumps({"version": MATCH_JSON_VERSION, "warnings": list(warnings)}, indent=2)
    click.echo(head.removesuffix("\n}") + ',\n  "pairs": [', nl=False)
    count = 0
    for pair in pairs:
        text = json.dumps(pair, indent=2).replace("\n", "\n    ")
        click.echo(("," if count else "") + "\n    " + text, nl=False)
        count += 1
    click.echo("\n  ]\n}" if count else "]\n}")


@click.command()
@INPUT_PATHS
@click.option("--layer", "layer_name", help="only this layer (its path, or its name)")
@click.option("--threshold", type=FiniteFloat(0.0, 100.0),
              help="threshold in percent of the layer's largest curve distance, for every "
                   "layer (default: the project's, else automatic)")
@click.option("--format", "output_format", type=click.Choice(["table", "json"]),
              default="table", show_default=True)
@CANVAS
def match_command(inputs: tuple[Path, ...], layer_name: str | None, threshold: float | None,
                  output_format: str, canvas_text: str | None) -> None:
    """Show which curve of each key frame matches which curve of the next."""
    shot = open_inputs(inputs, canvas_text)
    layers = _layer_filter(shot.scene, layer_name)
    engine_ready()
    pairs = match_pairs(shot, layers, threshold)
    if output_format == "json":
        _print_pairs_json(shot.scene.warnings, pairs)
        return
    if not shot.scene.pairs:
        say(match_table({"pairs": []}))
    for pair in pairs:
        say(match_table({"pairs": [pair]}))


def light_table_frame(scene: Scene, correspondences: dict[str, LayerCorrespondence],
                      key_i: int, key_j: int) -> Frame:
    """Key j's final art and guidelines with key i's final art warped by M∘A over it."""
    from dilight_review.engine.correspond import warp_curve
    from dilight_review.engine.types import Drawable, Frame

    drawables: list[Drawable] = []
    key = scene.keys[key_j]
    for layer in scene.layers:
        content = key.layer(layer.path)
        correspondence = correspondences.get(layer.path)
        z = content.z
        for guide in content.guides:
            drawables.append(Drawable(layer.path, "stroke", (guide.points,),
                                      guide.stroke or "#4fa3ff", guide.opacity,
                                      guide.stroke_width, guide.closed, source_b=guide.id,
                                      z=z, guide=True))
        for curve in content.curves:
            if curve.stroke is None:
                continue
            drawables.append(Drawable(layer.path, "stroke", (curve.points,), curve.stroke,
                                      curve.opacity, curve.stroke_width, curve.closed,
                                      source_b=curve.id, z=z))
        if correspondence is None:
            continue
        key_i_content = scene.keys[key_i].layer(layer.path)
        for curve in key_i_content.curves:
            warped = warp_curve(correspondence, curve)
            drawables.append(Drawable(layer.path, "stroke", (warped.points,), LIGHT_TABLE_COLOR,
                                      LIGHT_TABLE_OPACITY, max(curve.stroke_width, 1.0),
                                      curve.closed, source_a=curve.id, z=z))
    z_by_layer = {layer.path: key.layer(layer.path).z for layer in scene.layers}
    order = sorted(z_by_layer.items(), key=lambda item: item[1])
    drawables.sort(key=lambda drawable: (z_by_layer[drawable.layer], drawable.guide))
    return Frame(key.frame, (key_i, key_j), 1.0, key_j, tuple(drawables), tuple(order))


@click.command()
@INPUT_PATHS
@click.option("-o", "--output", type=OUTPUT_PATH, required=True, help="the SVG to write")
@click.option("--pair", "pair_number", type=click.IntRange(1), default=None,
              help="which key pair of a project (1 = first and second key)")
def lighttable_command(inputs: tuple[Path, ...], output: Path, pair_number: int | None) -> None:
    """Draw key i's final art warped by M∘A over key j, with key j's guidelines.

    Give two key files (KEY_I KEY_J), or a project and --pair N.
    """
    from dilight_review.engine.correspond import correspond_pair
    from dilight_review.export.svg import frame_to_svg

    shot = open_inputs(inputs)
    scene = shot.scene
    if len(scene.keys) < 2:
        raise InputError(inputs[0], "", "the light table needs two key frames")
    if pair_number is None:
        if len(scene.keys) != 2:
            raise InputError(inputs[0], "--pair", f"the shot has {len(scene.keys)} keys; "
                                                  "say which pair with --pair N")
        pair_number = 1
    if pair_number > len(scene.pairs):
        raise InputError(inputs[0], "--pair", f"there are only {len(scene.pairs)} key pairs")
    key_i, key_j = scene.pairs[pair_number - 1]
    guard = input_guard(shot, inputs)
    guard.check(output, "-o")
    engine_ready()
    pair = correspond_pair(scene, key_i, key_j, shot.project)
    frame = light_table_frame(scene, dict(pair.layers), key_i, key_j)
    atomic_write_text(output, frame_to_svg(frame, scene, guides=True), guard=guard, option="-o")
    say(f"wrote {output}: key {scene.keys[key_i].frame} warped onto key "
        f"{scene.keys[key_j].frame}")
