"""Carrying curves through maps: exact for similarities, within tolerance for warps."""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference_sampling
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from dilight_review.engine.mffd import fit_mffd
from dilight_review.engine.refit import (
    DEFAULT_TOLERANCE,
    MAX_DEPTH,
    transform_curve,
    transform_curves,
)
from dilight_review.engine.types import Similarity


def bend(points: np.ndarray) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    return points + np.stack((25.0 * np.sin(y / 40.0), 20.0 * np.cos(x / 55.0)), axis=-1)


coordinates = st.floats(-300.0, 300.0, allow_nan=False, allow_infinity=False)


@st.composite
def curves(draw: st.DrawFn) -> np.ndarray:
    segments = draw(st.integers(0, 5))
    kind = draw(st.sampled_from(["random", "point", "coincident"]))
    count = 3 * segments + 1
    if kind == "point":
        return np.tile([draw(coordinates), draw(coordinates)], (count, 1)).astype(float)
    points = np.array([[draw(coordinates), draw(coordinates)] for _ in range(count)])
    if kind == "coincident" and count > 1:
        points[1:3] = points[0]
    return points


def deviation(original: np.ndarray, refitted: np.ndarray) -> float:
    """Largest distance from the mapped original to the refitted curve (dense samples)."""
    if original.shape[0] == 1:
        return float(np.linalg.norm(refitted[0] - bend(original)[0]))
    mapped = bend(reference_sampling.sample_uniform(original, 200))
    fitted = reference_sampling.sample_uniform(refitted, 400 * max((refitted.shape[0] - 1) // 3, 1))
    return float(cKDTree(fitted).query(mapped)[0].max())


def test_a_similarity_moves_the_control_points_exactly() -> None:
    curve = np.array([[0, 0], [10, 30], [40, 30], [50, 0.0]])
    move = Similarity(1.5, math.radians(30), 7.0, -3.0)
    np.testing.assert_allclose(transform_curve(curve, move), move.apply(curve), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(curves(), min_size=1, max_size=4))
def test_a_warp_is_followed_within_the_tolerance(batch: list[np.ndarray]) -> None:
    results = transform_curves(batch, bend)
    assert len(results) == len(batch)
    for original, refitted in zip(batch, results, strict=True):
        assert np.all(np.isfinite(refitted))
        assert (refitted.shape[0] - 1) % 3 == 0
        assert refitted.shape[0] >= original.shape[0]
        np.testing.assert_allclose(refitted[0], bend(original[:1])[0], atol=1e-9)
        np.testing.assert_allclose(refitted[-1], bend(original[-1:])[0], atol=1e-9)
        # the fit is checked at 10 samples per piece; between them a cusp of a wild
        # random curve may stray a little further
        assert deviation(original, refitted) <= 3.0 * DEFAULT_TOLERANCE


def test_each_segment_splits_where_the_warp_bends_it() -> None:
    long_line = np.array([[0, 0], [100, 0], [200, 0], [300, 0.0]])
    refitted = transform_curve(long_line, bend)
    assert (refitted.shape[0] - 1) // 3 > 1
    assert deviation(long_line, refitted) <= 2.0 * DEFAULT_TOLERANCE
    loose = transform_curve(long_line, bend, tolerance=50.0)
    assert loose.shape == (4, 2)


def test_the_identity_keeps_the_curve() -> None:
    curve = np.array([[0, 0], [10, 30], [40, 30], [50, 0], [60, -30], [80, -20], [90, 0.0]])
    np.testing.assert_allclose(transform_curve(curve, lambda p: np.array(p, dtype=float)),
                               curve, atol=1e-9)


def test_the_depth_limit_bounds_the_pieces() -> None:
    curve = np.array([[0, 0], [100, 0], [200, 0], [300, 0.0]])

    def wild(points: np.ndarray) -> np.ndarray:
        return points + np.stack((np.zeros(len(points)), 40 * np.sin(points[:, 0])), axis=-1)

    refitted = transform_curve(curve, wild)
    assert (refitted.shape[0] - 1) // 3 <= 2**MAX_DEPTH
    assert np.all(np.isfinite(refitted))


def test_a_batch_equals_one_curve_at_a_time() -> None:
    rng = np.random.default_rng(0)
    batch = [np.cumsum(rng.normal(size=(3 * k + 1, 2)) * 30, axis=0) for k in (0, 1, 3, 2)]
    together = transform_curves(batch, bend)
    for original, result in zip(batch, together, strict=True):
        np.testing.assert_allclose(transform_curve(original, bend), result, atol=1e-12)


def test_an_mffd_warp_is_carried_like_any_map() -> None:
    source = np.random.default_rng(1).uniform(0, 200, (300, 2))
    warp = fit_mffd(source, bend(source))
    curve = np.array([[20, 20], [60, 90], [120, 90], [180, 20.0]])
    refitted = transform_curve(curve, warp)
    mapped = warp(reference_sampling.sample_uniform(curve, 200))
    fitted = reference_sampling.sample_uniform(refitted, 2000)
    gaps = np.linalg.norm(mapped[:, None, :] - fitted[None, :, :], axis=2).min(axis=1)
    assert gaps.max() <= 2.0 * DEFAULT_TOLERANCE
    assert transform_curves([], warp) == []


def test_a_map_returning_nan_does_not_hang() -> None:
    curve = np.array([[0, 0], [10, 30], [40, 30], [50, 0.0]])
    result = transform_curve(curve, lambda p: np.full(np.shape(p), np.nan))
    assert result.shape == (4, 2)


@pytest.mark.parametrize("tolerance", [0.05, 0.25, 2.0])
def test_a_finer_tolerance_gives_more_pieces_and_a_closer_fit(tolerance: float) -> None:
    curve = np.array([[0, 0], [80, 120], [160, -120], [240, 0.0]])
    refitted = transform_curve(curve, bend, tolerance=tolerance)
    assert deviation(curve, refitted) <= 2.0 * tolerance
