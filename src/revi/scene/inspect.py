"""Reports of what assets and scenes carry, as plain JSON-ready records."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from revi.scene.asset import Asset
from revi.scene.scene import Scene
from revi.scene.state import compute_state


@dataclass
class AnimationInfo:
    name: str
    frames: int  # keyframes of its longest channel
    seconds: float


@dataclass
class AssetInfo:
    file: str
    joints: int
    control_dims: int
    morph_targets: int
    vertices: int
    triangles: int
    animations: list[AnimationInfo]
    materials: int
    textures: int
    notes: list[str]  # what the file carries that REVI skips or ignores, by name

    def to_json(self) -> dict:
        return asdict(self)


def asset_info(asset: Asset) -> AssetInfo:
    doc = asset.document
    return AssetInfo(
        file=str(asset.source) if asset.source else asset.id,
        joints=asset.layout.skin_joint_count,
        control_dims=asset.layout.dims,
        morph_targets=asset.layout.morph_count,
        vertices=asset.vertex_count,
        triangles=asset.triangle_count,
        animations=[
            AnimationInfo(
                a.name,
                max((c.sampler.times.size for c in a.channels), default=0),
                round(a.duration, 6),
            )
            for a in doc.animations
        ],
        materials=len(doc.materials),
        textures=len(doc.textures),
        notes=list(doc.notes),
    )


def scene_report(scene: Scene, folder: Path | None = None) -> dict:
    """Assets, and per interval each asset's mean distance and in-view fraction."""
    state = compute_state(scene)
    assets = []
    for entry in scene.spec.assets:
        info = asset_info(scene.assets[entry.id])
        assets.append(
            {
                "id": entry.id,
                "kind": entry.kind,
                "source": entry.source,
                "joints": info.joints,
                "control_dims": info.control_dims,
                "morph_targets": info.morph_targets,
                "vertices": info.vertices,
                "triangles": info.triangles,
                "animation": entry.animation,
            }
        )
    intervals = []
    for k, frames in enumerate(scene.intervals()):
        rows = np.arange(frames.start, frames.stop)
        per_asset = {
            a.id: {
                "mean_distance": round(float(a.distance[rows].mean()), 4),
                "in_view_fraction": round(float(a.in_view[rows].mean()), 4),
            }
            for a in state.assets.values()
        }
        intervals.append({"index": k, "frames": [frames.start, frames.stop], "assets": per_asset})
    spec = scene.spec
    return {
        "scene": str(folder or scene.folder or spec.name),
        "name": spec.name,
        "fps": spec.fps,
        "frames": spec.frames,
        "size": [spec.width, spec.height],
        "interval": spec.interval,
        "camera": spec.camera.kind,
        "assets": assets,
        "intervals": intervals,
    }
