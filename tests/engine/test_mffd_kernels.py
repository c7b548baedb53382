"""The compiled MFFD loops against the formulas written out with numpy, and the compiled refit
against the batched one that any map of the plane goes through."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dilight_review.engine.mffd import MFFDWarp, fit_mffd, refine
from dilight_review.engine.refit import transform_curves


def basis(u: np.ndarray) -> np.ndarray:
    """Uniform cubic B-spline basis ``(N, 4)`` at ``u`` ``(N,)``."""
    v = 1.0 - u
    return np.stack((v**3, 3 * u**3 - 6 * u**2 + 4, -3 * u**3 + 3 * u**2 + 3 * u + 1, u**3),
                    axis=-1) / 6.0


def stencils(warp: MFFDWarp, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell corners ``(N,)`` ``(j, i)`` and the 16 weights ``(N, 4, 4)`` of clamped points."""
    mx, my = warp.cells
    position_x = np.clip((points[:, 0] - warp.origin[0]) / warp.spacing, 0.0, mx)
    position_y = np.clip((points[:, 1] - warp.origin[1]) / warp.spacing, 0.0, my)
    i = np.minimum(np.floor(position_x).astype(int), mx - 1)
    j = np.minimum(np.floor(position_y).astype(int), my - 1)
    weights = basis(position_y - j)[:, :, None] * basis(position_x - i)[:, None, :]
    return j, i, weights


def reference_displacement(warp: MFFDWarp, points: np.ndarray) -> np.ndarray:
    j, i, weights = stencils(warp, points)
    rows = j[:, None] + np.arange(4)[None, :]
    columns = i[:, None] + np.arange(4)[None, :]
    values = warp.control[rows[:, :, None], columns[:, None, :]]  # (N, 4, 4, 2)
    return np.einsum("nlk,nlkd->nd", weights, values)


def random_warp(seed: int) -> MFFDWarp:
    rng = np.random.default_rng(seed)
    cells = rng.integers(1, 9, 2)
    control = rng.normal(0.0, 3.0, (cells[1] + 3, cells[0] + 3, 2))
    return MFFDWarp((rng.uniform(-50, 50), rng.uniform(-50, 50)), rng.uniform(5, 40), control)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_evaluation_is_the_spline_sum_inside_and_clamped_outside(seed: int) -> None:
    warp = random_warp(seed)
    x0, y0, x1, y1 = warp.bounds
    rng = np.random.default_rng(seed + 1)
    points = rng.uniform([x0 - 30, y0 - 30], [x1 + 30, y1 + 30], (300, 2))
    points[:4] = [[x0, y0], [x1, y1], [x0, y1], [x1, y0]]
    expected = reference_displacement(warp, points)
    np.testing.assert_allclose(warp.displacement(points), expected, atol=1e-12)
    np.testing.assert_allclose(warp(points), points + expected, atol=1e-12)


def test_the_jacobian_determinant_matches_finite_differences() -> None:
    warp = random_warp(3)
    x0, y0, x1, y1 = warp.bounds
    points = np.random.default_rng(4).uniform([x0 + 1, y0 + 1], [x1 - 1, y1 - 1], (200, 2))
    step = 1e-6
    dx, dy = np.array([step, 0.0]), np.array([0.0, step])
    along_x = (warp(points + dx) - warp(points - dx)) / (2 * step)
    along_y = (warp(points + dy) - warp(points - dy)) / (2 * step)
    expected = along_x[:, 0] * along_y[:, 1] - along_y[:, 0] * along_x[:, 1]
    np.testing.assert_allclose(warp.jacobian_determinant(points), expected, rtol=1e-6,
                               atol=1e-6)
    beyond_a_corner = np.array([[x0 - 5.0, y1 + 5.0]])
    # both coordinates clamped: the warp is locally a shift
    assert warp.jacobian_determinant(beyond_a_corner)[0] == 1.0


