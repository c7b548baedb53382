"""Curve correspondence between two key frames, layer by layer (sections 4.1–4.3, 5.2, 5.3).

For one layer and keys i, j::

    guides:  A_p(G_i), G_j ── normalise → rotation search × matching ──▶ A   (Eq. 2 / Eq. 4)
             A∘A_p(G_i) → G_j ── multilevel B-splines ──────────────────▶ M
             M refitted on G and the final-art pairs that are sure ──────▶ M
    art:     key i's final art carried by M∘A∘A_p (refit) ── Eq. (1) ──▶ distances
             threshold + user fixes ── max-cardinality, min-distance matching ──▶ matches
    regions: matching over region pairs that share a matched contour curve

Split in two so that a threshold key press does not redo the geometry:
:func:`prepare_layer` does everything expensive once (A, M, the warped art, the distance
matrix or the sparse candidate edges, the automatic threshold) and returns a
:class:`PreparedLayer`; :func:`solve_layer` turns it into a :class:`LayerCorrespondence` for
a threshold and a set of fixes in about a millisecond for a hundred curves.
:func:`correspond_layer` and :func:`correspond_pair` are both; given a
:class:`~dilight_review.engine.prepared.PreparedLayers` (the caller's cache), they prepare
each layer once, so asking again with another threshold or other fixes only solves.

The stages live in their own modules (``docs/architecture.md``): guidelines and A in
:mod:`.similarity`, M and its refinement in :mod:`.alignment`, the prepared layer and the
cache in :mod:`.prepared`, the final-art matching in :mod:`.art_matching`, thresholds and
confidences in :mod:`.thresholds`. This module is their public entry.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from dilight_review.engine import motion
from dilight_review.engine.alignment import (
    MIN_GUIDES,
    Alignment,
    art_alignment,
    guide_warp,
)
from dilight_review.engine.art_matching import (
    art_stage,
    directions_trusted,
    ids_trusted,
    kept_directions,
    solve_layer,
)
from dilight_review.engine.curves import Curves
from dilight_review.engine.mffd import MFFDWarp
from dilight_review.engine.prepared import (
    Box,
    PreparedKey,
    PreparedLayer,
    PreparedLayers,
    Side,
    key_curves,
    union_bounds,
)
from dilight_review.engine.refit import transform_curves
from dilight_review.engine.similarity import GuideMatching, match_guides
from dilight_review.engine.stopwatch import STAGE_ART, STAGE_GUIDES, STAGE_WARP, Timings, timed
from dilight_review.engine.thresholds import confidences, distance_floor, nearest_rivals_dense
from dilight_review.engine.types import (
    IDENTITY,
    LayerCorrespondence,
    Match,
    PairCorrespondence,
    PointMap,
    Similarity,
)
from dilight_review.scene.model import Curve, LayerKey, Scene
from dilight_review.scene.project import Project

FloatArray = npt.NDArray[np.float64]

__all__ = ["STAGE_ART", "STAGE_GUIDES", "STAGE_WARP", "PreparedLayer", "PreparedLayers",
           "candidates", "correspond_layer", "correspond_pair", "direction_evidence",
           "ids_evidence",
           "prepare_layer",
           "prepare_layer_cached", "prepare_with_transform", "solve_layer", "warp_curve"]


def _guide_matches(content_i: LayerKey, content_j: LayerKey, matching: GuideMatching,
                   floor: float) -> tuple[Match, ...]:
    """The guideline pairs as matches, with their confidences (as the final art's)."""
    if not matching.pairs:
        return ()
    # the matrix's rows and columns are the searched curves, in that order
    position_a = {int(k): p for p, k in enumerate(matching.search_a)}
    position_b = {int(k): p for p, k in enumerate(matching.search_b)}
    rows = np.array([position_a[a] for a, _ in matching.pairs], dtype=np.intp)
    columns = np.array([position_b[b] for _, b in matching.pairs], dtype=np.intp)
    rivals = nearest_rivals_dense(matching.distance_matrix, rows, columns, ())
    distances = np.asarray(matching.distances, dtype=np.float64)
    confidence_values = confidences(distances, rivals, floor)
    return tuple(Match(content_i.guides[a].id, content_j.guides[b].id, distance, confidence,
                       back)
                 for (a, b), distance, confidence, back in zip(
                     matching.pairs, distances.tolist(), confidence_values.tolist(),
                     np.asarray(matching.reversed, dtype=bool).tolist(), strict=True))


def prepare_layer(scene: Scene, layer: str, key_i: int, key_j: int,
                  parent: LayerCorrespondence | None = None,
                  timings: Timings | None = None,
                  cache: PreparedLayers | None = None) -> PreparedLayer:
    """Everything about a layer's correspondence that does not depend on threshold or fixes.

    Args:
        scene: the scene.
        layer: the layer's path.
        key_i: index of key i in ``scene.keys``.
        key_j: index of key j.
        parent: the parent layer's correspondence for a sub-layer (its full similarity is
            A_p, Eq. 4); ``None`` for a top-level layer.
        timings: optional dict adding up seconds per stage (:data:`STAGE_GUIDES`,
            :data:`STAGE_WARP`, :data:`STAGE_ART`).
        cache: the scene's cache, whose key curves are used (each key is worked out once);
            the prepared layer itself is not kept (:func:`prepare_layer_cached` does).

    Returns:
        the prepared layer, to pass to :func:`solve_layer`.
    """
    content_i = scene.keys[key_i].layer(layer)
    content_j = scene.keys[key_j].layer(layer)
    if cache is not None:
        curves_i, curves_j = cache.key_curves(key_i, layer), cache.key_curves(key_j, layer)
    else:
        curves_i, curves_j = key_curves(content_i), key_curves(content_j)
    parent_similarity = parent.full_similarity if parent is not None else IDENTITY
    drawing_bounds = union_bounds(curves_j.art_box, curves_j.guides_box)
    floor = distance_floor(curves_i, curves_j)
    art_a = curves_i.art.moved(parent_similarity)
    alignment = Alignment(IDENTITY, None)
    guide_matches: tuple[Match, ...] = ()
    from_art = False
    options: tuple[Alignment, ...] = ()
    judge: motion.MotionJudge | None = None
    if len(content_i.guides) >= MIN_GUIDES and len(content_j.guides) >= MIN_GUIDES:
        guides_a = curves_i.guides.moved(parent_similarity)
        with timed(timings, STAGE_GUIDES):
            matching = match_guides(guides_a, curves_j.guides)
            guide_matches = _guide_matches(content_i, content_j, matching, floor)
        with timed(timings, STAGE_WARP):
            alignment = guide_warp(matching, guides_a, curves_j.guides, art_a, curves_j.art,
                                   drawing_bounds, floor)
    elif content_i.curves and content_j.curves:
        from_art = True
        alignment = art_alignment(art_a, curves_j.art, drawing_bounds, floor, timings)
        with timed(timings, STAGE_WARP):
            judge = motion.MotionJudge(art_a.curves, curves_j.art.curves)
            alignment, options = _judged_motion((alignment,), art_a, curves_j.art,
                                                drawing_bounds, floor, judge)
    with timed(timings, STAGE_ART):
        prepared = art_stage(scene, layer, key_i, key_j, content_i, content_j,
                             parent_similarity, alignment.similarity, alignment.warp,
                             guide_matches, from_art, floor, curves_i.art, curves_j.art,
                             alignment.carried)
    prepared.motions = tuple((option.similarity, option.warp) for option in options)
    prepared.judge = judge
    return prepared


def _judged_motion(built: Sequence[Alignment], art_a: Curves, art_b: Curves,
                   bounds: Box | None, floor: float, judge: motion.MotionJudge,
                   ) -> tuple[Alignment, tuple[Alignment, ...]]:
    """The alignment of a layer without guidelines that explains the whole final art best,
    and the alignments it was chosen from: the searched one (``built[0]``), or no motion or a
    translation (:mod:`.motion`), each as it is and as the start of the fitting rounds; the
    searched one stands when it is decisive. ``built``: the searched alignment alone, or
    every competitor when they were built already; ``judge``: the layer's, directed or
    not."""
    searched = built[0]
    competing = list(built)
    if len(competing) == 1:
        if judge.decisive(searched.similarity):
            return searched, (searched,)
        starts = judge.hypotheses()
        competing += [*(Alignment(start, None) for start in starts),
                      *(art_alignment(art_a, art_b, bounds, floor, start=start)
                        for start in starts)]
    return (competing[judge.choose([option.similarity for option in competing])],
            tuple(competing))


def _directed_layer(cache: PreparedLayers, undirected: PreparedLayer,
                    timings: Timings | None) -> PreparedLayer:
    """A layer prepared with drawn directions as evidence, from its preparation without
    (``undirected``, under the same parent similarity): a layer with guidelines is that one;
    so is one without whose motion carries every point of its art to a nearest partner that
    runs its way (``MotionJudge.misdirected``; directed costs are never below undirected
    ones, so that motion still wins). Otherwise the motion is judged again, directed, among
    the motions it was chosen from (and the other hypotheses when the searched one had won
    outright), and the final art matched again when another motion wins."""
    judge = undirected.judge
    if not undirected.guides_from_art or not undirected.motions or judge is None:
        return undirected
    directed = judge.with_directions()
    if not directed.misdirected(undirected.similarity):
        return replace(undirected, directed=True)
    scene = cache.scene
    layer, key_i, key_j = undirected.layer, undirected.key_i, undirected.key_j
    content_i, content_j = scene.keys[key_i].layer(layer), scene.keys[key_j].layer(layer)
    curves_i, curves_j = cache.key_curves(key_i, layer), cache.key_curves(key_j, layer)
    parent_similarity = undirected.parent_similarity
    floor = undirected.floor
    built = [Alignment(similarity, warp if isinstance(warp, MFFDWarp) else None)
             for similarity, warp in undirected.motions]
    with timed(timings, STAGE_WARP):
        chosen, options = _judged_motion(
            built, curves_i.art.moved(parent_similarity), curves_j.art,
            union_bounds(curves_j.art_box, curves_j.guides_box), floor, directed)
    if chosen.similarity == undirected.similarity and chosen.warp is undirected.warp:
        prepared = replace(undirected, directed=True)
    else:
        with timed(timings, STAGE_ART):
            prepared = art_stage(scene, layer, key_i, key_j, content_i, content_j,
                                 parent_similarity, chosen.similarity, chosen.warp, (), True,
                                 floor, curves_i.art, curves_j.art, chosen.carried)
        prepared.directed = True
    prepared.motions = tuple((option.similarity, option.warp) for option in options)
    prepared.judge = directed
    return prepared


def prepare_with_transform(scene: Scene, layer: str, key_i: int, key_j: int, *,
                           similarity: Similarity = IDENTITY,
                           parent_similarity: Similarity = IDENTITY,
                           warp: PointMap | None = None) -> PreparedLayer:
    """A prepared layer for a given transform, without the guideline stage.

    Key i's final art is carried by ``warp ∘ similarity ∘ parent_similarity`` and compared
    with key j's. With the identity this is the plain final-art matching of section 4.3
    without guidelines (a baseline).
    """
    content_i = scene.keys[key_i].layer(layer)
    content_j = scene.keys[key_j].layer(layer)
    curves_i, curves_j = key_curves(content_i), key_curves(content_j)
    return art_stage(scene, layer, key_i, key_j, content_i, content_j, parent_similarity,
                     similarity, warp, (), False, distance_floor(curves_i, curves_j),
                     curves_i.art, curves_j.art)


def prepare_layer_cached(cache: PreparedLayers, layer: str, key_i: int, key_j: int,
                         parent: LayerCorrespondence | None = None,
                         timings: Timings | None = None,
                         directed: bool | None = None) -> PreparedLayer:
    """:func:`prepare_layer` of the cache's scene, kept in ``cache`` under the layer, keys,
    parent similarity and ``directed``, so that asking again with another threshold or other
    fixes only solves (``timings``, as :func:`prepare_layer`'s, only add up when it is
    computed). ``directed``: whether the key pair's drawn directions are evidence
    (:func:`direction_evidence`, worked out here when ``None``); a directed layer is
    prepared from the undirected one (:func:`_directed_layer`)."""
    if directed is None:
        directed = direction_evidence(cache, key_i, key_j, timings)
    parent_similarity = parent.full_similarity if parent is not None else IDENTITY
    key: PreparedKey = (layer, key_i, key_j, (parent_similarity.scale, parent_similarity.angle,
                                              parent_similarity.tx, parent_similarity.ty),
                        directed)
    found = cache.get(key)
    if found is not None:
        return found
    if directed:
        prepared = _directed_layer(cache, prepare_layer_cached(
            cache, layer, key_i, key_j, parent, timings, directed=False), timings)
    else:
        prepared = prepare_layer(cache.scene, layer, key_i, key_j, parent, timings, cache)
    cache.put(key, prepared)
    return prepared


def _undirected_layers(cache: PreparedLayers, key_i: int, key_j: int,
                       timings: Timings | None) -> list[PreparedLayer]:
    """Every layer of a key pair prepared without drawn directions as evidence (and kept in
    ``cache``), parents first: what the evidence of ids and directions is read from."""
    compute, _ = _ordered_layers(cache.scene, key_i, key_j, None)
    motions: dict[str, LayerCorrespondence] = {}
    prepared_layers = []
    for path in compute:
        parent_path = _parent_path(cache.scene, path)
        prepared = prepare_layer_cached(
            cache, path, key_i, key_j,
            motions.get(parent_path) if parent_path is not None else None, timings,
            directed=False)
        # a sub-layer's preparation reads only its parent's similarities
        motions[path] = LayerCorrespondence(
            layer=path, key_i=key_i, key_j=key_j, similarity=prepared.similarity,
            parent_similarity=prepared.parent_similarity)
        prepared_layers.append(prepared)
    return prepared_layers


def ids_evidence(cache: PreparedLayers, key_i: int, key_j: int,
                 timings: Timings | None = None) -> bool:
    """Whether curve names (ids, or labels: ``PreparedLayer.name_partners``) are evidence in
    the final-art matching of keys ``key_i`` and ``key_j`` (``art_matching.ids_trusted``
    over every layer either key draws), worked out once per key pair and kept in ``cache``.
    Keys that share no curve id or label within any layer are answered without preparing
    anything; otherwise every layer is prepared (and kept)."""
    found = cache.ids.get((key_i, key_j))
    if found is not None:
        return found
    scene = cache.scene
    first, second = scene.keys[key_i], scene.keys[key_j]
    shared = any(
        {curve.id for curve in content.curves}
        & {curve.id for curve in second.layers[path].curves}
        or {curve.label for curve in content.curves if curve.label}
        & {curve.label for curve in second.layers[path].curves}
        for path, content in first.layers.items() if path in second.layers)
    trusted = shared and ids_trusted(_undirected_layers(cache, key_i, key_j, timings))
    cache.ids[(key_i, key_j)] = trusted
    return trusted


def direction_evidence(cache: PreparedLayers, key_i: int, key_j: int,
                       timings: Timings | None = None) -> bool:
    """Whether the files of keys ``key_i`` and ``key_j`` keep each stroke's drawn direction
    (``art_matching.directions_trusted`` over every layer either key draws, each prepared
    without that evidence), worked out once per key pair and kept in ``cache``. The evidence
    is used on layers without guidelines only, so keys where every layer both draw has
    guidelines are answered without preparing anything."""
    found = cache.directions.get((key_i, key_j))
    if found is not None:
        return found
    first, second = cache.scene.keys[key_i], cache.scene.keys[key_j]
    unguided = any(
        content.curves and second.layers[path].curves
        and min(len(content.guides), len(second.layers[path].guides)) < MIN_GUIDES
        for path, content in first.layers.items() if path in second.layers)
    trusted = unguided and directions_trusted(_undirected_layers(cache, key_i, key_j,
                                                                 timings))
    cache.directions[(key_i, key_j)] = trusted
    return trusted


def _cache_for(scene: Scene, cache: PreparedLayers | None) -> PreparedLayers:
    """``cache``, checked to be the scene's, or a new one for this call."""
    if cache is None:
        return PreparedLayers(scene)
    if cache.scene is not scene:
        raise ValueError("the cache of prepared layers belongs to another scene")
    return cache


def _parent_path(scene: Scene, layer: str) -> str | None:
    try:
        return scene.layer(layer).parent
    except KeyError:
        return None


def correspond_layer(scene: Scene, layer: str, key_i: int, key_j: int, project: Project,
                     parent: LayerCorrespondence | None = None,
                     threshold: float | None = None,
                     cache: PreparedLayers | None = None) -> LayerCorrespondence:
    """One layer's correspondence between keys ``key_i`` and ``key_j``.

    Args:
        scene: the scene.
        layer: the layer's path.
        key_i: index of key i in ``scene.keys``.
        key_j: index of key j.
        project: settings (the layer's threshold in this span) and fixes (for this layer and
            span).
        parent: the parent layer's correspondence; when ``None`` for a sub-layer it is
            computed here.
        threshold: percent of the layer's largest curve distance; overrides the project's.
        cache: the scene's cache of prepared layers (kept by the caller); ``None`` for one
            used by this call only.

    Returns:
        the correspondence (see :class:`LayerCorrespondence`).
    """
    cache = _cache_for(scene, cache)
    parent_path = _parent_path(scene, layer)
    if parent is None and parent_path is not None:
        parent = correspond_layer(scene, parent_path, key_i, key_j, project, cache=cache)
    prepared = prepare_layer_cached(cache, layer, key_i, key_j, parent)  # directed if trusted
    if threshold is None:
        threshold = project.threshold_for(layer, prepared.frame_i, prepared.frame_j)
    fixes = project.fixes_for(layer, prepared.frame_i, prepared.frame_j)
    return solve_layer(prepared, threshold, fixes, ids=ids_evidence(cache, key_i, key_j))


def _ordered_layers(scene: Scene, key_i: int, key_j: int,
                    layers: Iterable[str] | None) -> tuple[list[str], list[str]]:
    """(layers to compute, parents first; layers to return)."""
    present = set(scene.keys[key_i].layers) | set(scene.keys[key_j].layers)
    order = [layer.path for layer in scene.layers]
    order += sorted(present - set(order), key=lambda path: (path.count("/"), path))
    wanted = [path for path in order if path in present] if layers is None else list(
        dict.fromkeys(layers))
    needed: set[str] = set()
    for path in wanted:
        current: str | None = path
        while current is not None and current not in needed:
            needed.add(current)
            current = _parent_path(scene, current)
    rank = {path: k for k, path in enumerate(order)}
    compute = sorted(needed, key=lambda path: (rank.get(path, len(rank)), path.count("/"),
                                               path))
    return compute, wanted


def correspond_pair(scene: Scene, key_i: int, key_j: int, project: Project,
                    layers: Iterable[str] | None = None,
                    thresholds: Mapping[str, float] | None = None, *,
                    timings: Timings | None = None,
                    cache: PreparedLayers | None = None) -> PairCorrespondence:
    """Every layer's correspondence for one key pair, parents before children.

    Args:
        scene: the scene.
        key_i: index of key i.
        key_j: index of key j.
        project: settings and fixes.
        layers: only these layer paths (their parents are computed too, but not returned);
            every layer present in either key when ``None``.
        thresholds: per-layer thresholds in percent, overriding the project's.
        timings: optional dict adding up seconds per stage (:data:`STAGE_GUIDES`,
            :data:`STAGE_WARP`, :data:`STAGE_ART`); layers already prepared (cached) cost
            only their matching.

    Returns:
        the correspondences of the asked layers, by path.
    """
    cache = _cache_for(scene, cache)
    compute, wanted = _ordered_layers(scene, key_i, key_j, layers)
    ids = ids_evidence(cache, key_i, key_j, timings)
    directed = direction_evidence(cache, key_i, key_j, timings)
    done: dict[str, LayerCorrespondence] = {}
    for path in compute:
        parent_path = _parent_path(scene, path)
        parent = done.get(parent_path) if parent_path is not None else None
        explicit = thresholds.get(path) if thresholds is not None else None
        prepared = prepare_layer_cached(cache, path, key_i, key_j, parent, timings, directed)
        threshold = (explicit if explicit is not None
                     else project.threshold_for(path, prepared.frame_i, prepared.frame_j))
        done[path] = solve_layer(prepared, threshold, project.fixes_for(
            path, prepared.frame_i, prepared.frame_j), timings, ids)
    return PairCorrespondence(key_i, key_j, {path: done[path] for path in wanted})


def warp_curve(correspondence: LayerCorrespondence, curve: Curve) -> Curve:
    """A key-i curve carried into key j's space by M∘A∘A_p (refitted under M)."""
    full = correspondence.full_similarity
    points = full.apply(curve.points)
    if correspondence.warp is not None:
        points = transform_curves([points], correspondence.warp)[0]
    return curve.with_points(points)


def candidates(prepared: PreparedLayer, side: Side, curve_id: str,
               limit: int = 20) -> list[tuple[str, float, bool]]:
    """The other side's curves nearest to one curve, nearest first.

    Args:
        prepared: the layer's prepared layer (the one its correspondence was solved from).
        side: ``"a"`` for a curve of key i, ``"b"`` for one of key j.
        curve_id: the curve's id on that side.
        limit: at most this many.

    Returns:
        ``(id on the other side, Eq. (1) distance after M∘A∘A_p, reversed)`` tuples; on a
        layer whose drawn directions are evidence, each oriented as a match of that pair
        would be (``art_matching.kept_directions``).

    Raises:
        KeyError: when that side of the layer has no such curve.
    """
    index = prepared.index(side, curve_id)
    if index is None:
        raise KeyError(f"key {'i' if side == 'a' else 'j'} of layer {prepared.layer} has "
                       f"no curve {curve_id}")
    distances, flipped = prepared.row(side, index)
    others = prepared.ids_b if side == "a" else prepared.ids_a
    if prepared.directed:
        own = np.full(distances.shape, index, dtype=np.intp)
        every = np.arange(distances.shape[0], dtype=np.intp)
        rows, columns = (own, every) if side == "a" else (every, own)
        distances, flipped = kept_directions(prepared, rows, columns, distances, flipped)
    order = np.argsort(distances, kind="stable")[:max(0, limit)]
    return [(others[k], float(distances[k]), bool(flipped[k])) for k in order]
