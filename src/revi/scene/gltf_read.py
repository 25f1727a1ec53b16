"""glTF 2.0 loader: `.glb` and `.gltf` (external files and data URIs) into the scene model.

Every value read from the file is checked before it is used: offsets and lengths against
their buffers, indices against what they index, counts against an allocation limit, and
transforms for NaN and Inf. Anything wrong raises `GltfError` naming the file and the
field, so a hostile file costs neither a traceback nor a huge allocation.
"""

from __future__ import annotations

import base64
import binascii
import json
import struct
import urllib.parse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from revi.scene.errors import FileRuleError, GltfError
from revi.scene.files import inside, read_file
from revi.scene.model import (
    CHANNEL_PATHS,
    CLAMP_TO_EDGE,
    INTERPOLATIONS,
    LINEAR,
    LINEAR_MIPMAP_LINEAR,
    LINEAR_MIPMAP_NEAREST,
    MIRRORED_REPEAT,
    NEAREST,
    NEAREST_MIPMAP_LINEAR,
    NEAREST_MIPMAP_NEAREST,
    REPEAT,
    Animation,
    AnimationSampler,
    Channel,
    Document,
    Image,
    Material,
    Mesh,
    MorphTarget,
    Node,
    Primitive,
    Skin,
    Texture,
    TextureRef,
    TextureSampler,
    TextureTransform,
)

GLB_MAGIC = 0x46546C67  # b"glTF"
SAMPLER_MAG_FILTERS = frozenset({NEAREST, LINEAR})
SAMPLER_MIN_FILTERS = SAMPLER_MAG_FILTERS | {
    NEAREST_MIPMAP_NEAREST,
    LINEAR_MIPMAP_NEAREST,
    NEAREST_MIPMAP_LINEAR,
    LINEAR_MIPMAP_LINEAR,
}
SAMPLER_WRAPS = frozenset({REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT})
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
MAX_ACCESSOR_BYTES = 1 << 30  # one accessor may not allocate more than 1 GiB
MAX_FILE_BYTES = 4 << 30
# What a file's accessors may decode to, all together: 4 bytes per byte of its data (a
# normalised uint8 becomes a float32) and 16 MiB besides. An accessor needs no data (one
# without a bufferView is zeros), so without this budget a 654-byte .gltf whose accessors
# claimed just under 1 GiB each took 2.49 GB before its first error.
ACCESSOR_BUDGET_BASE = 16 << 20
ACCESSOR_BUDGET_PER_BYTE = 4

COMPONENT_DTYPES = {
    5120: np.dtype(np.int8),
    5121: np.dtype(np.uint8),
    5122: np.dtype(np.int16),
    5123: np.dtype(np.uint16),
    5125: np.dtype(np.uint32),
    5126: np.dtype(np.float32),
}
TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN = 4, 5, 6
ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")
TEXTURE_TRANSFORM = "KHR_texture_transform"
EMISSIVE_STRENGTH = "KHR_materials_emissive_strength"
SUPPORTED_EXTENSIONS = (TEXTURE_TRANSFORM, EMISSIVE_STRENGTH)
# What the extensions users' files most often carry do, for the error that names them.
UNSUPPORTED_EXTENSIONS = {
    "KHR_draco_mesh_compression": "Draco-compressed meshes",
    "EXT_meshopt_compression": "meshoptimizer-compressed buffers",
    "KHR_meshopt_compression": "meshoptimizer-compressed buffers",
    "KHR_texture_basisu": "KTX2 / Basis Universal textures",
    "EXT_texture_webp": "WebP textures",
    "KHR_mesh_quantization": "quantised vertex attributes",
    "KHR_materials_transmission": "transmission",
    "KHR_materials_volume": "volume",
    "KHR_lights_punctual": "lights in the file",
}


def load_document(path: str | Path, root: str | Path | None = None) -> Document:
    """Parse one glTF 2.0 file (binary or JSON) into a `Document`; the file must be a
    regular file inside `root` (default: its own folder), as `revi.scene.files` says."""
    path = Path(path)
    try:
        data = read_file(path, root if root is not None else path.parent, MAX_FILE_BYTES)
    except FileRuleError as exc:
        raise GltfError(path, exc.why) from None
    if data[:4] == b"glTF":
        gltf, bin_chunk = _split_glb(path, data)
    elif path.suffix.lower() == ".glb":
        raise GltfError(path, "not a GLB file (wrong magic; expected 'glTF')")
    else:
        gltf, bin_chunk = _parse_json(path, data), None
    return _Reader(path, gltf, bin_chunk).document()


