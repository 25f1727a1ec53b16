"""The procedural kit: what each item carries, and that other tools accept its files."""

import itertools

import numpy as np
import pygltflib
import pytest
from tests.gltf_validator import validate

from revi.scene import Asset, load_asset
from revi.scene.gltf_write import document_to_glb, save_document
from revi.scene.inspect import asset_info
from revi.scene.kit.avatar import (
    ARKIT_SHAPES,
    CORRECTIVES,
    avatar_catalog,
    build_head_avatar,
    talking_animation,
)
from revi.scene.kit.background import BACKGROUNDS, build_background
from revi.scene.kit.humanoid import build_humanoid, character_catalog
from revi.scene.kit.motion import FOOT_JOINTS, build_motion, joint_limit, motion_library
from revi.scene.kit.rig import mixamo_joints
from revi.scene.transforms import canonical_quaternions


def test_rig_has_mixamos_65_joints_parents_first():
    joints = mixamo_joints()
    assert len(joints) == 65
    seen = set()
    for j in joints:
        assert j.parent is None or j.parent in seen
        seen.add(j.name)
    fingers = [j for j in joints if "Hand" in j.name and j.name[-1].isdigit()]
    assert len(fingers) == 2 * 5 * 4


def test_all_18_characters_have_455_dims_and_differ_in_size():
    catalog = character_catalog()
    assert len(catalog) == 18 and len({c.name for c in catalog}) == 18
    counts = []
    for spec in catalog:
        info = asset_info(Asset(spec.name, "character", build_humanoid(spec.seed, spec.vertices)))
        assert (info.joints, info.control_dims) == (65, 455)
        assert abs(info.vertices - spec.vertices) < 0.2 * spec.vertices, spec
        assert info.materials == 5 and info.textures == 15  # base, normal, roughness each
        counts.append(info.vertices)
    assert min(counts) < 2500 and max(counts) > 27000


def test_humanoid_skin_is_smooth_and_normalised():
    doc = build_humanoid(seed=1, vertices=2000)
    weights = np.concatenate([p.weights for p in doc.meshes[0].primitives])
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-6)
    assert weights.shape[1] == 4
    blended = (weights > 0).sum(axis=1) > 1
    assert 0.2 < blended.mean() < 0.9  # joints bend smoothly, bones stay rigid


def test_same_seed_same_bytes_other_seed_other_character():
    def make(seed):
        doc = build_humanoid(seed=seed, vertices=500)
        doc.animations.append(build_motion(doc, "walk-1", 1.0))
        return document_to_glb(doc)

    assert make(5) == make(5)
    assert make(6) != make(5)


@pytest.fixture(scope="module")
def dancer() -> Asset:
    doc = build_humanoid(seed=4, vertices=600)
    doc.animations += [build_motion(doc, m, 4.0) for m in motion_library()]
    return Asset("dancer", "character", doc)


def test_motion_library_has_21_tagged_sequences_split_19_2():
    lib = motion_library()
    assert len(lib) == 21 and len({m.name for m in lib}) == 21
    assert {m.kind for m in lib} == {"idle", "walk", "run", "wave", "talk", "dance", "sit"}
    assert sum(m.split == "train" for m in lib) == 19
    assert {m.name for m in lib if m.split == "test"} == {"walk-3", "talk-3"}
    assert all(m.kind in m.tags and m.split in m.tags for m in lib)


def test_no_two_sequences_alike(dancer):
    t = np.linspace(0, 4, 41)
    ws = {a.name: dancer.weights_at(a.name, t) for a in dancer.animations}
    for (a, wa), (b, wb) in itertools.combinations(ws.items(), 2):
        assert np.abs(wa - wb).max() > 0.05, (a, b)


def test_joints_stay_within_limits(dancer):
    """Each joint's rotation angle is within what its Euler limits allow."""
    t = np.linspace(0, 4, 81)
    for anim in dancer.animations:
        quats, _, _ = dancer.layout.split(dancer.weights_at(anim.name, t))
        for k, name in enumerate(dancer.layout.node_names):
            bare = name.split(":")[-1]
            if bare == "Hips":
                continue  # its yaw follows the path
            limit = np.abs(joint_limit(bare)).max(axis=1)
            q = canonical_quaternions(quats[:, k])
            angle = 2 * np.arccos(np.clip(q[:, 3], -1, 1))
            assert angle.max() <= np.linalg.norm(limit) + 1e-6, (anim.name, name)


def test_feet_never_go_through_the_floor(dancer):
    feet = [dancer.layout.node_ids[dancer.layout.node_names.index(f"mixamorig:{j}")]
            for j in FOOT_JOINTS]  # fmt: skip
    rest = dancer.node_matrices(dancer.rest_weights[None])[0, feet, 1, 3].min()
    t = np.linspace(0, 4, 121)
    for anim in dancer.animations:
        low = dancer.node_matrices(dancer.weights_at(anim.name, t))[:, feet, 1, 3].min(axis=1)
        np.testing.assert_allclose(low, rest, atol=1e-6, err_msg=anim.name)


def test_locomotion_follows_a_path_on_the_ground(dancer):
    t = np.linspace(0.0, 4.0, 41)
    for m in motion_library():
        hips = dancer.node_matrices(dancer.weights_at(m.name, t))[:, dancer.layout.node_ids[0]]
        travel = np.linalg.norm(np.diff(hips[:, [0, 2], 3], axis=0), axis=1).sum()
        assert (travel > 1.0) == (m.path != "none"), m.name


