"""The compiled guideline search (``match_guides``) against the numpy reference of the same
steps (``reference_guides``), within :data:`TOLERANCE`: random guideline sets (1–3 and up to
20 curves per side, unequal counts, one-point and zero-length curves, trial rotations and
single-pair hypotheses winning), layers beyond the search limit (with and without the final
matching on every curve) and curves whose samples exceed one distance table. The compiled
loops add sums in order where numpy adds pairwise; the pairs found are the same and every
distance and parameter agrees to the tolerance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from random_strokes import random_curve
from reference_guides import best_placements, longest_first, pair_hypotheses, search_in_python

from dilight_review.engine import similarity
from dilight_review.engine.curves import Curves
from dilight_review.engine.kernels import guides as guide_kernels
from dilight_review.engine.similarity import GuideMatching, match_guides
from dilight_review.engine.types import Similarity

#: Largest difference allowed between the two searches (canvas units, radians).
TOLERANCE = 1e-6


def random_guides(seed: int, low: int, high: int,
                  ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Key i's guidelines (``low``–``high`` curves) and key j's: i's moved by a random
    similarity (any angle), with noise, some reversed, a curve dropped or added now and
    then; some degenerate curves on either side."""
    rng = np.random.default_rng(seed)
    count = int(rng.integers(low, high + 1))
    kinds = rng.choice(["any", "any", "any", "any", "point", "still"], count)
    centres = rng.uniform(0.0, 200.0, (count, 2))
    guides_a = [random_curve(rng, centres[k], str(kinds[k])) for k in range(count)]
    angle, scale = rng.uniform(-math.pi, math.pi), rng.uniform(0.7, 1.4)
    rotation = scale * np.array([[math.cos(angle), -math.sin(angle)],
                                 [math.sin(angle), math.cos(angle)]])
    shift = rng.uniform(-50.0, 50.0, 2)
    guides_b = []
    for points in guides_a:
        moved = points @ rotation.T + shift + rng.normal(0.0, 1.0, points.shape)
        guides_b.append(moved[::-1].copy() if rng.random() < 0.3 else moved)
    if len(guides_b) > 1 and rng.random() < 0.3:
        guides_b.pop(int(rng.integers(len(guides_b))))
    if rng.random() < 0.3:
        guides_b.append(random_curve(rng, rng.uniform(-300.0, 300.0, 2)))
    order = rng.permutation(len(guides_b))
    return guides_a, [guides_b[k] for k in order]


def degenerate(points: np.ndarray) -> bool:
    """Whether a curve has no extent (one point, or all its control points at one place): it
    reads the same both ways, so its orientation is a tie."""
    return bool(np.ptp(points, axis=0).max() < TOLERANCE)


def assert_same_matching(compiled: GuideMatching | None, python: GuideMatching,
                         guides_a: list[np.ndarray] | None = None,
                         guides_b: list[np.ndarray] | None = None) -> None:
    """The same pairs and curves searched; A and the distances within :data:`TOLERANCE`;
    the same orientations, except for a pair with a curve that reads the same both ways
    (when the guidelines are given). Which start won (``rotation_trial``) is not compared:
    starts that converge to the same A tie on totals equal to rounding."""
    assert compiled is not None
    assert compiled.pairs == python.pairs
    mine, theirs = compiled.similarity, python.similarity
    assert math.isclose(mine.scale, theirs.scale, rel_tol=TOLERANCE)
    assert abs(math.remainder(mine.angle - theirs.angle, 2 * math.pi)) <= TOLERANCE
    assert abs(mine.tx - theirs.tx) <= TOLERANCE and abs(mine.ty - theirs.ty) <= TOLERANCE
    for name in ("search_a", "search_b"):
        ours, expected = getattr(compiled, name), getattr(python, name)
        assert ours.dtype == expected.dtype and ours.shape == expected.shape, name
        assert np.array_equal(ours, expected), name
    assert compiled.reversed.shape == python.reversed.shape
    for k, (a, b) in enumerate(python.pairs):
        if compiled.reversed[k] != python.reversed[k]:
            assert guides_a is not None and guides_b is not None, f"orientation of pair {k}"
            assert degenerate(guides_a[a]) or degenerate(guides_b[b]), f"orientation of {k}"
    for name in ("distances", "distance_matrix"):
        ours, expected = getattr(compiled, name), getattr(python, name)
        assert ours.shape == expected.shape, name
        np.testing.assert_allclose(ours, expected, rtol=TOLERANCE, atol=TOLERANCE,
                                   err_msg=name)


