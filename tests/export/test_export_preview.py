"""Contact sheets and animated previews."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from export_helpers import line_art_frame
from PIL import Image

from dilight_review.errors import InputError
from dilight_review.export.preview import (
    CONTACT_GAP,
    CONTACT_LABEL_HEIGHT,
    KEY_OUTLINE_COLOR,
    contact_sheet,
    gif_delays,
    preview_gif,
    write_contact_sheet,
    write_preview_gif,
)

SIZE = (640.0, 360.0)


def frames(count: int, keys: tuple[int, ...] = (1,)) -> list:
    return [line_art_frame(n, number=n, strokes=20, fills=3,
                           key_index=0 if n in keys else None) for n in range(1, count + 1)]


def test_contact_sheet_tiles_every_frame_and_outlines_keys(tmp_path: Path):
    shown = frames(10, keys=(1, 10))
    sheet = contact_sheet(shown, SIZE, thumb_width=100, columns=4)
    thumb_height = 56  # 100 × 360/640, rounded
    cell_w, cell_h = 100 + CONTACT_GAP, thumb_height + CONTACT_LABEL_HEIGHT + CONTACT_GAP
    assert sheet.size == (CONTACT_GAP + 4 * cell_w, CONTACT_GAP + 3 * cell_h)
    pixels = np.asarray(sheet)
    outline = np.array(KEY_OUTLINE_COLOR)
    # key frame 1: the outline runs just above its thumbnail; frame 2 has none
    top = CONTACT_GAP - 2
    assert (pixels[top, CONTACT_GAP + 10:CONTACT_GAP + 90] == outline).all()
    assert not (pixels[top, CONTACT_GAP + cell_w + 10:CONTACT_GAP + cell_w + 90]
                == outline).all(axis=-1).any()
    # frame numbers are printed in the label strip under each thumbnail
    label = pixels[CONTACT_GAP + thumb_height:CONTACT_GAP + thumb_height + CONTACT_LABEL_HEIGHT,
                   CONTACT_GAP + cell_w:CONTACT_GAP + cell_w + 100]
    assert (label.sum(axis=-1) < 300).any()
    path = tmp_path / "sheet.png"
    write_contact_sheet(path, shown, SIZE, thumb_width=100, columns=4)
    with Image.open(path) as image:
        assert image.size == sheet.size


def test_gif_plays_at_the_scene_rate(tmp_path: Path):
    shown = frames(12)
    data = preview_gif(shown, SIZE, 24.0, width=160)
    with Image.open(io.BytesIO(data)) as image:
        assert image.format == "GIF" and image.size == (160, 90)
        count = getattr(image, "n_frames", 1)
        durations = []
        for index in range(count):
            image.seek(index)
            durations.append(image.info["duration"])
        assert count == 12
        assert sum(durations) == 500  # 12 frames at 24 fps
        assert image.info.get("loop") == 0
    path = tmp_path / "preview.gif"
    write_preview_gif(path, shown, SIZE, 24.0, width=160)
    assert path.read_bytes()[:6] == b"GIF89a"


def test_delays_add_up():
    assert gif_delays(4, 24.0) == [40, 40, 40, 50]
    assert sum(gif_delays(240, 24.0)) == 10000
    assert gif_delays(3, 12.5) == [80, 80, 80]
    with pytest.raises(InputError):
        gif_delays(3, 0.0)
    with pytest.raises(InputError):
        contact_sheet([], SIZE)
