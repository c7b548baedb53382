"""The alignment of a layer's keys (``engine.alignment``, compiled in ``kernels.warp``):
compared with the numpy reference of ``reference_alignment`` within a tolerance, and its
parts with what they stand for.

Tolerance: the compiled loops add sums in order where numpy adds pairwise, so values differ
in the last bits; the sure pairs they fit on are the same, so A, M and the carried art agree
to :data:`TOLERANCE` canvas units (angles to :data:`TOLERANCE` radians).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference_alignment
from hypothesis import given, settings
from hypothesis import strategies as st
from random_strokes import random_curve

from dilight_review.engine import alignment, thresholds
from dilight_review.engine.alignment import Alignment
from dilight_review.engine.curves import Curves
from dilight_review.engine.kernels import curves as curve_kernels
from dilight_review.engine.kernels import warp as warp_kernels
from dilight_review.engine.kernels.interface import flatten
from dilight_review.engine.prepared import PreparedLayers, curve_bounds, union_bounds
from dilight_review.engine.similarity import fit_similarity, match_guides
from dilight_review.engine.types import Similarity

#: Largest difference allowed between the engine and the reference (canvas units, radians).
TOLERANCE = 1e-6


def random_layer(seed: int, count: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Key i's strokes and key j's: j's are i's moved by a similarity and a smooth bend, with
    noise, a few strokes dropped or added; some degenerate strokes."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.0, 300.0, (count, 2))
    kinds = rng.choice(["any", "any", "any", "point", "still"], count)
    art_a = [random_curve(rng, centres[k], str(kinds[k]), step=12.0) for k in range(count)]
    angle, scale = rng.uniform(-0.4, 0.4), rng.uniform(0.8, 1.25)
    shift = rng.uniform(-40.0, 40.0, 2)
    rotation = scale * np.array([[math.cos(angle), -math.sin(angle)],
                                 [math.sin(angle), math.cos(angle)]])
    art_b = []
    for points in art_a:
        if rng.random() < 0.1:
            continue
        moved = points @ rotation.T + shift
        moved += 6.0 * np.sin(moved[:, ::-1] / 90.0) + rng.normal(0.0, 0.8, moved.shape)
        art_b.append(moved[::-1].copy() if rng.random() < 0.3 else moved)
    for _ in range(int(rng.integers(0, 3))):
        art_b.append(random_curve(rng, rng.uniform(0.0, 300.0, 2), step=12.0))
    order = rng.permutation(len(art_b))
    return art_a, [art_b[k] for k in order]


def assert_same_alignment(engine: Alignment, reference: Alignment) -> None:
    """The engine's A, M and carried art are the reference's, within :data:`TOLERANCE`."""
    mine, theirs = engine.similarity, reference.similarity
    assert math.isclose(mine.scale, theirs.scale, rel_tol=TOLERANCE)
    assert abs(mine.angle - theirs.angle) <= TOLERANCE
    assert abs(mine.tx - theirs.tx) <= TOLERANCE and abs(mine.ty - theirs.ty) <= TOLERANCE
    assert (engine.warp is None) == (reference.warp is None)
    if engine.warp is not None and reference.warp is not None:
        np.testing.assert_allclose(engine.warp.origin, reference.warp.origin, atol=TOLERANCE)
        assert math.isclose(engine.warp.spacing, reference.warp.spacing, rel_tol=TOLERANCE,
                            abs_tol=TOLERANCE)
        assert engine.warp.levels == reference.warp.levels
        np.testing.assert_allclose(engine.warp.control, reference.warp.control, rtol=0.0,
                                   atol=TOLERANCE)
    assert (engine.carried is None) == (reference.carried is None)
    if engine.carried is not None and reference.carried is not None:
        assert len(engine.carried) == len(reference.carried)
        for points, expected in zip(engine.carried.curves, reference.carried.curves,
                                    strict=True):
            np.testing.assert_allclose(points, expected, rtol=0.0, atol=TOLERANCE)
    assert engine.art_b is not None and reference.art_b is not None
    assert len(engine.art_b) == len(reference.art_b)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 25))
def test_centroids_are_the_samplers(seed: int, count: int) -> None:
    art, _ = random_layer(seed, count)
    batch = Curves(art)
    mine = warp_kernels.centroids(*batch.batch(), 5, 64)
    np.testing.assert_allclose(mine, Curves(art).centroids(), rtol=0.0, atol=1e-9)


def test_centroids_of_nothing() -> None:
    assert warp_kernels.centroids(*Curves([]).batch(), 5, 64).shape == (0, 2)


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans(), st.integers(1, 8))
def test_mutual_nearest_pairs_leave_out_only_distances_that_cannot_matter(
        seed: int, with_copies: bool, neighbours: int) -> None:
    rng = np.random.default_rng(seed)
    art_a, art_b = random_layer(seed, int(rng.integers(1, 15)))
    art_b = art_b or [np.zeros((1, 2))]
    if with_copies:  # exact ties: copies of curves on both sides
        art_a = [*art_a, art_b[0].copy(), art_b[0].copy()]
        art_b = [*art_b, art_b[-1].copy()]
    batch_a, batch_b = Curves(art_a), Curves(art_b)
    factor, shift = ((1.0 + 0.0j, 0.0j) if with_copies and rng.random() < 0.5 else
                     (complex(*rng.normal(1.0, 0.1, 2)), complex(*rng.normal(0.0, 20.0, 2))))
    centroids_a = warp_kernels.centroids(*batch_a.batch(), 5, 64)
    centroids_a = np.stack((factor.real * centroids_a[:, 0] - factor.imag * centroids_a[:, 1]
                            + shift.real, factor.imag * centroids_a[:, 0]
                            + factor.real * centroids_a[:, 1] + shift.imag), axis=1)
    centroids_b = warp_kernels.centroids(*batch_b.batch(), 5, 64)
    rows, columns = curve_kernels.nearest_pairs(centroids_a, centroids_b,
                                                 min(neighbours, len(art_b)),
                                                 min(neighbours, len(art_a)))
    full, full_flipped = curve_kernels.distance_pairs_mixed(
        *batch_a.batch(), factor, shift, *batch_b.batch(), rows, columns, 5)
    expected = curve_kernels.mutual_nearest(rows, columns, full, len(art_a), len(art_b))
    chosen, distance, flipped = warp_kernels.mutual_nearest_pairs(
        batch_a.batch(), factor, shift, batch_b.batch(), rows, columns, 5)
    np.testing.assert_array_equal(chosen, expected)
    known = np.isfinite(distance)
    np.testing.assert_array_equal(distance[known], full[known])
    np.testing.assert_array_equal(flipped[known], full_flipped[known])
    assert known[chosen].all()
    assert np.all(full[~known] > 0.0)  # only pairs apart were left out


def least_squares_similarity(source: np.ndarray, target: np.ndarray) -> Similarity:
    """Eq. (2) by numpy's linear least squares on ``[x −y 1 0; y x 0 1]·(a, b, tx, ty)``: the
    similarity ``z ↦ (a + ib)·z + t`` nearest in the sum of squares (the translation between
    the means for points all at one place, the identity for none)."""
    if source.shape[0] == 0:
        return Similarity()
    if np.ptp(source, axis=0).max() == 0.0:
        shift = target.mean(axis=0) - source.mean(axis=0)
        return Similarity(1.0, 0.0, float(shift[0]), float(shift[1]))
    x, y = source[:, 0], source[:, 1]
    ones, zeros = np.ones_like(x), np.zeros_like(x)
    system = np.concatenate((np.stack((x, -y, ones, zeros), axis=1),
                             np.stack((y, x, zeros, ones), axis=1)))
    (a, b, tx, ty), *_ = np.linalg.lstsq(system, np.concatenate((target[:, 0], target[:, 1])),
                                         rcond=None)
    return Similarity(math.hypot(a, b), math.atan2(b, a), float(tx), float(ty))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 700))
def test_similarity_fit_is_the_least_squares_one(seed: int, count: int) -> None:
    rng = np.random.default_rng(seed)
    source = rng.normal(0.0, 200.0, (count, 2)) + 300.0
    angle = rng.uniform(-3.0, 3.0)
    target = 1.1 * source @ np.array([[math.cos(angle), -math.sin(angle)],
                                      [math.sin(angle), math.cos(angle)]]).T
    target += rng.normal(0.0, 2.0, target.shape)
    if count and rng.random() < 0.2:
        source[:] = source[0]  # degenerate: one place
    expected = least_squares_similarity(source, target)
    scale, turn, tx, ty = warp_kernels.fit_similarity(source, target, 1e-24, 1e-9)
    found = fit_similarity(source, target)
    assert (found.scale, found.angle, found.tx, found.ty) == (scale, turn, tx, ty)
    assert math.isclose(scale, expected.scale, rel_tol=1e-9)
    assert abs(math.remainder(turn - expected.angle, 2 * math.pi)) <= 1e-9
    assert abs(tx - expected.tx) <= 1e-6 and abs(ty - expected.ty) <= 1e-6


@pytest.mark.parametrize("values", [[], [3.0], [2.0, 1.0], [5.0, 1.0, 3.0], [0.0, 0.0],
                                    [1.0, math.nan, 2.0], [0.001] * 7])
def test_automatic_threshold_is_the_median_rule(values: list[float]) -> None:
    floor = 0.01
    expected = (None if len(values) < 2 else max(
        thresholds.AUTO_MEDIAN_FACTOR * float(np.median(values)),
        thresholds.MIN_CUT_FLOORS * floor))
    got = thresholds.automatic_threshold(values, floor)
    if expected is None or math.isnan(expected):
        assert got is expected or (got is not None and math.isnan(got))
    else:
        assert got == expected


def test_automatic_threshold_on_random_sets() -> None:
    rng = np.random.default_rng(11)
    for size in range(2, 60):
        values = rng.exponential(3.0, size)
        assert thresholds.automatic_threshold(values, 0.5) == max(
            thresholds.AUTO_MEDIAN_FACTOR * float(np.median(values)),
            thresholds.MIN_CUT_FLOORS * 0.5)


def guide_layer(seed: int, count: int) -> tuple:
    """A random layer with guidelines: key i's and key j's guides and art, their matching
    and the drawing's bounds."""
    art_a, art_b = random_layer(seed, count)
    guides_a, guides_b = random_layer(seed + 1, 4)
    guides_a = [g for g in guides_a if g.shape[0] > 1] or [np.zeros((4, 2))]
    guides_b = [g for g in guides_b if g.shape[0] > 1] or [np.ones((4, 2))]
    bounds = union_bounds(curve_bounds(art_b), curve_bounds(guides_b))
    return guides_a, guides_b, match_guides(guides_a, guides_b), art_a, art_b, bounds


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("count", [0, 3, 12, 20])
def test_guide_warp_is_the_reference(seed: int, count: int) -> None:
    guides_a, guides_b, matching, art_a, art_b, bounds = guide_layer(seed, count)
    engine = alignment.guide_warp(matching, Curves(guides_a), Curves(guides_b),
                                  Curves(art_a), Curves(art_b), bounds, 0.75)
    expected = reference_alignment.guide_warp(guides_a, guides_b, matching, art_a, art_b,
                                              bounds, 0.75)
    if art_a and art_b:
        assert_same_alignment(engine, expected)
    else:  # M from the guidelines alone
        assert engine.carried is None and (engine.warp is None) == (expected.warp is None)
        if engine.warp is not None and expected.warp is not None:
            np.testing.assert_allclose(engine.warp.control, expected.warp.control,
                                       atol=TOLERANCE)


