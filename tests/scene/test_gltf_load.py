"""The loader on files written by an independent writer (pygltflib), and the round trip
load -> save -> load on every such file."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from tests.fixtures import gltf_builders as gb
from tests.gltf_validator import validate

from revi.scene import Asset, load_asset
from revi.scene.inspect import asset_info

CHARACTER_VARIANTS = {
    "default": {},
    "ushort-weights-separate-views": {"weights": "UNSIGNED_SHORT", "interleaved": False},
    "float-weights-one-skin": {"weights": "FLOAT", "two_skins": False},
    "sparse-morphs": {"morph_targets": 4, "sparse_morphs": True},
    "dense-morphs-armature-space": {
        "morph_targets": 3,
        "sparse_morphs": False,
        "mesh_space": "armature",
    },
    "no-prefix-no-texture": {"prefix": "", "texture": False, "root_scale": 1.0},
}


def _canonical(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def _slerp(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    """Textbook slerp, written here so the test does not trust revi's."""
    if np.dot(a, b) < 0:
        b = -b
    theta = np.arccos(np.clip(np.dot(a, b), -1, 1))
    if theta < 1e-9:
        return a
    return (np.sin((1 - u) * theta) * a + np.sin(u * theta) * b) / np.sin(theta)


def _quats(asset: Asset, w: np.ndarray, joint: str) -> np.ndarray:
    quats, _, _ = asset.layout.split(w)
    return quats[..., asset.layout.node_names.index(joint), :]


@pytest.fixture(params=sorted(CHARACTER_VARIANTS))
def character(request, tmp_path) -> tuple[gb.CharacterTruth, Asset]:
    truth = gb.build_mixamo_character(
        tmp_path / "hero.glb", vertices=600, **CHARACTER_VARIANTS[request.param]
    )
    return truth, load_asset(truth.path)


def test_mixamo_export_reports_65_joints_and_455_dims(character):
    truth, asset = character
    info = asset_info(asset)
    assert info.joints == 65
    assert info.control_dims == 455 + len(truth.morph_target_names)
    assert info.morph_targets == len(truth.morph_target_names)
    assert (info.vertices, info.triangles) == (truth.vertex_count, truth.triangle_count)
    assert list(asset.layout.node_names) == truth.joint_names
    assert {a.name for a in info.animations} >= {"Walk", "Wave", "Cubic"}


def test_rest_pose_is_the_written_one(character):
    truth, asset = character
    quats, trans, morphs = asset.layout.split(asset.rest_weights)
    np.testing.assert_allclose(_canonical(quats), _canonical(truth.rest_rotations), atol=1e-7)
    np.testing.assert_allclose(trans, truth.rest_translations, atol=1e-6)
    np.testing.assert_allclose(morphs, truth.morph_default_weights[: len(morphs)], atol=1e-7)


def test_rest_pose_skinning_puts_vertices_where_the_writer_did(character):
    """Armature scale (Mixamo's 0.01) applies through the joints, not the mesh node."""
    truth, asset = character
    if truth.morph_target_names:  # default morph weights move the body; compare without them
        q, t, m = asset.layout.split(asset.rest_weights)
        w = asset.layout.join(q, t, np.zeros_like(m))
    else:
        w = asset.rest_weights
    posed = np.concatenate([pos for _, pos, _ in asset.deform(w)])
    np.testing.assert_allclose(posed, truth.rest_world_positions, atol=2e-5)


def test_linear_channels_interpolate_by_slerp_and_leave_other_joints_at_rest(character):
    truth, asset = character
    walk = truth.animations["Walk"]
    joint, channel = next(iter(walk.channels.items()))
    times, values = channel["rotation"]
    t = np.array([times[3], (times[3] + times[4]) / 2])
    w = asset.weights_at("Walk", t)
    q = _quats(asset, w, joint)
    np.testing.assert_allclose(_canonical(q[0]), _canonical(values[3]), atol=1e-7)
    expected = _slerp(
        values[3] / np.linalg.norm(values[3]), values[4] / np.linalg.norm(values[4]), 0.5
    )
    np.testing.assert_allclose(_canonical(q[1]), _canonical(expected), atol=1e-6)
    still = next(n for n in truth.joint_names if n not in walk.channels)
    rest = _quats(asset, asset.rest_weights, still)
    np.testing.assert_allclose(_quats(asset, w, still), np.stack([rest, rest]), atol=1e-12)


