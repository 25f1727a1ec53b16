import numpy as np

from revi.scene import Asset
from revi.scene.gltf_write import document_to_glb
from revi.scene.kit.background import build_stage
from revi.scene.kit.humanoid import build_humanoid
from revi.scene.kit.motion import MOTIONS, build_motion
from revi.scene.kit.rig import mixamo_joints


def test_rig_has_mixamos_65_joints_parents_first():
    joints = mixamo_joints()
    assert len(joints) == 65
    seen = set()
    for j in joints:
        assert j.parent is None or j.parent in seen
        seen.add(j.name)
    fingers = [j for j in joints if "Hand" in j.name and j.name[-1].isdigit()]
    assert len(fingers) == 2 * 5 * 4


def test_humanoid_skin_is_smooth_and_normalised():
    doc = build_humanoid(seed=1, vertices=2000)
    prim = doc.meshes[0].primitives[0]
    assert 1500 <= prim.vertex_count <= 2500
    np.testing.assert_allclose(prim.weights.sum(axis=1), 1.0, atol=1e-6)
    assert prim.weights.shape[1] == 4
    blended = (prim.weights > 0).sum(axis=1) > 1
    assert 0.2 < blended.mean() < 0.9  # joints bend smoothly, bones stay rigid


def test_same_seed_same_bytes_other_seed_other_character():
    a = build_humanoid(seed=5, vertices=500)
    a.animations.append(build_motion(a, "walk", 1.0, seed=5))
    b = build_humanoid(seed=5, vertices=500)
    b.animations.append(build_motion(b, "walk", 1.0, seed=5))
    assert document_to_glb(a) == document_to_glb(b)
    c = build_humanoid(seed=6, vertices=500)
    assert document_to_glb(c) != document_to_glb(a)


def test_every_motion_animates_a_455_vector_and_stays_on_its_feet():
    doc = build_humanoid(seed=2, vertices=500)
    for kind in MOTIONS:
        doc.animations.append(build_motion(doc, kind, 1.0, seed=3))
    asset = Asset("h", "character", doc)
    for kind in MOTIONS:
        w = asset.weights_at(kind, np.linspace(0, 1, 11))
        assert w.shape == (11, 455)
        low = asset.bounds(w)[:, 0, 1]
        assert np.all(low > -0.1) and np.all(low < 0.1), kind  # feet near the floor


def test_stage_is_a_textured_background():
    doc = build_stage(seed=0)
    asset = Asset("stage", "background", doc)
    assert asset.layout.dims == 0
    assert len(doc.images) == 3 and all(m.base_color_texture for m in doc.materials)
