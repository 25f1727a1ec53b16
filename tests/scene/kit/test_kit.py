import numpy as np

from revi.scene import Asset
from revi.scene.gltf_write import document_to_glb
from revi.scene.kit.background import build_stage
from revi.scene.kit.humanoid import build_humanoid
from revi.scene.kit.motion import build_motion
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
    assert 1500 <= Asset("h", "character", doc).vertex_count <= 2500
    weights = np.concatenate([p.weights for p in doc.meshes[0].primitives])
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-6)
    assert weights.shape[1] == 4
    blended = (weights > 0).sum(axis=1) > 1
    assert 0.2 < blended.mean() < 0.9  # joints bend smoothly, bones stay rigid


def test_same_seed_same_bytes_other_seed_other_character():
    a = build_humanoid(seed=5, vertices=500)
    a.animations.append(build_motion(a, "walk-1", 1.0))
    b = build_humanoid(seed=5, vertices=500)
    b.animations.append(build_motion(b, "walk-1", 1.0))
    assert document_to_glb(a) == document_to_glb(b)
    c = build_humanoid(seed=6, vertices=500)
    assert document_to_glb(c) != document_to_glb(a)


def test_stage_is_a_textured_background():
    doc = build_stage(seed=0)
    asset = Asset("stage", "background", doc)
    assert asset.layout.dims == 0
    assert all(m.base_color_texture for m in doc.materials)
