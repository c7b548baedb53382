"""DiLight Review: inbetweening for 2D hand-drawn animation, pairing strokes by shape.

Key frames drawn in layers, with rough guidelines under the final art, go in; the engine finds
which stroke of one key becomes which stroke of the next (guidelines first, then the final art
warped by what the guidelines say), a person reviews and fixes the matches, and the inbetween
frames come out as PNG sequences or SVG frames.
"""

__version__ = "0.1.0"
