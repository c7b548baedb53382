"""Scenes, key-frame files and project files: the data every other part reads."""

from dilight_review.scene.model import Curve, Key, Layer, LayerKey, Region, Scene

__all__ = ["Curve", "Key", "Layer", "LayerKey", "Region", "Scene"]
