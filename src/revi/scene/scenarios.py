"""The paper's three scenarios (TPV, FPV, VR) as procedural scenes, and its 26-clip suite.

A clip is planned first (which kit assets, which motion each plays, where they stand, the
camera), then the assets it needs are built. The suite builds each asset once, with every
motion any clip asks of it, into a shared `assets/` folder that the clips' `scene.json`
files point to.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from revi.scene.asset import Asset
from revi.scene.gltf_write import save_document
from revi.scene.kit.avatar import avatar_catalog, build_head_avatar, talking_animation
from revi.scene.kit.background import build_background
from revi.scene.kit.humanoid import build_humanoid, character_catalog
from revi.scene.kit.motion import build_motion, motion_library
from revi.scene.scene import SCENE_FILE, Scene, write_spec
from revi.scene.spec import (
    FRAMING_CAMERAS,
    CameraKind,
    CameraPath,
    Light,
    Placement,
    SceneAsset,
    SceneSpec,
)

Scenario = Literal["tpv", "fpv", "vr"]
# TPV motions: everything but straight-line locomotion, which would leave the view, and
# sitting, which needs a seat the scenes do not place.
TPV_MOTIONS = tuple(m.name for m in motion_library() if m.path != "line" and m.kind != "sit")
# How far from its centre a camera may orbit inside each background (metres).
CAMERA_ROOM = {"room": 5.0, "stage": 7.0, "street": 8.0, "arena": 12.0}
TALK_MOTIONS = ("talk-1", "talk-2", "talk-3", "idle-1", "wave-2")
AVATAR_TALKS = ("talk-a", "talk-b")


class ClipSpec(BaseModel):
    """Everything that defines one procedural clip; the same spec gives the same files."""

    model_config = ConfigDict(extra="forbid")

    name: str
    scenario: Scenario
    seed: int = 0
    background: str = "room"
    camera: CameraKind = "orbit"
    characters: int = Field(9, ge=1, le=18)  # characters, or head avatars (vr heads)
    avatars: Literal["bodies", "heads"] = "bodies"  # vr only
    point_lights: int = Field(0, ge=0, le=4)  # moving point lights
    seconds: float = Field(8.0, gt=0)
    fps: int = Field(60, gt=0)
    width: int = Field(640, gt=0)
    height: int = Field(360, gt=0)
    interval: int = Field(120, gt=0)  # frames per REVI decision interval


@dataclass
class ClipPlan:
    """A clip's scene description and the kit assets (with their motions) it needs."""

    spec: SceneSpec
    needs: dict[str, tuple[str, set[str]]] = field(default_factory=dict)  # id -> (kind, motions)


def _place(x: float, z: float, face_x: float = 0.0, face_z: float = 1e3) -> Placement:
    yaw = np.degrees(np.arctan2(face_x - x, face_z - z))
    return Placement(translation=(float(x), 0.0, float(z)), yaw_degrees=float(yaw))


def _lights(clip: ClipSpec) -> list[Light]:
    lights = [Light(id="sun", kind="directional", intensity=2.5, position=(4.0, 8.0, 5.0))]
    for k in range(clip.point_lights):
        a = 2 * np.pi * k / max(clip.point_lights, 1)
        lights.append(
            Light(
                id=f"lamp{k}",
                kind="point",
                intensity=6.0,
                color=(1.0, 0.85, 0.6),
                position=(3.0 * float(np.cos(a)), 2.6, 3.0 * float(np.sin(a))),
                orbit_degrees_per_second=30.0,
                casts_shadows=False,
            )
        )
    return lights


def plan_clip(clip: ClipSpec, asset_folder: str = "assets") -> ClipPlan:
    """Choose and place the clip's assets; sources point into `asset_folder`."""
    rng = np.random.default_rng(clip.seed)
    plan = ClipPlan(SceneSpec(name=clip.name, assets=[]))
    entries: list[SceneAsset] = []

    def add(asset_id: str, kind: str, motion: str | None, placement: Placement, offset=0.0):
        kind_, motions = plan.needs.setdefault(asset_id, (kind, set()))
        if motion:
            motions.add(motion)
        entries.append(
            SceneAsset(
                id=asset_id,
                kind=kind,
                source=f"{asset_folder}/{asset_id}.glb",
                animation=motion,
                time_offset=offset,
                placement=placement,
            )
        )

    add(clip.background, "background", None, Placement())
    cast = list(rng.permutation([c.name for c in character_catalog()]))
    if clip.scenario == "tpv":
        camera = _tpv_cast(clip, rng, cast, add)
    elif clip.scenario == "fpv":
        camera = _fpv_cast(clip, rng, cast, add)
    else:
        camera = _vr_cast(clip, rng, cast, add)
    plan.spec = SceneSpec(
        name=clip.name,
        fps=clip.fps,
        frames=max(1, int(round(clip.seconds * clip.fps))),
        width=clip.width,
        height=clip.height,
        assets=entries,
        camera=camera,
        lights=_lights(clip),
        seed=clip.seed,
        interval=clip.interval,
    )
    return plan