def test_refinement_carries_any_trailing_axes() -> None:
    control = np.random.default_rng(6).normal(size=(5, 7, 2))
    fine = refine(control)
    for axis in range(2):
        np.testing.assert_array_equal(refine(control[..., axis]), fine[..., axis])
    assert refine(np.zeros((4, 6, 3, 2))).shape == (5, 9, 3, 2)


def test_one_level_is_the_ba_approximation() -> None:
    rng = np.random.default_rng(5)
    source = rng.uniform(0, 100, (150, 2))
    target = source + rng.normal(0, 3.0, (150, 2))
    warp = fit_mffd(source, target, max_levels=1, min_spacing=0.0)
    assert warp.levels == 1
    j, i, weights = stencils(warp, source)
    w2 = weights.reshape(-1, 16) ** 2
    values = target - source
    rows = (j[:, None, None] + np.arange(4)[None, :, None]) * (warp.cells[0] + 3)
    flat = (rows + i[:, None, None] + np.arange(4)[None, None, :]).reshape(-1, 16).ravel()
    size = warp.control.shape[0] * warp.control.shape[1]
    denominator = np.bincount(flat, w2.ravel(), minlength=size)
    expected = np.zeros((size, 2))
    for axis in range(2):
        share = (w2 * weights.reshape(-1, 16) * (values[:, axis] / w2.sum(axis=1))[:, None])
        numerator = np.bincount(flat, share.ravel(), minlength=size)
        expected[:, axis] = np.divide(numerator, denominator, out=np.zeros(size),
                                      where=denominator > 0)
    np.testing.assert_allclose(warp.control.reshape(-1, 2), expected, atol=1e-12)


coordinates = st.floats(-200.0, 200.0, allow_nan=False, allow_infinity=False)


@st.composite
def curve_batches(draw: st.DrawFn) -> list[np.ndarray]:
    batch = []
    for _ in range(draw(st.integers(0, 4))):
        count = 3 * draw(st.integers(0, 4)) + 1
        points = np.array([[draw(coordinates), draw(coordinates)] for _ in range(count)])
        if draw(st.booleans()) and count > 1:
            points[1:] = points[0]  # all control points coincident
        batch.append(points)
    return batch


@settings(max_examples=30, deadline=None)
@given(curve_batches(), st.integers(0, 2**32 - 1))
def test_refitting_under_a_warp_matches_the_batched_refit(batch: list[np.ndarray],
                                                          seed: int) -> None:
    rng = np.random.default_rng(seed)
    source = rng.uniform(-200, 200, (80, 2))
    warp = fit_mffd(source, source + rng.normal(0, 15.0, (80, 2)))
    compiled = transform_curves(batch, warp)
    batched = transform_curves(batch, lambda points: warp(points))
    assert len(compiled) == len(batched)
    for mine, theirs in zip(compiled, batched, strict=True):
        assert mine.shape == theirs.shape
        np.testing.assert_allclose(mine, theirs, atol=1e-9)


@pytest.mark.parametrize("source, target, bounds", [
    (np.zeros((0, 2)), np.zeros((0, 2)), (5.0, 5.0, 5.0, 5.0)),
    (np.full((7, 2), 3.0), np.full((7, 2), 4.0), None),
    (np.full((7, 2), 3.0), np.full((7, 2), 3.0), (3.0, 3.0, 3.0, 3.0)),
    (np.array([[1.0, 2.0]]), np.array([[1.0, 2.0]]), None),
])
def test_degenerate_point_sets_give_a_finite_one_to_one_warp(
        source: np.ndarray, target: np.ndarray,
        bounds: tuple[float, float, float, float] | None) -> None:
    warp = fit_mffd(source, target, bounds=bounds)
    assert warp.spacing > 0.0
    assert np.all(np.isfinite(warp.control))
    assert warp.is_one_to_one()
    moved = warp(np.concatenate((source, [[0.0, 0.0], [1e6, -1e6]])))
    assert np.all(np.isfinite(moved))


def test_nan_points_map_to_nan() -> None:
    warp = random_warp(8)
    moved = warp(np.array([[np.nan, 0.0], [0.0, 0.0]]))
    assert np.all(np.isnan(moved[0])) and np.all(np.isfinite(moved[1]))
