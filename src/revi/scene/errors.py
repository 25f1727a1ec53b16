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


class FileRuleError(SceneError):
    """A file that breaks `revi.scene.files`' rule: outside its folder, not a regular
    file, or over its size limit."""

    def __init__(self, path: str | Path, why: str):
        self.path = Path(path)
        self.why = why
        super().__init__(f"{self.path}: {why}")


def first_problem(exc, default: str) -> str:
    """`where: what` of the first error of a pydantic ValidationError, the field path
    dotted (`default` where the error is about the whole record)."""
    first = exc.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or default
    return f"{where}: {first['msg']}"
