"""Procedural backgrounds: textured static geometry around the play area."""

from __future__ import annotations

import numpy as np

from revi.scene.kit.shapes import Piece, box, merge
from revi.scene.kit.textures import checker
from revi.scene.model import Document, Material, Mesh, Node, Primitive, Texture, TextureRef

BACKGROUNDS = ("stage",)


def _primitive(piece: Piece, material: int) -> Primitive:
    return Primitive(
        positions=piece.positions,
        indices=piece.indices,
        normals=piece.normals,
        uvs=piece.uvs,
        material=material,
    )


def build_stage(seed: int = 0, crates: int = 6) -> Document:
    """A floor, three walls and scattered crates; each surface is textured."""
    rng = np.random.default_rng(seed)
    floor = box((-8, -0.1, -8), (8, 0.0, 8), uv_scale=0.25)
    walls = merge(
        [
            box((-8, 0, -8.2), (8, 4, -8), uv_scale=0.5),
            box((-8.2, 0, -8), (-8, 4, 8), uv_scale=0.5),
            box((8, 0, -8), (8.2, 4, 8), uv_scale=0.5),
        ]
    )
    pieces = []
    for _ in range(crates):
        x, z = rng.uniform(-6.5, 6.5), rng.uniform(-7, -2.5)
        s = rng.uniform(0.4, 1.0)
        pieces.append(box((x - s / 2, 0, z - s / 2), (x + s / 2, s, z + s / 2)))
    images = [
        checker(rng, 128, 8, (150, 140, 120), (90, 85, 75)),
        checker(rng, 128, 4, (170, 175, 190), (120, 125, 150)),
        checker(rng, 64, 2, (160, 110, 60), (120, 80, 40)),
    ]
    materials = [
        Material(name, metallic_factor=0.0, roughness_factor=r, base_color_texture=TextureRef(i))
        for i, (name, r) in enumerate((("floor", 0.8), ("walls", 0.9), ("crates", 0.7)))
    ]
    prims = [_primitive(floor, 0), _primitive(walls, 1), _primitive(merge(pieces), 2)]
    return Document(
        nodes=[Node(name="stage", mesh=0)],
        roots=[0],
        meshes=[Mesh("stage", prims)],
        materials=materials,
        textures=[Texture(i) for i in range(len(images))],
        images=images,
    )


def build_background(name: str, seed: int = 0) -> Document:
    if name not in BACKGROUNDS:
        raise ValueError(f"unknown kit background {name!r}; choose from {BACKGROUNDS}")
    return build_stage(seed)
