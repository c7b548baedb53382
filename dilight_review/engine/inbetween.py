"""Inbetween frames: the public face of the inbetweening engine (``docs/architecture.md``).

For each span (a pair of consecutive keys and their :class:`PairCorrespondence`) a plan is
made once (:mod:`.span_plan`) and the frames of the span built from it together; frames at
a key are the key's own drawing (:mod:`.key_frames`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt

from dilight_review.engine.key_frames import key_frame, key_frame_in_span
from dilight_review.engine.span_plan import (
    STAGE_EQUALISATION,
    STAGE_INTERPOLATION,
    STAGE_PREPARATION,
    SpanPlan,
    plan_span,
)
from dilight_review.engine.stopwatch import Timings
from dilight_review.engine.types import (
    Frame,
    PairCorrespondence,
)
from dilight_review.scene.model import Scene
from dilight_review.scene.project import Project

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

__all__ = ["STAGE_EQUALISATION", "STAGE_INTERPOLATION", "STAGE_PREPARATION", "SpanPlan",
           "key_frame", "plan_span", "scene_frames", "span_frames"]


# Public API ---------------------------------------------------------------------------------


def span_frames(scene: Scene, project: Project, pair: PairCorrespondence,
                include_keys: bool = True, *, timings: Timings | None = None) -> list[Frame]:
    """The frames of one span: key i, its inbetweens, key j (keys only with ``include_keys``).

    Frame numbers are the scene's; α follows the span's easing. The key frames are exactly
    the keys' drawings (:func:`key_frame`, reporting this span with α = 0 and 1).

    Args:
        timings: optional dict accumulating seconds per stage (``"equalisation"``,
            ``"preparation"``, ``"interpolation"``).

    Raises:
        ValueError: for a pair that is not two keys of the scene in order, a correspondence
            naming curves the keys do not have, or an unreadable easing.
    """
    if not (0 <= pair.key_i < pair.key_j < len(scene.keys)):
        raise ValueError(f"a span needs two keys of the scene in order, got "
                         f"{pair.key_i} and {pair.key_j}")
    frames = (scene.keys[pair.key_i].frame, scene.keys[pair.key_j].frame)
    span = (pair.key_i, pair.key_j)
    result = []
    if include_keys:
        result.append(key_frame_in_span(scene, project, pair.key_i, span, 0.0))
    if frames[1] - frames[0] > 1:
        plan = plan_span(scene, project, pair, timings)
        numbers, alphas = plan.alphas()
        result.extend(plan._frames(alphas[1:-1].tolist(), numbers[1:-1]))
    if include_keys:
        result.append(key_frame_in_span(scene, project, pair.key_j, span, 1.0))
    return result

def scene_frames(scene: Scene, project: Project, pairs: Sequence[PairCorrespondence],
                 frames: Iterable[int] | None = None, *,
                 timings: Timings | None = None) -> list[Frame]:
    """Every frame from the first key to the last, each once, in frame order.

    A key shared by two spans is emitted once (reporting the span it ends; the first key
    reports the first span). A one-key scene gives its key frame; a scene without keys gives
    nothing.

    Args:
        pairs: the correspondence of each consecutive key pair (any order).
        frames: only these frame numbers (only the spans they fall in are computed).
        timings: optional dict accumulating seconds per stage.

    Raises:
        ValueError: for a frame number outside the shot, or a span without a correspondence.
    """
    if not scene.keys:
        if frames is not None and list(frames):
            raise ValueError("the scene has no keys, so it has no frames")
        return []
    first, last = scene.first_frame, scene.last_frame
    wanted: set[int] | None = None
    if frames is not None:
        wanted = set()
        for number in frames:
            if not first <= int(number) <= last:
                raise ValueError(f"frame {number} is outside the shot (frames {first}–{last})")
            wanted.add(int(number))
    if len(scene.keys) == 1:
        return [key_frame(scene, project, 0)]
    by_keys = {(pair.key_i, pair.key_j): pair for pair in pairs}
    result: list[Frame] = []
    if wanted is None or first in wanted:
        result.append(key_frame_in_span(scene, project, 0, (0, 1), 0.0))
    for key_i, key_j in scene.pairs:
        start, stop = scene.keys[key_i].frame, scene.keys[key_j].frame
        inside = [number for number in range(start + 1, stop)
                  if wanted is None or number in wanted]
        if inside:
            pair = by_keys.get((key_i, key_j))
            if pair is None:
                raise ValueError(f"no correspondence for keys {key_i} and {key_j} "
                                 f"(frames {start} and {stop})")
            plan = plan_span(scene, project, pair, timings)
            numbers, alphas = plan.alphas()
            alpha_of = dict(zip(numbers, alphas.tolist(), strict=True))
            result.extend(plan._frames([alpha_of[number] for number in inside], inside))
        if wanted is None or stop in wanted:
            result.append(key_frame_in_span(scene, project, key_j, (key_i, key_j), 1.0))
    return result
