"""Looking at a shot at a glance: a contact sheet (every frame tiled, key frames outlined,
frame numbers under each) and an animated GIF at the scene's frame rate.

Both render their own small frames with the same rasteriser as the PNG export, composited
over an opaque background (white unless told).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from dilight_review.engine.types import Frame
from dilight_review.errors import InputError
from dilight_review.export.render import RGBA, render_frame
from dilight_review.fsutil import atomic_write_bytes
from dilight_review.output_guard import OutputGuard

#: Thumbnail width on a contact sheet, in pixels.
CONTACT_THUMB_WIDTH = 240
#: Most thumbnails per row.
CONTACT_MAX_COLUMNS = 8
#: Space between and around thumbnails, in pixels.
CONTACT_GAP = 8
#: Height of the frame-number strip under each thumbnail.
CONTACT_LABEL_HEIGHT = 16
#: Width of the outline around key frames.
KEY_OUTLINE_WIDTH = 3
KEY_OUTLINE_COLOR = (232, 89, 12)
SHEET_COLOR = (236, 236, 236)
LABEL_COLOR = (40, 40, 40)
WHITE: RGBA = (255, 255, 255, 255)
#: Default GIF width, in pixels.
PREVIEW_WIDTH = 480
#: GIF frame delays are whole centiseconds.
GIF_TICK_MS = 10
#: The longest delay a GIF frame can hold: 65,535 centiseconds (a 16-bit field).
GIF_MAX_DELAY_MS = 65_535 * GIF_TICK_MS


def _opaque(background: RGBA | None) -> RGBA:
    """A background the previews can show: the given one made opaque over white."""
    if background is None:
        return WHITE
    r, g, b, a = background
    if a == 255:
        return background
    blend = a / 255.0
    return (round(r * blend + 255 * (1 - blend)), round(g * blend + 255 * (1 - blend)),
            round(b * blend + 255 * (1 - blend)), 255)


def _thumbnail(frame: Frame, scene_size: tuple[float, float], width: int,
               background: RGBA, guides: bool, renderer: str) -> Image.Image:
    height = max(1, round(width * scene_size[1] / scene_size[0]))
    pixels = render_frame(frame, scene_size, width, height, background=background,
                          guides=guides, depth=8, renderer=renderer)
    return Image.fromarray(np.ascontiguousarray(pixels[..., :3]), "RGB")


def contact_sheet(frames: Sequence[Frame], scene_size: tuple[float, float], *,
                  thumb_width: int = CONTACT_THUMB_WIDTH, columns: int | None = None,
                  background: RGBA | None = None, guides: bool = False,
                  renderer: str = "auto") -> Image.Image:
    """Every frame tiled in frame order, key frames outlined, frame numbers under each.

    Args:
        frames: the frames, in the order to show them.
        scene_size: the canvas ``(width, height)`` in canvas units.
        thumb_width: each thumbnail's width in pixels.
        columns: thumbnails per row (default: up to ``CONTACT_MAX_COLUMNS``).
        background: under each frame (made opaque; white by default).
        guides: draw the guidelines too.
        renderer: ``"auto"``, ``"skia"`` or ``"resvg"``.

    Returns:
        An RGB image.

    Raises:
        InputError: when there are no frames.
    """
    if not frames:
        raise InputError("--contact-sheet", "", "no frames to put on the sheet")
    count = len(frames)
    columns = columns or min(count, CONTACT_MAX_COLUMNS)
    rows = math.ceil(count / columns)
    thumb_height = max(1, round(thumb_width * scene_size[1] / scene_size[0]))
    cell_width = thumb_width + CONTACT_GAP
    cell_height = thumb_height + CONTACT_LABEL_HEIGHT + CONTACT_GAP
    sheet = Image.new("RGB", (CONTACT_GAP + columns * cell_width,
                              CONTACT_GAP + rows * cell_height), SHEET_COLOR)
    draw = ImageDraw.Draw(sheet)
    font = ImageFont.load_default()
    fill = _opaque(background)
    for index, frame in enumerate(frames):
        left = CONTACT_GAP + (index % columns) * cell_width
        top = CONTACT_GAP + (index // columns) * cell_height
        sheet.paste(_thumbnail(frame, scene_size, thumb_width, fill, guides, renderer),
                    (left, top))
        is_key = frame.key_index is not None
        if is_key:
            pad = KEY_OUTLINE_WIDTH
            draw.rectangle((left - pad, top - pad, left + thumb_width + pad - 1,
                            top + thumb_height + pad - 1), outline=KEY_OUTLINE_COLOR,
                           width=KEY_OUTLINE_WIDTH)
        label = f"{frame.number}  key" if is_key else str(frame.number)
        draw.text((left + 2, top + thumb_height + 3), label,
                  fill=KEY_OUTLINE_COLOR if is_key else LABEL_COLOR, font=font)
    return sheet


def write_contact_sheet(path: Path, frames: Sequence[Frame], scene_size: tuple[float, float],
                        *, thumb_width: int = CONTACT_THUMB_WIDTH, columns: int | None = None,
                        background: RGBA | None = None, guides: bool = False,
                        renderer: str = "auto", guard: OutputGuard | None = None) -> None:
    """Write :func:`contact_sheet` as a PNG file (atomically), never over an input ``guard``
    names. Options as there."""
    sheet = contact_sheet(frames, scene_size, thumb_width=thumb_width, columns=columns,
                          background=background, guides=guides, renderer=renderer)
    buffer = io.BytesIO()
    sheet.save(buffer, format="PNG")
    atomic_write_bytes(Path(path), buffer.getvalue(), guard=guard, option="--contact-sheet")


def gif_delays(count: int, fps: float) -> list[int]:
    """Per-frame delays in milliseconds, whole centiseconds, that add up to ``count / fps``
    seconds as closely as GIF allows (24 fps gives 40, 40, 40, 50, …).

    Raises:
        InputError: when the frame rate is not positive, or so low that a frame would show
            longer than a GIF can hold one (:data:`GIF_MAX_DELAY_MS`).
    """
    if not fps > 0 or not math.isfinite(fps):
        raise InputError("--preview", "fps", f"the frame rate must be a positive number, "
                                             f"got {fps}")
    if 1000.0 / fps + GIF_TICK_MS > GIF_MAX_DELAY_MS:
        raise InputError("--preview", "fps", f"at {fps:g} fps a frame shows "
                                             f"{1 / fps:,.0f} s; a GIF frame shows at most "
                                             f"{GIF_MAX_DELAY_MS / 1000:g} s")
    delays = []
    elapsed = 0
    for index in range(1, count + 1):
        target = round(index * 1000.0 / fps / GIF_TICK_MS) * GIF_TICK_MS
        delays.append(max(GIF_TICK_MS, target - elapsed))
        elapsed += delays[-1]
    return delays


def preview_gif(frames: Sequence[Frame], scene_size: tuple[float, float], fps: float, *,
                width: int = PREVIEW_WIDTH, background: RGBA | None = None,
                guides: bool = False, renderer: str = "auto") -> bytes:
    """An animated GIF of the frames at ``fps``, looping.

    Args:
        frames: the frames in playback order.
        scene_size: the canvas ``(width, height)`` in canvas units.
        fps: frames per second (the scene's).
        width: the GIF's width in pixels; the height follows the canvas's aspect.
        background: under each frame (made opaque; white by default).
        guides: draw the guidelines too.
        renderer: ``"auto"``, ``"skia"`` or ``"resvg"``.

    Returns:
        The GIF file's bytes.

    Raises:
        InputError: when there are no frames or the frame rate is not positive.
    """
    if not frames:
        raise InputError("--preview", "", "no frames to animate")
    delays = gif_delays(len(frames), fps)
    fill = _opaque(background)
    images = [
        _thumbnail(frame, scene_size, width, fill, guides, renderer).quantize(
            colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        for frame in frames
    ]
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=delays, loop=0, disposal=1, optimize=False)
    return buffer.getvalue()


def write_preview_gif(path: Path, frames: Sequence[Frame], scene_size: tuple[float, float],
                      fps: float, *, width: int = PREVIEW_WIDTH, background: RGBA | None = None,
                      guides: bool = False, renderer: str = "auto",
                      guard: OutputGuard | None = None) -> None:
    """Write :func:`preview_gif` to ``path`` (atomically), never over an input ``guard``
    names. Options as there."""
    atomic_write_bytes(Path(path), preview_gif(frames, scene_size, fps, width=width,
                                               background=background, guides=guides,
                                               renderer=renderer),
                       guard=guard, option="--preview")
