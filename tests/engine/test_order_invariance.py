"""Strokes are paired by shape: the order they were drawn in changes nothing.

A redrawn figure (``benchmarks.redrawn``: every drawing redrawn with new ids, one layer, no
guidelines) hopping with squash and stretch is corresponded with its strokes listed in any
order: the matches (as ids), the layer's motion and the automatic threshold are the same.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.redrawn import MOTIONS, Redraw, write_sequence
from dilight_review.engine.correspond import correspond_pair
from dilight_review.engine.types import LayerCorrespondence
from dilight_review.scene.io import load_scene
from dilight_review.scene.model import Scene
from dilight_review.scene.project import Project

HOP = list(MOTIONS).index("hop")


@pytest.fixture(scope="module")
def hop(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    """Drawings 2 and 4 of a redrawn hop (the figure stretched 1.4× up, arms turning)."""
    folder = write_sequence(tmp_path_factory.mktemp("hop"), HOP, 8, Redraw(ids=True), seed=0)
    drawings = sorted(Path(folder).glob("*.svg"))
    return load_scene([drawings[1], drawings[3]])


def reordered(scene: Scene, seed: int) -> Scene:
    """The scene with every layer's curves of every key listed in a random order."""
    rng = np.random.default_rng(seed)
    keys = []
    for key in scene.keys:
        layers = {path: replace(content, curves=tuple(
                      content.curves[k] for k in rng.permutation(len(content.curves))))
                  for path, content in key.layers.items()}
        keys.append(replace(key, layers=layers))
    return replace(scene, keys=tuple(keys))


def figure_layer(scene: Scene) -> LayerCorrespondence:
    return correspond_pair(scene, 0, 1, Project()).layers["figure"]


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=8, deadline=None)
def test_the_drawing_order_of_strokes_changes_no_match(hop: Scene, seed: int) -> None:
    drawn = figure_layer(hop)
    shuffled = figure_layer(reordered(hop, seed))
    assert {(m.a, m.b) for m in shuffled.matches} == {(m.a, m.b) for m in drawn.matches}
    assert shuffled.threshold == pytest.approx(drawn.threshold, abs=1e-6)
    moved, first = shuffled.similarity, drawn.similarity
    assert moved.scale == pytest.approx(first.scale, abs=1e-6)
    assert moved.angle == pytest.approx(first.angle, abs=1e-6)
    assert np.hypot(moved.tx - first.tx, moved.ty - first.ty) < 0.05
