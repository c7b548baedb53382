"""Big layers (above ``DENSE_LIMIT`` curves, the sparse path): strokes far beyond the
guidelines still find their partners, and the coarse field of the drawing's displacement
finds a moved drawing."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.scenes import generate_scene
from dilight_review.engine.alignment import FIELD_CELLS_PER_BLOCK, coarse_field
from dilight_review.engine.correspond import prepare_layer, solve_layer
from dilight_review.engine.prepared import DENSE_LIMIT


def _recall_and_precision(curves: int, guides: int, warp: float, seed: int,
                          ) -> tuple[float, float]:
    scene, truth = generate_scene(1, guides, curves, 2, 2, warp=warp, seed=seed)
    prepared = prepare_layer(scene, "part0", 0, 1)
    assert prepared.candidates is not None  # the sparse path
    found = {(match.a, match.b) for match in solve_layer(prepared).matches}
    expected = truth.for_pair("part0", 0, 1)
    return len(found & expected) / len(expected), len(found & expected) / max(len(found), 1)


def test_a_big_layer_bent_beyond_its_few_guidelines_is_matched() -> None:
    # four guidelines for 500 strokes bent twice as much as the benchmark's: much of the art
    # lies where M fitted on the guidelines only extrapolates (0.92 of the true pairs were
    # found when the rounds started from that M)
    recall, precision = _recall_and_precision(DENSE_LIMIT + 300, 4, 0.2, 5)
    assert recall >= 0.98
    assert precision >= 0.98


@settings(max_examples=8, deadline=None)
@given(shift_x=st.floats(-0.9, 0.9), shift_y=st.floats(-0.9, 0.9),
       seed=st.integers(0, 2**16))
def test_the_coarse_field_finds_a_moved_drawing(shift_x: float, shift_y: float,
                                                seed: int) -> None:
    rng = np.random.default_rng(seed)
    block = 100.0
    # random strokes over 6 × 6 blocks, as dense sample points
    starts = rng.uniform(0.0, 6 * block, (300, 1, 2))
    turns = rng.normal(0.0, 6.0, (300, 12, 2)).cumsum(axis=1)
    points_a = (starts + turns).reshape(-1, 2)
    shift = np.array([shift_x, shift_y]) * block
    displacement, measured, _ = coarse_field(points_a, points_a + shift, block)
    assert measured.mean() > 0.9
    cell = block / FIELD_CELLS_PER_BLOCK
    assert np.all(np.abs(displacement[measured] - shift) <= 1.5 * cell)
