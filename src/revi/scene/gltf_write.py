"""glTF 2.0 saver: the scene model as one self-contained `.glb` (Blender and three.js open it).

The output is deterministic: the same document gives the same bytes. Vertex data is written
as float32, joints as unsigned short, indices as unsigned int; every accessor carries its
own tightly packed, 4-byte aligned buffer view.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np

from revi.scene.gltf_read import (
    CHUNK_BIN,
    CHUNK_JSON,
    EMISSIVE_STRENGTH,
    GLB_MAGIC,
    TEXTURE_TRANSFORM,
)
from revi.scene.model import (
    Animation,
    Document,
    Material,
    Mesh,
    Node,
    Primitive,
    Skin,
    TextureRef,
)

FLOAT, UBYTE, USHORT, UINT = 5126, 5121, 5123, 5125
TYPE_BY_WIDTH = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}


def save_document(doc: Document, path: str | Path, generator: str = "REVI") -> Path:
    """Write `doc` to `path` as GLB; the write is atomic (a temp file, then a rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(document_to_glb(doc, generator))
    tmp.replace(path)
    return path


def document_to_glb(doc: Document, generator: str = "REVI") -> bytes:
    return _Writer(generator).glb(doc)


class _Writer:
    def __init__(self, generator: str):
        self.gltf: dict[str, Any] = {"asset": {"version": "2.0", "generator": generator}}
        self.blob = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def glb(self, doc: Document) -> bytes:
        g = self.gltf
        g["scene"] = 0
        g["scenes"] = [{"nodes": list(doc.roots)}]
        g["nodes"] = [_node(n) for n in doc.nodes]
        if doc.meshes:
            g["meshes"] = [self.mesh(m) for m in doc.meshes]
        if doc.skins:
            g["skins"] = [self.skin(s) for s in doc.skins]
        if doc.materials:
            g["materials"] = [_material(m) for m in doc.materials]
            if used := _extensions_used(g):
                g["extensionsUsed"] = used
        if doc.textures:
            g["samplers"] = [_sampler(t.sampler) for t in doc.textures]
            g["textures"] = [{"source": t.image, "sampler": i} for i, t in enumerate(doc.textures)]
        if doc.images:
            g["images"] = [
                {"name": im.name, "mimeType": im.mime_type, "bufferView": self.view(im.data)}
                for im in doc.images
            ]
        if doc.animations:
            g["animations"] = [self.animation(a) for a in doc.animations]
        g["accessors"] = self.accessors
        g["bufferViews"] = self.views
        g["buffers"] = [{"byteLength": len(self.blob)}]
        json_bytes = json.dumps(g, separators=(",", ":"), sort_keys=True).encode()
        json_bytes += b" " * (-len(json_bytes) % 4)
        bin_bytes = bytes(self.blob) + b"\0" * (-len(self.blob) % 4)
        total = 12 + 8 + len(json_bytes) + 8 + len(bin_bytes)
        return b"".join(
            [
                struct.pack("<III", GLB_MAGIC, 2, total),
                struct.pack("<II", len(json_bytes), CHUNK_JSON),
                json_bytes,
                struct.pack("<II", len(bin_bytes), CHUNK_BIN),
                bin_bytes,
            ]
        )

    def view(self, data: bytes, target: int | None = None) -> int:
        self.blob += b"\0" * (-len(self.blob) % 4)
        spec: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)}
        if target is not None:
            spec["target"] = target
        self.blob += data
        self.views.append(spec)
        return len(self.views) - 1

    def accessor(
        self, arr: np.ndarray, component: int, target: int | None = None, bounds: bool = False
    ) -> int:
        dtype = {FLOAT: np.float32, UBYTE: np.uint8, USHORT: np.uint16, UINT: np.uint32}[component]
        data = np.ascontiguousarray(arr, dtype=dtype)
        width = 1 if data.ndim == 1 else int(np.prod(data.shape[1:]))
        data2 = data.reshape(len(data), width)
        spec: dict[str, Any] = {
            "bufferView": self.view(data2.tobytes(), target),
            "componentType": component,
            "count": len(data2),
            "type": TYPE_BY_WIDTH[width],
        }
        if bounds:  # required for POSITION by the spec
            spec["min"] = [float(v) for v in data2.min(axis=0)]
            spec["max"] = [float(v) for v in data2.max(axis=0)]
        self.accessors.append(spec)
        return len(self.accessors) - 1

    def delta_accessor(self, deltas: np.ndarray) -> int:
        """A morph target's deltas; sparse when most vertices do not move (local shapes such
        as blendshapes), which keeps a 60-shape face a fraction of its dense size."""
        data = np.ascontiguousarray(deltas, dtype=np.float32)
        rows = np.flatnonzero(np.any(data != 0, axis=1))
        if rows.size * 2 > len(data):
            return self.accessor(data, FLOAT, 34962, bounds=True)
        spec: dict[str, Any] = {
            "componentType": FLOAT,
            "count": len(data),
            "type": "VEC3",
            "min": [float(v) for v in np.minimum(data.min(axis=0), 0)],
            "max": [float(v) for v in np.maximum(data.max(axis=0), 0)],
        }
        if rows.size:  # no bufferView and no sparse part: all zeros, per the spec
            small = len(data) < 65536
            indices = rows.astype(np.uint16 if small else np.uint32)
            spec["sparse"] = {
                "count": int(rows.size),
                "indices": {
                    "bufferView": self.view(indices.tobytes()),
                    "componentType": USHORT if small else UINT,
                },
                "values": {"bufferView": self.view(data[rows].tobytes())},
            }
        self.accessors.append(spec)
        return len(self.accessors) - 1

    def mesh(self, mesh: Mesh) -> dict[str, Any]:
        spec: dict[str, Any] = {
            "name": mesh.name,
            "primitives": [self.primitive(p) for p in mesh.primitives],
        }
        if mesh.target_count:
            spec["weights"] = [float(w) for w in mesh.default_weights]
            spec["extras"] = {"targetNames": list(mesh.target_names)}
        return spec

    def primitive(self, prim: Primitive) -> dict[str, Any]:
        array_buffer, element_buffer = 34962, 34963
        attrs = {"POSITION": self.accessor(prim.positions, FLOAT, array_buffer, bounds=True)}
        for key, arr in (("NORMAL", prim.normals), ("TEXCOORD_0", prim.uvs)):
            if arr is not None:
                attrs[key] = self.accessor(arr, FLOAT, array_buffer)
        if prim.colors is not None:
            attrs["COLOR_0"] = self.accessor(prim.colors, FLOAT, array_buffer)
        if prim.joints is not None and prim.weights is not None:
            # A joint with zero weight has no effect; the spec asks for index 0 there.
            joints = np.where(prim.weights > 0, prim.joints, 0)
            for s in range(joints.shape[1] // 4):
                cols = slice(4 * s, 4 * s + 4)
                attrs[f"JOINTS_{s}"] = self.accessor(joints[:, cols], USHORT, array_buffer)
                attrs[f"WEIGHTS_{s}"] = self.accessor(prim.weights[:, cols], FLOAT, array_buffer)
        spec: dict[str, Any] = {
            "attributes": attrs,
            "indices": self.accessor(prim.indices, UINT, element_buffer),
            "mode": 4,
        }
        if prim.material is not None:
            spec["material"] = prim.material
        if prim.targets:
            spec["targets"] = []
            for t in prim.targets:
                target = {"POSITION": self.delta_accessor(t.positions)}
                if t.normals is not None:
                    target["NORMAL"] = self.delta_accessor(t.normals)
                spec["targets"].append(target)
        return spec

    def skin(self, skin: Skin) -> dict[str, Any]:
        # glTF stores matrices column-major: transpose each before flattening.
        ibm = skin.inverse_bind.transpose(0, 2, 1).reshape(-1, 16)
        spec: dict[str, Any] = {
            "name": skin.name,
            "joints": list(skin.joints),
            "inverseBindMatrices": self.accessor(ibm, FLOAT),
        }
        if skin.skeleton is not None:
            spec["skeleton"] = skin.skeleton
        return spec

    def animation(self, anim: Animation) -> dict[str, Any]:
        samplers, channels = [], []
        for ch in anim.channels:
            s = ch.sampler
            values = s.values.reshape(-1, s.values.shape[-1])
            samplers.append(
                {
                    "input": self.accessor(s.times, FLOAT, bounds=True),
                    "output": self.accessor(values.reshape(-1), FLOAT)
                    if ch.path == "weights"
                    else self.accessor(values, FLOAT),
                    "interpolation": s.interpolation,
                }
            )
            channels.append(
                {"sampler": len(samplers) - 1, "target": {"node": ch.node, "path": ch.path}}
            )
        return {"name": anim.name, "samplers": samplers, "channels": channels}


def _floats(arr: np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(arr).reshape(-1)]


def _node(node: Node) -> dict[str, Any]:
    spec: dict[str, Any] = {"name": node.name}
    if node.children:
        spec["children"] = list(node.children)
    if node.matrix is not None:
        if not np.array_equal(node.matrix, np.eye(4)):  # identity is the default
            spec["matrix"] = _floats(node.matrix.T)
    else:
        spec["translation"] = _floats(node.translation)
        spec["rotation"] = _floats(node.rotation)
        spec["scale"] = _floats(node.scale)
    if node.mesh is not None:
        spec["mesh"] = node.mesh
    if node.skin is not None:
        spec["skin"] = node.skin
    if node.weights is not None:
        spec["weights"] = _floats(node.weights)
    return spec


def _texture_ref(ref: TextureRef, scale_key: str | None = None) -> dict[str, Any]:
    spec: dict[str, Any] = {"index": ref.texture, "texCoord": ref.texcoord}
    if scale_key:
        spec[scale_key] = ref.scale
    if ref.transform is not None:
        t = ref.transform
        spec["extensions"] = {
            TEXTURE_TRANSFORM: {
                "offset": list(t.offset),
                "rotation": t.rotation,
                "scale": list(t.scale),
            }
        }
    return spec


def _extensions_used(g: dict[str, Any]) -> list[str]:
    """The extensions the written document carries, for its `extensionsUsed`."""
    found: set[str] = set()

    def walk(v: Any) -> None:
        if isinstance(v, dict):
            found.update(v.get("extensions", {}))
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)

    walk(g.get("materials", []))
    return sorted(found)


