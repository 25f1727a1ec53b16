"""Shared fixtures: small procedural assets and scenes."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

from revi.compaction.codebook import default_cache, load_host
from revi.scene import Asset
from revi.scene.host import SceneHost
from revi.scene.kit.humanoid import build_humanoid
from revi.scene.kit.motion import build_motion
from revi.scene.scenarios import ClipSpec, make_scene, write_scene
from revi.scene.scene import Scene

# Property tests draw the same examples on every run and every clone: a red CI run can be
# rerun and reproduced, and a green one is not luck.
settings.register_profile("revi", derandomize=True, database=None)
settings.load_profile("revi")

# Fitted codebooks are kept by the scene's content and the fitting code (as `revi serve`
# keeps them): every server a test starts on the streaming scene, in any worker, reads
# the one fit (12 s of CPU each otherwise). Away from the user's own cache.
os.environ.setdefault("REVI_CACHE", str(Path(tempfile.gettempdir()) / "revi-test-cache"))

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


# Three characters on the stage, an orbiting camera, 96x54 pixels, 16 frames in two
# intervals of 8: small, yet big enough that the characters are what the bits pay for.
STREAM_CLIP = ClipSpec(
    name="stream",
    scenario="tpv",
    background="stage",
    camera="orbit",
    characters=3,
    seconds=16 / 30,
    fps=30,
    width=96,
    height=54,
    seed=3,
    interval=8,
)


def write_stream_scene(folder: Path) -> Path:
    write_scene(STREAM_CLIP, folder, glb=False)
    return folder


@pytest.fixture(scope="session")
def stream_scene(tmp_path_factory) -> Path:
    return write_stream_scene(tmp_path_factory.mktemp("stream") / "scene")


@pytest.fixture(scope="session")
def stream_host(stream_scene) -> SceneHost:
    return load_host(stream_scene, default_cache())


# Tests whose assertions are about wall-clock time under a calibrated load (late
# frames, a welcome's delay), by module or module::test: `make test` runs them alone,
# after the rest has run on every core (pytest-xdist), so that no other test's work
# shares their cores.
SERIAL = {
    "test_netns.py",
    "test_admission.py",
    "test_e2e.py::test_real_time_paces_and_counts_late_frames",
    "test_live.py::test_frames_the_server_dropped_are_late_and_keep_the_last_picture",
    "test_page_browser.py",  # a real-time stream into a browser: no stall, no drop
}


# The longest modules (a minute or more each), handed out first in the parallel run:
# pytest-xdist gives a worker a module at a time in collection order, and one of these
# started last ran on alone while the other core idled (the demo's test, 80 s, came
# near the end).
LONGEST_FIRST = (
    "test_faults.py",
    "test_demo.py",
    "test_reproduce.py",
    "test_session.py",
    "test_e2e.py",
    "test_live.py",
    "test_benchmarks.py",
    "test_profile.py",
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        name = item.path.name
        if name in SERIAL or f"{name}::{item.originalname}" in SERIAL:
            item.add_marker(pytest.mark.serial)
    # The serial run keeps the collection's order (its tests share nothing to balance).
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    last = len(rank)

    def place(item) -> int:
        return last if item.get_closest_marker("serial") else rank.get(item.path.name, last)

    items.sort(key=place)  # stable: else as found
