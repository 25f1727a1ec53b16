"""Assets and their control layout: the per-frame vector `w` that poses an asset.

A skinned asset's `w` holds, per control node (the skins' joints, in skin order, then any
other animated node), a local rotation quaternion (x, y, z, w) and a translation: 7 numbers.
Morph weights of every mesh instance with targets follow. A 65-joint Mixamo rig has
n = 7 x 65 = 455, the paper's n. The per-vertex layout (n = 3 x vertices, the paper's head
avatars) is derived from it by `vertex_controls`.

Decoding any `w` poses the asset: quaternions are re-normalised, and q and -q give the
same pose, so a lossy `w` from a codec is always renderable.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from revi.scene.animation import sample
from revi.scene.errors import SceneError
from revi.scene.gltf_read import load_document
from revi.scene.gltf_write import save_document
from revi.scene.model import Animation, Document, Primitive
from revi.scene.transforms import (
    normalize_quaternions,
    transform_boxes,
    trs_matrices,
)

ASSET_KINDS = ("background", "character", "avatar", "prop")
JOINT_WIDTH = 7  # quaternion (4) + translation (3)
# `Asset.positions` poses this many vertices at once (F poses x V): its skinning
# transforms, 48 bytes a vertex, then take 1.5 MB. Batches of 12 MB were 1.8x slower than
# one pose at a time (13-29k vertices): out of the caches, the gathers wait on memory.
POSE_BATCH_VERTICES = 1 << 15


@dataclass(frozen=True)
class ControlLayout:
    """Which numbers of `w` drive what."""

    node_ids: tuple[int, ...]  # control nodes, in `w` order
    node_names: tuple[str, ...]
    skin_joint_count: int  # the first this many control nodes are skin joints
    morph_nodes: tuple[int, ...]  # mesh instances with morph targets, in `w` order
    morph_names: tuple[str, ...]  # one per morph weight

    @property
    def joint_count(self) -> int:
        return len(self.node_ids)

    @property
    def morph_count(self) -> int:
        return len(self.morph_names)

    @property
    def dims(self) -> int:
        return JOINT_WIDTH * self.joint_count + self.morph_count

    def split(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(..., n) -> quaternions (..., J, 4), translations (..., J, 3), morphs (..., M)."""
        w = np.asarray(w, dtype=np.float64)
        if w.shape[-1] != self.dims:
            raise ValueError(f"control vector has {w.shape[-1]} numbers, layout has {self.dims}")
        k = JOINT_WIDTH * self.joint_count
        per_joint = w[..., :k].reshape(w.shape[:-1] + (self.joint_count, JOINT_WIDTH))
        return per_joint[..., :4], per_joint[..., 4:], w[..., k:]

    def join(self, quats: np.ndarray, trans: np.ndarray, morphs: np.ndarray) -> np.ndarray:
        per_joint = np.concatenate([quats, trans], axis=-1)
        flat = per_joint.reshape(per_joint.shape[:-2] + (-1,))
        return np.concatenate([flat, morphs], axis=-1)

    def labels(self) -> list[str]:
        """A name for each of the n numbers, e.g. 'mixamorig:Hips.qx'."""
        parts = ("qx", "qy", "qz", "qw", "tx", "ty", "tz")
        return [f"{n}.{p}" for n in self.node_names for p in parts] + list(self.morph_names)


