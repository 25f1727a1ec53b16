"""Restoring the x87 FPU after x265.

x265's assembly leaves the CPU in MMX state: it does not execute EMMS before it returns.
Every x87 instruction after that returns NaN. That breaks np.mod (fmod), long-double
arithmetic and LAPACK's SVD, in the same thread, until some other library happens to run
EMMS. Measured: after one LowLatencyEncoder.encode, np.mod on finite floats gave NaN, and
np.linalg.svd raised "SVD did not converge". In a streaming server, a character's pose
became NaN and it vanished from a frame. `clear_mmx_state()` runs EMMS (three bytes of
machine code, called through ctypes). It does nothing off x86-64, or where the system
refuses an executable page.
"""

from __future__ import annotations

import ctypes
import mmap
import platform

_EMMS_RET = b"\x0f\x77\xc3"  # emms; ret


def _emms():
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return None
    try:
        page = mmap.mmap(-1, mmap.PAGESIZE, prot=mmap.PROT_READ | mmap.PROT_WRITE | mmap.PROT_EXEC)
    except (OSError, AttributeError):
        return None
    page.write(_EMMS_RET)
    function = ctypes.CFUNCTYPE(None)(ctypes.addressof(ctypes.c_char.from_buffer(page)))
    return page, function  # the page must outlive the function


_HELD = _emms()


def clear_mmx_state() -> None:
    """Leave MMX state so that x87 arithmetic works again (after a call into x265)."""
    if _HELD is not None:
        _HELD[1]()
