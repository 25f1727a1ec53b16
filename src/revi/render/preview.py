"""An asset alone on a neutral background, framed by a still camera."""

from __future__ import annotations

import numpy as np

from revi.scene.asset import Asset
from revi.scene.scene import Scene
from revi.scene.spec import CameraPath, Environment, SceneAsset, SceneSpec


def alone_scene(asset: Asset, size: tuple[int, int], yaw_degrees: float = 20.0) -> Scene:
    """A one-asset scene on a neutral grey background, framed by a still camera."""
    lo, hi = asset.rest_bounds()
    centre, extent = (lo + hi) / 2, float(np.max(hi - lo))
    camera = CameraPath(
        kind="still",
        target=tuple(float(v) for v in centre),
        radius=1.6 * extent + 0.2,
        height=0.15 * extent,
        start_degrees=yaw_degrees,
        far=max(200.0, 10 * extent),
    )
    entry = SceneAsset(
        id=asset.id, kind=asset.kind, source=f"assets/{asset.id}.glb", animation=None
    )
    spec = SceneSpec(
        name=f"{asset.id}-alone",
        fps=30,
        frames=1,
        width=size[0],
        height=size[1],
        assets=[entry],
        camera=camera,
        environment=Environment(sky_color=(0.5, 0.5, 0.5)),
    )
    return Scene(spec, {asset.id: asset})
