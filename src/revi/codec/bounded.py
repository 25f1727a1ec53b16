"""Decompression with its output bounded while it inflates, never checked after: the
one rule for every .npz archive a peer (or a file) hands REVI.

The bound is what the format allows: a model's arrays for its asset's weight count.
Before this rule a 2 MB MODEL chunk (a deflated .npy that claimed 2 GiB) drove `revi
play` to 4.47 GB before its error. (The exact map was the other deflated stream; its
range coder now decodes into its frame's pixels and no more.)
"""

from __future__ import annotations

import io
import zipfile
import zlib

import numpy as np
from numpy.lib import format as npy


def load_npz(data: bytes, limit: int, what: str) -> dict[str, np.ndarray]:
    """The arrays of an .npz archive (no pickles), ValueError when it is not one or when
    its members would inflate past `limit` bytes in all: the archive's declared sizes are
    checked before any member is read, and a member is never read past its declared
    size (zipfile stops there, and its CRC then fails on a lie)."""
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
        members = archive.infolist()
    except (zipfile.BadZipFile, ValueError, OSError) as err:
        raise ValueError(f"{what}: not an .npz archive ({err})") from None
    declared = sum(m.file_size for m in members)
    if declared > limit:
        raise ValueError(f"{what}: its arrays declare {declared} bytes, over its {limit}")
    arrays = {}
    for member in members:
        name = member.filename.removesuffix(".npy")
        try:
            with archive.open(member) as f:
                arrays[name] = _read_array(f, member.file_size)
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as err:
            raise ValueError(f"{what}: array {name[:40]!r} is not an .npy ({err})") from None
    return arrays


def _read_array(f, size: int) -> np.ndarray:
    """One .npy member whose header's shape fits the member's declared size (numpy
    allocates the header's shape before it reads the data)."""
    readers = {(1, 0): npy.read_array_header_1_0, (2, 0): npy.read_array_header_2_0}
    version = npy.read_magic(f)
    if version not in readers:
        raise ValueError(f".npy version {version} is not read")
    shape, _, dtype = readers[version](f)
    if dtype.hasobject:
        raise ValueError("object arrays are not allowed")
    if int(np.prod(shape, dtype=np.float64)) * dtype.itemsize > size:
        raise ValueError(f"header claims shape {shape} in {size} bytes")
    f.seek(0)
    return npy.read_array(f, allow_pickle=False)