def _tpv_cast(clip, rng, cast, add) -> CameraPath:
    """N characters spread in depth in front of the camera, in rows."""
    per_row = int(np.ceil(np.sqrt(clip.characters * 1.5)))
    for k in range(clip.characters):
        row, col = divmod(k, per_row)
        x = (col - (per_row - 1) / 2) * 1.5 + rng.uniform(-0.3, 0.3)
        z = -row * 1.8 + rng.uniform(-0.3, 0.3)
        motion = str(rng.choice(TPV_MOTIONS))
        add(cast[k], "character", motion, _place(x, z, 0.0, 8.0), float(rng.uniform(0, 2)))
    rows = (clip.characters + per_row - 1) // per_row
    depth = (rows - 1) * 1.8
    wanted = 3.5 + 0.9 * per_row
    # Inside walls the camera cannot back off: it widens its lens instead.
    radius = min(wanted, CAMERA_ROOM.get(clip.background, 8.0) - depth / 2)
    fov = float(min(80.0, np.degrees(2 * np.arctan(np.tan(np.radians(25)) * wanted / radius))))
    return CameraPath(
        kind=clip.camera if clip.camera != "head" else "orbit",
        target=(0.0, 0.9, -depth / 2),
        radius=radius,
        fov_degrees=fov,
        height=1.2,
        start_degrees=float(rng.uniform(-40, -20)),
        sweep_degrees=120.0,
        zoom=0.6,
    )


def _fpv_cast(clip, rng, cast, add) -> CameraPath:
    """The camera rides on a walker's head; the others stand and move ahead of it."""
    walker = cast[0]
    motion = "walk-1" if clip.background == "room" or rng.random() < 0.6 else "run-1"
    start = {"room": -5.0, "stage": -6.0}.get(clip.background, -10.0)
    add(walker, "character", motion, _place(0.0, start), 0.0)
    for k in range(1, clip.characters):
        x, z = rng.uniform(-3.0, 3.0), rng.uniform(start + 3.0, start + 11.0)
        add(
            cast[k],
            "character",
            str(rng.choice(TPV_MOTIONS)),
            _place(x, z, 0.0, start),
            float(rng.uniform(0, 2)),
        )
    return CameraPath(kind="head", follow=walker, joint="Head", forward=0.15, fov_degrees=70.0)


def _vr_cast(clip, rng, cast, add) -> CameraPath:
    """A conversation: people (or heads) in a circle; the viewer stands in the circle."""
    n = clip.characters
    heads = clip.avatars == "heads"
    # Heads gather closer, as faces do in a call; bodies keep a conversational distance.
    radius = 0.5 + 0.15 * n if heads else 0.9 + 0.25 * n
    names = [a.name for a in avatar_catalog()]
    # The viewer stands at the near side of the circle; the others fill the far arc.
    spread = np.radians(min(70.0, 25.0 * (n - 1)))
    for k in range(n):
        a = np.pi + (spread * (2 * k / (n - 1) - 1) if n > 1 else 0.0)
        x, z = radius * np.sin(a), radius * np.cos(a)
        place = _place(x, z, 0.0, 0.0)
        if heads:
            place = place.model_copy(update={"translation": (float(x), 1.6, float(z))})
            add(
                names[k % len(names)],
                "avatar",
                AVATAR_TALKS[k % 2],
                place,
                float(rng.uniform(0, 2)),
            )
        else:
            add(
                cast[k], "character", str(rng.choice(TALK_MOTIONS)), place, float(rng.uniform(0, 2))
            )
    return CameraPath(
        kind="still",
        target=(0.0, 1.6 if heads else 1.45, 0.0),
        radius=radius + (0.1 if heads else 0.4),
        height=0.2,
        start_degrees=0.0,
        fov_degrees=45.0 if heads else 60.0,
    )


