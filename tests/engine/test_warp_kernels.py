"""The compiled refinement rounds against the Python steps they fuse, bit for bit: numpy's
sums and products, the sampler's centroids, the pair distances, the similarity fit, the
automatic cut, and whole ``_guide_warp`` / ``_art_iterations`` runs on random small layers
(degenerate curves and layers of 0–2 curves among them)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from random_strokes import random_curve

from dilight_review.engine import _curve_kernels, _warp_kernels, correspond
from dilight_review.engine.bezier import CurveBatch
from dilight_review.engine.distance import CurveSampler
from dilight_review.engine.similarity import fit_similarity, match_guides
from dilight_review.engine.types import Similarity

SIZES = [*range(0, 300), 511, 1000, 1023, 2049, 5000]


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


def reference(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the correspondence take its Python steps (as for a big layer)."""
    monkeypatch.setattr(_warp_kernels, "flatten_small_layer", lambda *args: None)


def fused_run(function, name: str, *arguments):  # type: ignore[no-untyped-def]
    """``function(*arguments)``, checking that it went through the kernel ``name``."""
    calls = []
    kernel = getattr(_warp_kernels, name)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(_warp_kernels, name, lambda *args: calls.append(1) or kernel(*args))
        result = function(*arguments)
    assert calls, f"{name} was not used"
    return result


def assert_same_alignment(fused: correspond._Alignment,
                          unfused: correspond._Alignment) -> None:
    assert fused.similarity == unfused.similarity
    assert (fused.warp is None) == (unfused.warp is None)
    if fused.warp is not None and unfused.warp is not None:
        assert fused.warp.origin == unfused.warp.origin
        assert fused.warp.spacing == unfused.warp.spacing
        assert fused.warp.levels == unfused.warp.levels
        assert fused.warp.residual == unfused.warp.residual
        np.testing.assert_array_equal(fused.warp.control, unfused.warp.control)
    assert (fused.carried is None) == (unfused.carried is None)
    if fused.carried is not None and unfused.carried is not None:
        assert len(fused.carried) == len(unfused.carried)
        for mine, theirs in zip(fused.carried.curves, unfused.carried.curves, strict=True):
            np.testing.assert_array_equal(mine, theirs)
    assert fused.sampler_b is not None and unfused.sampler_b is not None
    assert len(fused.sampler_b) == len(unfused.sampler_b)


def test_sums_are_numpys() -> None:
    rng = np.random.default_rng(3)
    for size in SIZES:
        values = rng.normal(0.0, 100.0, size)
        assert 0.0 + _warp_kernels.pairwise_sum(values, 0, size) == values.sum()
        complex_values = values + 1j * rng.normal(0.0, 100.0, size)
        assert 0.0 + _warp_kernels.pairwise_sum_complex(complex_values, 0, size) == (
            complex_values.sum())
    values = rng.normal(size=50)
    assert _warp_kernels.pairwise_sum(values, 7, 30) + 0.0 == values[7:37].sum()


def test_complex_products_follow_numpys_rule() -> None:
    rule = _warp_kernels.product_rule()
    assert rule != _warp_kernels.UNKNOWN_PRODUCTS
    rng = np.random.default_rng(5)
    for size in (1, 2, 3, 7, 8, 9, 100, 1001):
        first = rng.normal(size=size) + 1j * rng.normal(size=size)
        second = rng.normal(size=size) + 1j * rng.normal(size=size)
        np.testing.assert_array_equal(_warp_kernels.products(first, second, rule),
                                      first * second)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 25))
def test_centroids_are_the_samplers(seed: int, count: int) -> None:
    art, _ = random_layer(seed, count)
    batch = CurveBatch(art)
    mine = _warp_kernels.centroids(*batch.flattened(), 5, 64)
    np.testing.assert_array_equal(mine, CurveSampler(art).centroids())


