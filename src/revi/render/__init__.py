"""Rendering: scenes posed from control weights, drawn headless, layer by layer."""

from __future__ import annotations

from revi.render.layer import SCENE_BACKGROUND, Layer, RenderSession
from revi.scene.scene import Scene

# pygfx is the default; Blender (Cycles/EEVEE) is optional: `make blender` installs it.
BACKENDS = ("pygfx", "blender")


def open(  # noqa: A001 - the protocol's name: revi.render.open(scene, size)
    scene: Scene, size: tuple[int, int] | None = None, backend: str = "pygfx"
) -> RenderSession:
    """A render session for `scene` at `size` (default: the scene's own)."""
    if backend == "pygfx":
        from revi.render.pygfx_backend import PygfxSession

        return PygfxSession(scene, size)
    if backend == "blender":
        from revi.render.blender_backend import BlenderSession

        return BlenderSession(scene, size)
    raise ValueError(f"unknown render backend {backend!r}; choose from {BACKENDS}")


__all__ = ["BACKENDS", "SCENE_BACKGROUND", "Layer", "RenderSession", "open"]