def both_searches(guides_a: list[np.ndarray], guides_b: list[np.ndarray],
                  step_deg: float = similarity.DEFAULT_ROTATION_STEP_DEG,
                  limit: int = similarity.MAX_SEARCH_CURVES, match_all: bool = True,
                  ) -> tuple[GuideMatching, GuideMatching, list[np.ndarray], list[np.ndarray]]:
    """The compiled search and the reference of the same guidelines, and the guidelines."""
    return (match_guides(guides_a, guides_b, rotation_step_deg=step_deg, search_limit=limit,
                         match_all=match_all),
            search_in_python(guides_a, guides_b, step_deg, limit, match_all),
            guides_a, guides_b)


@pytest.mark.parametrize("seed", range(60))
def test_few_guides_match_the_python_search(seed: int) -> None:
    guides_a, guides_b = random_guides(seed, 1, 3)
    assert_same_matching(*both_searches(guides_a, guides_b))


@pytest.mark.parametrize("seed", range(30))
def test_layers_of_guides_match_the_python_search(seed: int) -> None:
    guides_a, guides_b = random_guides(1000 + seed, 4, 20)
    assert_same_matching(*both_searches(guides_a, guides_b))


@pytest.mark.parametrize("step_deg", [360.0, 100.0, 30.0, 7.5])
def test_other_rotation_steps_match_the_python_search(step_deg: float) -> None:
    for seed in range(5):
        guides_a, guides_b = random_guides(2000 + seed, 2, 8)
        assert_same_matching(*both_searches(guides_a, guides_b, step_deg))


def test_single_pair_hypotheses_win_as_in_python() -> None:
    won_by_pairs = 0
    for seed in range(40):
        guides_a, guides_b = random_guides(3000 + seed, 3, 6)
        # a long stroke far away in key j only throws the normalisation off
        far = np.array([[900.0, 900.0], [1400.0, 900.0], [1900.0, 1500.0], [2400.0, 900.0]])
        compiled, python, _, _ = both_searches(guides_a, [*guides_b, far])
        assert_same_matching(compiled, python, guides_a, [*guides_b, far])
        won_by_pairs += math.isnan(python.rotation_trial)
    assert won_by_pairs > 0


def test_degenerate_guides_match_the_python_search() -> None:
    rng = np.random.default_rng(11)
    point = np.array([[5.0, 7.0]])
    still = np.repeat(np.array([[3.0, -2.0]]), 4, axis=0)
    stroke = random_curve(rng, np.array([10.0, 10.0]))
    for guides_a, guides_b in (([point], [point.copy()]), ([point], [still]),
                               ([still], [still + 1.0]), ([point, still], [stroke]),
                               ([stroke], [point, still]), ([point, point], [point, point])):
        assert_same_matching(*both_searches(guides_a, guides_b))


def test_control_points_that_are_not_finite_are_refused() -> None:
    guides_a, guides_b = random_guides(5, 3, 3)
    not_finite = [guides_a[0].copy(), *guides_a[1:]]
    not_finite[0][0, 0] = math.nan
    with pytest.raises(ValueError, match="finite"):
        match_guides(not_finite, guides_b)


@pytest.mark.parametrize("match_all", [True, False])
@pytest.mark.parametrize("seed", range(8))
def test_layers_beyond_the_search_limit_match_the_reference(seed: int,
                                                            match_all: bool) -> None:
    guides_a, guides_b = random_guides(21 + seed, 6, 12)
    found, expected, _, _ = both_searches(guides_a, guides_b, limit=4, match_all=match_all)
    assert_same_matching(found, expected, guides_a, guides_b)
    searched = len(found.search_a), len(found.search_b)
    assert searched == ((len(guides_a), len(guides_b)) if match_all
                        else (min(4, len(guides_a)), min(4, len(guides_b))))


