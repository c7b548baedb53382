"""A redrawn figure's parts stay with their own parts: no far-fetched growth group carries
an arm onto a leg (engine.motion.group_motions, engine.art_matching)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks.redrawn import (
    LAYER,
    MOTIONS,
    configuration,
    figure,
    posed_figure,
    redrawn,
    write_sequence,
)
from dilight_review.engine.correspond import correspond_pair
from dilight_review.scene.io import load_scene
from dilight_review.scene.project import Project

#: The ``wave`` and ``hop`` motions' places in the benchmark's sequences, and their
#: drawing count.
WAVE, HOP, DRAWINGS = 1, 2, 8


def part(name: str) -> str:
    """The figure's part a drawn stroke belongs to (``arm_l.fore.outer+arm_l.hand`` →
    ``arm_l``; a torso or head stroke is its own part)."""
    return name.split(".")[0]


def drawn_names(sequence: int, redraw_name: str, seed: int, drawing: int) -> dict[str, str]:
    """The model names of a benchmark drawing's strokes by their new ids: the drawing made
    again from the same random state without new ids (ids are drawn last)."""
    redraw = configuration(redraw_name)
    model, chains = figure()
    pose = MOTIONS[list(MOTIONS)[sequence]](drawing / (DRAWINGS - 1))

    def strokes(with_ids: bool) -> list:
        return redrawn(posed_figure(model, pose), chains, replace(redraw, ids=with_ids),
                       np.random.default_rng([seed, sequence, drawing]))

    return {new.id: old.id for new, old in zip(strokes(True), strokes(False), strict=True)}


def test_a_waving_arm_drawn_again_is_not_carried_onto_the_still_legs(tmp_path: Path) -> None:
    # drawings 5 and 7 (frames 9, 13) of the wave with strokes merged across joints: an
    # affine map of 137° and 1.35× carries two arm strokes of one onto leg strokes of the
    # other; the legs do not move
    folder = write_sequence(tmp_path, WAVE, DRAWINGS, configuration("merge"), seed=0)
    scene = load_scene([folder / "wave-1.0009.svg", folder / "wave-1.0013.svg"])
    names_a, names_b = drawn_names(WAVE, "merge", 0, 4), drawn_names(WAVE, "merge", 0, 6)
    layer = correspond_pair(scene, 0, 1, Project()).layers[LAYER]
    pairs = [(part(names_a[match.a]), part(names_b[match.b])) for match in layer.matches]
    assert pairs, "the figure keeps some matches"
    assert all(a == b for a, b in pairs), pairs
    for group in layer.groups:
        assert all(part(names_a[member]) == part(names_b[partner])
                   for member, partner in zip(group.members, group.partners, strict=True))


def test_a_hopping_figure_drawn_again_keeps_each_part_with_itself(tmp_path: Path) -> None:
    # drawings 4 and 6 (frames 7, 11) of the hop with strokes merged across joints: the
    # growth search's maps once took in both arms, the belt and a thigh as one group and
    # the collar with the legs as another (strokes that do not touch: no one part), and 17
    # of 24 matches paired one part with another
    folder = write_sequence(tmp_path, HOP, DRAWINGS, configuration("merge"), seed=0)
    scene = load_scene([folder / "hop-1.0007.svg", folder / "hop-1.0011.svg"])
    names_a, names_b = drawn_names(HOP, "merge", 0, 3), drawn_names(HOP, "merge", 0, 5)
    layer = correspond_pair(scene, 0, 1, Project()).layers[LAYER]
    pairs = [(part(names_a[match.a]), part(names_b[match.b])) for match in layer.matches]
    assert len(pairs) >= 12, "the figure keeps most of its matches"
    assert all(a == b for a, b in pairs), pairs