def test_centroids_of_nothing() -> None:
    assert _warp_kernels.centroids(*CurveBatch([]).flattened(), 5, 64).shape == (0, 2)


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
    batch_a, batch_b = CurveBatch(art_a), CurveBatch(art_b)
    factor, shift = ((1.0 + 0.0j, 0.0j) if with_copies and rng.random() < 0.5 else
                     (complex(*rng.normal(1.0, 0.1, 2)), complex(*rng.normal(0.0, 20.0, 2))))
    centroids_a = _warp_kernels.centroids(*batch_a.flattened(), 5, 64)
    centroids_a = np.stack((factor.real * centroids_a[:, 0] - factor.imag * centroids_a[:, 1]
                            + shift.real, factor.imag * centroids_a[:, 0]
                            + factor.real * centroids_a[:, 1] + shift.imag), axis=1)
    centroids_b = _warp_kernels.centroids(*batch_b.flattened(), 5, 64)
    rows, columns = _curve_kernels.nearest_pairs(centroids_a, centroids_b,
                                                 min(neighbours, len(art_b)),
                                                 min(neighbours, len(art_a)))
    full, full_flipped = _curve_kernels.distance_pairs_mixed(
        *batch_a.flattened(), factor, shift, *batch_b.flattened(), rows, columns, 5)
    expected = _curve_kernels.mutual_nearest(rows, columns, full, len(art_a), len(art_b))
    chosen, distance, flipped = _warp_kernels.mutual_nearest_pairs(
        batch_a.flattened(), factor, shift, batch_b.flattened(), rows, columns, 5)
    np.testing.assert_array_equal(chosen, expected)
    known = np.isfinite(distance)
    np.testing.assert_array_equal(distance[known], full[known])
    np.testing.assert_array_equal(flipped[known], full_flipped[known])
    assert known[chosen].all()
    assert np.all(full[~known] > 0.0)  # only pairs apart were left out


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 700))
def test_similarity_fit_is_numpys(seed: int, count: int) -> None:
    rng = np.random.default_rng(seed)
    source = rng.normal(0.0, 200.0, (count, 2)) + 300.0
    angle = rng.uniform(-3.0, 3.0)
    target = 1.1 * source @ np.array([[math.cos(angle), -math.sin(angle)],
                                      [math.sin(angle), math.cos(angle)]]).T
    target += rng.normal(0.0, 2.0, target.shape)
    if count and rng.random() < 0.2:
        source[:] = source[0]  # degenerate: one place
    expected = fit_similarity(source, target)
    mine = _warp_kernels.fit_similarity(source, target, 1e-24, 1e-9,
                                        _warp_kernels.product_rule())
    assert mine == (expected.scale, expected.angle, expected.tx, expected.ty)


@pytest.mark.parametrize("values", [[], [3.0], [2.0, 1.0], [5.0, 1.0, 3.0], [0.0, 0.0],
                                    [1.0, math.nan, 2.0], [0.001] * 7])
def test_automatic_threshold_is_the_median_rule(values: list[float]) -> None:
    floor = 0.01
    expected = (None if len(values) < 2 else max(
        correspond.AUTO_MEDIAN_FACTOR * float(np.median(values)),
        correspond.MIN_CUT_FLOORS * floor))
    got = correspond.automatic_threshold(values, floor)
    if expected is None or math.isnan(expected):
        assert got is expected or (got is not None and math.isnan(got))
    else:
        assert got == expected


def test_automatic_threshold_on_random_sets() -> None:
    rng = np.random.default_rng(11)
    for size in range(2, 60):
        values = rng.exponential(3.0, size)
        assert correspond.automatic_threshold(values, 0.5) == max(
            correspond.AUTO_MEDIAN_FACTOR * float(np.median(values)),
            correspond.MIN_CUT_FLOORS * 0.5)


def guide_inputs(seed: int, count: int) -> tuple:
    """Arguments of ``_guide_warp`` for a random layer with guidelines."""
    art_a, art_b = random_layer(seed, count)
    guides_a, guides_b = random_layer(seed + 1, 4)
    guides_a = [g for g in guides_a if g.shape[0] > 1] or [np.zeros((4, 2))]
    guides_b = [g for g in guides_b if g.shape[0] > 1] or [np.ones((4, 2))]
    bounds = correspond._union_bounds(correspond._bounds(art_b), correspond._bounds(guides_b))
    return (guides_a, guides_b, match_guides(guides_a, guides_b), art_a, art_b, bounds, 0.75)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.integers(0, 20))
