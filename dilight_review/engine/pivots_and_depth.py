"""What the inbetweening engine reads from the drawing and the project, resolved in one place.

Precedence: a project override beats what the drawing says, which beats a default.

Pivot default (neither the project nor the drawing gives one): the barycentre of the layer's
guideline control points in that key, else of its final-art control points, else the canvas
centre. Guidelines come first because they are what the similarity ``A`` is fitted on, so the
default pivots of two keys correspond under ``A`` as well as the guides do. Inside a span the
engine goes further (:func:`span_pivots`): a key without an explicit pivot takes the other
key's pivot carried by the layer's similarity, so a layer without pivots moves along its
similarity with its pivot travelling on a straight line.
"""

from __future__ import annotations

import numpy as np

from dilight_review.engine.types import Similarity
from dilight_review.scene.model import LayerKey, Scene
from dilight_review.scene.project import Project

Point = tuple[float, float]


def _layer_key(scene: Scene, key_index: int, layer: str) -> LayerKey:
    if not 0 <= key_index < len(scene.keys):
        raise IndexError(f"key index {key_index} is outside the scene's {len(scene.keys)} keys")
    return scene.keys[key_index].layer(layer)


def explicit_pivot(scene: Scene, project: Project, key_index: int, layer: str) -> Point | None:
    """The pivot the project or the drawing gives for ``layer`` in key ``key_index``, if any.

    Returns:
        ``(x, y)`` in canvas units: the project's per-key override, else the drawing's pivot;
        ``None`` when neither gives one.
    """
    layer_key = _layer_key(scene, key_index, layer)
    override = project.key_layer_settings(scene.keys[key_index].frame, layer).pivot
    if override is not None:
        return (float(override[0]), float(override[1]))
    if layer_key.pivot is not None:
        return (float(layer_key.pivot[0]), float(layer_key.pivot[1]))
    return None


def has_content(scene: Scene, key_index: int, layer: str) -> bool:
    """True when ``layer`` draws any guideline or final-art curve in key ``key_index``."""
    layer_key = _layer_key(scene, key_index, layer)
    return bool(layer_key.guides or layer_key.curves)


def default_pivot(scene: Scene, key_index: int, layer: str) -> Point:
    """The pivot used when neither the project nor the drawing gives one.

    The barycentre of the layer's guideline control points in that key; without guidelines,
    of its final-art control points; without either, the canvas centre. Canvas units.
    """
    layer_key = _layer_key(scene, key_index, layer)
    for curves in (layer_key.guides, layer_key.curves):
        if curves:
            centre = np.concatenate([curve.points for curve in curves], axis=0).mean(axis=0)
            return (float(centre[0]), float(centre[1]))
    return (0.5 * float(scene.width), 0.5 * float(scene.height))


def resolved_pivot(scene: Scene, project: Project, key_index: int, layer: str) -> Point:
    """The pivot of ``layer`` in key ``key_index``: project override > drawing > default.

    Returns:
        ``(x, y)`` in canvas units.

    Raises:
        IndexError: when ``key_index`` is not a key of the scene.
    """
    pivot = explicit_pivot(scene, project, key_index, layer)
    return pivot if pivot is not None else default_pivot(scene, key_index, layer)


def resolved_z(scene: Scene, project: Project, key_index: int, layer: str) -> float:
    """The z index of ``layer`` in key ``key_index``: project override > drawing's z.

    A layer the key does not draw at all reports the drawing default (0.0); the inbetweening
    engine then uses the other key's z (see :func:`span_z`).

    Raises:
        IndexError: when ``key_index`` is not a key of the scene.
    """
    layer_key = _layer_key(scene, key_index, layer)
    override = project.key_layer_settings(scene.keys[key_index].frame, layer).z
    return float(override) if override is not None else float(layer_key.z)


def _has_z(scene: Scene, project: Project, key_index: int, layer: str) -> bool:
    key = scene.keys[key_index]
    return (layer in key.layers
            or project.key_layer_settings(key.frame, layer).z is not None)


def span_z(scene: Scene, project: Project, key_i: int, key_j: int,
           layer: str) -> tuple[float, float]:
    """``(z_i, z_j)`` of ``layer`` over a span; a key without the layer takes the other's."""
    z_i = resolved_z(scene, project, key_i, layer)
    z_j = resolved_z(scene, project, key_j, layer)
    has_i, has_j = _has_z(scene, project, key_i, layer), _has_z(scene, project, key_j, layer)
    if has_i and not has_j:
        z_j = z_i
    elif has_j and not has_i:
        z_i = z_j
    return z_i, z_j


def span_pivots(scene: Scene, project: Project, key_i: int, key_j: int, layer: str,
                carry: Similarity) -> tuple[Point, Point]:
    """``(o_i, o_j)`` of ``layer`` over the span from key ``key_i`` to key ``key_j``.

    Args:
        carry: the layer's full similarity ``A∘A_p`` (key i's space to key j's).

    Explicit pivots (project or drawing) are used as given. A key without one takes the other
    key's pivot carried by ``carry`` (``o_j = carry(o_i)`` or ``o_i = carry⁻¹(o_j)``); when
    neither key has one, ``o_i`` is the default pivot of key i (of key j carried back when
    only key j draws the layer) and ``o_j = carry(o_i)``. Canvas units.
    """
    pivot_i = explicit_pivot(scene, project, key_i, layer)
    pivot_j = explicit_pivot(scene, project, key_j, layer)
    if pivot_i is None and pivot_j is None:
        if has_content(scene, key_i, layer) or not has_content(scene, key_j, layer):
            pivot_i = default_pivot(scene, key_i, layer)
        else:
            pivot_j = default_pivot(scene, key_j, layer)
    if pivot_i is not None and pivot_j is None:
        moved = carry.apply(np.array(pivot_i))
        pivot_j = (float(moved[0]), float(moved[1]))
    elif pivot_j is not None and pivot_i is None:
        moved = carry.inverse().apply(np.array(pivot_j))
        pivot_i = (float(moved[0]), float(moved[1]))
    assert pivot_i is not None and pivot_j is not None
    return pivot_i, pivot_j
