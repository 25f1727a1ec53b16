import numpy as np
import pytest

from revi.scene import SceneError
from revi.scene.transforms import quaternion_to_matrix


def test_mixamo_rig_layout_is_the_papers_n(kit_character):
    layout = kit_character.layout
    assert layout.joint_count == 65
    assert layout.skin_joint_count == 65
    assert layout.dims == 455
    assert layout.node_names[0] == "mixamorig:Hips"
    assert len(layout.labels()) == 455


def test_rest_weights_pose_the_bind_pose(kit_character):
    """At rest, skinning reproduces the mesh's own vertex positions."""
    posed = kit_character.deform(kit_character.rest_weights)
    for prim, pos, _ in posed:
        np.testing.assert_allclose(pos, prim.positions, atol=1e-5)


def test_sign_flipped_and_unnormalised_quaternions_give_the_same_pose(kit_character):
    w = kit_character.weights_at("walk-2", np.array([0.37]))[0]
    quats, trans, morphs = kit_character.layout.split(w)
    flipped = kit_character.layout.join(-quats * 3.0, trans, morphs)
    a = kit_character.vertex_controls(w)
    b = kit_character.vertex_controls(flipped)
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_zero_quaternion_decodes_to_identity():
    q = np.zeros((2, 4))
    np.testing.assert_allclose(quaternion_to_matrix(q), np.tile(np.eye(3), (2, 1, 1)))


def test_animation_moves_joints_and_keys_are_exact(kit_character):
    anim = kit_character.animations[0]
    ch = next(c for c in anim.channels if c.path == "rotation")
    times = ch.sampler.times[[0, 5, 10]]
    w = kit_character.weights_at(0, times)
    quats, _, _ = kit_character.layout.split(w)
    slot = kit_character.layout.node_ids.index(ch.node)
    np.testing.assert_allclose(quats[:, slot], ch.sampler.values[[0, 5, 10]], atol=1e-12)
    assert np.abs(w[0] - w[2]).max() > 1e-3


def test_vertex_layout_has_three_numbers_per_vertex(kit_character):
    v = kit_character.vertex_controls(kit_character.rest_weights)
    assert v.shape == (3 * kit_character.vertex_count,)


def test_bounds_contain_every_posed_vertex(kit_character):
    w = kit_character.weights_at("walk-2", np.linspace(0, 1, 9))
    boxes = kit_character.bounds(w)
    for f in range(len(w)):
        pts = kit_character.vertex_controls(w[f]).reshape(-1, 3)
        assert np.all(pts >= boxes[f, 0] - 1e-9) and np.all(pts <= boxes[f, 1] + 1e-9)


def test_wrong_length_control_vector_is_rejected(kit_character):
    with pytest.raises(ValueError, match="455"):
        kit_character.layout.split(np.zeros(454))


def test_unknown_animation_is_a_scene_error(kit_character):
    with pytest.raises(SceneError, match="no animation"):
        kit_character.weights_at("moonwalk", np.zeros(1))


def test_posing_many_poses_and_control_motion_agree_with_one_pose_at_a_time(tmp_path):
    """`positions` is `deform`'s positions, pose by pose; `control_motion` (a Gram matrix
    per primitive for the joints, posed morphs) is the finite difference posed directly,
    on a character with two skins, morph targets and an unskinned part."""
    from tests.fixtures import gltf_builders as gb

    from revi.scene import load_asset

    truth = gb.build_mixamo_character(tmp_path / "c.glb", vertices=300, morph_targets=2)
    asset = load_asset(truth.path)
    rng = np.random.default_rng(5)
    rest = asset.rest_weights
    poses = rest + 0.05 * rng.standard_normal((5, asset.layout.dims))
    one_at_a_time = [np.concatenate([p for _, p, _ in asset.deform(w)]) for w in poses]
    np.testing.assert_array_equal(asset.positions(poses), np.stack(one_at_a_time))

    step, w0 = 1e-3, poses[2]
    base = np.concatenate([p for _, p, _ in asset.deform(w0)]).astype(np.float64)
    direct = []
    for i in range(asset.layout.dims):
        w = w0.copy()
        w[i] += step
        moved = np.concatenate([p for _, p, _ in asset.deform(w)]) - base
        direct.append(np.sqrt(np.mean(np.sum(moved**2, axis=1))))
    direct = np.array(direct)
    motion = asset.control_motion(w0, step)
    assert asset.layout.morph_count == 2 and direct[-2:].min() > 0
    # float32 posing rounds a 1 mm nudge's motion to about 1e-7 m
    np.testing.assert_allclose(motion, direct, rtol=0.02, atol=2e-7)


def test_control_motion_of_a_rigid_part_is_its_nodes_motion(tmp_path):
    """A mesh that no skin poses moves with its node: a child of the animated "mid"."""
    import json

    from tests.fixtures.gltf_builders import tiny_skinned_document
    from tests.fixtures.hostile import pack_glb

    from revi.scene import load_asset

    doc, blob = tiny_skinned_document()
    doc["nodes"][3].pop("skin")
    doc["nodes"][1]["children"] = [2, 3]
    doc["scenes"][0]["nodes"] = [0]
    path = tmp_path / "rigid.glb"
    path.write_bytes(pack_glb(json.dumps(doc).encode(), blob))
    asset = load_asset(path)
    assert all(asset._skin(n, p) is None for n, p in asset._primitives())
    w0, step = asset.rest_weights, 1e-3
    base = asset.positions(w0)[0].astype(np.float64)
    nudged = w0 + step * np.eye(len(w0))
    direct = np.sqrt(np.mean(np.sum((asset.positions(nudged) - base) ** 2, axis=2), axis=1))
    np.testing.assert_allclose(asset.control_motion(w0, step), direct, rtol=0.02, atol=2e-7)
    assert direct.max() > 0
