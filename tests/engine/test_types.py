"""Values made by filling their fields directly are the values the constructor makes."""

from __future__ import annotations

from dataclasses import FrozenInstanceError, dataclass

import numpy as np
import pytest

from dilight_review.engine.equalise import EqualisedPair
from dilight_review.engine.types import Drawable, Match, fillable, filled


def test_a_filled_match_is_the_constructed_one_and_stays_frozen() -> None:
    fields = {"a": "c1", "b": "c7", "distance": 2.5, "confidence": 0.25, "reversed": True,
              "source": "forced"}
    made = filled(Match, dict(fields))
    assert made == Match(**fields)  # type: ignore[arg-type]
    assert hash(made) == hash(Match(**fields))  # type: ignore[arg-type]
    assert repr(made) == repr(Match(**fields))  # type: ignore[arg-type]
    with pytest.raises(FrozenInstanceError):
        made.distance = 0.0  # type: ignore[misc]


def test_filled_drawables_and_pairs_read_like_constructed_ones() -> None:
    path = np.zeros((4, 2))
    drawable = filled(Drawable, {
        "layer": "body", "kind": "stroke", "paths": (path,), "color": "#112233",
        "opacity": 0.5, "stroke_width": 2.0, "closed": False, "fill_rule": "nonzero",
        "source_a": "c1", "source_b": None, "z": 1.0, "guide": False})
    assert drawable.color == "#112233" and drawable.paths[0] is path
    pair = filled(EqualisedPair, {"a": path, "b": path, "b_reversed": True})
    assert pair.b_reversed and pair.a is path


@dataclass(frozen=True)
class _Checked:
    value: float

    def __post_init__(self) -> None:
        if self.value < 0:
            raise ValueError("negative")


def test_a_class_with_checks_is_made_through_its_constructor() -> None:
    assert not fillable(_Checked)
    assert filled(_Checked, {"value": 1.0}) == _Checked(1.0)
    with pytest.raises(ValueError, match="negative"):
        filled(_Checked, {"value": -1.0})
