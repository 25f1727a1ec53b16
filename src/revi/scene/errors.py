"""Errors of the scene layer: one clear line naming the file and what is wrong."""

from __future__ import annotations

import re
from pathlib import Path

PRINT_LIMIT = 500  # characters of one message that reach a terminal or a log
# C0 and C1 controls and DEL (escape sequences, bells, line breaks), and the Unicode
# bidirectional overrides that reorder what a terminal shows.
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u200e\u200f\u202a-\u202e\u2066-\u2069]")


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


def printable(text: str, limit: int = PRINT_LIMIT) -> str:
    """`text` safe for a terminal or a log, on one line: every control character
    escaped (\\x1b, \\n, ...), at most `limit` characters of it. Everything a peer or
    a file says passes through here before it is printed (a server's error text once
    reached the terminal raw: screen clears, colours, 5 MB of it)."""
    text = str(text)
    cut = len(text) - limit
    text = _CONTROL.sub(lambda m: m.group().encode("unicode_escape").decode(), text[:limit])
    return text + (f"... ({cut} more characters)" if cut > 0 else "")
