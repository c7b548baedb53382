"""DiLight Review: inbetweening for 2D hand-drawn animation, pairing strokes by shape.

Key frames drawn in layers, with rough guidelines under the final art, go in; the engine finds
which stroke of one key becomes which stroke of the next (guidelines first, then the final art
warped by what the guidelines say), a person reviews and fixes the matches, and the inbetween
frames come out as PNG sequences or SVG frames.
"""

__version__ = "0.1.0"

from typing import Any

__all__ = ["correspond", "export_shot", "inbetween", "load"]


def __getattr__(name: str) -> Any:
    """The public API (``load``, ``correspond``, ``inbetween``, ``export_shot``), imported on first
    use so that ``import dilight_review`` stays cheap."""
    if name in __all__:
        from dilight_review import api

        return getattr(api, name)
    raise AttributeError(f"module 'dilight_review' has no attribute {name!r}")
