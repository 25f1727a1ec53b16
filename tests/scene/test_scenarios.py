"""The three scenarios and the 26-clip suite."""

import json

import numpy as np
import pytest
from tests.gltf_validator import validate
from tests.test_cli import revi

from revi.scene.scenarios import ClipSpec, make_scene, plan_clip, suite_clips, write_scene
from revi.scene.scene import Scene
from revi.scene.state import compute_state

SMALL = {"seconds": 0.5, "fps": 12, "width": 64, "height": 36}


def test_tpv_spreads_characters_in_depth_and_keeps_them_in_view():
    scene = make_scene(
        ClipSpec(
            name="t", scenario="tpv", background="stage", characters=9, camera="orbit", **SMALL
        )
    )
    state = compute_state(scene)
    chars = [t for t in state.assets.values() if t.kind == "character"]
    assert len(chars) == 9
    depths = [t.world[0, 2, 3] for t in chars]
    assert np.ptp(depths) > 2.5
    assert np.mean([t.in_view.mean() for t in chars]) > 0.9
    rel = state.camera[[0, -1], :3, 3] - np.asarray(scene.spec.camera.target)
    yaw = np.degrees(np.arctan2(rel[:, 0], rel[:, 2]))
    assert yaw[1] - yaw[0] >= 90  # the paper's "at least 90 degrees" of rotation


def test_fpv_camera_rides_on_the_walkers_head():
    clip = ClipSpec(name="f", scenario="fpv", background="stage", characters=3, **SMALL)
    scene = make_scene(clip)
    state = compute_state(scene)
    walker = scene.spec.camera.follow
    asset = scene.assets[walker]
    head = [n.name for n in asset.document.nodes].index("mixamorig:Head")
    frames = state.frames
    heads = asset.node_matrices(scene.weights(walker, frames))[:, head, :3, 3]
    heads = heads + np.asarray(scene.spec.assets[1].placement.translation)
    eye = state.camera[:, :3, 3]
    assert np.all(np.linalg.norm(eye - heads, axis=1) < 0.3)
    assert np.linalg.norm(eye[-1] - eye[0]) > 0.3  # it walks
    look = -state.camera[:, :3, 2]
    assert np.all(look[:, 2] > 0.8)  # forward, the way the walker goes (+Z)


@pytest.mark.parametrize("avatars", ["bodies", "heads"])
def test_vr_conversation_faces_the_centre(avatars):
    clip = ClipSpec(
        name="v", scenario="vr", background="room", characters=3, avatars=avatars, **SMALL
    )
    scene = make_scene(clip)
    kind = "avatar" if avatars == "heads" else "character"
    people = [a for a in scene.spec.assets if a.kind == kind]
    assert len(people) == 3
    for a in people:
        x, _, z = a.placement.translation
        yaw = np.radians(a.placement.yaw_degrees)
        facing = np.array([np.sin(yaw), np.cos(yaw)])
        assert facing @ -np.array([x, z]) / np.hypot(x, z) > 0.99
    state = compute_state(scene)
    assert all(state.assets[a.id].in_view.all() for a in people)


def test_same_seed_gives_byte_identical_files(tmp_path):
    clip = ClipSpec(name="d", scenario="vr", background="stage", characters=2, **SMALL)
    write_scene(clip, tmp_path / "a")
    write_scene(clip, tmp_path / "b")
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*.*"))
    assert len(files) >= 5
    for f in files:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    other = clip.model_copy(update={"seed": 1})
    assert plan_clip(other).spec != plan_clip(clip).spec


def test_scene_glb_replays_the_clip_and_validates(tmp_path):
    clip = ClipSpec(name="g", scenario="tpv", background="stage", characters=2, **SMALL)
    scene = write_scene(clip, tmp_path)
    import pygltflib

    gltf = pygltflib.GLTF2().load(str(tmp_path / "scene.glb"))
    assert [a.name for a in gltf.animations] == ["clip"]
    assert len(gltf.animations[0].channels) > 20
    (report,) = validate(tmp_path / "scene.glb")
    assert report["errors"] == 0, report
    assert Scene.load(tmp_path).spec == scene.spec


def test_suite_lists_26_clips_across_three_scenarios():
    clips = suite_clips()
    assert len(clips) == 26 and len({c.name for c in clips}) == 26
    by = {s: [c for c in clips if c.scenario == s] for s in ("tpv", "fpv", "vr")}
    assert all(by.values())
    assert {c.camera for c in by["tpv"]} == {"still", "orbit", "orbit-zoom"}
    assert {c.background for c in clips} >= {"room", "street", "arena"}
    assert all(5 <= c.seconds <= 10 and c.fps == 60 for c in clips)
    small = suite_clips("small")
    assert all(c.seconds < 5 and c.width < 640 for c in small)
    medium = suite_clips("medium")
    assert all((c.seconds, c.fps, c.width, c.height) == (5, 30, 320, 180) for c in medium)
    assert all(c.seconds * c.fps // c.interval == 5 for c in medium)  # 5 intervals a clip


def test_cli_suite_list_json():
    out = revi("scene", "suite", "--list", "--json")
    assert out.returncode == 0, out.stderr
    clips = json.loads(out.stdout)
    assert len(clips) == 26 and {"name", "scenario", "seed", "camera"} <= set(clips[0])


def test_cli_small_suite_writes_every_clip_sharing_assets(tmp_path):
    out = revi("scene", "suite", "--scale", "small", "--out", tmp_path)
    assert out.returncode == 0, out.stderr
    clips = json.loads((tmp_path / "suite.json").read_text())
    assert len(clips) == 26
    assets = {p.name for p in (tmp_path / "assets").glob("*.glb")}
    assert {"room.glb", "street.glb", "arena.glb"} <= assets and len(assets) >= 18 + 5 + 3
    for c in clips[::5]:  # every fifth clip loads and computes its state
        scene = Scene.load(tmp_path / c["name"])
        assert compute_state(scene).camera.shape[0] == scene.frames


def test_cli_scene_make_and_bad_arguments(tmp_path):
    out = revi(
        "scene",
        "make",
        "vr",
        "--avatars",
        "heads",
        "--characters",
        "2",
        "--seconds",
        "0.5",
        "--fps",
        "10",
        "--size",
        "64x36",
        "--out",
        tmp_path / "vr",
    )
    assert out.returncode == 0, out.stderr
    info = json.loads(
        revi(
            "asset", "inspect", next((tmp_path / "vr" / "assets").glob("head*.glb")), "--json"
        ).stdout
    )
    assert info["morph_targets"] >= 50
    bad = revi("scene", "make", "tpv", "--characters", "40", "--out", tmp_path / "x")
    assert bad.returncode == 2 and "characters" in bad.stderr
