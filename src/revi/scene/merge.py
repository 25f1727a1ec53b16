"""Merging documents: several assets into one glTF scene (for export and viewers)."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from revi.scene.model import Animation, Channel, Document, Node


def node_offsets(docs: list[Document]) -> list[int]:
    """Where each input's nodes start in the merged document (each input adds its own
    nodes, then one placement node)."""
    starts, total = [], 0
    for doc in docs:
        starts.append(total)
        total += len(doc.nodes) + 1
    return starts


def merge_documents(
    docs: list[Document],
    placements: list[np.ndarray],
    names: list[str],
    keep_animations: bool = True,
) -> Document:
    """One document: each input's nodes, then one placement node that holds its roots.

    Node k of input i becomes node k + node_offsets(docs)[i]."""
    out = Document(nodes=[], roots=[])
    for doc, placement, name in zip(docs, placements, names, strict=True):
        n0, m0, s0 = len(out.nodes), len(out.meshes), len(out.skins)
        t0, i0, a0 = len(out.textures), len(out.images), len(out.materials)
        for node in doc.nodes:
            node = copy.deepcopy(node)
            node.children = [c + n0 for c in node.children]
            node.mesh = None if node.mesh is None else node.mesh + m0
            node.skin = None if node.skin is None else node.skin + s0
            out.nodes.append(node)
        for mesh in doc.meshes:
            mesh = copy.deepcopy(mesh)
            for prim in mesh.primitives:
                prim.material = None if prim.material is None else prim.material + a0
            out.meshes.append(mesh)
        for skin in doc.skins:
            joints = [j + n0 for j in skin.joints]
            skeleton = None if skin.skeleton is None else skin.skeleton + n0
            out.skins.append(replace(skin, joints=joints, skeleton=skeleton))
        for material in doc.materials:
            material = copy.deepcopy(material)
            for ref in material.texture_refs():
                ref.texture += t0
            out.materials.append(material)
        out.textures += [replace(t, image=t.image + i0) for t in doc.textures]
        out.images += list(doc.images)
        for anim in doc.animations if keep_animations else []:
            channels = [Channel(c.node + n0, c.path, c.sampler) for c in anim.channels]
            out.animations.append(Animation(f"{name}/{anim.name}", channels))
        # Skinned mesh nodes stay roots: parent transforms never move a skinned mesh
        # (its joints, under the placement node, do).
        skinned = [r for r in doc.roots if doc.nodes[r].skin is not None]
        placed = [r + n0 for r in doc.roots if r not in skinned]
        out.nodes.append(Node(name=name, children=placed, matrix=placement))
        out.roots += [len(out.nodes) - 1] + [r + n0 for r in skinned]
    return out