def test_curves_beyond_one_distance_table_match_the_reference() -> None:
    """Curves of many segments whose samples at every count would not fit one table: the
    search samples them level by level and finds what the reference finds."""
    rng = np.random.default_rng(77)
    guides_a = []
    for segments in [*rng.choice(np.arange(150, 400), 30, replace=False).tolist(), 1, 2]:
        steps = rng.normal(0.0, 3.0, (3 * segments, 2)).cumsum(axis=0)
        guides_a.append(np.vstack(([0.0, 0.0], steps)) + rng.uniform(0.0, 300.0, 2))
    move = Similarity(1.1, 0.4, 20.0, -10.0)
    guides_b = [move.apply(points) for points in guides_a[::-1]]
    counts = [(len(points) - 1) // 3 for points in guides_a + guides_b]
    levels = len({max(count, 1) for count in counts})
    assert (similarity.SAMPLES_PER_SEGMENT * len(counts) * levels * max(counts)
            > similarity.MIXED_TABLE_ELEMENTS)
    found, expected, _, _ = both_searches(guides_a, guides_b)
    assert_same_matching(found, expected)
    assert found.pairs == tuple((k, len(guides_a) - 1 - k) for k in range(len(guides_a)))


@pytest.mark.parametrize("seed", range(20))
def test_pair_hypotheses_are_the_numpy_ones(seed: int) -> None:
    guides_a, guides_b = random_guides(4000 + seed, 1, 9)
    sampler_a, sampler_b = Curves(guides_a), Curves(guides_b)
    za = sampler_a.complex_samples(similarity.HYPOTHESIS_SAMPLES)[
        longest_first(sampler_a, similarity.SCORING_CURVES)]
    zb = sampler_b.complex_samples(similarity.HYPOTHESIS_SAMPLES)[
        longest_first(sampler_b, similarity.SCORING_CURVES)]
    factors, shifts = guide_kernels.pair_hypotheses(
        za, zb, similarity.HYPOTHESIS_CURVES, similarity.DEGENERATE_SPREAD,
        similarity.MIN_SCALE)
    # numpy's steps of the reference's pair_hypotheses
    proposers_a = za[:similarity.HYPOTHESIS_CURVES]
    proposers_b = zb[:similarity.HYPOTHESIS_CURVES]
    sources = np.repeat(proposers_a, 2 * proposers_b.shape[0], axis=0)
    targets = np.tile(np.concatenate((proposers_b, proposers_b[:, ::-1])),
                      (proposers_a.shape[0], 1))
    centred_x = sources - sources.mean(axis=1, keepdims=True)
    centred_y = targets - targets.mean(axis=1, keepdims=True)
    spread = (np.abs(centred_x) ** 2).sum(axis=1)
    usable = spread > similarity.DEGENERATE_SPREAD * np.maximum(
        1.0, np.abs(sources.mean(axis=1)) ** 2)
    expected = (np.conj(centred_x) * centred_y).sum(axis=1)[usable] / spread[usable]
    expected = np.where(np.abs(expected) < similarity.MIN_SCALE, similarity.MIN_SCALE,
                        expected)
    expected_shifts = (targets.mean(axis=1)[usable]
                       - expected * sources.mean(axis=1)[usable])
    np.testing.assert_allclose(factors, expected, rtol=TOLERANCE, atol=TOLERANCE)
    np.testing.assert_allclose(shifts, expected_shifts, rtol=TOLERANCE, atol=TOLERANCE)
    best = best_placements(za, zb, factors, shifts, similarity.REFINED_TRIALS)
    found = [Similarity(float(abs(factors[k])), math.atan2(factors[k].imag, factors[k].real),
                        float(shifts[k].real), float(shifts[k].imag)) for k in best]
    ranked = pair_hypotheses(sampler_a, sampler_b)
    assert len(found) == len(ranked)
    for mine, theirs in zip(found, ranked, strict=True):
        np.testing.assert_allclose([mine.scale, mine.angle, mine.tx, mine.ty],
                                   [theirs.scale, theirs.angle, theirs.tx, theirs.ty],
                                   rtol=TOLERANCE, atol=TOLERANCE)
