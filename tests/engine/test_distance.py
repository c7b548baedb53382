"""Eq. (1) distances: agreement with a direct reading of the formula, orientation, and
degenerate curves."""

from __future__ import annotations

from unittest.mock import patch

import numpy as np
import pytest
import reference_sampling
from hypothesis import given, settings
from hypothesis import strategies as st

from dilight_review.engine import art_matching
from dilight_review.engine import distance as distance_module
from dilight_review.engine.curves import Curves
from dilight_review.engine.distance import (
    curve_distance,
    distance_matrix,
    distance_matrix_fixed,
    moved_distance_matrices,
    pair_distances,
    sample_count,
)
from dilight_review.engine.types import Similarity

coordinates = st.floats(-500.0, 500.0, allow_nan=False, allow_infinity=False)


@st.composite
def curves(draw: st.DrawFn, max_segments: int = 4) -> np.ndarray:
    """A piecewise cubic with 0..max_segments segments; sometimes degenerate."""
    segments = draw(st.integers(0, max_segments))
    kind = draw(st.sampled_from(["random", "point", "coincident"]))
    count = 3 * segments + 1
    if kind == "point":
        point = [draw(coordinates), draw(coordinates)]
        return np.tile(point, (count, 1)).astype(float)
    points = np.array([[draw(coordinates), draw(coordinates)] for _ in range(count)])
    if kind == "coincident" and count > 1:
        points[1:3] = points[0]
    return points