def test_step_channels_hold_the_previous_key(character):
    truth, asset = character
    joint, channel = next(iter(truth.animations["Wave"].channels.items()))
    path = "rotation" if "rotation" in channel else "translation"
    times, values = channel[path]
    t = np.array([times[1], times[1] + 0.9 * (times[2] - times[1]), times[2]])
    quats, trans, _ = asset.layout.split(asset.weights_at("Wave", t))
    slot = asset.layout.node_names.index(joint)
    got = (quats if path == "rotation" else trans)[:, slot]
    want = values[[1, 1, 2]]
    if path == "rotation":
        got, want = _canonical(got), _canonical(want)
    np.testing.assert_allclose(got, want, atol=1e-7)


def test_cubic_spline_channels_follow_the_hermite_spline(character):
    truth, asset = character
    joint, channel = next(iter(truth.animations["Cubic"].channels.items()))
    path = "translation" if "translation" in channel else "rotation"
    times, values = channel[path]
    triplets = values.reshape(len(times), 3, -1)  # in-tangent, value, out-tangent
    k, u = 2, 0.3
    dt = times[k + 1] - times[k]
    p0, m0 = triplets[k, 1], triplets[k, 2] * dt
    p1, m1 = triplets[k + 1, 1], triplets[k + 1, 0] * dt
    h = (2 * u**3 - 3 * u**2 + 1) * p0 + (u**3 - 2 * u**2 + u) * m0
    h += (-2 * u**3 + 3 * u**2) * p1 + (u**3 - u**2) * m1
    quats, trans, _ = asset.layout.split(asset.weights_at("Cubic", [times[k] + u * dt]))
    slot = asset.layout.node_names.index(joint)
    if path == "translation":
        np.testing.assert_allclose(trans[0, slot], h, atol=1e-6)
    else:
        np.testing.assert_allclose(_canonical(quats[0, slot]), _canonical(h), atol=1e-6)


def test_pbr_material_and_texture(tmp_path):
    truth = gb.build_mixamo_character(tmp_path / "hero.glb", vertices=300)
    doc = load_asset(truth.path).document
    m = doc.materials[0]
    np.testing.assert_allclose(m.base_color_factor, truth.material.base_color_factor, atol=1e-7)
    assert m.metallic_factor == pytest.approx(truth.material.metallic_factor)
    assert m.roughness_factor == pytest.approx(truth.material.roughness_factor)
    assert m.normal_texture is not None
    assert m.normal_texture.scale == pytest.approx(truth.material.normal_scale)
    image = doc.images[doc.textures[m.base_color_texture.texture].image]
    rgba = np.asarray(Image.open(io.BytesIO(image.data)).convert("RGBA"))
    np.testing.assert_array_equal(rgba, truth.material.base_color_image)


def test_morph_head_weights_and_vertex_layout(tmp_path):
    truth = gb.build_morph_head(tmp_path / "head.glb", vertices=400, targets=6)
    asset = load_asset(truth.path, kind="avatar")
    assert asset.layout.morph_count == 6
    assert [n.split("/")[-1] for n in asset.layout.morph_names] == truth.target_names
    w = asset.weights_at(truth.animation_name, [truth.animation.duration / 3])[0]
    _, _, morphs = asset.layout.split(w)
    local = truth.positions + np.einsum("k,kvd->vd", morphs, truth.position_deltas)
    x, y, z, s = truth.node_rotation
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * s), 2 * (x * z + y * s)],
            [2 * (x * y + z * s), 1 - 2 * (x * x + z * z), 2 * (y * z - x * s)],
            [2 * (x * z - y * s), 2 * (y * z + x * s), 1 - 2 * (x * x + y * y)],
        ]
    )
    expected = local @ rot.T + truth.node_translation
    got = asset.vertex_controls(w)
    assert got.shape == (3 * truth.vertex_count,)
    np.testing.assert_allclose(got.reshape(-1, 3), expected, atol=1e-5)