@dataclass
class Asset:
    """One glTF asset of a scene, with its control layout."""

    id: str
    kind: str
    document: Document
    source: Path | None = None
    layout: ControlLayout = field(init=False)

    def __post_init__(self) -> None:
        self._weight_cache: dict[int, np.ndarray] = {}
        if self.kind not in ASSET_KINDS:
            raise SceneError(f"asset {self.id!r}: kind {self.kind!r} is not one of {ASSET_KINDS}")
        self.layout = _control_layout(self.document)

    # ---- facts ------------------------------------------------------------------------
    @property
    def animations(self) -> list[Animation]:
        return self.document.animations

    def _primitives(self) -> list[tuple[int, Primitive]]:
        """(mesh node, primitive) for every drawn primitive, in hierarchy order."""
        doc = self.document
        return [(n, p) for n in doc.mesh_nodes() for p in doc.meshes[doc.nodes[n].mesh].primitives]

    @property
    def vertex_count(self) -> int:
        return sum(p.vertex_count for _, p in self._primitives())

    @property
    def triangle_count(self) -> int:
        return sum(p.triangle_count for _, p in self._primitives())

    @cached_property
    def rest_weights(self) -> np.ndarray:
        """`w` of the rest pose: the nodes' own transforms and the meshes' default morphs."""
        doc = self.document
        quats = np.array([doc.nodes[i].rotation for i in self.layout.node_ids]).reshape(-1, 4)
        trans = np.array([doc.nodes[i].translation for i in self.layout.node_ids]).reshape(-1, 3)
        morphs = [_instance_weights(doc, n) for n in self.layout.morph_nodes]
        return self.layout.join(quats, trans, np.concatenate(morphs) if morphs else np.zeros(0))

    def animation_index(self, which: int | str) -> int:
        names = [a.name for a in self.animations]
        if isinstance(which, str):
            if which not in names:
                raise SceneError(f"asset {self.id!r} has no animation {which!r} (has {names})")
            return names.index(which)
        if not 0 <= which < len(names):
            raise SceneError(f"asset {self.id!r} has no animation {which} (has {len(names)})")
        return which

    # ---- control weights ----------------------------------------------------------------
    def weights_at(self, animation: int | str | None, times: np.ndarray) -> np.ndarray:
        """`w` (F, n) of `animation` sampled at `times` seconds; None gives the rest pose."""
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        w = np.tile(self.rest_weights, (times.size, 1))
        if animation is None or not self.animations:
            return w
        anim = self.animations[self.animation_index(animation)]
        quats, trans, morphs = self.layout.split(w)
        slot = {node: k for k, node in enumerate(self.layout.node_ids)}
        morph_start = _morph_offsets(self.document, self.layout)
        for ch in anim.channels:
            if ch.path == "rotation" and ch.node in slot:
                quats[:, slot[ch.node]] = sample(ch.sampler, times, rotation=True)
            elif ch.path == "translation" and ch.node in slot:
                trans[:, slot[ch.node]] = sample(ch.sampler, times)
            elif ch.path == "weights" and ch.node in morph_start:
                start = morph_start[ch.node]
                values = sample(ch.sampler, times)
                morphs[:, start : start + values.shape[1]] = values
        return self.layout.join(quats, trans, morphs)

    def node_matrices(self, w: np.ndarray) -> np.ndarray:
        """Asset-space matrices (F, nodes, 4, 4) of every node, posed by `w` (F, n)."""
        w = np.atleast_2d(w)
        frames = w.shape[0]
        quats, trans, _ = self.layout.split(w)
        t, q, s, fixed = self._rest
        t, q = np.tile(t, (frames, 1, 1)), np.tile(q, (frames, 1, 1))
        ids = list(self.layout.node_ids)
        t[:, ids], q[:, ids] = trans, normalize_quaternions(quats)
        local = trs_matrices(t, q, np.broadcast_to(s, t.shape))
        for i, matrix in fixed:
            local[:, i] = matrix
        world = local.copy()  # the roots (and any node no root reaches) as they are
        for nodes, parents in self._levels:  # a depth at a time: a humanoid's 65 joints
            world[:, nodes] = world[:, parents] @ local[:, nodes]  # are 10-15 of them
        return world

    @cached_property
    def _rest(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[int, np.ndarray]]]:
        """Every node's own translation, rotation and scale, and the nodes given by a
        matrix (posed every frame for every asset: read off the document once)."""
        nodes = self.document.nodes
        t = np.array([n.translation for n in nodes]).reshape(-1, 3)
        q = np.array([n.rotation for n in nodes]).reshape(-1, 4)
        s = np.array([n.scale for n in nodes]).reshape(-1, 3)
        return t, q, s, [(i, n.matrix) for i, n in enumerate(nodes) if n.matrix is not None]

    @cached_property
    def _levels(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The non-root nodes the roots reach, by depth: (nodes, their parents) a level,
        each level's parents in the levels before it."""
        parent, depth = self.document.parents(), {}
        for i in self.document.topological_order():
            depth[i] = 0 if parent[i] < 0 else depth[parent[i]] + 1
        levels = []
        for d in range(1, max(depth.values(), default=0) + 1):
            nodes = np.array([i for i, k in depth.items() if k == d], np.int64)
            levels.append((nodes, parent[nodes]))
        return levels

    def deform(self, w: np.ndarray) -> list[tuple[Primitive, np.ndarray, np.ndarray | None]]:
        """Posed (primitive, positions (V, 3), normals (V, 3) or None) in asset space.

        float32, like the vertex data itself: this runs for every asset every frame."""
        w = np.asarray(w, dtype=np.float64)
        world = self.node_matrices(w[None])[0]
        _, _, morphs = self.layout.split(w)
        out = []
        for node_id, prim in self._primitives():
            targets = self._morph_weights(node_id, prim, morphs)
            pos = _morphed(prim.positions, [t.positions for t in prim.targets], targets)
            nrm = prim.normals
            if nrm is not None and targets is not None:
                nrm = _morphed(nrm, [t.normals for t in prim.targets], targets)
            blend = self._vertex_transforms(world, node_id, prim)  # (V, 3, 4)
            pos = _apply(blend, pos) + blend[..., 3]
            if nrm is not None:
                nrm = _apply(blend, nrm)
                nrm /= np.maximum(np.sqrt(np.einsum("vi,vi->v", nrm, nrm))[:, None], 1e-12)
            out.append((prim, pos, nrm))
        return out

    def positions(self, W: np.ndarray) -> np.ndarray:
        """Posed vertex positions (F, V, 3), float32, of poses `W` (F, n): each row is
        `deform`'s positions of that pose, every primitive's in turn, without normals
        (fitting a codebook poses an asset hundreds of times), in batches of
        `POSE_BATCH_VERTICES`."""
        W = np.atleast_2d(np.asarray(W, dtype=np.float64))
        out = np.empty((len(W), self.vertex_count, 3), np.float32)
        batch = max(1, POSE_BATCH_VERTICES // max(self.vertex_count, 1))
        for lo in range(0, len(W), batch):
            world = self.node_matrices(W[lo : lo + batch])
            _, _, morphs = self.layout.split(W[lo : lo + batch])
            start = 0
            for node_id, prim in self._primitives():
                targets = self._morph_weights(node_id, prim, morphs)
                pos = _morphed(prim.positions, [t.positions for t in prim.targets], targets)
                blend = self._vertex_transforms(world, node_id, prim)  # (F, V, 3, 4)
                stop = start + prim.vertex_count
                out[lo : lo + batch, start:stop] = _apply(blend, pos) + blend[..., 3]
                start = stop
        return out

    def _morph_weights(self, node_id: int, prim: Primitive, morphs: np.ndarray):
        """The weights (..., targets) of `prim`'s morph targets in `morphs`, or None."""
        morph_start = _morph_offsets(self.document, self.layout)
        if not prim.targets or node_id not in morph_start:
            return None
        start = morph_start[node_id]
        return morphs[..., start : start + len(prim.targets)].astype(np.float32)

    def control_motion(self, w0: np.ndarray, step: float) -> np.ndarray:
        """Per control number, the RMS vertex motion (m) when that number alone of the pose
        `w0` moves by `step`.

        The joint numbers are exact and cheap: a posed vertex is linear in its palette (the
        skinning matrices), so its squared motion is a quadratic form of the palette's
        change, and the sum over vertices is one Gram matrix per primitive, built once.
        Posing every vertex once per number cost 8 of the 12 s the tests' streaming scene
        (3 characters of 13-29k vertices, 455 numbers) took to fit its codebooks. The morph
        numbers (a vertex's rest position moves) are posed."""
        w0 = np.asarray(w0, dtype=np.float64)
        nudged = w0 + step * np.eye(len(w0))
        joints = JOINT_WIDTH * self.layout.joint_count
        squared = np.zeros(len(w0))
        before = self.node_matrices(w0[None])[0]
        after = self.node_matrices(nudged[:joints])  # (joint numbers, nodes, 4, 4)
        _, _, morphs = self.layout.split(w0)
        for node_id, prim in self._primitives():
            targets = self._morph_weights(node_id, prim, morphs)
            rest = _morphed(prim.positions, [t.positions for t in prim.targets], targets)
            skin = self._skin(node_id, prim)
            if skin is None:  # the node's own matrix: one palette entry, weight 1
                palette = [world[..., [node_id], :3, :] for world in (before, after)]
                index = np.zeros((prim.vertex_count, 1), np.int64)
                weights = np.ones((prim.vertex_count, 1))
            else:
                palette = [_palette(world, skin) for world in (before, after)]
                index, weights = prim.joints, self._normalised_weights(prim)
            gram = _palette_gram(rest, index, weights, palette[0].shape[-3])
            change = palette[1] - palette[0]  # (numbers, entries, 3, 4)
            change = change.transpose(0, 2, 1, 3).reshape(len(change), 3, -1)
            squared[:joints] += np.sum((change @ gram) * change, axis=(1, 2))
        if len(w0) > joints:
            moved = self.positions(nudged[joints:]) - self.positions(w0)
            squared[joints:] = np.sum(moved.astype(np.float64) ** 2, axis=(1, 2))
        return np.sqrt(squared / max(self.vertex_count, 1))

    def _skin(self, node_id: int, prim: Primitive):
        """The skin that poses `prim`, or None: its node's own matrix does."""
        node = self.document.nodes[node_id]
        if node.skin is None or prim.joints is None or prim.weights is None:
            return None
        return self.document.skins[node.skin]

    def _vertex_transforms(self, world: np.ndarray, node_id: int, prim: Primitive) -> np.ndarray:
        """Per-vertex (..., V, 3, 4) affine transforms from node matrices (..., nodes, 4,
        4): linear blend skinning, or the node's own."""
        skin = self._skin(node_id, prim)
        lead = world.shape[:-3]
        if skin is None:
            own = world[..., node_id, None, :3, :].astype(np.float32)
            return np.broadcast_to(own, lead + (prim.vertex_count, 3, 4))
        palette = _palette(world, skin).astype(np.float32)
        weights = self._normalised_weights(prim)
        blend = np.zeros(lead + (prim.vertex_count, 3, 4), np.float32)
        for k in range(weights.shape[1]):  # a few influences: one gather-and-add each
            blend += weights[:, k, None, None] * palette[..., prim.joints[:, k], :, :]
        return blend

    def _normalised_weights(self, prim: Primitive) -> np.ndarray:
        key = id(prim)
        if key not in self._weight_cache:
            weights = prim.weights.astype(np.float32)
            total = weights.sum(axis=1, keepdims=True)
            self._weight_cache[key] = weights / np.where(total > 0, total, 1.0)
        return self._weight_cache[key]

    def pose_vertices(self, v: np.ndarray) -> list[tuple[Primitive, np.ndarray, np.ndarray]]:
        """The per-vertex layout back to posed primitives: positions from `v` (3 x
        vertices, as `vertex_controls` gives), normals recomputed from the faces."""
        v = np.asarray(v, dtype=np.float32).reshape(-1, 3)
        if len(v) != self.vertex_count:
            raise ValueError(
                f"per-vertex vector has {len(v)} vertices, asset has {self.vertex_count}"
            )
        out, start = [], 0
        for _, prim in self._primitives():
            pos = v[start : start + prim.vertex_count]
            start += prim.vertex_count
            out.append((prim, pos, _face_normals(pos, prim.indices)))
        return out

    def pose(self, w: np.ndarray) -> list[tuple[Primitive, np.ndarray, np.ndarray | None]]:
        """Posed primitives from either layout: control weights (n = layout.dims) or
        per-vertex positions (n = 3 x vertices)."""
        w = np.asarray(w)
        return self.deform(w) if w.size == self.layout.dims else self.pose_vertices(w)

    def vertex_controls(self, w: np.ndarray) -> np.ndarray:
        """The per-vertex layout: posed positions of all vertices, flattened (3 x vertices)."""
        return np.concatenate([pos.reshape(-1) for _, pos, _ in self.deform(w)])

    # ---- bounds ---------------------------------------------------------------------------
    @cached_property
    def _bound_pieces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boxes (node, lo, hi), each in the local space of a node (a joint or a mesh node).

        A skinned vertex is a convex blend of its joints' transforms of it, so it lies inside
        the union of each joint's box of its bind-space vertices: a cheap, safe bound.
        """
        nodes, los, his = [], [], []
        doc = self.document
        for node_id, prim in self._primitives():
            lo_v, hi_v = _morph_extent(prim)
            node = doc.nodes[node_id]
            if node.skin is None or prim.joints is None:
                nodes.append(node_id)
                los.append(lo_v.min(axis=0))
                his.append(hi_v.max(axis=0))
                continue
            skin = doc.skins[node.skin]
            for k, joint in enumerate(skin.joints):
                mask = ((prim.joints == k) & (prim.weights > 0)).any(axis=1)
                if not mask.any():
                    continue
                lo, hi = transform_boxes(
                    skin.inverse_bind[k], lo_v[mask].min(axis=0), hi_v[mask].max(axis=0)
                )
                nodes.append(joint)
                los.append(lo)
                his.append(hi)
        if not nodes:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3))
        return np.array(nodes), np.array(los), np.array(his)

    def bounds(self, w: np.ndarray) -> np.ndarray:
        """Asset-space boxes (F, 2, 3) = (min, max) that contain the asset posed by `w`."""
        w = np.atleast_2d(w)
        nodes, lo, hi = self._bound_pieces
        if nodes.size == 0:
            return np.zeros((w.shape[0], 2, 3))
        world = self.node_matrices(w)[:, nodes]  # (F, P, 4, 4)
        lo, hi = transform_boxes(world, lo, hi)
        return np.stack([lo.min(axis=1), hi.max(axis=1)], axis=1)

    def rest_bounds(self) -> np.ndarray:
        return self.bounds(self.rest_weights[None])[0]

    # ---- I/O ----------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        return save_document(self.document, path)


def load_asset(
    path: str | Path,
    kind: str = "character",
    asset_id: str | None = None,
    root: str | Path | None = None,
) -> Asset:
    """Load one glTF 2.0 file (`.glb` or `.gltf`) as an asset; raises `GltfError`. The
    file must lie inside `root` (default: its own folder; a scene's: `scene_root`)."""
    path = Path(path)
    return Asset(asset_id or path.stem, kind, load_document(path, root), source=path)


def save_asset(asset: Asset, path: str | Path) -> Path:
    return asset.save(path)


def _control_layout(doc: Document) -> ControlLayout:
    ids: list[int] = []
    for skin in doc.skins:
        ids += [j for j in skin.joints if j not in ids]
    skin_joints = len(ids)
    animated = {
        c.node
        for a in doc.animations
        for c in a.channels
        if c.path in ("rotation", "translation") and doc.nodes[c.node].matrix is None
    }
    ids += sorted(animated - set(ids))
    morph_nodes = [n for n in doc.mesh_nodes() if doc.meshes[doc.nodes[n].mesh].target_count]
    morph_names = [
        f"{doc.nodes[n].name}/{t}"
        for n in morph_nodes
        for t in doc.meshes[doc.nodes[n].mesh].target_names
    ]
    return ControlLayout(
        node_ids=tuple(ids),
        node_names=tuple(doc.nodes[i].name for i in ids),
        skin_joint_count=skin_joints,
        morph_nodes=tuple(morph_nodes),
        morph_names=tuple(morph_names),
    )


def _instance_weights(doc: Document, node_id: int) -> np.ndarray:
    node = doc.nodes[node_id]
    mesh = doc.meshes[node.mesh]
    return np.asarray(node.weights if node.weights is not None else mesh.default_weights, float)


def _morph_offsets(doc: Document, layout: ControlLayout) -> dict[int, int]:
    """Where each morphed mesh instance's weights start within the morph block."""
    offsets, start = {}, 0
    for n in layout.morph_nodes:
        offsets[n] = start
        start += doc.meshes[doc.nodes[n].mesh].target_count
    return offsets


def _face_normals(pos: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals of a triangle mesh."""
    tris = indices.reshape(-1, 3)
    face = np.cross(pos[tris[:, 1]] - pos[tris[:, 0]], pos[tris[:, 2]] - pos[tris[:, 0]])
    normals = np.zeros_like(pos)
    for k in range(3):
        np.add.at(normals, tris[:, k], face)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def _apply(blend: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The 3x3 part of per-vertex transforms (..., V, 3, 4) applied to vectors (..., V, 3)."""
    return blend[..., 0] * v[..., 0:1] + blend[..., 1] * v[..., 1:2] + blend[..., 2] * v[..., 2:3]


def _palette(world: np.ndarray, skin) -> np.ndarray:
    """A skin's (..., joints, 3, 4) skinning matrices from node matrices (..., nodes, 4, 4)."""
    return (world[..., skin.joints, :, :] @ skin.inverse_bind)[..., :3, :]


def _palette_gram(rest: np.ndarray, index: np.ndarray, weights: np.ndarray, entries: int):
    """G (entries x 4, entries x 4) with sum over vertices of |dP x_v|^2 = sum over rows r
    of dP[:, r, :] . G . dP[:, r, :], for any change dP (entries, 3, 4) of the palette:
    x_v is the vertex's rest position and 1, blended by its (index, weights) influences."""
    from scipy.sparse import coo_matrix

    vertices, influences = index.shape
    x = np.concatenate([rest.astype(np.float64), np.ones((vertices, 1))], axis=1)
    rows = np.repeat(np.arange(vertices), influences * 4)
    cols = (4 * index.astype(np.int64)[:, :, None] + np.arange(4)).reshape(-1)
    values = (weights.astype(np.float64)[:, :, None] * x[:, None, :]).reshape(-1)
    a = coo_matrix((values, (rows, cols)), shape=(vertices, 4 * entries)).tocsr()
    return (a.T @ a).toarray()


def _morphed(base: np.ndarray, deltas: list, weights: np.ndarray | None) -> np.ndarray:
    """`base` (V, 3) plus each target's `deltas` (V, 3) times its weight in `weights`
    (..., targets): (..., V, 3); `base` itself without weights."""
    if weights is None:
        return base
    out = np.broadcast_to(base, weights.shape[:-1] + base.shape).copy()
    for k, delta in enumerate(deltas):
        if delta is not None and np.any(weights[..., k]):  # a face's many unused targets
            out += weights[..., k, None, None] * delta
    return out


def _morph_extent(prim: Primitive) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex lowest and highest positions reachable with morph weights in [0, 1]."""
    lo = prim.positions.astype(np.float64)
    hi = lo.copy()
    for t in prim.targets:
        lo = lo + np.minimum(t.positions, 0)
        hi = hi + np.maximum(t.positions, 0)
    return lo, hi