def build_assets(needs: dict[str, tuple[str, set[str]]], seconds: float) -> dict[str, Asset]:
    """Kit assets by id, each with the motions asked of it, `seconds` long."""
    chars = {c.name: c for c in character_catalog()}
    heads = {a.name: a for a in avatar_catalog()}
    out = {}
    for asset_id, (kind, motions) in sorted(needs.items()):
        if kind == "background":
            doc = build_background(asset_id, seed=0)
        elif kind == "avatar":
            spec = heads[asset_id]
            doc = build_head_avatar(spec.seed, asset_id)
            for m in sorted(motions):
                doc.animations.append(
                    talking_animation(doc, seconds, spec.seed * 7 + ord(m[-1]), m)
                )
        else:
            spec = chars[asset_id]
            doc = build_humanoid(spec.seed, spec.vertices, asset_id)
            doc.animations += [build_motion(doc, m, seconds) for m in sorted(motions)]
        out[asset_id] = Asset(asset_id, kind, doc)
    return out


def make_scene(clip: ClipSpec) -> Scene:
    plan = plan_clip(clip)
    return Scene(plan.spec, build_assets(plan.needs, clip.seconds))


def write_scene(clip: ClipSpec, out: Path, glb: bool = True) -> Scene:
    """A scene folder: scene.json, assets/*.glb and (optionally) the combined scene.glb."""
    scene = make_scene(clip)
    scene.save(out)
    if glb:
        scene.export_glb(out / "scene.glb")
    return scene


# ---- the suite --------------------------------------------------------------------------

# How large the suite's clips are. paper: the paper's 640x360 at 60 fps, 5-10 s, a 2 s
# interval (for a GPU or a Ray cluster); medium: 5 intervals of 1 s per clip at 320x180,
# so that the rate control has a history (a 2-core CPU profiles it in hours); small: one
# 1 s interval at 160x90 (minutes).
SCALES = {
    "paper": {},
    "medium": {"seconds": 5.0, "fps": 30, "width": 320, "height": 180, "interval": 30},
    "small": {"seconds": 1.0, "fps": 30, "width": 160, "height": 90},
}


def suite_clips(scale: str = "paper") -> list[ClipSpec]:
    """The 26 clips: 12 TPV, 8 FPV, 6 VR (the paper's 26 clips across three scenarios)."""
    if scale not in SCALES:
        raise ValueError(f"unknown scale {scale!r}; choose from {sorted(SCALES)}")
    clips: list[dict] = []
    for b, bg in enumerate(("room", "street", "arena")):
        for c, cam in enumerate(FRAMING_CAMERAS):
            clips.append(
                dict(
                    name=f"tpv-{bg}-{cam}",
                    scenario="tpv",
                    background=bg,
                    camera=cam,
                    seed=10 + 3 * b + c,
                    point_lights=c % 2,
                )
            )
        clips.append(
            dict(
                name=f"tpv-{bg}-orbit-b",
                scenario="tpv",
                background=bg,
                camera="orbit",
                seed=40 + b,
                characters=6 + 3 * b,
            )
        )
    for b, bg in enumerate(("room", "street", "arena", "stage")):
        for v in range(2):
            clips.append(
                dict(
                    name=f"fpv-{bg}-{v + 1}",
                    scenario="fpv",
                    background=bg,
                    camera="head",
                    seed=60 + 2 * b + v,
                    characters=5 + 2 * v,
                )
            )
    for avatars, counts, seed, lights in (
        ("bodies", (3, 4, 5), 80, 1),
        ("heads", (2, 3, 5), 90, 0),
    ):
        for k, n in enumerate(counts):
            clips.append(
                dict(
                    name=f"vr-{avatars}-{n}",
                    scenario="vr",
                    background="room",
                    camera="still",
                    seed=seed + k,
                    characters=n,
                    avatars=avatars,
                    point_lights=lights,
                )
            )
    for i, c in enumerate(clips):
        c.setdefault("seconds", 5.0 + i % 6)
        c.update(SCALES[scale])
    return [ClipSpec(**c) for c in clips]


def write_suite(out: Path, scale: str = "paper", progress=None) -> list[ClipSpec]:
    """All clips into `out/<clip>/scene.json`, sharing `out/assets/*.glb`."""
    clips = suite_clips(scale)
    plans = [plan_clip(c, asset_folder="../assets") for c in clips]
    needs: dict[str, tuple[str, set[str]]] = {}
    for plan in plans:
        for asset_id, (kind, motions) in plan.needs.items():
            needs.setdefault(asset_id, (kind, set()))[1].update(motions)
    seconds = max(c.seconds for c in clips)
    for asset_id, asset in build_assets(needs, seconds).items():
        save_document(asset.document, out / "assets" / f"{asset_id}.glb")
        if progress:
            progress(asset_id)
    for clip, plan in zip(clips, plans, strict=True):
        write_spec(plan.spec, out / clip.name / SCENE_FILE)
    index = [c.model_dump() for c in clips]
    (out / "suite.json").write_text(json.dumps(index, indent=2, sort_keys=True) + "\n")
    return clips
