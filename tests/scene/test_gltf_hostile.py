"""The glTF loader against files it did not write.

Hostile files must fail with GltfError alone, naming the file, without large allocations;
their uncorrupted base must load. The independent fixtures themselves are checked with
pygltflib's own reader, so a failure here is the loader's, not the fixture's.
"""

from __future__ import annotations

import importlib
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pygltflib
import pytest
from tests.fixtures import gltf_builders as gb
from tests.fixtures.hostile import BASE_IDS, CASE_IDS, hostile_cases, valid_bases

# What each error must say, so the user learns what is wrong, not only that something is.
EXPECTED = {
    "truncated_glb": "truncated GLB",
    "wrong_magic": "wrong magic",
    "json_chunk_length_past_eof": "past the end of file",
    "bin_chunk_length_past_eof": "past the end of file",
    "glb_length_past_eof": "truncated GLB",
    "invalid_json_chunk": "invalid JSON",
    "json_not_object": "not an object",
    "accessor_past_buffer_view": "past its bufferView",
    "buffer_view_past_buffer": "past its buffer",
    "buffer_view_missing_buffer": "out of range for buffers",
    "buffer_view_negative_buffer": "out of range for buffers",
    "huge_accessor_count": "more than 1 GiB",
    "huge_accessor_without_buffer_view": "more than 1 GiB",
    "index_out_of_range": "indices: index 7 out of range",
    "joint_index_out_of_range": "joint index 9 past skins[0]",
    "nan_translation": "translation: NaN or Inf",
    "inf_matrix": "matrix: NaN or Inf",
    "cyclic_nodes": "cycle",
    "cyclic_nodes_off_scene": "cycle",
    "node_two_parents": "more than one parent",
    "sampler_bad_filter": "samplers[0].minFilter: [9987] is not one of",
    "uri_escapes_directory": "outside the file's folder",
    "uri_escapes_to_real_file": "outside the file's folder",
    "missing_external_buffer": "cannot read",
    "invalid_base64_data_uri": "invalid base64",
}
PEAK_LIMIT = 64 * 2**20  # bytes traced by tracemalloc during one load_asset call


@pytest.fixture(scope="module")
def scene() -> ModuleType:
    """revi.scene, imported here so a missing API fails these tests, not collection."""
    return importlib.import_module("revi.scene")


