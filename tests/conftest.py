"""Shared fixtures: small procedural assets and scenes."""

from __future__ import annotations

import pytest
from hypothesis import settings

from revi.scene import Asset
from revi.scene.kit.humanoid import build_humanoid
from revi.scene.kit.motion import build_motion
from revi.scene.scenarios import ClipSpec, make_scene
from revi.scene.scene import Scene

# Property tests draw the same examples on every run and every clone: a red CI run can be
# rerun and reproduced, and a green one is not luck.
settings.register_profile("revi", derandomize=True, database=None)
settings.load_profile("revi")

TINY_CLIP = ClipSpec(
    name="tiny",
    scenario="tpv",
    background="stage",
    camera="orbit",
    characters=2,
    seconds=8 / 30,
    fps=30,
    width=64,
    height=36,
    seed=3,
)


@pytest.fixture(scope="session")
def kit_character() -> Asset:
    doc = build_humanoid(seed=3, vertices=800)
    doc.animations.append(build_motion(doc, "walk-2", 1.0))
    doc.animations.append(build_motion(doc, "wave-1", 1.0))
    return Asset("hero", "character", doc)


@pytest.fixture(scope="session")
def _tiny_scene() -> Scene:
    return make_scene(TINY_CLIP)


@pytest.fixture()
def tiny_scene(_tiny_scene) -> Scene:
    """Two kit characters on the stage, 64x36 pixels, 8 frames, intervals of 4 frames.

    Built once; each test gets its own spec (tests replace it), sharing the assets."""
    spec = _tiny_scene.spec.model_copy(update={"interval": 4})
    return Scene(spec, _tiny_scene.assets)
