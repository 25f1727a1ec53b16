"""Errors of the scene layer: one clear line naming the file and what is wrong."""

from __future__ import annotations

from pathlib import Path


class GltfError(ValueError):
    """A glTF file that cannot be loaded: malformed, hostile or unsupported."""

    def __init__(self, path: str | Path, what: str):
        self.path = Path(path)
        self.what = what
        super().__init__(f"{self.path}: {what}")


class SceneError(ValueError):
    """A scene folder or scene description that does not validate."""
