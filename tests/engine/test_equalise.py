"""Segment equalisation: equal segment counts, exact tracing, corners matched, degenerate input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from dilight_review.engine.bezier import evaluate, line_to_cubic, parameter_breaks
from dilight_review.engine.equalise import (
    align_loops,
    close_loop,
    cut_between,
    equalise,
    equalise_many,
    restart_loop,
)


def polyline(points: list[tuple[float, float]]) -> np.ndarray:
    """A piecewise cubic made of straight segments through ``points``."""
    parts = [np.asarray(points[0], dtype=float)[None]]
    for start, end in itertools.pairwise(points):
        parts.append(line_to_cubic(start, end)[1:])
    return np.concatenate(parts)


def dense(points: np.ndarray, count: int = 400) -> np.ndarray:
    """Points densely along the curve, segment by segment (independent of arc length)."""
    segments = (points.shape[0] - 1) // 3
    if segments == 0:
        return points.copy()
    t = np.linspace(0.0, 1.0, count)
    u = t[:, None]
    out = []
    for k in range(segments):
        p0, p1, p2, p3 = points[3 * k:3 * k + 4]
        out.append((1 - u) ** 3 * p0 + 3 * (1 - u) ** 2 * u * p1 + 3 * (1 - u) * u * u * p2
                   + u ** 3 * p3)
    return np.concatenate(out)


def one_sided_distance(first: np.ndarray, second: np.ndarray) -> float:
    """Largest distance from a point of ``first`` to the nearest point of ``second``."""
    return float(cKDTree(second).query(first)[0].max())


def traces(result: np.ndarray, original: np.ndarray) -> bool:
    """True when ``result`` draws the same shape as ``original``, both ways.

    Each side is sampled coarsely and compared against a dense sampling of the other; the
    tolerance is what the dense spacing allows (a cubic moves at most 3·(its control span)
    per unit of parameter).
    """
    fine = 20_001
    span = max(float(np.ptp(result, axis=0).max()), float(np.ptp(original, axis=0).max()))
    tolerance = 2.0 * 3.0 * span / (fine - 1) + 1e-9
    return (one_sided_distance(dense(result, 40), dense(original, fine)) <= tolerance
            and one_sided_distance(dense(original, 40), dense(result, fine)) <= tolerance)


coordinates = st.floats(-500.0, 500.0, allow_nan=False, allow_infinity=False)


@st.composite
def cubic_curves(draw: st.DrawFn, max_segments: int = 6) -> np.ndarray:
    segments = draw(st.integers(1, max_segments))
    values = draw(st.lists(st.tuples(coordinates, coordinates),
                           min_size=3 * segments + 1, max_size=3 * segments + 1))
    return np.array(values, dtype=float)


def test_identical_curves_keep_their_segments() -> None:
    square = polyline([(0, 0), (10, 0), (10, 10), (0, 10)])
    a, b = equalise(square, square * 2.0)
    assert np.array_equal(a, square)
    assert np.array_equal(b, square * 2.0)


def test_corners_line_up() -> None:
    # An L whose corner sits at 3/4 of its length and one whose corner sits at 1/2.
    first = polyline([(0, 0), (3, 0), (3, 1)])
    second = polyline([(0, 0), (1, 0), (2, 0), (2, 2)])
    a, b = equalise(first, second)
    assert a.shape == b.shape
    corner_a = np.flatnonzero(np.all(np.isclose(a, [3.0, 0.0]), axis=1))
    corner_b = np.flatnonzero(np.all(np.isclose(b, [2.0, 0.0]), axis=1))
    assert corner_a.size == 1 and corner_b.size == 1
    assert corner_a[0] == corner_b[0] and corner_a[0] % 3 == 0


@given(cubic_curves(), cubic_curves())
@settings(max_examples=60, deadline=None)
def test_equal_segment_counts_and_exact_tracing(first: np.ndarray, second: np.ndarray) -> None:
    a, b = equalise(first, second)
    assert a.shape == b.shape
    assert (a.shape[0] - 1) % 3 == 0
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    assert np.array_equal(a[0], first[0]) and np.array_equal(a[-1], first[-1])
    assert np.array_equal(b[0], second[0]) and np.array_equal(b[-1], second[-1])
    # every original segment end survives as a segment end
    ends_a = a[::3]
    for end in first[::3]:
        assert np.min(np.linalg.norm(ends_a - end, axis=1)) == 0.0
    ends_b = b[::3]
    for end in second[::3]:
        assert np.min(np.linalg.norm(ends_b - end, axis=1)) == 0.0
    assert traces(a, first)
    assert traces(b, second)


def test_many_equals_one_by_one() -> None:
    rng = np.random.default_rng(3)
    curves = [np.cumsum(rng.normal(size=(3 * int(rng.integers(1, 9)) + 1, 2)), axis=0)
              for _ in range(24)]
    pairs = [(curves[2 * k], curves[2 * k + 1]) for k in range(12)]
    together = equalise_many(pairs)
    for (first, second), result in zip(pairs, together, strict=True):
        alone_a, alone_b = equalise(first, second)
        assert np.array_equal(result.a, alone_a)
        assert np.array_equal(result.b, alone_b)


def test_many_with_several_warps_equals_one_by_one_with_each_pair_s_warp() -> None:
    rng = np.random.default_rng(11)
    curves = [np.cumsum(rng.normal(size=(3 * int(rng.integers(1, 7)) + 1, 2)), axis=0)
              for _ in range(20)]
    pairs = [(curves[2 * k], curves[2 * k + 1]) for k in range(10)]

    def bend(points: np.ndarray) -> np.ndarray:
        return points + 0.3 * np.sin(points[:, ::-1])

    def slide(points: np.ndarray) -> np.ndarray:
        return points * 1.2 + 0.5

    def broken(points: np.ndarray) -> np.ndarray:
        return np.where(points > 0.0, np.inf, points)

    def wrong_shape(points: np.ndarray) -> np.ndarray:
        return points[:-1]

    warps = [bend, None, slide, bend, broken, wrong_shape, slide, None, bend, broken]
    together = equalise_many(pairs, warps=warps)
    for (first, second), warp, result in zip(pairs, warps, together, strict=True):
        alone_a, alone_b = equalise(first, second, warp=warp)
        assert np.array_equal(result.a, alone_a)
        assert np.array_equal(result.b, alone_b)


def test_cut_between_is_exact_at_segment_ends() -> None:
    curve = np.array([[0, 0], [1, 2], [3, 2], [4, 0], [5, -2], [7, -2], [8, 0]], dtype=float)
    breaks = parameter_breaks(curve)
    middle = 0.5 * (breaks[0] + breaks[1])
    result = cut_between(curve, breaks, np.array([0.0, middle, breaks[1], breaks[1], 1.0]))
    assert result.shape == (13, 2)
    assert np.array_equal(result[6], curve[3])
    assert np.array_equal(result[6:10], np.repeat(curve[3:4], 4, axis=0))  # one-point piece
    assert np.array_equal(result[9:], curve[3:])
    assert np.allclose(result[3], evaluate(curve, [middle])[0])


def test_point_curve_grows_into_the_other() -> None:
    point = np.array([[5.0, 5.0]])
    curve = polyline([(0, 0), (10, 0), (10, 10)])
    a, b = equalise(point, curve)
    assert a.shape == b.shape == curve.shape
    assert np.all(a == 5.0)
    a, b = equalise(curve, point)
    assert np.array_equal(a, curve) and np.all(b == 5.0)
    a, b = equalise(point, point)
    assert a.shape == b.shape == (1, 2)


@pytest.mark.parametrize("first, second", [
    (np.zeros((4, 2)), polyline([(0, 0), (1, 1)])),                    # zero length
    (np.zeros((7, 2)), np.ones((4, 2))),                               # both zero length
    (np.array([[0, 0], [0, 0], [1, 1], [1, 1]], float),                 # coincident handles
     np.array([[2, 2], [2, 2], [2, 2], [3, 3], [3, 3], [3, 3], [3, 3]], float)),
    (polyline([(0, 0), (0, 0), (0, 0), (1, 0)]), polyline([(0, 0), (1, 0)])),  # empty segments
])
def test_degenerate_input_gives_no_nan(first: np.ndarray, second: np.ndarray) -> None:
    a, b = equalise(first, second)
    assert a.shape == b.shape
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    a, b = equalise(first, second, closed=True)
    assert a.shape == b.shape
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))


def test_hairpin_pairs_stay_finite() -> None:
    first = polyline([(0, 0), (10, 0), (0, 0.001)])
    second = polyline([(0, 0), (10, 0), (0, -0.001)])
    a, b = equalise(first, second)
    assert a.shape == b.shape and np.all(np.isfinite(a + b))


def test_close_loop_adds_a_closing_line_only_when_needed() -> None:
    open_square = polyline([(0, 0), (10, 0), (10, 10), (0, 10)])
    loop = close_loop(open_square)
    assert loop.shape[0] == open_square.shape[0] + 3
    assert np.array_equal(loop[0], loop[-1])
    assert np.array_equal(close_loop(loop), loop)


def test_restart_loop_keeps_the_shape() -> None:
    square = polyline([(0, 0), (10, 0), (10, 10), (0, 10), (0, 0)])
    restarted = restart_loop(square, 0.375)     # halfway along the second side
    assert np.allclose(restarted[0], [10.0, 5.0])
    assert np.array_equal(restarted[0], restarted[-1])
    assert traces(restarted, square)
    on_corner = restart_loop(square, 0.5)
    assert np.allclose(on_corner[0], [10.0, 10.0])
    assert on_corner.shape == square.shape


def test_closed_loops_line_up_whatever_their_starts() -> None:
    square = polyline([(0, 0), (10, 0), (10, 10), (0, 10), (0, 0)])
    # the same square, starting at another corner and running the other way
    other = polyline([(10, 10), (10, 0), (0, 0), (0, 10), (10, 10)]) + 1.0
    _loop_a, loop_b, flipped = align_loops(square, other)
    assert flipped
    assert np.allclose(loop_b[0], [1.0, 1.0])
    a, b = equalise(square, other, closed=True)
    assert a.shape == b.shape
    assert np.allclose(b - a, 1.0)          # corner to corner: a pure translation
    assert np.array_equal(a[0], a[-1]) and np.array_equal(b[0], b[-1])


def test_warp_only_steers_the_correspondence() -> None:
    first = polyline([(0, 0), (4, 0), (4, 4)])
    second = polyline([(0, 0), (2, 0), (4, 0), (4, 4)])

    def shift(points: np.ndarray) -> np.ndarray:
        return points + np.array([0.0, 0.0])

    plain = equalise(first, second)
    warped = equalise(first, second, warp=shift)
    assert np.array_equal(plain[0], warped[0]) and np.array_equal(plain[1], warped[1])

    def broken(points: np.ndarray) -> np.ndarray:
        return np.full_like(points, np.nan)

    a, _b = equalise(first, second, warp=broken)     # an unusable warp is ignored
    assert np.all(np.isfinite(a)) and traces(a, first)


def _stretch(before: float, after: float) -> float:
    """Stretching work as the module notes write it."""
    from dilight_review.engine import equalise as module

    blend = module.STRETCH_BLEND
    denominator = (1 - blend) * min(before, after) + blend * max(before, after)
    if denominator <= 1e-300:
        return 0.0
    return module.STRETCH_WEIGHT * abs(after - before) ** module.STRETCH_EXPONENT / denominator


def _bend(turn_a: float, turn_b: float) -> float:
    """Bending work as the module notes write it."""
    from dilight_review.engine import equalise as module

    change = abs(turn_b - turn_a)
    folds = change > np.pi
    change = 2 * np.pi - change if folds else change
    return (module.BEND_WEIGHT * change ** module.BEND_EXPONENT
            + (module.FOLD_PENALTY if folds else 0.0))


def _least_work(length_a: np.ndarray, length_b: np.ndarray, turn_a: np.ndarray,
                turn_b: np.ndarray) -> float:
    """The least work from ``(0, 0)`` to ``(m, n)`` by the plain cell-by-cell recurrence."""
    m, n = length_a.shape[0], length_b.shape[0]
    work = np.full((m + 1, n + 1), np.inf)
    for i in range(m + 1):
        for j in range(n + 1):
            best = 0.0 if i == 0 and j == 0 else np.inf
            if i > 0 and j > 0:
                best = min(best, work[i - 1, j - 1] + _stretch(length_a[i - 1], length_b[j - 1]))
            if i > 0:
                best = min(best, work[i - 1, j] + _stretch(length_a[i - 1], 0.0))
            if j > 0:
                best = min(best, work[i, j - 1] + _stretch(0.0, length_b[j - 1]))
            work[i, j] = best + _bend(turn_a[i], turn_b[j])
    return float(work[m, n])


@given(st.integers(1, 12), st.integers(1, 12), st.integers(0, 10_000))
@settings(max_examples=60, deadline=None)
def test_the_compiled_path_has_the_least_work(m: int, n: int, seed: int) -> None:
    """The kernel's running-minimum sweep finds a path of least work (checked against the
    plain recurrence), made of unit moves from (0, 0) to (m, n)."""
    from dilight_review.engine import equalise as module
    from dilight_review.engine.kernels.equalise import _least_work_path

    rng = np.random.default_rng(seed)
    length_a, length_b = rng.random(m) / m, rng.random(n) / n
    length_a[rng.random(m) < 0.2] = 0.0
    turn_a, turn_b = rng.uniform(-3.1, 3.1, m + 1), rng.uniform(-3.1, 3.1, n + 1)
    side = max(m, n) + 1
    path_i, path_j = np.empty(2 * side, np.intp), np.empty(2 * side, np.intp)
    count = _least_work_path(length_a, length_b, turn_a, turn_b, m, n,
                             np.empty((m + 1) * (n + 1), np.uint8),
                             np.empty((m + 1) * (n + 1), np.uint8), np.empty(side),
                             np.empty(side), np.empty(side), path_i, path_j,
                             module._WORK_CONSTANTS)
    nodes = list(zip(path_i[:count].tolist(), path_j[:count].tolist(), strict=True))
    assert nodes[0] == (0, 0) and nodes[-1] == (m, n)
    total = _bend(turn_a[0], turn_b[0])
    for (i0, j0), (i1, j1) in itertools.pairwise(nodes):
        assert (i1 - i0, j1 - j0) in ((1, 1), (1, 0), (0, 1))
        before = length_a[i0] if i1 > i0 else 0.0
        after = length_b[j0] if j1 > j0 else 0.0
        total += _stretch(before, after) + _bend(turn_a[i1], turn_b[j1])
    least = _least_work(length_a, length_b, turn_a, turn_b)
    assert total == pytest.approx(least, rel=1e-12, abs=1e-12)



@given(st.lists(cubic_curves(), min_size=1, max_size=4))
@settings(max_examples=60, deadline=None)
def test_stacked_breaks_are_each_curves_breaks(curves: list[np.ndarray]) -> None:
    from dilight_review.engine import equalise as module

    counts = [module.segment_count(curve) for curve in curves]
    samples = module._sample_many(curves, [5 * count for count in counts], counts)
    for c, curve in enumerate(curves):
        start = samples.break_offsets[c]
        assert np.array_equal(samples.breaks[start:start + counts[c] + 1],
                              parameter_breaks(curve))
        rows = slice(samples.starts[c], samples.starts[c] + samples.sizes[c])
        np.testing.assert_allclose(samples.xy[rows], evaluate(curve, samples.params[rows]),
                                   rtol=0, atol=1e-9)