def test_every_joint_with_a_child_moves_on_three_axes_like_captured_motion(dancer):
    t = np.linspace(0.0, 4.0, 61)
    quats, _, _ = dancer.layout.split(dancer.weights_at("talk-1", t))
    for k, name in enumerate(dancer.layout.node_names):
        bare = name.split(":")[-1]
        if bare.endswith("_End") or bare[-1] == "4":  # end joints carry no motion
            continue
        spread = canonical_quaternions(quats[:, k])[:, :3].std(axis=0)
        assert np.all(spread > 1e-4), (name, spread)


def test_in_place_keeps_the_body_motion_and_drops_the_path():
    doc = build_humanoid(seed=4, vertices=600)
    doc.animations += [build_motion(doc, "walk-2", 3.0), build_motion(doc, "walk-2", 3.0, True)]
    asset = Asset("walker", "character", doc)
    t = np.linspace(0.0, 3.0, 31)
    free, fixed = (asset.weights_at(i, t) for i in (0, 1))
    quats, trans, _ = asset.layout.split(fixed)
    assert np.ptp(trans[:, 0, [0, 2]], axis=0).max() == 0  # no travel
    assert np.ptp(trans[:, 0, 1]) > 0.005  # the hips still bob
    arms = asset.layout.node_names.index("mixamorig:LeftArm")
    np.testing.assert_allclose(asset.layout.split(free)[0][:, arms], quats[:, arms])


@pytest.fixture(scope="module")
def head() -> Asset:
    spec = avatar_catalog()[0]
    doc = build_head_avatar(spec.seed, spec.name)
    doc.animations.append(talking_animation(doc, 6.0, seed=1))
    return Asset(spec.name, "avatar", doc)


def test_head_avatars_carry_50_named_shapes_and_about_7k_vertices(head):
    assert len(avatar_catalog()) == 5
    info = asset_info(head)
    assert info.morph_targets >= 50
    assert 6500 <= info.vertices <= 7500
    names = [n.split("/")[-1] for n in head.layout.morph_names]
    assert names[: len(ARKIT_SHAPES)] == list(ARKIT_SHAPES)
    assert 3 * info.vertices > 20000  # the per-vertex n, like the paper's 21918


def test_avatars_differ_in_shape_and_skin():
    a, b = (build_head_avatar(s.seed, s.name) for s in avatar_catalog()[:2])
    pa, pb = a.meshes[0].primitives[0], b.meshes[0].primitives[0]
    assert np.abs(pa.positions - pb.positions).max() > 0.003
    assert a.images[0].data != b.images[0].data


def test_per_vertex_data_is_not_linear_in_the_blendshape_weights(head):
    """Fit vertices ~ linear(base weights): the correctives leave a residual."""
    t = np.linspace(0, 6, 181)
    w = head.weights_at(0, t)
    _, _, morphs = head.layout.split(w)
    head_only = head.layout.join(*head.layout.split(w)[:2], morphs)
    q, tr, _ = head.layout.split(head_only)
    still = head.layout.join(np.tile([0, 0, 0, 1.0], q.shape[:-1] + (1,)), tr, morphs)
    verts = np.stack([head.vertex_controls(x) for x in still])  # (F, 3V), no head motion
    base = morphs[:, : len(ARKIT_SHAPES)]
    design = np.concatenate([base, np.ones((len(base), 1))], axis=1)
    coef, *_ = np.linalg.lstsq(design, verts, rcond=None)
    residual = np.abs(design @ coef - verts).max()
    assert residual > 1e-4  # metres: a tenth of a millimetre and more
    corr = morphs[:, len(ARKIT_SHAPES) :]
    for k, (_, (x, y)) in enumerate(CORRECTIVES):
        ix, iy = ARKIT_SHAPES.index(x), ARKIT_SHAPES.index(y)
        np.testing.assert_allclose(corr[:, k], base[:, ix] * base[:, iy], atol=1e-9)


def test_talking_moves_the_mouth_blinks_and_turns_the_head(head):
    t = np.linspace(0, 6, 181)
    quats, _, morphs = head.layout.split(head.weights_at(0, t))
    names = [n.split("/")[-1] for n in head.layout.morph_names]
    assert morphs[:, names.index("jawOpen")].max() > 0.3
    assert morphs[:, names.index("eyeBlinkLeft")].max() > 0.9
    assert morphs[:, names.index("browInnerUp")].max() > 0.1
    assert np.ptp(quats[:, 0], axis=0).max() > 0.02


def test_backgrounds_are_rich_and_textured():
    assert {"room", "street", "arena"} <= set(BACKGROUNDS)
    for name in ("room", "street", "arena"):
        asset = Asset(name, "background", build_background(name))
        assert asset.triangle_count > 10000, name
        assert len(asset.document.images) >= 20, name
        assert all(m.base_color_texture for m in asset.document.materials)


def test_kit_files_pass_independent_readers(tmp_path, head):
    """pygltflib reads every kit file, and the Khronos validator finds no error."""
    docs = {
        "character": build_humanoid(seed=9, vertices=1500),
        "head": head.document,
        **{name: build_background(name) for name in ("room", "street", "arena")},
    }
    docs["character"].animations.append(build_motion(docs["character"], "dance-1", 1.0))
    paths = [save_document(doc, tmp_path / f"{name}.glb") for name, doc in docs.items()]
    for path in paths:
        gltf = pygltflib.GLTF2().load(str(path))
        assert gltf.meshes and gltf.asset.version == "2.0"
        assert load_asset(path).layout == Asset("x", "prop", docs[path.stem]).layout
    for report in validate(*paths):
        assert report["errors"] == 0, report
