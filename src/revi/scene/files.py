"""Reading the files of a scene: the one rule for every file REVI reads from a folder it
was given (scene.json, assets, a glTF's external buffers and images).

A file is read only when its resolved path lies inside its root (links that leave the
folder, `../../dev/zero`, absolute paths: refused), when it is a regular file (devices,
FIFOs and sockets: refused, checked on the opened descriptor so that a FIFO cannot block
the open), and then never past `limit` bytes or past its size when opened (a device
reports size 0 and reads forever; a file that grows while read is refused). Each refusal
is a `FileRuleError`: one line naming the file and why.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from revi.scene.errors import FileRuleError

SUITE_FILE = "suite.json"  # a folder of scenes that share an assets/ folder beside them


def scene_root(folder: str | Path) -> Path:
    """The folder a scene's files must lie in: the scene's own, or the suite's around
    it (a suite's clips name `../assets/...`, shared by all of them)."""
    folder = Path(folder).resolve()
    return folder.parent if (folder.parent / SUITE_FILE).is_file() else folder


def inside(path: str | Path, root: str | Path) -> Path:
    """`path` resolved (links followed), or FileRuleError when that leaves `root`."""
    resolved = Path(path).resolve()
    if not resolved.is_relative_to(Path(root).resolve()):
        raise FileRuleError(path, f"points outside {root}")
    return resolved


def read_file(path: str | Path, root: str | Path, limit: int) -> bytes:
    """The bytes of a regular file inside `root`, at most `limit` of them."""
    resolved = inside(path, root)
    try:
        fd = os.open(resolved, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise FileRuleError(path, f"cannot read ({exc.strerror})") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise FileRuleError(path, f"not a regular file ({_kind(info.st_mode)})")
    with os.fdopen(fd, "rb") as f:
        if info.st_size > limit:
            raise FileRuleError(path, f"{info.st_size} bytes, over the {limit}-byte limit")
        data = f.read(info.st_size + 1)
    if len(data) > info.st_size:
        raise FileRuleError(path, "grew while it was read")
    return data


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISDIR, "a folder"),
    ):
        if test(mode):
            return name
    return "not a plain file"
