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
        self,
        name: str,
        textures: TextureSet,
        colour=(1.0, 1.0, 1.0, 1.0),
        metallic: float = 0.0,
        double_sided: bool = False,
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
                double_sided=double_sided,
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


def outward_winding(positions: np.ndarray, normals: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Triangles reordered, where needed, to be counter-clockwise seen from the side their
    normals face (glTF's front faces): renderers cull and shadow-map by winding."""
    tris = indices.reshape(-1, 3).copy()
    p = positions[tris]
    facing = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    flip = np.einsum("ij,ij->i", facing, normals[tris].sum(axis=1)) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    return tris.reshape(-1)


def primitive(piece: Piece, material: int, **skin) -> Primitive:
    """A primitive from a mesh piece (skin: optional joints= and weights= arrays)."""
    return Primitive(
        positions=piece.positions.astype(np.float32),
        indices=outward_winding(piece.positions, piece.normals, piece.indices).astype(np.uint32),
        normals=piece.normals.astype(np.float32),
        uvs=piece.uvs.astype(np.float32),
        material=material,
        **skin,
    )
