"""The glTF-shaped scene model: what one parse of a glTF 2.0 file yields.

Renderers, the control layout and the saver all work from these records, never from a
second parse of the file. Arrays are NumPy; transforms follow glTF (column vectors,
quaternions as x, y, z, w, metres where the file's units are metres).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

IDENTITY_ROTATION = np.array([0.0, 0.0, 0.0, 1.0])


@dataclass
class Node:
    name: str
    children: list[int] = field(default_factory=list)
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: IDENTITY_ROTATION.copy())
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    # A node given by a matrix keeps it: glTF forbids animating such nodes, so the matrix
    # is its whole local transform and is saved back as a matrix.
    matrix: np.ndarray | None = None
    mesh: int | None = None
    skin: int | None = None
    # Morph weights of this node's mesh instance (None: the mesh's defaults).
    weights: np.ndarray | None = None


@dataclass
class MorphTarget:
    positions: np.ndarray  # (V, 3) float32 deltas
    normals: np.ndarray | None = None  # (V, 3) float32 deltas


@dataclass
class Primitive:
    positions: np.ndarray  # (V, 3) float32
    indices: np.ndarray  # (T*3,) uint32, triangle list
    normals: np.ndarray | None = None  # (V, 3) float32
    uvs: np.ndarray | None = None  # (V, 2) float32, TEXCOORD_0
    colors: np.ndarray | None = None  # (V, 4) float32, COLOR_0
    joints: np.ndarray | None = None  # (V, K) uint16, K = 4 per JOINTS_n set
    weights: np.ndarray | None = None  # (V, K) float32
    material: int | None = None
    targets: list[MorphTarget] = field(default_factory=list)

    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])

    @property
    def triangle_count(self) -> int:
        return int(self.indices.shape[0] // 3)


@dataclass
class Mesh:
    name: str
    primitives: list[Primitive]
    default_weights: np.ndarray = field(default_factory=lambda: np.zeros(0))
    target_names: list[str] = field(default_factory=list)

    @property
    def target_count(self) -> int:
        return len(self.primitives[0].targets) if self.primitives else 0


@dataclass
class Skin:
    name: str
    joints: list[int]
    inverse_bind: np.ndarray  # (J, 4, 4) float64
    skeleton: int | None = None


@dataclass
class Image:
    name: str
    data: bytes
    mime_type: str


# glTF's sampler constants (WebGL's).
NEAREST, LINEAR = 9728, 9729
NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST = 9984, 9985
NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR = 9986, 9987
REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT = 10497, 33071, 33648


@dataclass
class TextureSampler:
    """A glTF sampler; an undefined filter is the renderer's to choose."""

    mag_filter: int | None = None
    min_filter: int | None = None
    wrap_s: int = REPEAT
    wrap_t: int = REPEAT


@dataclass
class Texture:
    image: int
    sampler: TextureSampler = field(default_factory=TextureSampler)


@dataclass
class TextureRef:
    texture: int
    texcoord: int = 0
    scale: float = 1.0  # normalTexture.scale or occlusionTexture.strength
    transform: TextureTransform | None = None  # KHR_texture_transform


@dataclass(frozen=True)
class TextureTransform:
    """KHR_texture_transform: uv' = translation x rotation x scale x uv."""

    offset: tuple[float, float] = (0.0, 0.0)
    rotation: float = 0.0  # radians, counter-clockwise in uv
    scale: tuple[float, float] = (1.0, 1.0)


@dataclass
class Material:
    name: str
    base_color_factor: np.ndarray = field(default_factory=lambda: np.ones(4))
    metallic_factor: float = 1.0
    roughness_factor: float = 1.0
    base_color_texture: TextureRef | None = None
    metallic_roughness_texture: TextureRef | None = None
    normal_texture: TextureRef | None = None
    occlusion_texture: TextureRef | None = None
    emissive_texture: TextureRef | None = None
    emissive_factor: np.ndarray = field(default_factory=lambda: np.zeros(3))
    emissive_strength: float = 1.0  # KHR_materials_emissive_strength
    alpha_mode: str = "OPAQUE"
    alpha_cutoff: float = 0.5
    double_sided: bool = False

    def texture_refs(self) -> list[TextureRef]:
        refs = (
            self.base_color_texture,
            self.metallic_roughness_texture,
            self.normal_texture,
            self.occlusion_texture,
            self.emissive_texture,
        )
        return [r for r in refs if r is not None]


INTERPOLATIONS = ("LINEAR", "STEP", "CUBICSPLINE")
CHANNEL_PATHS = ("translation", "rotation", "scale", "weights")


@dataclass
class AnimationSampler:
    times: np.ndarray  # (K,) float64 seconds, non-decreasing
    # (K, C) for LINEAR/STEP; (K, 3, C) for CUBICSPLINE: in-tangent, value, out-tangent.
    values: np.ndarray
    interpolation: str = "LINEAR"


@dataclass
class Channel:
    node: int
    path: str  # one of CHANNEL_PATHS
    sampler: AnimationSampler


@dataclass
class Animation:
    name: str
    channels: list[Channel]

    @property
    def start(self) -> float:
        return min((float(c.sampler.times[0]) for c in self.channels), default=0.0)

    @property
    def duration(self) -> float:
        end = max((float(c.sampler.times[-1]) for c in self.channels), default=0.0)
        return end - self.start


@dataclass
class Document:
    """One glTF file: its default scene, with every record it needs."""

    nodes: list[Node]
    roots: list[int]
    meshes: list[Mesh] = field(default_factory=list)
    skins: list[Skin] = field(default_factory=list)
    materials: list[Material] = field(default_factory=list)
    textures: list[Texture] = field(default_factory=list)
    images: list[Image] = field(default_factory=list)
    animations: list[Animation] = field(default_factory=list)
    # What the loader met but does not model (e.g. a point primitive), one line each.
    notes: list[str] = field(default_factory=list)

    def parents(self) -> np.ndarray:
        """Parent index per node, -1 for a root."""
        parent = np.full(len(self.nodes), -1, dtype=np.int64)
        for i, node in enumerate(self.nodes):
            parent[node.children] = i
        return parent

    def topological_order(self) -> list[int]:
        """Nodes reachable from the roots, each after its parent."""
        order: list[int] = []
        stack = list(reversed(self.roots))
        while stack:
            i = stack.pop()
            order.append(i)
            stack.extend(reversed(self.nodes[i].children))
        return order

    def mesh_nodes(self) -> list[int]:
        """Nodes in the scene that instantiate a mesh, in hierarchy order."""
        return [i for i in self.topological_order() if self.nodes[i].mesh is not None]