def _material(m: Material) -> dict[str, Any]:
    pbr: dict[str, Any] = {
        "baseColorFactor": _floats(m.base_color_factor),
        "metallicFactor": m.metallic_factor,
        "roughnessFactor": m.roughness_factor,
    }
    if m.base_color_texture:
        pbr["baseColorTexture"] = _texture_ref(m.base_color_texture)
    if m.metallic_roughness_texture:
        pbr["metallicRoughnessTexture"] = _texture_ref(m.metallic_roughness_texture)
    spec: dict[str, Any] = {
        "name": m.name,
        "pbrMetallicRoughness": pbr,
        "emissiveFactor": _floats(m.emissive_factor),
        "alphaMode": m.alpha_mode,
        "doubleSided": m.double_sided,
    }
    if m.alpha_mode == "MASK":
        spec["alphaCutoff"] = m.alpha_cutoff
    if m.normal_texture:
        spec["normalTexture"] = _texture_ref(m.normal_texture, "scale")
    if m.occlusion_texture:
        spec["occlusionTexture"] = _texture_ref(m.occlusion_texture, "strength")
    if m.emissive_texture:
        spec["emissiveTexture"] = _texture_ref(m.emissive_texture)
    if m.emissive_strength != 1.0:
        spec["extensions"] = {EMISSIVE_STRENGTH: {"emissiveStrength": m.emissive_strength}}
    return spec


def _sampler(s) -> dict[str, Any]:
    spec = {"wrapS": s.wrap_s, "wrapT": s.wrap_t}
    if s.mag_filter is not None:
        spec["magFilter"] = s.mag_filter
    if s.min_filter is not None:
        spec["minFilter"] = s.min_filter
    return spec
