"""Procedural humanoid characters on the Mixamo 65-joint rig, smoothly skinned."""

from __future__ import annotations

import numpy as np

from revi.scene.kit.rig import MIXAMO_PREFIX, mixamo_joints
from revi.scene.kit.shapes import Piece, merge, sphere, tube
from revi.scene.kit.textures import cloth
from revi.scene.model import Document, Material, Mesh, Node, Primitive, Skin, Texture, TextureRef

# Tube radii (start, end) in metres by the bone's parent joint name.
RADII = {
    "Hips": (0.13, 0.12),
    "Spine": (0.12, 0.13),
    "Spine1": (0.13, 0.14),
    "Spine2": (0.12, 0.06),
    "Neck": (0.05, 0.05),
    "Shoulder": (0.05, 0.05),
    "Arm": (0.05, 0.04),
    "ForeArm": (0.04, 0.03),
    "Hand": (0.03, 0.02),
    "UpLeg": (0.08, 0.06),
    "Leg": (0.055, 0.045),
    "Foot": (0.04, 0.035),
    "ToeBase": (0.035, 0.03),
}
FINGER_RADIUS = (0.009, 0.007)


def _radius(name: str, scale: float) -> tuple[float, float]:
    bare = name.removeprefix("Left").removeprefix("Right")
    r = FINGER_RADIUS if "Hand" in bare and bare != "Hand" else RADII.get(bare, (0.03, 0.03))
    return r[0] * scale, r[1] * scale


def build_humanoid(
    seed: int = 0, vertices: int = 4000, name: str = "humanoid", prefix: str = MIXAMO_PREFIX
) -> Document:
    """A skinned character: one tube per bone and an ellipsoid head, about `vertices` big.

    Body proportions (height, girth) and clothing colour come from `seed`.
    """
    rng = np.random.default_rng(seed)
    height, girth = rng.uniform(0.9, 1.1), rng.uniform(0.85, 1.25)
    joints = mixamo_joints()
    index = {j.name: i for i, j in enumerate(joints)}
    parent = [index[j.parent] if j.parent else -1 for j in joints]
    offsets = np.array([j.offset for j in joints]) * height
    rest = offsets.copy()
    for i, p in enumerate(parent):  # parents come first, so one pass accumulates
        if p >= 0:
            rest[i] = rest[p] + offsets[i]
    budget = max(vertices / 66, 12)
    sides = int(np.clip(round(np.sqrt(budget * 1.5)), 4, 48))
    rings = int(np.clip(round(budget / sides), 3, 64))

    pieces: list[Piece] = []
    bone_of: list[tuple[int, int]] = []  # per piece: (joint it follows, child joint)
    for c, p in enumerate(parent):
        if p < 0 or joints[p].name == "Head":
            continue
        pieces.append(tube(rest[p], rest[c], _radius(joints[p].name, girth), rings, sides))
        bone_of.append((p, c))
    head, top = index["Head"], index["HeadTop_End"]
    centre = (rest[head] + rest[top]) / 2
    pieces.append(sphere(centre, np.array([0.09, 0.12, 0.1]) * height, rings + 4, sides))
    bone_of.append((head, head))

    joint_ids, weights = _skin_weights(pieces, bone_of, parent)
    body = merge(pieces)
    prim = Primitive(
        positions=body.positions,
        indices=body.indices,
        normals=body.normals,
        uvs=body.uvs,
        joints=joint_ids,
        weights=weights,
        material=0,
    )
    nodes = [Node(name=f"{prefix}{j.name}", translation=offsets[i]) for i, j in enumerate(joints)]
    for i, p in enumerate(parent):
        if p >= 0:
            nodes[p].children.append(i)
    armature = len(nodes)
    mesh_node = armature + 1
    # The skinned mesh node is a root: parent transforms never move a skinned mesh.
    nodes.append(Node(name="Armature", children=[index["Hips"]]))
    nodes.append(Node(name=f"{name}_body", mesh=0, skin=0))
    inverse_bind = np.tile(np.eye(4), (len(joints), 1, 1))
    inverse_bind[:, :3, 3] = -rest
    colour = tuple(int(v) for v in rng.integers(40, 220, size=3))
    return Document(
        nodes=nodes,
        roots=[armature, mesh_node],
        meshes=[Mesh(f"{name}_body", [prim])],
        skins=[Skin("skin", list(range(len(joints))), inverse_bind, skeleton=index["Hips"])],
        materials=[
            Material(
                "clothing",
                metallic_factor=0.0,
                roughness_factor=float(rng.uniform(0.5, 0.9)),
                base_color_texture=TextureRef(0),
            )
        ],
        textures=[Texture(0)],
        images=[cloth(rng, 64, colour, int(rng.integers(4, 12)))],
    )


def _skin_weights(
    pieces: list[Piece], bone_of: list[tuple[int, int]], parent: list[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Up to 4 influences per vertex: the bone's joint, blended with its parent near the
    start and with its child near the end, so joints bend smoothly."""
    joint_rows, weight_rows = [], []
    for piece, (j, child) in zip(pieces, bone_of, strict=True):
        s = piece.along
        w_parent = np.clip((0.3 - s) / 0.3, 0, 1) * 0.5 if parent[j] >= 0 else np.zeros_like(s)
        w_child = np.clip((s - 0.7) / 0.3, 0, 1) * 0.5 if child != j else np.zeros_like(s)
        w_self = 1.0 - w_parent - w_child
        v = len(s)
        ids = np.zeros((v, 4), np.uint16)
        ids[:, 0], ids[:, 1], ids[:, 2] = j, max(parent[j], 0), child
        joint_rows.append(ids)
        weight_rows.append(np.stack([w_self, w_parent, w_child, np.zeros(v)], axis=1))
    return np.concatenate(joint_rows), np.concatenate(weight_rows).astype(np.float32)
