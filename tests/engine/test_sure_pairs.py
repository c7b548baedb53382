"""The sure pairs the warp is refitted on: mutual nearest curves, one edge per curve."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from dilight_review.engine import art_matching


def mutual_nearest_reference(rows: np.ndarray, columns: np.ndarray, distances: np.ndarray,
                             shape: tuple[int, int]) -> np.ndarray:
    """The rule written out with numpy: edges at the minimum of both their row and their
    column; on ties the first such edge of a row, then the first of those in a column."""
    best_row = np.full(shape[0], np.inf)
    np.minimum.at(best_row, rows, distances)
    best_column = np.full(shape[1], np.inf)
    np.minimum.at(best_column, columns, distances)
    chosen = np.flatnonzero((distances <= best_row[rows]) & (distances <= best_column[columns]))
    _, first_row = np.unique(rows[chosen], return_index=True)
    chosen = chosen[first_row]
    _, first_column = np.unique(columns[chosen], return_index=True)
    chosen = chosen[first_column]
    return chosen[np.argsort(rows[chosen], kind="stable")]


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 12), st.integers(1, 12), st.integers(0, 2**32 - 1), st.booleans())
def test_mutual_nearest_keeps_one_edge_per_curve_even_on_ties(count_a: int, count_b: int,
                                                              seed: int, shuffled: bool,
                                                              ) -> None:
    rng = np.random.default_rng(seed)
    present = rng.random((count_a, count_b)) < 0.7
    rows, columns = (axis.astype(np.intp) for axis in np.nonzero(present))
    if shuffled:
        order = rng.permutation(rows.shape[0])
        rows, columns = rows[order], columns[order]
    distances = rng.integers(0, 4, size=rows.shape[0]).astype(float)  # many ties
    found = art_matching.mutual_nearest(rows, columns, distances, (count_a, count_b))
    expected = mutual_nearest_reference(rows, columns, distances, (count_a, count_b))
    np.testing.assert_array_equal(found, expected)
    assert len(set(rows[found].tolist())) == len(found)
    assert len(set(columns[found].tolist())) == len(found)
