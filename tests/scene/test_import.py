"""`revi scene import` frames what users bring: the camera stays inside the set, the cast
in view, scales evened out on request, the longest animation played by default, and a
still animation reported."""

import numpy as np
import pytest
from tests.fixtures import gltf_builders as gb

from revi.scene.camera import camera_matrices
from revi.scene.framing import Stage, first_hits
from revi.scene.importer import clip_bounds, import_scene, posed_vertices
from revi.scene.state import compute_state

IN_VIEW_SHARE = 0.8


@pytest.fixture(scope="module")
def mixed_cast(tmp_path_factory):
    """A 1.8-ish m Mixamo character, the same rig exported 2.2x larger (a 4 m robot), one
    at 0.6x, a morph head and a prop."""
    d = tmp_path_factory.mktemp("cast")
    hero = gb.build_mixamo_character(d / "hero.glb", vertices=400).path
    robot = gb.rescaled_copy(hero, d / "robot.glb", 2.2)
    small = gb.rescaled_copy(hero, d / "small.glb", 0.6)
    head = gb.build_morph_head(d / "head.glb").path
    gb.build_static_prop(d / "crate.glb")
    return [hero, robot, small, head, d / "crate.glb"]


def _centres_in_view(scene) -> dict[str, float]:
    """Per asset, the share of frames whose box centre projects inside the image."""
    frames = np.arange(scene.frames)
    state = compute_state(scene, frames)
    view_proj = state.projection @ np.linalg.inv(state.camera)
    shares = {}
    for a, track in state.assets.items():
        if track.kind == "background":
            continue
        centre = np.concatenate([track.bounds.mean(axis=1), np.ones((len(frames), 1))], axis=1)
        clip = np.einsum("fij,fj->fi", view_proj, centre)
        ndc = clip[:, :2] / clip[:, 3:]
        inside = (clip[:, 3] > 0) & (np.abs(ndc) <= 1).all(axis=1)
        shares[a] = float(inside.mean())
    return shares


@pytest.mark.parametrize("background", ["stage", "room"])
@pytest.mark.parametrize("camera", ["still", "orbit", "orbit-zoom"])
def test_camera_stays_inside_the_set_and_the_cast_in_view(mixed_cast, background, camera):
    imported = import_scene(
        mixed_cast, background=background, camera=camera, seconds=2, fps=12, size=(64, 36)
    )
    scene = imported.scene
    stage = Stage.of(scene.assets["background"])
    eyes = camera_matrices(scene.spec.camera, np.arange(scene.frames), scene.frames)[:, :3, 3]
    assert (eyes >= stage.lo).all() and (eyes <= stage.hi).all(), "the camera left the set"
    # Nothing of the set stands between the camera and the cast's centre.
    target = np.asarray(scene.spec.camera.target)
    to_eye = eyes - target
    length = np.linalg.norm(to_eye, axis=1)
    hits = first_hits(stage.triangles, target, to_eye / length[:, None])
    assert (hits > length).all(), "a wall stands between the camera and the cast"
    shares = _centres_in_view(scene)
    assert min(shares.values()) >= IN_VIEW_SHARE, shares


def test_height_evens_out_the_cast_and_props_keep_their_size(mixed_cast):
    scene = import_scene(mixed_cast, seconds=1, fps=8, size=(64, 36), height=1.7).scene
    tall = {}
    for entry in scene.spec.assets[1:]:
        box = clip_bounds(posed_vertices(scene, entry.id)) * entry.placement.scale
        tall[entry.id] = box[1, 1] - box[0, 1]
    for a in ("hero", "robot", "small"):
        assert tall[a] == pytest.approx(1.7, rel=1e-6), tall
    assert scene.spec.assets[-1].placement.scale == 1.0  # the crate


def test_the_longest_animation_plays_and_a_still_one_is_reported(tmp_path):
    posed = gb.build_mixamo_character(tmp_path / "posed.glb", vertices=300, still_first=4.0)
    walker = gb.build_mixamo_character(tmp_path / "walker.glb", vertices=300, seed=1)
    imported = import_scene([walker.path, posed.path], seconds=1, fps=8, size=(64, 36))
    plays = {e.id: e.animation for e in imported.scene.spec.assets}
    names = [a.name for a in imported.scene.assets["walker"].animations]
    assert names[plays["walker"]] == "Cubic"  # 2 s, the longest of Walk, Wave, Cubic
    assert imported.scene.assets["posed"].animations[plays["posed"]].name == "TPose"
    assert [n for n in imported.notes if n.startswith("posed:")], imported.notes
    assert not [n for n in imported.notes if n.startswith("walker:")], imported.notes
    chosen = import_scene([posed.path], seconds=1, fps=8, size=(64, 36), animation="Walk")
    entry = chosen.scene.spec.assets[-1]
    assert chosen.scene.assets["posed"].animations[entry.animation].name == "Walk"
    assert not chosen.notes
