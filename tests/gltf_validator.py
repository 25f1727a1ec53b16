"""The Khronos glTF-Validator (installed by `make setup` into .venv/node when npm exists)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VALIDATOR_DIR = ROOT / ".venv" / "node" / "node_modules" / "gltf-validator"
SCRIPT = ROOT / "scripts" / "validate-gltf.mjs"


def validate(*paths: Path) -> list[dict]:
    """One report per file: {'file', 'errors', 'warnings', 'messages'}."""
    node = shutil.which("node")
    if node is None or not VALIDATOR_DIR.exists():
        pytest.skip("Node.js or the glTF validator is missing (run make setup)")
    out = subprocess.run(
        [node, str(SCRIPT), *map(str, paths)],
        capture_output=True,
        text=True,
        timeout=120,
        env={"GLTF_VALIDATOR_DIR": str(VALIDATOR_DIR), "PATH": "/usr/bin:/bin"},
        check=True,
    )
    return json.loads(out.stdout)