def _split_glb(path: Path, data: bytes) -> tuple[dict[str, Any], bytes | None]:
    if len(data) < 20:
        raise GltfError(path, "truncated GLB: shorter than its 12-byte header and one chunk")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC:
        raise GltfError(path, "not a GLB file (wrong magic)")
    if version != 2:
        raise GltfError(path, f"GLB version {version} is not supported (expected 2)")
    if length > len(data):
        raise GltfError(path, f"truncated GLB: header says {length} bytes, file has {len(data)}")
    chunks: list[tuple[int, bytes]] = []
    offset = 12
    while offset < length:
        if offset + 8 > length:
            raise GltfError(path, f"truncated GLB: chunk header at byte {offset} cut off")
        chunk_len, chunk_type = struct.unpack_from("<II", data, offset)
        start = offset + 8
        if start + chunk_len > length:
            raise GltfError(
                path, f"GLB chunk at byte {offset} claims {chunk_len} bytes past the end of file"
            )
        chunks.append((chunk_type, data[start : start + chunk_len]))
        offset = start + chunk_len
    if not chunks or chunks[0][0] != CHUNK_JSON:
        raise GltfError(path, "GLB does not start with a JSON chunk")
    bin_chunk = next((c for t, c in chunks[1:] if t == CHUNK_BIN), None)
    return _parse_json(path, chunks[0][1]), bin_chunk


def _parse_json(path: Path, raw: bytes) -> dict[str, Any]:
    try:
        gltf = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GltfError(path, f"invalid JSON: {exc}") from None
    if not isinstance(gltf, dict):
        raise GltfError(path, "the glTF JSON is not an object")
    asset = gltf.get("asset")
    version = str(asset.get("version", "2.0")) if isinstance(asset, dict) else "2.0"
    if not version.startswith("2"):
        raise GltfError(path, f"glTF version {version} is not supported (expected 2.x)")
    return gltf


@dataclass
class _View:
    data: memoryview
    stride: int | None


