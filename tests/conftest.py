"""Shared fixtures: small procedural assets and scenes, written to temporary folders."""

from __future__ import annotations

import pytest

from revi.scene import Asset
from revi.scene.kit.humanoid import build_humanoid
from revi.scene.kit.motion import build_motion
from revi.scene.kit.scenes import third_person_scene


@pytest.fixture(scope="session")
def kit_character() -> Asset:
    doc = build_humanoid(seed=3, vertices=800)
    doc.animations.append(build_motion(doc, "walk", 1.0, seed=1))
    doc.animations.append(build_motion(doc, "wave", 1.0, seed=2))
    return Asset("hero", "character", doc)


@pytest.fixture()
def tiny_scene():
    """Two characters on the stage, 64x36 pixels, 8 frames, intervals of 4 frames."""
    scene = third_person_scene(characters=2, seconds=8 / 30, fps=30, size=(64, 36), vertices=600)
    scene.spec = scene.spec.model_copy(update={"interval": 4})
    return scene
