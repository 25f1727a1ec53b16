"""Shadow proxies: a character cast into the shadow map as a box per joint, posed rigidly
by its joints instead of skinned vertex by vertex.

On a CPU renderer a skinned character's shadow costs about what drawing it does: the
client casting 9 server characters' shadows onto its floor spent 13 ms posing them and
16 ms more in the shadow pass (demo room, 320x180). A proxy of some 60 boxes poses in
microseconds and rasters a few hundred triangles. Both sides cast every shadow from
proxies, so the composite still matches the full render.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revi.scene.asset import Asset
from revi.scene.scene import Scene
from revi.scene.transforms import box_corners

MIN_VERTICES = 8  # a joint that dominates fewer vertices gets no box
# The 6 faces of a box as corner quads (corner i has x = bit 0, y = bit 1, z = bit 2).
_FACES = ((0, 2, 6, 4), (1, 5, 7, 3), (0, 4, 5, 1), (2, 3, 7, 6), (0, 1, 3, 2), (4, 6, 7, 5))


def _box_triangles() -> np.ndarray:
    """12 triangles of a unit box, counter-clockwise about their outward normals (the
    shadow pass culls by winding)."""
    corners = box_corners(np.zeros(3), np.ones(3))
    tris = []
    for a, b, c, d in _FACES:
        for tri in ((a, b, c), (a, c, d)):
            p = corners[list(tri)]
            outward = p.mean(axis=0) - 0.5
            if np.dot(np.cross(p[1] - p[0], p[2] - p[0]), outward) < 0:
                tri = (tri[0], tri[2], tri[1])
            tris.append(tri)
    return np.array(tris, dtype=np.int32)


BOX_TRIANGLES = _box_triangles()


@dataclass(frozen=True)
class ShadowProxy:
    joints: np.ndarray  # (B,) node ids, one box each
    corners: np.ndarray  # (B, 8, 4) homogeneous corners in each joint's bind space
    indices: np.ndarray  # (B * 12, 3) int32 triangles over the B * 8 corners

    def positions(self, nodes: np.ndarray) -> np.ndarray:
        """(B * 8, 3) float32 asset-space corners, given the asset's posed node matrices
        (nodes, 4, 4): each box moves with its joint."""
        posed = np.einsum("bij,bkj->bki", nodes[self.joints], self.corners)[..., :3]
        return posed.reshape(-1, 3).astype(np.float32)


def shadow_proxy(asset: Asset) -> ShadowProxy | None:
    """A box per joint around the bind-pose vertices it moves most, in the joint's own
    space; None for an asset without skinned primitives (its mesh is posed per node,
    cheaply, and casts its own shadow)."""
    doc = asset.document
    joints, boxes = [], []
    for node_id, prim in asset._primitives():
        node = doc.nodes[node_id]
        if node.skin is None or prim.joints is None or prim.weights is None:
            continue
        skin = doc.skins[node.skin]
        dominant = prim.joints[np.arange(prim.vertex_count), np.argmax(prim.weights, axis=1)]
        homogeneous = np.c_[prim.positions, np.ones(prim.vertex_count)]
        for k, joint in enumerate(skin.joints):
            mine = homogeneous[dominant == k]
            if len(mine) < MIN_VERTICES:
                continue
            local = mine @ skin.inverse_bind[k].T  # into the joint's bind space
            lo, hi = local[:, :3].min(axis=0), local[:, :3].max(axis=0)
            joints.append(joint)
            boxes.append(np.c_[box_corners(lo, hi), np.ones(8)])
    if not joints:
        return None
    n = len(joints)
    indices = (BOX_TRIANGLES[None] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3)
    return ShadowProxy(np.array(joints), np.array(boxes), indices.astype(np.int32))


def shadow_extent(scene: Scene) -> float:
    """Width (metres) of the sun's shadow map: the characters' play area, not a whole
    arena, so the 1024-texel map stays sharp where shadows matter."""
    boxes = [
        scene.assets[a.id].rest_bounds() + np.asarray(a.placement.translation)
        for a in scene.spec.assets
        if a.kind != "background"
    ]
    if not boxes:
        return 20.0
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    return float(np.clip(2.5 * np.max(hi - lo), 8.0, 40.0))
