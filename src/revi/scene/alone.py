"""An asset alone in front of a neutral grey background: how the paper measures an asset
(the estimators' training clips, the server's probe, the profiler, the rate search)."""

from __future__ import annotations

import numpy as np

from revi.scene.asset import Asset
from revi.scene.scene import Scene
from revi.scene.spec import CameraPath, Environment, Light, SceneAsset, SceneSpec

NEUTRAL_GREY = (0.5, 0.5, 0.5)


def framing_camera(asset: Asset, yaw_degrees: float = 20.0) -> CameraPath:
    """A still camera that frames the asset's rest pose."""
    lo, hi = asset.rest_bounds()
    centre, extent = (lo + hi) / 2, float(np.max(hi - lo))
    return CameraPath(
        kind="still",
        target=tuple(float(v) for v in centre),
        radius=1.6 * extent + 0.2,
        height=0.15 * extent,
        start_degrees=yaw_degrees,
        far=max(200.0, 10 * extent),
    )


def alone_scene(
    asset: Asset,
    size: tuple[int, int],
    camera: CameraPath | None = None,
    fps: int = 30,
    frames: int = 1,
    interval: int = 120,
    animation: str | None = None,
    lights: list[Light] | None = None,
    name: str | None = None,
) -> Scene:
    """A one-asset scene on the neutral grey, framed by `camera` (default: a still
    camera on the rest pose), playing `animation` (default: its rest pose)."""
    entry = SceneAsset(
        id=asset.id, kind=asset.kind, source=f"assets/{asset.id}.glb", animation=animation
    )
    spec = SceneSpec(
        name=name or f"{asset.id}-alone",
        fps=fps,
        frames=frames,
        width=size[0],
        height=size[1],
        interval=interval,
        assets=[entry],
        camera=camera or framing_camera(asset),
        environment=Environment(sky_color=NEUTRAL_GREY),
        **({"lights": lights} if lights is not None else {}),
    )
    return Scene(spec, {asset.id: asset})
