"""The MFFD warp: it carries its points where asked, stays one-to-one, pickles, and is fast
to evaluate; also on the warps the bundled samples produce."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dilight_review.engine.mffd import MFFDWarp, fit_mffd, refine

SAMPLES = Path(__file__).resolve().parents[2] / "dilight_review" / "samples"

#: What "reproduces its point pairs" means here: every point lands within this fraction of
#: the drawing's size of its target (0.1 % of a 400-unit drawing is 0.4 units).
REPRODUCTION_TOLERANCE = 0.001


def smooth_warp(points: np.ndarray) -> np.ndarray:
    """A bending that a drawing could undergo (no fold: its gradient stays below 0.3)."""
    x, y = points[:, 0], points[:, 1]
    return points + np.stack((18.0 * np.sin(y / 90.0), 14.0 * np.cos(x / 110.0)), axis=-1)


def strokes(count: int, seed: int) -> np.ndarray:
    """Points along ``count`` wavy strokes over a 400 × 400 drawing."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, 120)
    result = []
    for _ in range(count):
        start, end = rng.uniform(0, 400, 2), rng.uniform(0, 400, 2)
        bend = rng.normal(0, 40, 2)
        result.append(start + np.outer(t, end - start) + np.outer(np.sin(np.pi * t), bend))
    return np.concatenate(result)


def test_refinement_keeps_the_function() -> None:
    rng = np.random.default_rng(0)
    control = rng.normal(size=(6, 9, 2))
    coarse = MFFDWarp((10.0, -5.0), 7.0, control)
    fine = MFFDWarp((10.0, -5.0), 3.5, refine(control))
    points = rng.uniform([10.0, -5.0], [10.0 + 6 * 7.0, -5.0 + 3 * 7.0], (500, 2))
    np.testing.assert_allclose(fine(points), coarse(points), atol=1e-12)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_warp_reproduces_its_point_pairs_and_stays_one_to_one(seed: int) -> None:
    source = strokes(8, seed)
    warp = fit_mffd(source, smooth_warp(source))
    error = np.linalg.norm(warp(source) - smooth_warp(source), axis=1)
    assert error.max() < REPRODUCTION_TOLERANCE * 400.0
    assert warp.residual == pytest.approx(error.max())
    grid = warp.check_grid(per_cell=4)
    assert warp.jacobian_determinant(grid).min() > 0.0


def test_between_the_strokes_the_warp_follows_the_smooth_field() -> None:
    source = strokes(12, 3)
    warp = fit_mffd(source, smooth_warp(source))
    probe = np.random.default_rng(4).uniform(60, 340, (2000, 2))
    assert np.median(np.linalg.norm(warp(probe) - smooth_warp(probe), axis=1)) < 3.0


def test_matching_points_give_the_identity() -> None:
    source = strokes(3, 1)
    warp = fit_mffd(source, source)
    np.testing.assert_allclose(warp(source), source, atol=1e-12)
    assert warp.levels == 0


def test_contradictory_pairs_are_damped_rather_than_folded() -> None:
    rng = np.random.default_rng(2)
    source = rng.uniform(0, 100, (300, 2))
    target = source[::-1].copy()  # every point swaps with another: no one-to-one map does it
    warp = fit_mffd(source, target)
    assert warp.jacobian_determinant(warp.check_grid(per_cell=6)).min() > 0.0
    assert np.all(np.isfinite(warp(source)))


def test_points_outside_the_lattice_move_continuously() -> None:
    source = strokes(4, 5)
    warp = fit_mffd(source, smooth_warp(source))
    _, y0, x1, y1 = warp.bounds
    inside = np.array([[x1 - 1e-9, (y0 + y1) / 2]])
    outside = np.array([[x1 + 1e-9, (y0 + y1) / 2], [x1 + 1e4, (y0 + y1) / 2]])
    moved = warp(np.concatenate((inside, outside)))
    assert np.all(np.isfinite(moved))
    assert np.allclose(moved[0] - inside[0], moved[1] - outside[0], atol=1e-6)


def test_the_warp_pickles_and_evaluates_many_points_at_once() -> None:
    source = strokes(5, 6)
    warp = fit_mffd(source, smooth_warp(source))
    again = pickle.loads(pickle.dumps(warp))
    points = np.random.default_rng(7).uniform(-50, 450, (50_000, 2))
    np.testing.assert_array_equal(again(points), warp(points))
    assert warp(points).shape == (50_000, 2)
    assert warp(np.zeros((0, 2))).shape == (0, 2)


def test_no_points_give_the_identity() -> None:
    warp = fit_mffd(np.zeros((0, 2)), np.zeros((0, 2)))
    points = np.array([[1.0, 2.0], [-300.0, 5.0]])
    np.testing.assert_array_equal(warp(points), points)


def test_a_single_point_moves_its_neighbourhood() -> None:
    warp = fit_mffd([[10.0, 10.0]], [[13.0, 6.0]])
    assert np.allclose(warp(np.array([[10.0, 10.0]])), [[13.0, 6.0]], atol=1e-6)
    assert warp.is_one_to_one()


def sample_scenes() -> list[list[Path]]:
    if not SAMPLES.is_dir():
        return []
    return [sorted(folder.glob("*.svg")) for folder in sorted(SAMPLES.iterdir())
            if folder.is_dir() and any(folder.glob("*.svg"))]


@pytest.mark.skipif(not sample_scenes(), reason="no bundled SVG scenes")
@pytest.mark.parametrize("paths", sample_scenes(), ids=lambda paths: paths[0].parent.name)
def test_the_samples_warps_are_one_to_one(paths: list[Path]) -> None:
    io = pytest.importorskip("dilight_review.scene.io",
                             reason="the SVG importer is not there yet")
    from dilight_review.engine.correspond import correspond_pair
    from dilight_review.scene.project import Project

    scene = io.load_scene(paths)
    checked = 0
    for key_i, key_j in scene.pairs:
        for layer, result in correspond_pair(scene, key_i, key_j, Project()).layers.items():
            warp = result.warp
            if warp is None:
                continue
            assert isinstance(warp, MFFDWarp)
            determinant = warp.jacobian_determinant(warp.check_grid(per_cell=4))
            assert determinant.min() > 0.0, f"{layer} {key_i}->{key_j} folds"
            assert math.isfinite(warp.residual)
            checked += 1
    assert checked > 0