@pytest.fixture(scope="module")
def cases(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return dict(hostile_cases(tmp_path_factory.mktemp("hostile")))


@pytest.fixture(scope="module")
def bases(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return dict(valid_bases(tmp_path_factory.mktemp("bases")))


def test_every_case_is_written(cases: dict[str, Path]) -> None:
    assert tuple(cases) == CASE_IDS
    assert len({p.name for p in cases.values()}) == len(cases)
    assert all(p.is_file() for p in cases.values())


@pytest.mark.parametrize("case_id", CASE_IDS)
def test_hostile_file_raises_gltf_error(
    scene: ModuleType, cases: dict[str, Path], case_id: str
) -> None:
    path = cases[case_id]
    tracemalloc.start()
    try:
        with pytest.raises(scene.GltfError) as caught:  # any other exception fails the test
            scene.load_asset(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert path.name in str(caught.value)
    assert EXPECTED[case_id] in caught.value.what
    assert peak < PEAK_LIMIT, f"peak {peak / 2**20:.1f} MiB while rejecting {case_id}"


@pytest.mark.parametrize("base_id", BASE_IDS)
def test_uncorrupted_base_loads(scene: ModuleType, bases: dict[str, Path], base_id: str) -> None:
    """Loads as the tiny skinned triangle it is, whichever container carries the buffer:
    its bytes arrive intact (the rest pose is the written positions), skin and animation
    pose it."""
    asset = scene.load_asset(bases[base_id])
    assert asset.layout.node_names == ("root", "mid", "tip")
    assert (asset.vertex_count, asset.triangle_count) == (3, 1)
    assert [a.name for a in asset.animations] == ["Bend"]
    ((_, rest, _),) = asset.pose(asset.rest_weights)
    np.testing.assert_allclose(rest, [[0, 0, 0], [1, 1, 0], [0, 2, 0]], atol=1e-6)
    # "Bend" ends with "mid" (at y = 1) turned 0.5 rad about +Z; vertex 2 rides on "tip",
    # 1 m above "mid".
    ((_, bent, _),) = asset.pose(asset.weights_at("Bend", [1.0])[0])
    np.testing.assert_allclose(bent[2], [-np.sin(0.5), 1 + np.cos(0.5), 0], atol=1e-6)


# --- the fixtures themselves, read with pygltflib ---------------------------------

BUILDS: dict[str, Callable[[Path], Path]] = {
    "character": lambda d: gb.build_mixamo_character(d / "c.glb", morph_targets=3).path,
    "character_float_armature": lambda d: (
        gb.build_mixamo_character(
            d / "f.glb",
            weights="FLOAT",
            interleaved=False,
            two_skins=False,
            morph_targets=2,
            sparse_morphs=False,
            mesh_space="armature",
        ).path
    ),
    "character_ushort": lambda d: (
        gb.build_mixamo_character(
            d / "u.glb", weights="UNSIGNED_SHORT", texture=False, vertices=600
        ).path
    ),
    "separate": lambda d: gb.build_gltf_separate(d / "sep"),
    "data_uri": lambda d: gb.build_gltf_separate(d / "uri", data_uri=True),
    "morph_head": lambda d: gb.build_morph_head(d / "head.glb").path,
    "static_prop": lambda d: gb.build_static_prop(d / "prop.glb").path,
}


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("built")
    return {name: build(folder) for name, build in BUILDS.items()}


def _open(path: Path) -> tuple[pygltflib.GLTF2, bytes]:
    """pygltflib's reading of a fixture, with the bytes of its one buffer."""
    gltf = pygltflib.GLTF2().load(str(path))
    assert gltf is not None
    uri = gltf.buffers[0].uri
    if uri is None:
        blob = gltf.binary_blob()
    elif uri.startswith("data:"):
        blob = gltf.decode_data_uri(uri)
    else:
        blob = (path.parent / uri).read_bytes()
    assert len(blob) >= gltf.buffers[0].byteLength
    return gltf, blob


@pytest.mark.parametrize("name", [*BUILDS, *BASE_IDS])
def test_fixture_opens_in_pygltflib(
    built: dict[str, Path], bases: dict[str, Path], name: str
) -> None:
    path = built[name] if name in built else bases[name]
    gltf, blob = _open(path)
    assert gltf.asset.version == "2.0"
    for view in gltf.bufferViews:
        assert view.byteOffset + view.byteLength <= len(blob)
    for image in gltf.images:
        assert image.bufferView is not None or (path.parent / image.uri).is_file()


def _local(node: pygltflib.Node) -> np.ndarray:
    """A node's TRS as a matrix, computed here rather than with the builders' math."""
    x, y, z, w = node.rotation or (0.0, 0.0, 0.0, 1.0)
    m = np.eye(4)
    m[:3, :3] = [
        [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
    ]
    m[:3, :3] *= np.asarray(node.scale or (1.0, 1.0, 1.0))
    m[:3, 3] = node.translation or (0.0, 0.0, 0.0)
    return m


def _world_matrices(gltf: pygltflib.GLTF2) -> list[np.ndarray]:
    parent = {c: i for i, node in enumerate(gltf.nodes) for c in node.children or []}
    worlds: dict[int, np.ndarray] = {}

    def world(i: int) -> np.ndarray:
        if i not in worlds:
            above = world(parent[i]) if i in parent else np.eye(4)
            worlds[i] = above @ _local(gltf.nodes[i])
        return worlds[i]

    return [world(i) for i in range(len(gltf.nodes))]


def _matrices(gltf: pygltflib.GLTF2, blob: bytes, accessor: int) -> np.ndarray:
    a = gltf.accessors[accessor]
    view = gltf.bufferViews[a.bufferView]
    start = (view.byteOffset or 0) + (a.byteOffset or 0)
    floats = np.frombuffer(blob, np.float32, 16 * a.count, start)
    return floats.reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major in the file


@pytest.mark.parametrize("mesh_space", ["world", "armature"])
def test_mixamo_fixture_skeleton(tmp_path: Path, mesh_space: gb.MeshSpace) -> None:
    truth = gb.build_mixamo_character(tmp_path / "c.glb", vertices=400, mesh_space=mesh_space)
    gltf, blob = _open(truth.path)
    names = [node.name for node in gltf.nodes]
    assert sum(name.startswith("mixamorig:") for name in names) == 65
    assert [names[j] for j in gltf.skins[0].joints] == truth.joint_names
    worlds = _world_matrices(gltf)
    bind = np.eye(4) if mesh_space == "world" else worlds[names.index("Armature")]
    for skin, expected in zip(gltf.skins, truth.inverse_bind_matrices, strict=True):
        ibm = _matrices(gltf, blob, skin.inverseBindMatrices)
        np.testing.assert_array_equal(ibm, expected)
        for joint, inverse in zip(skin.joints, ibm, strict=True):
            np.testing.assert_allclose(worlds[joint] @ inverse, bind, atol=1e-5)