def test_guide_warp_rounds_are_the_python_ones(seed: int, count: int) -> None:
    arguments = guide_inputs(seed, count)
    with pytest.MonkeyPatch.context() as patch:
        reference(patch)
        unfused = correspond._guide_warp(*arguments)
    if arguments[3] and arguments[4]:
        assert_same_alignment(fused_run(correspond._guide_warp, "guide_rounds", *arguments),
                              unfused)
    else:
        fused = correspond._guide_warp(*arguments)
        assert fused.similarity == unfused.similarity and fused.carried is None


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 20), st.booleans())
def test_art_iterations_are_the_python_ones(seed: int, count: int, bounded: bool) -> None:
    art_a, art_b = random_layer(seed, count)
    if not art_b:
        art_b = [np.zeros((1, 2))]
    bounds = correspond._bounds(art_b) if bounded else None
    start = Similarity(1.05, 0.1, 3.0, -2.0)
    fused = fused_run(correspond._art_iterations, "art_rounds", art_a, art_b, bounds, 0.75,
                      start)
    with pytest.MonkeyPatch.context() as patch:
        reference(patch)
        unfused = correspond._art_iterations(art_a, art_b, bounds, 0.75, start)
    assert_same_alignment(fused, unfused)


@pytest.mark.parametrize("count_a, count_b", [(1, 1), (1, 2), (2, 1), (2, 2)])
def test_tiny_layers(count_a: int, count_b: int) -> None:
    rng = np.random.default_rng(count_a * 10 + count_b)
    art_a = [random_curve(rng, rng.uniform(0, 100, 2), step=12.0) for _ in range(count_a)]
    art_b = [random_curve(rng, rng.uniform(0, 100, 2), "point" if k else "any", step=12.0)
             for k in range(count_b)]
    fused = fused_run(correspond._art_iterations, "art_rounds", art_a, art_b, None, 0.5,
                      Similarity())
    with pytest.MonkeyPatch.context() as patch:
        reference(patch)
        unfused = correspond._art_iterations(art_a, art_b, None, 0.5, Similarity())
    assert_same_alignment(fused, unfused)


def test_malformed_curves_take_the_python_steps() -> None:
    assert _warp_kernels.flatten([np.zeros((2, 2))]) is None
    assert _warp_kernels.flatten_small_layer(200, [np.zeros((4, 2))], []) is None
    assert _warp_kernels.flatten_small_layer(1, [np.zeros((4, 2))] * 2,
                                             [np.zeros((4, 2))]) is None
    flat = _warp_kernels.flatten_small_layer(200, [np.zeros((4, 2))], [np.ones((1, 2))])
    assert flat is not None
    parts = CurveSampler.from_flat(*flat[0]).curves
    assert len(parts) == 1 and parts[0].shape == (4, 2)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 6), st.integers(0, 6),
       st.sampled_from([Similarity(), Similarity(1.3, 0.7, 5.0, -2.0)]))
def test_curves_stacked_once_per_key_are_those_stacked_per_pair(
        seed: int, count_a: int, count_b: int, parent: Similarity) -> None:
    rng = np.random.default_rng(seed)
    art = [random_curve(rng, rng.uniform(0, 300, 2), str(rng.choice(["any", "point", "still"])))
           for _ in range(count_a)]
    guides = [random_curve(rng, rng.uniform(0, 300, 2)) for _ in range(count_b)]
    moved_art, moved_guides = (correspond.move_curves(art, parent),
                               correspond.move_curves(guides, parent))
    per_pair = _warp_kernels.flatten_small_layer(4, moved_art, guides, moved_guides, art)
    once = _warp_kernels.small_layer(
        4, correspond._moved_flat(_warp_kernels.flatten(art), parent),
        _warp_kernels.flatten(guides), correspond._moved_flat(_warp_kernels.flatten(guides),
                                                              parent),
        _warp_kernels.flatten(art))
    assert (per_pair is None) == (once is None)
    for (flat, counts), (other_flat, other_counts) in zip(per_pair or [], once or [],
                                                          strict=True):
        assert np.array_equal(flat, other_flat) and np.array_equal(counts, other_counts)


def test_forgetting_prepared_layers_forgets_what_was_worked_out_per_key() -> None:
    from dilight_review.scene.model import LayerKey
    content = LayerKey()
    correspond._key_curves(content)
    assert id(content) in correspond._KEY_CURVES
    correspond.clear_prepared_cache()
    assert id(content) not in correspond._KEY_CURVES
