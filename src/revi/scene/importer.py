"""A scene from the user's own glTF files: laid out side by side in front of the camera."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from revi.scene.asset import Asset, load_asset
from revi.scene.kit.background import BACKGROUNDS, build_background
from revi.scene.scene import Scene
from revi.scene.spec import CameraPath, Placement, SceneAsset, SceneSpec

GAP = 0.4  # metres between neighbouring assets


def guess_kind(asset: Asset) -> str:
    """Skinned: a character; morph targets only: an avatar; otherwise a prop."""
    if asset.layout.skin_joint_count:
        return "character"
    return "avatar" if asset.layout.morph_count else "prop"


def _unique_id(stem: str, taken: set[str]) -> str:
    base = "".join(c if c.isalnum() or c in "_.-" else "_" for c in stem) or "asset"
    name, k = base, 1
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    taken.add(name)
    return name


def import_scene(
    files: list[Path],
    background: str | None = "stage",
    camera: str = "still",
    seconds: float = 5.0,
    fps: int = 60,
    size: tuple[int, int] = (640, 360),
) -> Scene:
    """Each file plays its first animation; `background` is a kit name or a glTF file."""
    taken: set[str] = set()
    assets: dict[str, Asset] = {}
    entries: list[SceneAsset] = []
    if background:
        bg_id = _unique_id("background", taken)
        if background in BACKGROUNDS:
            bg = Asset(bg_id, "background", build_background(background))
        else:
            bg = load_asset(background, kind="background", asset_id=bg_id)
        assets[bg_id] = bg
        entries.append(SceneAsset(id=bg_id, kind="background", source=f"assets/{bg_id}.glb"))
    loaded = []
    for f in files:
        probe = load_asset(f)
        asset = Asset(_unique_id(Path(f).stem, taken), guess_kind(probe), probe.document, Path(f))
        loaded.append(asset)
    boxes = [a.rest_bounds() for a in loaded]
    widths = [b[1, 0] - b[0, 0] for b in boxes]
    x = -(sum(widths) + GAP * (len(widths) - 1)) / 2
    for asset, box, width in zip(loaded, boxes, widths, strict=True):
        # Centre each asset on its slot, feet on the ground (y = 0), at z = 0.
        centre = box.mean(axis=0)
        offset = (x + width / 2 - centre[0], -box[0, 1], -centre[2])
        x += width + GAP
        assets[asset.id] = asset
        entries.append(
            SceneAsset(
                id=asset.id,
                kind=asset.kind,
                source=f"assets/{asset.id}.glb",
                animation=0 if asset.animations else None,
                placement=Placement(translation=tuple(float(v) for v in offset)),
            )
        )
    spec = SceneSpec(
        name="imported",
        fps=fps,
        frames=max(1, int(round(seconds * fps))),
        width=size[0],
        height=size[1],
        assets=entries,
        camera=_framing_camera(boxes, widths, camera, size),
    )
    return Scene(spec, assets)


def _framing_camera(
    boxes: list[np.ndarray], widths: list[float], kind: str, size: tuple[int, int]
) -> CameraPath:
    """A camera in front (+Z) far enough that the whole row fits the view."""
    fov = 50.0
    total = sum(widths) + GAP * max(len(widths) - 1, 0) if widths else 2.0
    tallest = max((b[1, 1] - b[0, 1] for b in boxes), default=1.8)
    half_h = np.tan(np.radians(fov) / 2)
    half_w = half_h * size[0] / size[1]
    radius = 1.2 * max(total / 2 / half_w, tallest / 2 / half_h) + 0.5
    return CameraPath(
        kind=kind,
        target=(0.0, tallest / 2, 0.0),
        radius=float(radius),
        height=0.2 * tallest,
        fov_degrees=fov,
        sweep_degrees=90.0,
    )
