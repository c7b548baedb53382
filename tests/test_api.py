"""The public Python API that pipelines use: load, correspond, inbetween, export."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import dilight_review as dl

ARM = sorted((Path(__file__).resolve().parents[1] / "dilight_review" / "samples"
              / "limb-swing").glob("*.svg"))


def test_a_pipeline_gets_every_frame_with_key_frames_exact(tmp_path: Path) -> None:
    shot = dl.load(ARM)
    pairs = dl.correspond(shot.scene, shot.project)
    frames = dl.inbetween(shot.scene, shot.project, pairs)
    assert [frame.number for frame in frames] == list(range(1, 26))
    first = shot.scene.keys[0]
    strokes = {d.source_a: d for d in frames[0].drawables if d.kind == "stroke" and not d.guide}
    for layer in shot.scene.layers:
        for curve in first.layer(layer.path).curves:
            if curve.stroke is not None:
                np.testing.assert_allclose(strokes[curve.id].paths[0], curve.points, atol=1e-9)
    middle = frames[6]
    assert all(d.source_a is not None or d.source_b is not None for d in middle.drawables)

    result = dl.export_shot(shot.scene, shot.project, str(tmp_path / "arm.####.svg"),
                       frames=(1, 7))
    assert result.ok and sorted(result.written) == [1, 7]
    assert (tmp_path / "arm.0007.svg").read_text().count("data-dilight-from") > 10


def test_a_threshold_set_for_one_span_changes_that_span_only() -> None:
    """A project's per-span threshold (set in the reviewer) is what ``correspond`` uses for
    that key pair; the other pairs keep the layer's own."""
    import dataclasses

    shot = dl.load(ARM)
    before = dl.correspond(shot.scene, shot.project)
    layer = next(path for path, found in before[0].layers.items() if found.matches)
    first, second = shot.scene.keys[0].frame, shot.scene.keys[1].frame
    strict = dataclasses.replace(shot.project,
                                 pair_thresholds={(layer, first, second): 1e-6})
    after = dl.correspond(shot.scene, strict)
    assert after[0].layers[layer].matches == ()
    assert after[1].layers[layer].matches == before[1].layers[layer].matches
