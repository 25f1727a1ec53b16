"""Faster first use of wgpu's C structs: every renderer process paid about 3 s for it.

wgpu-py builds each C struct with `ffi.new("WGPUSomething *")`. The first time cffi meets
a type string it parses it with pycparser, and before the string it declares *every*
typedef the library's header knows (some 440 `typedef int X;` lines for wgpu), because
pycparser must know which words name types. Opening a renderer meets 76 new strings, so
it parsed about 33,000 declarations: 3.0 s of the 5.2 s `render.open` took on this
project's 2-core machine, in every `revi serve` and `revi play` process and every test
that starts one.

Parsing one type string only needs the typedefs its words name; what a typedef stands for
is looked up after the parse, in the full table. So `lean_type_parsing` gives the parser
only those. Types come out the same (tests/render/test_ctypes_parse.py checks). With a
cffi whose internals differ it changes nothing.
"""

from __future__ import annotations

import re
import threading

_WORD = re.compile(r"\w+")
_TYPEDEF = "typedef "


def lean_type_parsing(ffi) -> bool:
    """Make `ffi` declare only the typedefs a parsed string names; True if it took."""
    parser = getattr(ffi, "_parser", None)
    full_parse = getattr(parser, "_parse", None)
    if not isinstance(getattr(parser, "_declarations", None), dict) or full_parse is None:
        return False
    if getattr(full_parse, "lean", False):
        return True
    lock = threading.Lock()

    def parse(csource: str):
        words = set(_WORD.findall(csource))
        with lock:  # the table is swapped for the parse only
            everything = parser._declarations
            parser._declarations = {
                name: value
                for name, value in everything.items()
                if not name.startswith(_TYPEDEF) or name[len(_TYPEDEF) :] in words
            }
            try:
                return full_parse(csource)
            finally:
                parser._declarations = everything

    parse.lean = True
    parser._parse = parse
    return True


def lean_wgpu() -> bool:
    """`lean_type_parsing` for wgpu-py's native backend, before its first struct."""
    from wgpu.backends.wgpu_native import _ffi

    return lean_type_parsing(_ffi.ffi)
