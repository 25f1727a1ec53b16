"""Lean type parsing (revi.render.ctypes_parse) gives cffi's own types for wgpu's header."""

from __future__ import annotations

from cffi import FFI
from wgpu.backends.wgpu_native._ffi import get_wgpu_header

from revi.render.ctypes_parse import lean_type_parsing

# Structs, pointers to them, arrays, enums and a callback, as wgpu-py asks for them.
TYPES = [
    "WGPUTextureDescriptor *",
    "WGPURenderPassColorAttachment[]",
    "WGPUBufferUsage",
    "WGPUTextureFormat *",
    "WGPURequestAdapterCallbackInfo",
    "uint32_t[4]",
    "void(*)(WGPUBuffer, void *)",
]


def _ffi(lean: bool) -> FFI:
    ffi = FFI()
    ffi.cdef(get_wgpu_header())
    if lean:
        assert lean_type_parsing(ffi)
    return ffi


def test_lean_parsing_gives_the_same_types():
    full, lean = _ffi(False), _ffi(True)
    for name in TYPES:
        want, got = full.typeof(name), lean.typeof(name)
        assert (got.cname, got.kind) == (want.cname, want.kind), name
        if want.kind != "function" and not name.endswith("[]"):
            assert lean.sizeof(got) == full.sizeof(want), name
    # A struct built through it holds what was set, its enum fields included.
    desc = lean.new("WGPUTextureDescriptor *", {"mipLevelCount": 3, "sampleCount": 1})
    assert (desc.mipLevelCount, desc.sampleCount) == (3, 1)


def test_a_typo_is_still_an_error_and_a_second_call_is_harmless():
    ffi = _ffi(True)
    assert lean_type_parsing(ffi)  # already lean: kept as it is
    try:
        ffi.typeof("WGPUNoSuchStruct *")
    except Exception as error:  # cffi's own CDefError
        assert "WGPUNoSuchStruct" in str(error)
    else:
        raise AssertionError("an unknown type parsed")


def test_an_ffi_without_the_internals_is_left_alone():
    class Bare:
        pass

    assert lean_type_parsing(Bare()) is False