def reference_distance(a: np.ndarray, b: np.ndarray) -> tuple[float, bool]:
    """Eq. (1) read literally, one pair, with the bezier module's own sampling."""
    n = sample_count((len(a) - 1) // 3, (len(b) - 1) // 3)
    pa, pb = reference_sampling.sample_uniform(a, n), reference_sampling.sample_uniform(b, n)
    ca, cb = pa - pa.mean(axis=0), pb - pb.mean(axis=0)
    dfw = np.linalg.norm(ca - cb, axis=1).sum()
    dbw = np.linalg.norm(ca - cb[::-1], axis=1).sum()
    if dfw > dbw:
        return float(np.linalg.norm(pa - pb[::-1], axis=1).mean()), True
    return float(np.linalg.norm(pa - pb, axis=1).mean()), False


@settings(max_examples=60, deadline=None)
@given(st.lists(curves(), min_size=1, max_size=5), st.lists(curves(), min_size=1, max_size=5))
def test_matrix_agrees_with_the_formula_pair_by_pair(left: list[np.ndarray],
                                                     right: list[np.ndarray]) -> None:
    distance, flipped = distance_matrix(left, right)
    assert distance.shape == (len(left), len(right))
    assert np.all(np.isfinite(distance)) and np.all(distance >= 0.0)
    for i, a in enumerate(left):
        for j, b in enumerate(right):
            expected, back = reference_distance(a, b)
            assert distance[i, j] == pytest.approx(expected, rel=1e-9, abs=1e-9)
            if abs(expected - reference_distance(a, b[::-1].copy())[0]) > 1e-6:
                assert flipped[i, j] == back


@settings(max_examples=40, deadline=None)
@given(st.lists(curves(), min_size=1, max_size=6), st.lists(curves(), min_size=1, max_size=6))
def test_pairs_read_the_same_distances_as_the_matrix(left: list[np.ndarray],
                                                     right: list[np.ndarray]) -> None:
    distance, flipped = distance_matrix(left, right)
    rows, columns = np.meshgrid(np.arange(len(left)), np.arange(len(right)), indexing="ij")
    values, backs = pair_distances(left, right, rows.ravel(), columns.ravel())
    np.testing.assert_allclose(values, distance.ravel(), rtol=1e-12, atol=1e-12)
    assert np.array_equal(backs, flipped.ravel())


def test_a_curve_is_at_distance_zero_from_itself_and_from_its_reverse() -> None:
    curve = np.array([[0, 0], [30, 40], [60, 40], [90, 0], [120, -30], [150, -10], [170, 20.0]])
    assert curve_distance(curve, curve) == (pytest.approx(0.0, abs=1e-12), False)
    distance, flipped = curve_distance(curve, curve[::-1].copy())
    assert distance == pytest.approx(0.0, abs=1e-9)
    assert flipped


def test_a_shifted_copy_is_as_far_as_the_shift() -> None:
    curve = np.array([[0, 0], [10, 50], [60, 50], [80, 0.0]])
    moved = Similarity(1.0, 0.0, 3.0, -4.0).apply(curve)
    assert curve_distance(curve, moved)[0] == pytest.approx(5.0, rel=1e-12)


def test_the_distance_is_symmetric() -> None:
    rng = np.random.default_rng(4)
    left = [rng.normal(size=(3 * k + 1, 2)) * 40 for k in (1, 2, 3, 4)]
    right = [rng.normal(size=(3 * k + 1, 2)) * 40 for k in (3, 1, 2)]
    forward, _ = distance_matrix(left, right)
    backward, _ = distance_matrix(right, left)
    np.testing.assert_allclose(forward, backward.T, rtol=1e-12)


def test_large_matrices_are_exact_too() -> None:
    """Above the small-matrix shortcut the grouping by sample count gives the same values."""
    rng = np.random.default_rng(5)
    left = [rng.normal(size=(3 * int(rng.integers(0, 6)) + 1, 2)) * 40 for _ in range(40)]
    right = [rng.normal(size=(3 * int(rng.integers(0, 6)) + 1, 2)) * 40 for _ in range(30)]
    distance, _ = distance_matrix(left, right)
    for i, j in [(0, 0), (5, 7), (39, 29), (17, 3)]:
        assert distance[i, j] == pytest.approx(reference_distance(left[i], right[j])[0],
                                               rel=1e-9, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.lists(curves(max_segments=6), min_size=1, max_size=8), st.integers(2, 40))
def test_batched_sampling_equals_one_curve_at_a_time(batch: list[np.ndarray],
                                                     count: int) -> None:
    expected = np.stack([reference_sampling.sample_uniform(points, count) for points in batch])
    np.testing.assert_allclose(Curves(batch).samples(count), expected,
                               rtol=0, atol=1e-9)
    same = [points for points in batch if len(points) == len(batch[0])]
    one_at_a_time = [reference_sampling.sample_uniform(p, count) for p in same]
    np.testing.assert_allclose(reference_sampling.sample_uniform_batch(np.stack(same), count),
                               np.stack(one_at_a_time), rtol=0, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.lists(curves(max_segments=6), max_size=8), st.lists(curves(), min_size=1, max_size=4))
def test_a_sampler_of_stacked_curves_is_the_sampler_of_the_list(
        batch: list[np.ndarray], others: list[np.ndarray]) -> None:
    counts = np.array([(len(points) - 1) // 3 for points in batch], dtype=np.intp)
    flat = np.concatenate(batch) if batch else np.zeros((0, 2))
    stacked, listed = Curves.stacked(flat, counts), Curves(batch)
    assert len(stacked) == len(batch)
    assert all(np.array_equal(a, b) for a, b in zip(stacked.curves, batch, strict=True))
    assert stacked.points_nbytes() == listed.points_nbytes()
    if batch:
        assert np.array_equal(stacked.samples(7), listed.samples(7))
        assert np.array_equal(stacked.centroids(), listed.centroids())
        assert np.array_equal(stacked.lengths(), listed.lengths())
        move = Similarity(1.5, 0.3, 4.0, -2.0)
        for a, b in zip(distance_matrix(stacked.moved(move), others),
                        distance_matrix(listed.moved(move), others), strict=True):
            assert np.array_equal(a, b)


def test_a_moved_sampler_samples_the_moved_curves() -> None:
    rng = np.random.default_rng(6)
    batch = [rng.normal(size=(3 * k + 1, 2)) * 40 for k in (1, 2, 5)]
    move = Similarity(1.7, 2.0, 30.0, -8.0)
    moved = Curves(batch).moved(move)
    direct = Curves([move.apply(points) for points in batch])
    np.testing.assert_allclose(moved.samples(13), direct.samples(13), atol=1e-9)
    np.testing.assert_allclose(moved.centroids(), direct.centroids(), atol=1e-9)


def test_the_fixed_count_version_uses_the_same_formula() -> None:
    rng = np.random.default_rng(7)
    batch_a = [rng.normal(size=(7, 2)) * 30 for _ in range(3)]
    batch_b = [rng.normal(size=(7, 2)) * 30 for _ in range(4)]
    samples_a = np.stack([reference_sampling.sample_uniform(p, 10) for p in batch_a])
    samples_b = np.stack([reference_sampling.sample_uniform(p, 10) for p in batch_b])
    fixed, _ = distance_matrix_fixed(samples_a, samples_b)
    exact, _ = distance_matrix(batch_a, batch_b)  # two segments each: n = 10 as well
    np.testing.assert_allclose(fixed, exact, rtol=1e-12)


def test_empty_sides_give_empty_matrices() -> None:
    curve = np.zeros((4, 2))
    assert distance_matrix([], [curve])[0].shape == (0, 1)
    assert distance_matrix([curve], [])[0].shape == (1, 0)
    values, backs = pair_distances([curve], [curve], [], [])
    assert values.shape == (0,) and backs.shape == (0,)


@settings(max_examples=40, deadline=None)
@given(st.lists(curves(max_segments=6), min_size=1, max_size=6),
       st.lists(curves(max_segments=6), min_size=1, max_size=6),
       st.floats(0.2, 5.0), st.floats(-3.2, 3.2))
def test_tabled_and_count_by_count_distances_agree(left: list[np.ndarray], right: list[np.ndarray],
                                              scale: float, angle: float) -> None:
    """The tables of every count and the sampling one count at a time (taken when the samples
    would not fit :data:`MIXED_TABLE_ELEMENTS`) give the same distances and orientations."""
    moves = [Similarity(), Similarity(scale, angle, 40.0, -7.0)]
    sampler_a = Curves(left).moved(Similarity(1.3, 0.4, 2.0, 5.0))
    sampler_b = Curves(right)
    one_pass = moved_distance_matrices(sampler_a, moves, sampler_b)
    with patch.object(distance_module, "MIXED_TABLE_ELEMENTS", 0):
        grouped = moved_distance_matrices(sampler_a, moves, sampler_b)
    np.testing.assert_allclose(one_pass[0], grouped[0], rtol=1e-9, atol=1e-9)
    for h in range(2):
        for i in range(len(left)):
            for j in range(len(right)):
                if one_pass[1][h, i, j] != grouped[1][h, i, j]:
                    # only a tie between the two orientations may flip
                    reverse = distance_matrix([sampler_a.moved(moves[h]).curves[i]],
                                              [right[j][::-1].copy()])[0][0, 0]
                    assert reverse == pytest.approx(one_pass[0][h, i, j], rel=1e-6, abs=1e-6)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 30), st.integers(1, 30), st.booleans())
def test_nearest_curves_found_pair_by_pair_are_the_k_d_tree_s(seed: int, count_a: int,
                                                             count_b: int, both_ways: bool,
                                                             ) -> None:
    """Small layers compare every pair of centroids; the candidates are those of the k-d
    trees that large layers use."""
    rng = np.random.default_rng(seed)
    left = Curves([rng.normal(size=(3 * int(rng.integers(0, 4)) + 1, 2)) * 60
                         for _ in range(count_a)])
    right = Curves([rng.normal(size=(3 * int(rng.integers(0, 4)) + 1, 2)) * 60
                          for _ in range(count_b)])
    brute = art_matching.knn_candidates(left, right, both_ways)
    with patch.object(art_matching, "BRUTE_FORCE_PAIRS", 0):
        trees = art_matching.knn_candidates(left, right, both_ways)
    for found, expected in zip(brute, trees, strict=True):
        np.testing.assert_array_equal(found, expected)
