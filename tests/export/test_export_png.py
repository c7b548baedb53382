"""PNG encoding: decodable by Pillow and by a reader written from the specification, 8 and
16 bits, tagged sRGB, straight alpha, deterministic bytes."""

from __future__ import annotations

import io
import struct
import subprocess
import sys

import numpy as np
import pytest
from export_helpers import line_art_frame, read_png, rectangle
from PIL import Image

from dilight_review.engine.types import Drawable, Frame
from dilight_review.export.png import encode_png
from dilight_review.export.render import render_frame


def half_red_frame() -> Frame:
    red = Drawable("a", "fill", (rectangle(8, 4, 24, 12),), "#ff0000", opacity=0.5)
    return Frame(1, (0, 1), 0.0, None, (red,))


def test_half_red_reads_back_straight_from_both_readers():
    pixels = render_frame(half_red_frame(), (32, 16), 32, 16, renderer="skia")
    data = encode_png(pixels)
    with Image.open(io.BytesIO(data)) as image:
        assert image.mode == "RGBA"
        assert image.getpixel((16, 8)) == (255, 0, 0, 128)
        assert image.getpixel((1, 1)) == (0, 0, 0, 0)
    decoded, info = read_png(data)
    assert info["bit_depth"] == 8 and info["color_type"] == 6
    assert tuple(decoded[8, 16]) == (255, 0, 0, 128)
    assert np.array_equal(decoded, pixels)


def test_16_bit_png_is_16_bit_and_lossless():
    pixels = render_frame(half_red_frame(), (32, 16), 32, 16, depth=16, renderer="skia")
    data = encode_png(pixels)
    decoded, info = read_png(data)
    assert info["bit_depth"] == 16
    assert decoded.dtype == np.uint16
    assert np.array_equal(decoded, pixels)
    assert tuple(decoded[8, 16, :3]) == (65535, 0, 0)
    assert abs(int(decoded[8, 16, 3]) - 32768) <= 128
    # IHDR as stored: width, height, bit depth 16, colour type 6 (RGBA).
    assert struct.unpack(">IIBB", info["IHDR"][:10]) == (32, 16, 16, 6)
    with Image.open(io.BytesIO(data)) as image:
        image.load()
        assert image.size == (32, 16)
        # Pillow reads 16-bit RGBA down to 8 bits per channel: the high bytes.
        pixel = image.getpixel((16, 8))
        assert isinstance(pixel, tuple) and pixel[:3] == (255, 0, 0)


def test_srgb_chunk_comes_before_the_image_data():
    data = encode_png(np.zeros((2, 3, 4), dtype=np.uint16))
    _, info = read_png(data)
    chunks = info["chunks"]
    assert chunks[0] == "IHDR" and chunks[-1] == "IEND"
    assert "sRGB" in chunks and chunks.index("sRGB") < chunks.index("IDAT")
    assert info["sRGB"] == b"\x00"  # perceptual intent
    assert struct.unpack(">I", info["gAMA"])[0] == 45455
    assert "tIME" not in chunks and "tEXt" not in chunks
    with Image.open(io.BytesIO(data)) as image:
        assert image.info.get("srgb") == 0


def test_equal_arrays_give_equal_bytes_in_another_process():
    pixels = render_frame(line_art_frame(4, width=160, height=90, strokes=20, fills=3),
                          (160, 90), 160, 90, renderer="skia")
    here = encode_png(pixels)
    assert encode_png(pixels.copy()) == here
    code = (
        "import sys, numpy as np; sys.path.insert(0, 'tests/export');"
        "from export_helpers import line_art_frame;"
        "from dilight_review.export.render import render_frame;"
        "from dilight_review.export.png import encode_png;"
        "f = line_art_frame(4, width=160, height=90, strokes=20, fills=3);"
        "sys.stdout.buffer.write(encode_png(render_frame(f, (160, 90), 160, 90, "
        "renderer='skia')))"
    )
    there = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                           cwd=_repo_root()).stdout
    assert there == here


def test_other_channel_counts_and_errors():
    gray = np.arange(12, dtype=np.uint8).reshape(3, 4)
    decoded, info = read_png(encode_png(gray))
    assert info["color_type"] == 0 and np.array_equal(decoded[..., 0], gray)
    rgb = np.full((2, 2, 3), 7, dtype=np.uint8)
    decoded, info = read_png(encode_png(rgb))
    assert info["color_type"] == 2 and np.array_equal(decoded, rgb)
    with pytest.raises(ValueError, match="uint8 or uint16"):
        encode_png(np.zeros((2, 2, 4), dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        encode_png(np.zeros((2, 2, 5), dtype=np.uint8))
    with pytest.raises(ValueError, match="size"):
        encode_png(np.zeros((0, 2, 4), dtype=np.uint8))


def _repo_root() -> str:
    from pathlib import Path

    return str(Path(__file__).resolve().parents[2])
