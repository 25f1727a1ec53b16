"""Ready-made procedural scenes (the demo's embedded default)."""

from __future__ import annotations

from revi.scene.asset import Asset
from revi.scene.kit.background import build_stage
from revi.scene.kit.humanoid import build_humanoid
from revi.scene.kit.motion import build_motion
from revi.scene.scene import Scene
from revi.scene.spec import CameraPath, Placement, SceneAsset, SceneSpec


def third_person_scene(
    characters: int = 3,
    seconds: float = 2.0,
    fps: int = 30,
    size: tuple[int, int] = (640, 360),
    vertices: int = 4000,
    seed: int = 0,
) -> Scene:
    """A stage with `characters` humanoids in a row, each idle, walking or waving, seen
    by a camera orbiting 120 degrees: a small third-person view (the paper's TPV)."""
    motions = ("walk", "wave", "idle")
    assets = {"stage": Asset("stage", "background", build_stage(seed))}
    entries = [SceneAsset(id="stage", kind="background", source="assets/stage.glb")]
    for k in range(characters):
        doc = build_humanoid(seed + k + 1, vertices, name=f"char{k}")
        doc.animations.append(build_motion(doc, motions[k % 3], 4.0, seed + k))
        cid = f"char{k}"
        assets[cid] = Asset(cid, "character", doc)
        x = (k - (characters - 1) / 2) * 1.4
        entries.append(
            SceneAsset(
                id=cid,
                kind="character",
                source=f"assets/{cid}.glb",
                placement=Placement(translation=(x, 0.0, -0.8 * (k % 2)), yaw_degrees=10.0 * k),
            )
        )
    spec = SceneSpec(
        name="tpv-demo",
        fps=fps,
        frames=int(round(seconds * fps)),
        width=size[0],
        height=size[1],
        assets=entries,
        camera=CameraPath(
            kind="orbit",
            target=(0.0, 0.9, -0.4),
            radius=5.0,
            height=0.8,
            start_degrees=-60.0,
            sweep_degrees=120.0,
        ),
        seed=seed,
    )
    return Scene(spec, assets)
