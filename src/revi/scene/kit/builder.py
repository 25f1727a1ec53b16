"""Assembling kit assets into a scene-model `Document`."""

from __future__ import annotations

import numpy as np

from revi.scene.kit.shapes import Piece
from revi.scene.kit.textures import TextureSet
from revi.scene.model import Document, Material, Mesh, Node, Primitive, Texture, TextureRef


class DocumentBuilder:
    """Adds images, textured materials, meshes and nodes, keeping the indices right."""

    def __init__(self) -> None:
        self.doc = Document(nodes=[], roots=[])

    def _texture(self, image) -> int:
        self.doc.images.append(image)
        self.doc.textures.append(Texture(len(self.doc.images) - 1))
        return len(self.doc.textures) - 1

    def material(
        self, name: str, textures: TextureSet, colour=(1.0, 1.0, 1.0, 1.0), metallic: float = 0.0
    ) -> int:
        """A PBR material with base colour, normal and metallic-roughness textures."""
        self.doc.materials.append(
            Material(
                name,
                base_color_factor=np.asarray(colour, float),
                metallic_factor=1.0 if metallic else 0.0,
                roughness_factor=1.0,
                base_color_texture=TextureRef(self._texture(textures.base)),
                normal_texture=TextureRef(self._texture(textures.normal)),
                metallic_roughness_texture=TextureRef(self._texture(textures.metallic_roughness)),
            )
        )
        return len(self.doc.materials) - 1

    def mesh(self, name: str, primitives: list[Primitive]) -> int:
        self.doc.meshes.append(Mesh(name, primitives))
        return len(self.doc.meshes) - 1

    def node(self, node: Node, root: bool = True) -> int:
        self.doc.nodes.append(node)
        index = len(self.doc.nodes) - 1
        if root:
            self.doc.roots.append(index)
        return index


def primitive(piece: Piece, material: int, **skin) -> Primitive:
    """A primitive from a mesh piece (skin: optional joints= and weights= arrays)."""
    return Primitive(
        positions=piece.positions.astype(np.float32),
        indices=piece.indices.astype(np.uint32),
        normals=piece.normals.astype(np.float32),
        uvs=piece.uvs.astype(np.float32),
        material=material,
        **skin,
    )
