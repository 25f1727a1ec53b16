"""The one compiled part: the exact map's entropy coder (src/revi/codec/_bilevel.c).
Everything else is in pyproject.toml."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension("revi.codec._bilevel", ["src/revi/codec/_bilevel.c"], extra_compile_args=["-O2"])
    ]
)
