"""Quick looks: an asset rendered alone, and contact sheets of many."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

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


def asset_preview(asset: Asset, size: tuple[int, int] = (256, 256)) -> np.ndarray:
    """RGB (H, W, 3) of the asset in its rest pose, alone on a neutral background."""
    from revi import render

    return render.open(alone_scene(asset, size), size).render(0).rgb


def contact_sheet(images: list[np.ndarray], labels: list[str], cols: int) -> Image.Image:
    """Images of one size in a grid, each with its label."""
    h, w = images[0].shape[:2]
    rows = (len(images) + cols - 1) // cols
    sheet = Image.new("RGB", (cols * w, rows * h), (0, 0, 0))
    draw = ImageDraw.Draw(sheet)
    for k, (img, label) in enumerate(zip(images, labels, strict=True)):
        x, y = (k % cols) * w, (k // cols) * h
        sheet.paste(Image.fromarray(img), (x, y))
        draw.text((x + 4, y + 3), label, fill=(255, 255, 0))
    return sheet
