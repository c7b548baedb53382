"""The preview: zoom and pan, the onion skin of playback, and pixel previews (the graphics
mode, the pixels a frame shows against its exported PNG)."""

from __future__ import annotations

import io
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from tui_helpers import press, review_screen, reviewing, settle

from dilight_review.export.sequence import ExportOptions, export_sequence
from dilight_review.session import Session
from dilight_review.tui.app import make_app
from dilight_review.tui.graphics import (
    GRAPHICS_VARIABLE,
    frame_pixels,
    graphics_mode,
    picture_image,
)
from dilight_review.tui.screens import review as review_module
from dilight_review.tui.widgets.canvas import Ink, View, rasterise
from dilight_review.tui.widgets.preview import frame_picture

SIZE = (100, 30)


def shown(screen: object) -> tuple[bytes, bytes]:
    """The preview's cells (characters and inks) as drawn now."""
    preview = screen.preview  # type: ignore[attr-defined]
    preview._rebuild()
    characters, inks = preview._cells
    return characters.tobytes(), inks.tobytes()


async def test_zoom_draws_other_cells_and_0_fits_again(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        screen.preview.focus()
        await settle(pilot)
        fitted = shown(screen)
        threshold = session.effective_threshold(0, screen.layer_path)
        await press(pilot, "plus")
        assert screen.preview.view.zoom > 1.0
        zoomed = shown(screen)
        assert zoomed != fitted
        assert "zoom" in str(screen.preview.border_subtitle)
        # with the preview focused + zooms; the threshold stays
        assert session.effective_threshold(0, screen.layer_path) == threshold
        await press(pilot, "L")
        assert shown(screen) != zoomed
        await press(pilot, "0")
        assert screen.preview.view == View()
        assert shown(screen) == fitted
        assert "zoom" not in str(screen.preview.border_subtitle)
        await press(pilot, "minus")
        assert screen.preview.view == View()


async def test_zoom_centres_on_the_selected_stroke(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        await press(pilot, "j")
        selected = screen.match_table.selected
        assert selected is not None and selected.b is not None
        focus = screen.preview.picture.focus
        assert focus is not None
        screen.preview.focus()
        await press(pilot, "plus", "plus")
        viewport = screen.preview.viewport
        assert viewport is not None
        dot = viewport.to_dots(np.array(focus))
        middle = ((viewport.dots_wide - 1) / 2, (viewport.dots_high - 1) / 2)
        assert np.allclose(dot, middle)
        # the selected stroke fills more of the preview than in the fitted view
        selected_dots = int((screen.preview._cells[1] == Ink.SELECTED).sum())
        fitted, _ = rasterise(screen.preview.picture, *screen.preview.content_size)
        assert selected_dots > int((fitted.cells()[1] == Ink.SELECTED).sum())


async def test_onion_skin_adds_the_frames_before_and_after_dimmed(session: Session) -> None:
    async with reviewing(session, SIZE) as (_app, pilot, screen):
        screen.select_layer("upper_arm/forearm")  # the layer that moves most
        await settle(pilot)
        await press(pilot, "full_stop", "full_stop")
        assert screen.frame_position == 1
        onion_inks = {Ink.ONION_BEFORE, Ink.ONION_AFTER}
        plain = screen.preview.picture
        assert not {stroke.ink for stroke in plain.strokes} & onion_inks
        await press(pilot, "O")
        assert screen.onion
        picture = screen.preview.picture
        assert {stroke.ink for stroke in picture.strokes} >= onion_inks
        frames = session.cached_span_frames(0)
        assert frames is not None
        assert [frame for frame, _ in picture.neighbours] == [frames[0], frames[2]]
        # drawn below everything else, in the dim onion colours
        assert Ink.ONION_BEFORE < Ink.GUIDE and Ink.ONION_AFTER < Ink.GUIDE
        inks = screen.preview._cells[1]
        assert np.isin(inks, [int(ink) for ink in onion_inks]).any()
        assert "onion" in str(screen.preview.border_subtitle)
        await press(pilot, "O")
        assert not {stroke.ink for stroke in screen.preview.picture.strokes} & onion_inks


def test_graphics_mode_comes_from_the_environment_variable() -> None:
    asked: list[bool] = []

    def detect() -> str:
        asked.append(True)
        return "sixel"

    for value in ("kitty", "sixel", "braille", " Kitty "):
        mode, warning = graphics_mode({GRAPHICS_VARIABLE: value}, detect)  # type: ignore[arg-type]
        assert (mode, warning) == (value.strip().lower(), None)
    assert not asked  # a forced mode asks the terminal nothing
    assert graphics_mode({}, detect) == ("sixel", None)  # type: ignore[arg-type]
    assert graphics_mode({GRAPHICS_VARIABLE: "auto"}, detect) == ("sixel", None)  # type: ignore[arg-type]
    mode, warning = graphics_mode({GRAPHICS_VARIABLE: "iterm"}, detect)  # type: ignore[arg-type]
    assert mode == "sixel" and warning is not None and GRAPHICS_VARIABLE in warning
    # not a terminal: braille
    assert graphics_mode({}) == ("braille", None)


async def test_forced_sixel_preview_shows_the_pixels_of_the_drawing(
        session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    from textual_image.widget import SixelImage

    monkeypatch.setenv(GRAPHICS_VARIABLE, "sixel")
    app = make_app(session, read_user_keymap=False)
    assert app.graphics == "sixel"
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = review_screen(app)
        await pilot.pause()
        preview = screen.preview
        assert isinstance(preview.pixels, SixelImage)
        image = preview.pixels.image
        assert isinstance(image, Image.Image)
        width, height = preview.content_size
        assert image.size[0] % width == 0 and image.size[1] % height == 0
        # the light table's inks are painted: more than the background colour
        assert len(np.unique(np.asarray(image).reshape(-1, 4), axis=0)) > 2
        screen.preview.focus()
        await press(pilot, "plus")
        assert preview.pixels.image is not image


async def test_forced_kitty_preview_sends_the_image_to_the_terminal(
        session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    from textual_image.widget import TGPImage

    terminal = io.StringIO()
    monkeypatch.setattr(sys, "__stdout__", terminal)
    monkeypatch.setenv(GRAPHICS_VARIABLE, "kitty")
    app = make_app(session, read_user_keymap=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.pause()
        assert isinstance(review_screen(app).preview.pixels, TGPImage)
    # the Kitty graphics protocol: the image goes out as escape sequences of PNG data
    assert "\x1b_G" in terminal.getvalue() and "f=100" in terminal.getvalue()


async def test_pixel_frame_is_the_exported_png(session: Session, tmp_path: Path) -> None:
    frames = session.span_frames(0)
    frame = frames[len(frames) // 2]
    scene = session.scene
    width = 160
    options = ExportOptions(kind="png", pattern="shot.####.png", frames=(frame.number,),
                            width=width, base_dir=tmp_path)
    export_sequence(scene, session.frames, options)
    with Image.open(tmp_path / f"shot.{frame.number:04d}.png") as exported:
        png = np.asarray(exported.convert("RGBA"))
    height = png.shape[0]
    canvas = (0.0, 0.0, float(scene.width), float(scene.height))
    assert np.array_equal(frame_pixels(frame, canvas, width, height, guides=False), png)
    # what the preview shows in playback: that frame over white paper
    picture = frame_picture(frame, scene.layers[0].path, show_guides=False, bounds=canvas)
    shown_pixels = picture_image(picture, View(), width, height, (0, 0, 0, 255))
    paper = Image.new("RGBA", (width, height), (255, 255, 255, 255))
    expected = Image.alpha_composite(paper, Image.fromarray(png, "RGBA"))
    assert np.array_equal(np.asarray(shown_pixels), np.asarray(expected))
    # zoomed in, the preview paints a smaller part of the canvas at the same size
    zoomed = picture_image(picture, View(2.0, (scene.width / 2, scene.height / 2)), width,
                           height, (0, 0, 0, 255))
    assert not np.array_equal(np.asarray(zoomed), np.asarray(shown_pixels))


async def test_a_slow_light_table_keeps_the_drawing_then_says_so(
        session: Session, monkeypatch: pytest.MonkeyPatch) -> None:
    release = threading.Event()
    warp = session.warped_curves

    def slow(pair_index: int, layer: str, guides: bool = False) -> object:
        release.wait(30)
        return warp(pair_index, layer, guides)

    async with reviewing(session, SIZE) as (_app, pilot, screen):
        shown_before = screen.preview.picture
        assert shown_before.strokes
        monkeypatch.setattr(session, "warped_curves", slow)
        # however slow the machine, the notice waits longer than the test looks
        monkeypatch.setattr(review_module, "UPDATING_NOTICE_SECONDS", 3600.0)
        other = next(layer.path for layer in session.scene.layers
                     if layer.path != screen.layer_path
                     and session.layer_curves(session.pair_keys(0)[1], layer.path))
        screen.select_layer(other)
        await pilot.pause()
        # the drawing stays while the new layer's light table is warped
        assert screen.preview.picture is shown_before
        # a warp still missing when the notice is due says so
        screen.show_warping()
        assert screen.preview.picture.message == "warping…"
        release.set()
        await settle(pilot)
        picture = screen.preview.picture
        assert not picture.message and picture.strokes and picture is not shown_before
