"""Hostile scene folders and glTF files (issue "Reliability 2", findings 4-6): each ends
in one clear line, with the `revi` process's peak memory under budget.

Before the rule of `revi.scene.files`, an asset linked to /dev/zero (or named
`../../../../dev/zero`) drove `revi scene inspect` to 5.4 GB and a MemoryError, a FIFO
hung it, and a 654-byte .gltf of four near-1 GiB accessors took 2.49 GB.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from tests.conftest import write_stream_scene
from tests.fixtures.peak import PEAK_BUDGET_MB, revi_measured

from revi.scene.errors import FileRuleError
from revi.scene.files import read_file, scene_root


@pytest.fixture(scope="module")
def base_scene(tmp_path_factory) -> Path:
    return write_stream_scene(tmp_path_factory.mktemp("rule") / "scene")


def _scene_with_source(base: Path, folder: Path, source: str) -> Path:
    """A copy of the base scene whose first asset's source is `source`."""
    shutil.copytree(base, folder)
    spec = json.loads((folder / "scene.json").read_text())
    spec["assets"][0]["source"] = source
    (folder / "scene.json").write_text(json.dumps(spec))
    return folder


def _hostile_scene(kind: str, base: Path, tmp_path: Path) -> Path:
    folder = tmp_path / kind
    if kind == "link-to-dev-zero":
        folder = _scene_with_source(base, folder, "assets/zero.glb")
        os.symlink("/dev/zero", folder / "assets" / "zero.glb")
    elif kind == "dotdot-dev-zero":
        folder = _scene_with_source(base, folder, "../../../../../../../../dev/zero")
    elif kind == "fifo":
        folder = _scene_with_source(base, folder, "assets/pipe.glb")
        os.mkfifo(folder / "assets" / "pipe.glb")
    elif kind == "huge-accessors":
        folder = _scene_with_source(base, folder, "assets/huge.gltf")
        (folder / "assets" / "huge.gltf").write_text(json.dumps(_huge_accessors()))
    return folder


def _huge_accessors() -> dict:
    """Four accessors with no data (zeros by the spec), each just under the 1 GiB limit."""
    count = (1 << 30) // 16 - 1
    accessor = {"componentType": 5126, "type": "VEC4", "count": count}
    return {
        "asset": {"version": "2.0"},
        "accessors": [accessor] * 4,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
    }


SAYS = {
    "link-to-dev-zero": "points outside",
    "dotdot-dev-zero": "points outside",
    "fifo": "not a regular file (a FIFO)",
    "huge-accessors": "over its budget",
}


@pytest.mark.parametrize("kind", sorted(SAYS))
def test_a_hostile_scene_folder_ends_in_one_line_under_budget(kind, base_scene, tmp_path):
    folder = _hostile_scene(kind, base_scene, tmp_path)
    run = revi_measured("scene", "inspect", folder, timeout=60)
    assert run.returncode == 2, run.stderr[-2000:]
    assert SAYS[kind] in run.one_line()
    assert run.peak_mb < PEAK_BUDGET_MB, f"{kind}: peak {run.peak_mb:.0f} MB"


def test_the_rule_on_its_own(tmp_path):
    (tmp_path / "a.bin").write_bytes(b"12345")
    assert read_file(tmp_path / "a.bin", tmp_path, 5) == b"12345"
    with pytest.raises(FileRuleError, match="over the 4-byte limit"):
        read_file(tmp_path / "a.bin", tmp_path, 4)
    (tmp_path / "inner").mkdir()
    os.symlink(tmp_path / "a.bin", tmp_path / "inner" / "link.bin")
    with pytest.raises(FileRuleError, match="points outside"):
        read_file(tmp_path / "inner" / "link.bin", tmp_path / "inner", 5)
    assert read_file(tmp_path / "inner" / "link.bin", tmp_path, 5) == b"12345"  # inside
    with pytest.raises(FileRuleError, match="a folder"):
        read_file(tmp_path / "inner", tmp_path, 5)


def test_a_suites_clips_share_the_assets_beside_them(tmp_path):
    """A suite's clips name ../assets/: the suite's folder is their root."""
    (tmp_path / "clip").mkdir()
    assert scene_root(tmp_path / "clip") == (tmp_path / "clip").resolve()
    (tmp_path / "suite.json").write_text("{}")
    assert scene_root(tmp_path / "clip") == tmp_path.resolve()