class _Reader:
    """Reads one parsed glTF JSON; every accessor is decoded at most once."""

    def __init__(self, path: Path, gltf: dict[str, Any], bin_chunk: bytes | None):
        self.path = path
        self.gltf = gltf
        self.bin_chunk = bin_chunk
        self._buffers: dict[int, bytes] = {}
        self._accessors: dict[int, np.ndarray] = {}
        self._items: dict[str, list[dict[str, Any]]] = {}
        self.notes: list[str] = []

    # ---- helpers ------------------------------------------------------------------
    def fail(self, what: str) -> GltfError:
        return GltfError(self.path, what)

    def items(self, key: str) -> list[dict[str, Any]]:
        """A top-level list of objects (checked once, then cached)."""
        if key not in self._items:
            value = self.gltf.get(key, [])
            if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
                raise self.fail(f"'{key}' must be a list of objects")
            self._items[key] = value
        return self._items[key]

    def index(self, value: Any, key: str, where: str) -> int:
        """An index into the top-level list `key`, checked."""
        n = len(self.items(key))
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < n:
            raise self.fail(f"{where}: index {value!r} out of range for {key} (has {n})")
        return value

    def number(self, value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(f"{where}: expected a number, got {value!r}")
        return float(value)

    def vector(self, value: Any, size: int, where: str) -> np.ndarray:
        if not isinstance(value, list) or len(value) != size:
            raise self.fail(f"{where}: expected {size} numbers")
        arr = np.array([self.number(v, where) for v in value], dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            raise self.fail(f"{where}: NaN or Inf")
        return arr

    # ---- buffers and accessors ------------------------------------------------------
    def buffer(self, i: int) -> bytes:
        if i in self._buffers:
            return self._buffers[i]
        spec = self.items("buffers")[i]
        declared = int(self.number(spec.get("byteLength", 0), f"buffers[{i}].byteLength"))
        uri = spec.get("uri")
        if uri is None:
            if i != 0 or self.bin_chunk is None:
                raise self.fail(f"buffers[{i}] has no uri and there is no GLB BIN chunk")
            data = self.bin_chunk
        else:
            data = self.read_uri(uri, f"buffers[{i}].uri")
        if len(data) < declared:
            raise self.fail(f"buffers[{i}] has {len(data)} bytes, byteLength says {declared}")
        self._buffers[i] = data
        return data

    def read_uri(self, uri: Any, where: str) -> bytes:
        if not isinstance(uri, str):
            raise self.fail(f"{where} is not a string")
        if uri.startswith("data:"):
            header, _, payload = uri.partition(",")
            if not header.endswith(";base64"):
                raise self.fail(f"{where}: only base64 data URIs are supported")
            try:
                return base64.b64decode(payload, validate=True)
            except (binascii.Error, ValueError):
                raise self.fail(f"{where}: invalid base64 in data URI") from None
        if "://" in uri:
            raise self.fail(f"{where}: remote URI {uri!r} is not allowed")
        base = self.path.parent
        name = urllib.parse.unquote(uri)
        try:
            if Path(name).is_absolute():
                raise FileRuleError(name, "absolute")
            inside(base / name, base)
        except FileRuleError:
            raise self.fail(f"{where}: {uri[:80]!r} points outside the file's folder") from None
        try:
            return read_file(base / name, base, MAX_FILE_BYTES)
        except FileRuleError as exc:
            raise self.fail(f"{where}: {uri[:80]!r}: {exc.why}") from None

    def view(self, i: int, where: str) -> _View:
        i = self.index(i, "bufferViews", where)
        spec = self.items("bufferViews")[i]
        buf = self.buffer(self.index(spec.get("buffer"), "buffers", f"bufferViews[{i}]"))
        offset = int(self.number(spec.get("byteOffset", 0), f"bufferViews[{i}].byteOffset"))
        length = int(self.number(spec.get("byteLength"), f"bufferViews[{i}].byteLength"))
        if offset < 0 or length < 0 or offset + length > len(buf):
            raise self.fail(
                f"bufferViews[{i}]: bytes {offset}..{offset + length} past its buffer "
                f"({len(buf)} bytes)"
            )
        stride = spec.get("byteStride")
        if stride is not None:
            stride = int(self.number(stride, f"bufferViews[{i}].byteStride"))
            if not 4 <= stride <= 252:
                raise self.fail(f"bufferViews[{i}].byteStride {stride} outside 4..252")
        return _View(memoryview(buf)[offset : offset + length], stride)

    def accessor(self, i: Any, where: str) -> np.ndarray:
        """Accessor `i` as a float32/int array of shape (count, components), normalized."""
        i = self.index(i, "accessors", where)
        if i not in self._accessors:
            self._accessors[i] = self._read_accessor(i)
        return self._accessors[i]

    def _read_accessor(self, i: int) -> np.ndarray:
        spec = self.items("accessors")[i]
        where = f"accessors[{i}]"
        dtype = COMPONENT_DTYPES.get(spec.get("componentType"))
        ncomp = TYPE_SIZES.get(spec.get("type"))
        if dtype is None or ncomp is None:
            raise self.fail(f"{where}: unknown componentType/type")
        count = spec.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise self.fail(f"{where}: count must be a positive integer")
        if count * ncomp * max(dtype.itemsize, 4) > MAX_ACCESSOR_BYTES:
            raise self.fail(f"{where}: count {count} would allocate more than 1 GiB")
        if "bufferView" in spec:
            arr = self._strided(spec, dtype, ncomp, count, where)
        else:
            arr = np.zeros((count, ncomp), dtype=dtype)
        if "sparse" in spec:
            arr = self._apply_sparse(spec["sparse"], arr, dtype, ncomp, where)
        if spec.get("normalized"):
            arr = _normalize(arr)
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            raise self.fail(f"{where}: NaN or Inf in data")
        return arr

    def _strided(
        self, spec: dict[str, Any], dtype: np.dtype, ncomp: int, count: int, where: str
    ) -> np.ndarray:
        view = self.view(spec["bufferView"], f"{where}.bufferView")
        offset = int(self.number(spec.get("byteOffset", 0), f"{where}.byteOffset"))
        elem = dtype.itemsize * ncomp
        stride = view.stride or elem
        end = offset + stride * (count - 1) + elem
        if offset < 0 or end > len(view.data):
            raise self.fail(
                f"{where}: {count} elements from byte {offset} run past its bufferView "
                f"({len(view.data)} bytes)"
            )
        raw = np.frombuffer(view.data, dtype=np.uint8, count=end - offset, offset=offset)
        if stride == elem:
            return raw.view(dtype).reshape(count, ncomp).copy()
        rows = np.lib.stride_tricks.as_strided(raw, shape=(count, elem), strides=(stride, 1))
        return np.ascontiguousarray(rows).view(dtype).reshape(count, ncomp)

    def _apply_sparse(
        self, sparse: Any, arr: np.ndarray, dtype: np.dtype, ncomp: int, where: str
    ) -> np.ndarray:
        if not isinstance(sparse, dict):
            raise self.fail(f"{where}.sparse must be an object")
        n = sparse.get("count")
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= arr.shape[0]:
            raise self.fail(f"{where}.sparse.count {n!r} outside 1..{arr.shape[0]}")
        idx_spec, val_spec = sparse.get("indices"), sparse.get("values")
        if not isinstance(idx_spec, dict) or not isinstance(val_spec, dict):
            raise self.fail(f"{where}.sparse needs indices and values")
        idx_dtype = COMPONENT_DTYPES.get(idx_spec.get("componentType"))
        if idx_dtype is None or idx_dtype.kind != "u":
            raise self.fail(f"{where}.sparse.indices: componentType must be unsigned")
        indices = self._strided(idx_spec, idx_dtype, 1, n, f"{where}.sparse.indices")[:, 0]
        values = self._strided(val_spec, dtype, ncomp, n, f"{where}.sparse.values")
        if indices.size and int(indices.max()) >= arr.shape[0]:
            raise self.fail(f"{where}.sparse.indices past the accessor count {arr.shape[0]}")
        arr = arr.copy()
        arr[indices.astype(np.int64)] = values
        return arr

    # ---- document ---------------------------------------------------------------------
    def check_extensions(self) -> None:
        """Extensions the file needs that REVI cannot read fail it, by name and with what
        to do; ones it merely uses are noted (`asset inspect` shows the notes)."""
        used, required = (self.gltf.get(k, []) for k in ("extensionsUsed", "extensionsRequired"))
        if not isinstance(used, list) or not isinstance(required, list):
            raise self.fail("extensionsUsed and extensionsRequired must be lists")
        for name in required:
            if str(name) not in SUPPORTED_EXTENSIONS:
                what = UNSUPPORTED_EXTENSIONS.get(str(name), "an extension REVI does not read")
                raise self.fail(f"requires {str(name)[:60]} ({what}): export the asset without it")
        for name in used:
            if str(name) not in SUPPORTED_EXTENSIONS and name not in required:
                what = UNSUPPORTED_EXTENSIONS.get(str(name), "not supported")
                self.notes.append(f"uses {str(name)[:60]} ({what}); it is ignored")

    def check_budget(self) -> None:
        """Every accessor's decoded size summed, against the file's budget, before any
        is decoded (every buffer is read first: the budget counts the bytes it has)."""
        data = sum(len(self.buffer(i)) for i in range(len(self.items("buffers"))))
        budget = ACCESSOR_BUDGET_BASE + ACCESSOR_BUDGET_PER_BYTE * data
        total = 0
        for i, spec in enumerate(self.items("accessors")):
            count, dtype = spec.get("count"), COMPONENT_DTYPES.get(spec.get("componentType"))
            if not isinstance(count, int) or dtype is None:
                continue  # refused with its own error when it is read
            size = max(count, 0) * TYPE_SIZES.get(spec.get("type"), 1) * max(dtype.itemsize, 4)
            if size > MAX_ACCESSOR_BYTES:
                raise self.fail(f"accessors[{i}]: count {count} would allocate more than 1 GiB")
            total += size
        if total > budget:
            raise self.fail(
                f"its accessors would decode to {total} bytes, over its budget of {budget} "
                f"({ACCESSOR_BUDGET_BASE >> 20} MiB + {ACCESSOR_BUDGET_PER_BYTE}x its "
                f"{data} bytes of data)"
            )

    def document(self) -> Document:
        self.check_extensions()
        self.items("accessors")  # type-check the lists early
        self.check_budget()
        nodes = [self.node(i, spec) for i, spec in enumerate(self.items("nodes"))]
        roots = self.scene_roots(nodes)
        _check_hierarchy(self, nodes, roots)
        doc = Document(
            nodes=nodes,
            roots=roots,
            meshes=[self.mesh(i, spec) for i, spec in enumerate(self.items("meshes"))],
            skins=[self.skin(i, spec) for i, spec in enumerate(self.items("skins"))],
            images=[self.image(i, spec) for i, spec in enumerate(self.items("images"))],
            textures=[self.texture(i, spec) for i, spec in enumerate(self.items("textures"))],
            materials=[self.material(i, s) for i, s in enumerate(self.items("materials"))],
            notes=self.notes,
        )
        doc.animations = [self.animation(i, s, doc) for i, s in enumerate(self.items("animations"))]
        _check_skinning(self, doc)
        return doc

    def node(self, i: int, spec: dict[str, Any]) -> Node:
        where = f"nodes[{i}]"
        children = spec.get("children", [])
        if not isinstance(children, list):
            raise self.fail(f"{where}.children must be a list")
        node = Node(
            name=str(spec.get("name", f"node{i}")),
            children=[self.index(c, "nodes", f"{where}.children") for c in children],
        )
        if "matrix" in spec:
            node.matrix = self.vector(spec["matrix"], 16, f"{where}.matrix").reshape(4, 4).T
        if "translation" in spec:
            node.translation = self.vector(spec["translation"], 3, f"{where}.translation")
        if "rotation" in spec:
            node.rotation = self.vector(spec["rotation"], 4, f"{where}.rotation")
            norm = np.linalg.norm(node.rotation)
            if norm < 1e-8:
                raise self.fail(f"{where}.rotation is a zero quaternion")
            node.rotation = node.rotation / norm
        if "scale" in spec:
            node.scale = self.vector(spec["scale"], 3, f"{where}.scale")
        if "mesh" in spec:
            node.mesh = self.index(spec["mesh"], "meshes", f"{where}.mesh")
        if "skin" in spec:
            node.skin = self.index(spec["skin"], "skins", f"{where}.skin")
        if "weights" in spec:
            w = spec["weights"]
            node.weights = self.vector(w, len(w) if isinstance(w, list) else -1, where)
        return node

    def scene_roots(self, nodes: list[Node]) -> list[int]:
        scenes = self.items("scenes")
        if scenes:
            which = self.index(self.gltf.get("scene", 0), "scenes", "scene")
            roots = scenes[which].get("nodes", [])
            if not isinstance(roots, list):
                raise self.fail(f"scenes[{which}].nodes must be a list")
            return [self.index(r, "nodes", f"scenes[{which}].nodes") for r in roots]
        has_parent = {c for n in nodes for c in n.children}
        return [i for i in range(len(nodes)) if i not in has_parent]

    def mesh(self, i: int, spec: dict[str, Any]) -> Mesh:
        where = f"meshes[{i}]"
        prims_spec = spec.get("primitives")
        if not isinstance(prims_spec, list) or not prims_spec:
            raise self.fail(f"{where}.primitives must be a non-empty list")
        primitives = []
        for k, p in enumerate(prims_spec):
            prim = self.primitive(p, f"{where}.primitives[{k}]")
            if prim is not None:
                primitives.append(prim)
        counts = {len(p.targets) for p in primitives}
        if len(counts) > 1:
            raise self.fail(f"{where}: primitives disagree on the number of morph targets")
        n_targets = counts.pop() if counts else 0
        weights = np.zeros(n_targets)
        if "weights" in spec:
            weights = self.vector(spec["weights"], n_targets, f"{where}.weights")
        extras = spec.get("extras") if isinstance(spec.get("extras"), dict) else {}
        names = extras.get("targetNames", [])
        if not (isinstance(names, list) and len(names) == n_targets):
            names = [f"target{t}" for t in range(n_targets)]
        return Mesh(str(spec.get("name", f"mesh{i}")), primitives, weights, [str(n) for n in names])

    def primitive(self, spec: Any, where: str) -> Primitive | None:
        if not isinstance(spec, dict) or not isinstance(spec.get("attributes"), dict):
            raise self.fail(f"{where}: needs an attributes object")
        mode = spec.get("mode", TRIANGLES)
        if mode not in (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN):
            self.notes.append(f"{where}: mode {mode} (points/lines) is not rendered; skipped")
            return None
        attrs = spec["attributes"]
        if "POSITION" not in attrs:
            raise self.fail(f"{where}: no POSITION attribute")
        positions = self.float_attr(attrs["POSITION"], 3, f"{where}.POSITION")
        v = positions.shape[0]
        if "indices" in spec:
            indices = self.accessor(spec["indices"], f"{where}.indices")
            if indices.dtype.kind != "u" or indices.shape[1] != 1:
                raise self.fail(f"{where}.indices must be unsigned scalars")
            indices = indices[:, 0].astype(np.uint32)
            if indices.size and int(indices.max()) >= v:
                raise self.fail(
                    f"{where}.indices: index {int(indices.max())} out of range ({v} vertices)"
                )
        else:
            indices = np.arange(v, dtype=np.uint32)
        prim = Primitive(positions=positions, indices=_triangle_list(indices, mode))
        prim.normals = self.optional_float(attrs, "NORMAL", 3, v, where)
        prim.uvs = self.optional_float(attrs, "TEXCOORD_0", 2, v, where)
        if "COLOR_0" in attrs:
            colors = self.float_attr(attrs["COLOR_0"], None, f"{where}.COLOR_0", v)
            if colors.shape[1] == 3:
                colors = np.concatenate([colors, np.ones((v, 1), np.float32)], axis=1)
            prim.colors = colors
        prim.joints, prim.weights = self.skin_attrs(attrs, v, where)
        if "material" in spec:
            prim.material = self.index(spec["material"], "materials", f"{where}.material")
        targets = spec.get("targets", [])
        if not isinstance(targets, list):
            raise self.fail(f"{where}.targets must be a list")
        for t, target in enumerate(targets):
            tw = f"{where}.targets[{t}]"
            if not isinstance(target, dict) or "POSITION" not in target:
                raise self.fail(f"{tw}: a morph target needs POSITION")
            prim.targets.append(
                MorphTarget(
                    self.float_attr(target["POSITION"], 3, f"{tw}.POSITION", v),
                    self.optional_float(target, "NORMAL", 3, v, tw),
                )
            )
        return prim

    def float_attr(
        self, acc: Any, ncomp: int | None, where: str, count: int | None = None
    ) -> np.ndarray:
        arr = self.accessor(acc, where)
        if ncomp is not None and arr.shape[1] != ncomp:
            raise self.fail(f"{where}: expected {ncomp} components, got {arr.shape[1]}")
        if count is not None and arr.shape[0] != count:
            raise self.fail(f"{where}: has {arr.shape[0]} elements, POSITION has {count}")
        return arr.astype(np.float32, copy=False)

    def optional_float(
        self, attrs: dict[str, Any], key: str, ncomp: int, count: int, where: str
    ) -> np.ndarray | None:
        if key not in attrs:
            return None
        return self.float_attr(attrs[key], ncomp, f"{where}.{key}", count)

    def skin_attrs(
        self, attrs: dict[str, Any], v: int, where: str
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        joints, weights = [], []
        s = 0
        while f"JOINTS_{s}" in attrs and f"WEIGHTS_{s}" in attrs:
            j = self.accessor(attrs[f"JOINTS_{s}"], f"{where}.JOINTS_{s}")
            w = self.float_attr(attrs[f"WEIGHTS_{s}"], 4, f"{where}.WEIGHTS_{s}", v)
            if j.dtype.kind != "u" or j.shape != (v, 4):
                raise self.fail(f"{where}.JOINTS_{s}: expected {v} unsigned VEC4")
            joints.append(j.astype(np.uint16))
            weights.append(w)
            s += 1
        if not joints:
            return None, None
        return np.concatenate(joints, axis=1), np.concatenate(weights, axis=1)

    def skin(self, i: int, spec: dict[str, Any]) -> Skin:
        where = f"skins[{i}]"
        joints = spec.get("joints")
        if not isinstance(joints, list) or not joints:
            raise self.fail(f"{where}.joints must be a non-empty list")
        joints = [self.index(j, "nodes", f"{where}.joints") for j in joints]
        if len(set(joints)) != len(joints):
            raise self.fail(f"{where}.joints lists a node twice")
        if "inverseBindMatrices" in spec:
            ibm = self.accessor(spec["inverseBindMatrices"], f"{where}.inverseBindMatrices")
            if ibm.shape != (len(joints), 16):
                raise self.fail(f"{where}.inverseBindMatrices: expected {len(joints)} MAT4")
            inverse_bind = ibm.astype(np.float64).reshape(-1, 4, 4).transpose(0, 2, 1)
        else:
            inverse_bind = np.tile(np.eye(4), (len(joints), 1, 1))
        skeleton = spec.get("skeleton")
        if skeleton is not None:
            skeleton = self.index(skeleton, "nodes", f"{where}.skeleton")
        return Skin(str(spec.get("name", f"skin{i}")), joints, inverse_bind, skeleton)

    def image(self, i: int, spec: dict[str, Any]) -> Image:
        where = f"images[{i}]"
        if "bufferView" in spec:
            data = bytes(self.view(spec["bufferView"], f"{where}.bufferView").data)
        elif "uri" in spec:
            data = self.read_uri(spec["uri"], f"{where}.uri")
        else:
            raise self.fail(f"{where}: needs a uri or a bufferView")
        mime = spec.get("mimeType") or _sniff_mime(data)
        return Image(str(spec.get("name", f"image{i}")), data, str(mime))

    def texture(self, i: int, spec: dict[str, Any]) -> Texture:
        where = f"textures[{i}]"
        source = spec.get("source")
        if source is None:  # e.g. only an extension's image (KHR_texture_basisu)
            raise self.fail(f"{where}: no source image (texture extensions are unsupported)")
        texture = Texture(self.index(source, "images", f"{where}.source"))
        if "sampler" in spec:
            index = self.index(spec["sampler"], "samplers", where)
            texture.sampler = self.sampler(self.items("samplers")[index], f"samplers[{index}]")
        return texture

    def sampler(self, spec: Any, where: str) -> TextureSampler:
        """A sampler whose every field is one glTF allows (or absent)."""
        if not isinstance(spec, dict):
            raise self.fail(f"{where}: must be an object")
        allowed = {
            "magFilter": SAMPLER_MAG_FILTERS,
            "minFilter": SAMPLER_MIN_FILTERS,
            "wrapS": SAMPLER_WRAPS,
            "wrapT": SAMPLER_WRAPS,
        }
        for key, values in allowed.items():
            value = spec.get(key)
            if value is not None and (type(value) is not int or value not in values):
                raise self.fail(f"{where}.{key}: {value!r} is not one of {sorted(values)}")
        return TextureSampler(
            spec.get("magFilter"),
            spec.get("minFilter"),
            spec.get("wrapS", REPEAT),
            spec.get("wrapT", REPEAT),
        )

    def texture_ref(self, spec: Any, where: str, scale_key: str = "scale") -> TextureRef | None:
        if spec is None:
            return None
        if not isinstance(spec, dict):
            raise self.fail(f"{where} must be an object")
        return TextureRef(
            self.index(spec.get("index"), "textures", f"{where}.index"),
            int(self.number(spec.get("texCoord", 0), f"{where}.texCoord")),
            self.number(spec.get(scale_key, 1.0), f"{where}.{scale_key}"),
            self.texture_transform(self.extension(spec, TEXTURE_TRANSFORM, where), where),
        )

    def extension(self, spec: dict[str, Any], name: str, where: str) -> dict[str, Any] | None:
        """`spec`'s extension object `name` (None: absent)."""
        ext = spec.get("extensions", {})
        if not isinstance(ext, dict) or not isinstance(ext.get(name, {}), dict):
            raise self.fail(f"{where}.extensions.{name} must be an object")
        return ext.get(name)

    def texture_transform(self, spec: dict[str, Any] | None, where: str):
        if spec is None:
            return None
        w = f"{where}.{TEXTURE_TRANSFORM}"
        return TextureTransform(
            tuple(float(v) for v in self.vector(spec.get("offset", [0, 0]), 2, f"{w}.offset")),
            self.number(spec.get("rotation", 0.0), f"{w}.rotation"),
            tuple(float(v) for v in self.vector(spec.get("scale", [1, 1]), 2, f"{w}.scale")),
        )

    def material(self, i: int, spec: dict[str, Any]) -> Material:
        where = f"materials[{i}]"
        pbr = spec.get("pbrMetallicRoughness", {})
        if not isinstance(pbr, dict):
            raise self.fail(f"{where}.pbrMetallicRoughness must be an object")
        m = Material(str(spec.get("name", f"material{i}")))
        if "baseColorFactor" in pbr:
            m.base_color_factor = self.vector(pbr["baseColorFactor"], 4, f"{where}.baseColorFactor")
        m.metallic_factor = self.number(pbr.get("metallicFactor", 1.0), f"{where}.metallicFactor")
        m.roughness_factor = self.number(pbr.get("roughnessFactor", 1.0), f"{where}.roughness")
        m.base_color_texture = self.texture_ref(pbr.get("baseColorTexture"), f"{where}.baseColor")
        m.metallic_roughness_texture = self.texture_ref(
            pbr.get("metallicRoughnessTexture"), f"{where}.metallicRoughnessTexture"
        )
        m.normal_texture = self.texture_ref(spec.get("normalTexture"), f"{where}.normalTexture")
        m.occlusion_texture = self.texture_ref(
            spec.get("occlusionTexture"), f"{where}.occlusionTexture", "strength"
        )
        m.emissive_texture = self.texture_ref(spec.get("emissiveTexture"), f"{where}.emissive")
        if "emissiveFactor" in spec:
            m.emissive_factor = self.vector(spec["emissiveFactor"], 3, f"{where}.emissiveFactor")
        strength = self.extension(spec, EMISSIVE_STRENGTH, where)
        if strength is not None:
            m.emissive_strength = self.number(
                strength.get("emissiveStrength", 1.0), f"{where}.{EMISSIVE_STRENGTH}"
            )
        m.alpha_mode = str(spec.get("alphaMode", "OPAQUE"))
        if m.alpha_mode not in ALPHA_MODES:
            raise self.fail(f"{where}.alphaMode must be one of {ALPHA_MODES}")
        m.alpha_cutoff = self.number(spec.get("alphaCutoff", 0.5), f"{where}.alphaCutoff")
        m.double_sided = bool(spec.get("doubleSided", False))
        return m

    def animation(self, i: int, spec: dict[str, Any], doc: Document) -> Animation:
        where = f"animations[{i}]"
        samplers = spec.get("samplers", [])
        channels = spec.get("channels", [])
        if not isinstance(samplers, list) or not isinstance(channels, list):
            raise self.fail(f"{where}: samplers and channels must be lists")
        anim = Animation(str(spec.get("name", f"animation{i}")), [])
        for c, ch in enumerate(channels):
            cw = f"{where}.channels[{c}]"
            target = ch.get("target") if isinstance(ch, dict) else None
            if not isinstance(target, dict):
                raise self.fail(f"{cw}: needs a target object")
            if "node" not in target:  # e.g. KHR_animation_pointer: not modelled
                self.notes.append(f"{cw}: channel without a node is ignored")
                continue
            node = self.index(target["node"], "nodes", f"{cw}.target.node")
            path = target.get("path")
            if path not in CHANNEL_PATHS:
                raise self.fail(f"{cw}.target.path {path!r} is not one of {CHANNEL_PATHS}")
            s = ch.get("sampler")
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < len(samplers):
                raise self.fail(f"{cw}.sampler {s!r} out of range")
            width = _channel_width(doc, node, path)
            if width is None:
                raise self.fail(f"{cw}: animates weights of a node without morph targets")
            sampler = self.anim_sampler(samplers[s], width, f"{where}.samplers[{s}]")
            anim.channels.append(Channel(node, path, sampler))
        return anim

    def anim_sampler(self, spec: Any, width: int, where: str) -> AnimationSampler:
        if not isinstance(spec, dict):
            raise self.fail(f"{where} must be an object")
        interp = spec.get("interpolation", "LINEAR")
        if interp not in INTERPOLATIONS:
            raise self.fail(f"{where}.interpolation {interp!r} is not one of {INTERPOLATIONS}")
        times = self.accessor(spec.get("input"), f"{where}.input")
        if times.shape[1] != 1 or times.dtype.kind != "f":
            raise self.fail(f"{where}.input must be float scalars")
        times = times[:, 0].astype(np.float64)
        if np.any(np.diff(times) < 0):
            raise self.fail(f"{where}.input: key times decrease")
        values = self.accessor(spec.get("output"), f"{where}.output").astype(np.float64)
        per_key = 3 if interp == "CUBICSPLINE" else 1
        k = times.shape[0]
        if values.size != k * per_key * width:
            raise self.fail(
                f"{where}.output: {values.size} numbers, expected {k}x{per_key}x{width}"
            )
        values = values.reshape(k, 3, width) if per_key == 3 else values.reshape(k, width)
        return AnimationSampler(times, values, interp)


def _channel_width(doc: Document, node: int, path: str) -> int | None:
    if path == "weights":
        mesh = doc.nodes[node].mesh
        n = doc.meshes[mesh].target_count if mesh is not None else 0
        return n or None
    return 4 if path == "rotation" else 3


def _check_hierarchy(reader: _Reader, nodes: list[Node], roots: list[int]) -> None:
    """Every node has at most one parent, and the hierarchy has no cycle."""
    parent = [-1] * len(nodes)
    for i, node in enumerate(nodes):
        for c in node.children:
            if c == i or parent[c] != -1:
                raise reader.fail(f"nodes[{c}] has more than one parent (or is its own child)")
            parent[c] = i
    # With one parent each, a node on a cycle is never reached from a parentless node.
    seen: set[int] = set()
    stack = [i for i in range(len(nodes)) if parent[i] == -1]
    while stack:
        i = stack.pop()
        seen.add(i)
        stack.extend(nodes[i].children)
    if len(seen) != len(nodes):
        cyclic = min(set(range(len(nodes))) - seen)
        raise reader.fail(f"node hierarchy has a cycle through nodes[{cyclic}]")
    for r in roots:
        if parent[r] != -1:
            raise reader.fail(f"scene root nodes[{r}] has a parent")


def _check_skinning(reader: _Reader, doc: Document) -> None:
    """Joint indices stay inside the skin each skinned mesh instance is bound to."""
    for i, node in enumerate(doc.nodes):
        if node.mesh is None or node.skin is None:
            continue
        n = len(doc.skins[node.skin].joints)
        for k, prim in enumerate(doc.meshes[node.mesh].primitives):
            if prim.joints is not None and prim.joints.size and int(prim.joints.max()) >= n:
                raise reader.fail(
                    f"meshes[{node.mesh}].primitives[{k}].JOINTS: joint index "
                    f"{int(prim.joints.max())} past skins[{node.skin}] ({n} joints, nodes[{i}])"
                )
        if node.weights is not None and node.weights.shape[0] != doc.meshes[node.mesh].target_count:
            raise reader.fail(f"nodes[{i}].weights does not match its mesh's morph targets")


def _normalize(arr: np.ndarray) -> np.ndarray:
    """Normalized integer components to floats, per the glTF spec."""
    if arr.dtype.kind == "f":
        return arr
    info = np.iinfo(arr.dtype)
    out = arr.astype(np.float32) / np.float32(info.max)
    return np.maximum(out, -1.0) if info.min < 0 else out


def _triangle_list(indices: np.ndarray, mode: int) -> np.ndarray:
    if mode == TRIANGLES:
        return indices[: indices.size // 3 * 3]
    n = indices.size - 2
    if n <= 0:
        return np.zeros(0, dtype=np.uint32)
    k = np.arange(n)
    if mode == TRIANGLE_STRIP:
        # The spec's order: p_i = (v_i, v_{i+1+i%2}, v_{i+2-i%2}), same winding throughout.
        odd = k % 2
        tris = np.stack([indices[k], indices[k + 1 + odd], indices[k + 2 - odd]], axis=1)
    else:  # fan
        tris = np.stack([np.full(n, indices[0]), indices[k + 1], indices[k + 2]], axis=1)
    return tris.reshape(-1).astype(np.uint32)


def _sniff_mime(data: bytes) -> str:
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return "image/png"
    if data[:3] == b"\xff\xd8\xff":
        return "image/jpeg"
    return "application/octet-stream"