def art_inputs(seed: int, count: int) -> tuple:
    art_a, art_b = random_layer(seed, count)
    return art_a, art_b or [np.zeros((1, 2))]


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("count", [1, 6, 20])
@pytest.mark.parametrize("bounded", [False, True])
def test_art_alignment_is_the_reference(seed: int, count: int, bounded: bool,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    art_a, art_b = art_inputs(seed, count)
    bounds = curve_bounds(art_b) if bounded else None
    start = Similarity(1.05, 0.1, 3.0, -2.0)
    monkeypatch.setattr(alignment, "match_guides", lambda *args, **kwargs: type(
        "Found", (), {"similarity": start})())
    engine = alignment.art_alignment(Curves(art_a), Curves(art_b), bounds, 0.75)
    expected = reference_alignment.art_iterations(art_a, art_b, bounds, 0.75, start)
    assert_same_alignment(engine, expected)


@pytest.mark.parametrize("count_a, count_b", [(1, 1), (1, 2), (2, 1), (2, 2)])
def test_tiny_layers(count_a: int, count_b: int, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(count_a * 10 + count_b)
    art_a = [random_curve(rng, rng.uniform(0, 100, 2), step=12.0) for _ in range(count_a)]
    art_b = [random_curve(rng, rng.uniform(0, 100, 2), "point" if k else "any", step=12.0)
             for k in range(count_b)]
    monkeypatch.setattr(alignment, "match_guides", lambda *args, **kwargs: type(
        "Found", (), {"similarity": Similarity()})())
    engine = alignment.art_alignment(Curves(art_a), Curves(art_b), None, 0.5)
    expected = reference_alignment.art_iterations(art_a, art_b, None, 0.5, Similarity())
    assert_same_alignment(engine, expected)


@pytest.mark.parametrize("seed", range(4))
def test_a_big_layer_is_probed_by_a_spread_subset(seed: int,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(alignment, "MAX_PROBE_CURVES", 7)
    guides_a, guides_b, matching, art_a, art_b, bounds = guide_layer(seed, 20)
    engine = alignment.guide_warp(matching, Curves(guides_a), Curves(guides_b),
                                  Curves(art_a), Curves(art_b), bounds, 0.75)
    expected = reference_alignment.guide_warp(guides_a, guides_b, matching, art_a, art_b,
                                              bounds, 0.75)
    assert engine.carried is None  # the probe did not cover the layer
    assert_same_alignment(engine, expected)


def test_curves_that_are_not_cubic_pieces_are_refused() -> None:
    with pytest.raises(ValueError, match="not"):
        flatten([np.zeros((2, 2))])
    flat, counts = flatten([np.zeros((4, 2)), np.ones((1, 2))])
    assert flat.shape == (5, 2) and counts.tolist() == [1, 0]


def test_key_curves_are_worked_out_once_per_key_and_forgotten_with_the_cache() -> None:
    from dilight_review.scene.model import Key, Layer, LayerKey, Scene

    scene = Scene(10.0, 10.0, layers=(Layer("a", "a"),),
                  keys=(Key(1, "k", {"a": LayerKey()}), Key(2, "k", {"a": LayerKey()})))
    cache = PreparedLayers(scene)
    first = cache.key_curves(0, "a")
    assert cache.key_curves(0, "a") is first
    cache.clear()
    assert cache.key_curves(0, "a") is not first