def test_gltf_with_external_files_and_data_uri_match_the_glb(tmp_path):
    glb = load_asset(gb.build_mixamo_character(tmp_path / "c.glb", **gb.SMALL_CHARACTER).path)
    ext = load_asset(gb.build_gltf_separate(tmp_path / "ext"))
    uri = load_asset(gb.build_gltf_separate(tmp_path / "uri", data_uri=True))
    t = np.linspace(0, 1, 7)
    for other in (ext, uri):
        np.testing.assert_allclose(other.weights_at("Walk", t), glb.weights_at("Walk", t))
        np.testing.assert_array_equal(
            other.vertex_controls(other.rest_weights), glb.vertex_controls(glb.rest_weights)
        )
        assert [i.data for i in other.document.images] == [i.data for i in glb.document.images]


def test_static_prop_with_matrix_and_triangle_strip(tmp_path):
    truth = gb.build_static_prop(tmp_path / "crate.glb")
    asset = load_asset(truth.path, kind="prop")
    assert asset.layout.dims == 0
    ((prim, pos, _),) = asset.deform(asset.rest_weights)
    np.testing.assert_array_equal(prim.indices.reshape(-1, 3), truth.triangles)
    expected = truth.positions @ truth.matrix[:3, :3].T + truth.matrix[:3, 3]
    np.testing.assert_allclose(pos, expected, atol=1e-6)


# ---- round trip: everything the loader reads survives save and load -------------------


def _every_fixture(folder: Path) -> list[Path]:
    paths = [
        gb.build_mixamo_character(folder / f"{name}.glb", vertices=400, **opts).path
        for name, opts in CHARACTER_VARIANTS.items()
    ]
    paths.append(gb.build_morph_head(folder / "head.glb", vertices=300).path)
    paths.append(gb.build_static_prop(folder / "prop.glb").path)
    paths.append(gb.build_gltf_separate(folder / "ext"))
    paths.append(gb.build_gltf_separate(folder / "uri", data_uri=True))
    return paths


def _assert_same_mesh(a: Asset, b: Asset) -> None:
    prims_a = [p for m in a.document.meshes for p in m.primitives]
    prims_b = [p for m in b.document.meshes for p in m.primitives]
    assert len(prims_a) == len(prims_b)
    for pa, pb in zip(prims_a, prims_b, strict=True):
        np.testing.assert_array_equal(pa.positions, pb.positions)
        np.testing.assert_array_equal(pa.indices, pb.indices)
        for attr in ("normals", "uvs", "weights"):
            va, vb = getattr(pa, attr), getattr(pb, attr)
            assert (va is None) == (vb is None)
            if va is not None:
                np.testing.assert_array_equal(va, vb)
        if pa.joints is not None:  # joints with zero weight carry no meaning
            used = pa.weights > 0
            np.testing.assert_array_equal(pa.joints[used], pb.joints[used])
        assert len(pa.targets) == len(pb.targets)
        for ta, tb in zip(pa.targets, pb.targets, strict=True):
            np.testing.assert_array_equal(ta.positions, tb.positions)


def test_every_fixture_round_trips_with_the_same_weights_and_mesh(tmp_path):
    for path in _every_fixture(tmp_path / "in"):
        first = load_asset(path)
        saved = first.save(tmp_path / "out" / f"{path.parent.name}_{path.stem}.glb")
        again = load_asset(saved)
        assert again.layout == first.layout, path
        for anim in [None] + [a.name for a in first.animations]:
            t = np.linspace(0, max((a.duration for a in first.animations), default=0), 13)
            np.testing.assert_allclose(
                again.weights_at(anim, t), first.weights_at(anim, t), atol=1e-6, err_msg=str(path)
            )
        _assert_same_mesh(first, again)
        assert [i.data for i in again.document.images] == [i.data for i in first.document.images]
        assert [m.base_color_texture for m in again.document.materials] == [
            m.base_color_texture for m in first.document.materials
        ]


def test_saved_files_pass_the_khronos_validator(tmp_path, kit_character):
    outputs = [kit_character.save(tmp_path / "kit.glb")]
    for path in _every_fixture(tmp_path / "in"):
        outputs.append(load_asset(path).save(tmp_path / f"{path.parent.name}_{path.stem}.glb"))
    for report in validate(*outputs):
        assert report["errors"] == 0, report
