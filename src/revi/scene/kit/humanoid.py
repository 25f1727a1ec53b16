"""Procedural humanoid characters on the Mixamo 65-joint rig, smoothly skinned.

A character is one tube per bone (elliptic for the torso), an ellipsoid head and hair,
split into clothing regions (skin, shirt, trousers, shoes, hair), each a primitive with its
own PBR texture set. Proportions, colours, patterns, sleeve length, texture size and
vertex count come from the seed, so characters differ in render cost and video bitrate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revi.scene.kit.builder import DocumentBuilder, primitive
from revi.scene.kit.rig import MIXAMO_PREFIX, mixamo_joints
from revi.scene.kit.shapes import Piece, merge, sphere, tube
from revi.scene.kit.textures import fabric, skin, surface
from revi.scene.model import Document, Node, Skin

REGIONS = ("skin", "shirt", "trousers", "shoes", "hair")
# Tube radii (start, end) in metres by the bone's joint name (sides stripped).
RADII = {
    "Hips": (0.13, 0.12),
    "Spine": (0.12, 0.125),
    "Spine1": (0.125, 0.135),
    "Spine2": (0.12, 0.06),
    "Neck": (0.05, 0.05),
    "Shoulder": (0.05, 0.05),
    "Arm": (0.05, 0.04),
    "ForeArm": (0.04, 0.03),
    "Hand": (0.03, 0.02),
    "UpLeg": (0.08, 0.06),
    "Leg": (0.055, 0.045),
    "Foot": (0.045, 0.04),
    "ToeBase": (0.04, 0.035),
}
FINGER_RADIUS = (0.009, 0.007)
LEFT_LEG_CHAIN = ("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase")
SOLE = 0.035  # metres from the toe-base joint down to the bottom of the shoe
TORSO = ("Hips", "Spine", "Spine1", "Spine2")
SKIN_TONES = ((241, 194, 167), (224, 172, 105), (198, 134, 66), (141, 85, 36), (94, 58, 38))
NAMES = (
    "ada",
    "ben",
    "cleo",
    "dev",
    "eli",
    "fay",
    "gus",
    "hana",
    "ivo",
    "jun",
    "kai",
    "lea",
    "milo",
    "nia",
    "omar",
    "pia",
    "quin",
    "rosa",
)


@dataclass(frozen=True)
class CharacterSpec:
    name: str
    seed: int
    vertices: int


def character_catalog() -> list[CharacterSpec]:
    """The kit's 18 characters, from 2k to 30k vertices (the paper's 18 characters)."""
    counts = np.geomspace(2000, 30000, len(NAMES)).round(-2).astype(int)
    return [
        CharacterSpec(n, 100 + i, int(v))
        for i, (n, v) in enumerate(zip(NAMES, counts, strict=True))
    ]


def _bare(name: str) -> str:
    return name.removeprefix("Left").removeprefix("Right")


def _radius(name: str, girth: float) -> tuple[float, float]:
    bare = _bare(name)
    r = FINGER_RADIUS if "Hand" in bare and bare != "Hand" else RADII.get(bare, (0.03, 0.03))
    return r[0] * girth, r[1] * girth


def _region(joint: str, short_sleeves: bool) -> str:
    bare = _bare(joint)
    if "Hand" in bare or bare == "Neck" or (bare == "ForeArm" and short_sleeves):
        return "skin"
    if bare in ("UpLeg", "Leg"):
        return "trousers"
    if bare in ("Foot", "ToeBase"):
        return "shoes"
    return "shirt"


def _rest_offsets(rng: np.random.Generator) -> np.ndarray:
    """Joint offsets of a body with random height, shoulder width and leg length."""
    joints = mixamo_joints()
    offsets = np.array([j.offset for j in joints])
    height, shoulders, legs = rng.uniform(0.9, 1.1), rng.uniform(0.9, 1.15), rng.uniform(0.94, 1.06)
    for i, j in enumerate(joints):
        bare = _bare(j.name)
        if bare in ("Shoulder", "Arm"):
            offsets[i, 0] *= shoulders
        if bare in ("Leg", "Foot"):
            offsets[i, 1] *= legs
    offsets *= height
    # Hips at the height that puts the toe bases on the floor, with room for the sole.
    chain = [i for i, j in enumerate(joints) if j.name in LEFT_LEG_CHAIN]
    offsets[0, 1] = -offsets[chain, 1].sum() + SOLE
    return offsets


def _allocate(lengths: np.ndarray, radii: np.ndarray, vertices: int) -> list[tuple[int, int]]:
    """(rings, sides) per bone, vertices shared in proportion to surface area."""
    area = lengths * radii
    budget = vertices * area / area.sum()
    out = []
    for b, length, r in zip(budget, lengths, radii, strict=True):
        sides = int(np.clip(round(np.sqrt(b * 2 * np.pi * r / max(length, 1e-3))), 4, 64))
        out.append((int(np.clip(round(b / sides), 3, 96)), sides))
    return out


def build_humanoid(
    seed: int = 0, vertices: int = 4000, name: str = "humanoid", prefix: str = MIXAMO_PREFIX
) -> Document:
    """A skinned, textured character of about `vertices` vertices."""
    rng = np.random.default_rng(seed)
    joints = mixamo_joints()
    index = {j.name: i for i, j in enumerate(joints)}
    parent = [index[j.parent] if j.parent else -1 for j in joints]
    offsets = _rest_offsets(rng)
    girth = rng.uniform(0.85, 1.3)
    short_sleeves = bool(rng.random() < 0.4)
    rest = offsets.copy()
    for i, p in enumerate(parent):  # parents come first, so one pass accumulates
        if p >= 0:
            rest[i] = rest[p] + offsets[i]

    bones = [(p, c) for c, p in enumerate(parent) if p >= 0 and joints[p].name != "Head"]
    lengths = np.array([np.linalg.norm(rest[c] - rest[p]) for p, c in bones])
    radii = np.array([np.mean(_radius(joints[p].name, girth)) for p, _ in bones])
    head_budget = 0.12 * vertices
    plan = _allocate(lengths, radii, int(vertices - 2 * head_budget))
    by_region: dict[str, list[tuple[Piece, int, int]]] = {r: [] for r in REGIONS}
    for (p, c), (rings, sides) in zip(bones, plan, strict=True):
        aspect = (1.3, 0.8) if _bare(joints[p].name) in TORSO else (1.0, 1.0)
        piece = tube(rest[p], rest[c], _radius(joints[p].name, girth), rings, sides, aspect)
        by_region[_region(joints[p].name, short_sleeves)].append((piece, p, c))
    head, top = index["Head"], index["HeadTop_End"]
    centre = (rest[head] + rest[top]) / 2
    n = int(np.sqrt(head_budget))
    radii3 = np.array([0.085, 0.115, 0.1]) * rng.uniform(0.95, 1.08)
    by_region["skin"].append((sphere(centre, radii3, n, n), head, head))
    if rng.random() < 0.85:
        hair = sphere(centre + np.array([0, 0.025, -0.012]), radii3 * [1.08, 0.95, 1.1], n, n)
        keep = hair.positions[:, 1] > centre[1] - 0.02  # a cap: the upper part only
        by_region["hair"].append((_crop(hair, keep), head, head))

    b = DocumentBuilder()
    nodes = [Node(name=f"{prefix}{j.name}", translation=offsets[i]) for i, j in enumerate(joints)]
    for node in nodes:
        b.node(node, root=False)
    for i, p in enumerate(parent):
        if p >= 0:
            nodes[p].children.append(i)
    b.node(Node(name="Armature", children=[index["Hips"]]))
    materials = _materials(b, rng, vertices)
    prims = []
    for region, pieces in by_region.items():
        if not pieces:
            continue
        ids, weights = _skin_weights(pieces, parent)
        body = merge([pc for pc, _, _ in pieces])
        prims.append(primitive(body, materials[region], joints=ids, weights=weights))
    mesh = b.mesh(f"{name}_body", prims)
    # The skinned mesh node is a root: parent transforms never move a skinned mesh.
    b.node(Node(name=f"{name}_body", mesh=mesh, skin=0))
    inverse_bind = np.tile(np.eye(4), (len(joints), 1, 1))
    inverse_bind[:, :3, 3] = -rest
    b.doc.skins.append(Skin("skin", list(range(len(joints))), inverse_bind, skeleton=index["Hips"]))
    return b.doc


def _crop(piece: Piece, keep: np.ndarray) -> Piece:
    """The part of a piece whose triangles have all their vertices in `keep`."""
    tris = piece.indices.reshape(-1, 3)
    tris = tris[keep[tris].all(axis=1)]
    used = np.unique(tris)
    remap = np.full(len(keep), -1)
    remap[used] = np.arange(used.size)
    return Piece(
        piece.positions[used],
        piece.normals[used],
        piece.uvs[used],
        remap[tris].reshape(-1).astype(np.uint32),
        piece.along[used],
    )


def _materials(b: DocumentBuilder, rng: np.random.Generator, vertices: int) -> dict[str, int]:
    """One PBR texture set per region; bigger characters get bigger textures."""
    size = 64 if vertices < 5000 else 128 if vertices < 15000 else 256
    tone = np.array(SKIN_TONES[int(rng.integers(len(SKIN_TONES)))], float)
    patterns = ("plain", "stripes", "checks", "dots")

    def colour() -> tuple:
        return tuple(float(v) for v in rng.integers(30, 230, size=3))

    sets = {
        "skin": skin(rng, size, tuple(tone)),
        "shirt": fabric(rng, size, colour(), patterns[int(rng.integers(4))]),
        "trousers": fabric(rng, size, colour(), patterns[int(rng.integers(2))]),
        "shoes": surface(rng, max(32, size // 2), "plaster", colour()),
        "hair": surface(rng, max(32, size // 2), "leaves", tuple(rng.integers(10, 120, 3) * 1.0)),
    }
    # The hair is an open cap: seen from below, its inside must show.
    return {r: b.material(r, t, double_sided=r == "hair") for r, t in sets.items()}


def _skin_weights(
    pieces: list[tuple[Piece, int, int]], parent: list[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Up to 4 influences per vertex: the bone's joint, blended with its parent near the
    start and with its child near the end, so joints bend smoothly."""
    joint_rows, weight_rows = [], []
    for piece, j, child in pieces:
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
