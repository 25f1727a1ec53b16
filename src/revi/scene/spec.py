"""The scene description (`scene.json`): validated pydantic models.

A scene folder holds `scene.json` and the glTF files it names. Everything about the scene
except the assets' own contents lives here: placement, which animation plays, the camera
path, the lights, fps, frame count, resolution and the interval length.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Vec3 = tuple[float, float, float]
AssetKind = Literal["background", "character", "avatar", "prop"]
# Camera paths that frame a set from outside, and the first-person one riding a head.
FRAMING_CAMERAS = ("still", "orbit", "orbit-zoom")
CAMERA_KINDS = (*FRAMING_CAMERAS, "head")
CameraKind = Literal[CAMERA_KINDS]  # type: ignore[valid-type]
SCENE_FORMAT = 1
SKY = "sky"  # Environment.ibl: the generated sky-and-ground map


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Placement(Strict):
    """Asset space to world: scale, then a turn about +Y, then a translation (metres)."""

    translation: Vec3 = (0.0, 0.0, 0.0)
    yaw_degrees: float = 0.0
    scale: float = Field(1.0, gt=0)


class SceneAsset(Strict):
    id: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    kind: AssetKind
    source: str  # path of the .glb/.gltf, relative to the scene folder
    # Which animation plays (name or index); None holds the rest pose.
    animation: str | int | None = 0
    speed: float = 1.0
    time_offset: float = 0.0  # seconds into the animation at frame 0
    placement: Placement = Placement()

    @field_validator("source")
    @classmethod
    def _relative(cls, v: str) -> str:
        # Relative, so a scene folder moves as one; '..' lets a suite's clips share assets.
        if v.startswith(("/", "\\")) or (len(v) > 1 and v[1] == ":"):
            raise ValueError("source must be a path relative to the scene folder")
        return v


class CameraPath(Strict):
    """Looks at `target` from `radius` metres away and `height` above it.

    still: fixed at `start_degrees`; orbit: turns `sweep_degrees` over the clip (the paper
    uses at least 90); orbit-zoom: orbits while the radius shrinks to `zoom` x radius;
    head: rides on the `joint` of asset `follow`, `forward` metres in front of it, looking
    where it looks (first-person view).
    """

    kind: CameraKind = "still"
    target: Vec3 = (0.0, 1.0, 0.0)
    radius: float = Field(6.0, gt=0)
    height: float = 0.6
    start_degrees: float = 0.0
    sweep_degrees: float = 120.0
    zoom: float = Field(0.6, gt=0)
    fov_degrees: float = Field(50.0, gt=1, lt=179)
    near: float = Field(0.05, gt=0)
    far: float = Field(200.0, gt=0)
    follow: str | None = None
    joint: str = "Head"
    forward: float = 0.15

    @model_validator(mode="after")
    def _head_needs_a_target(self) -> CameraPath:
        if self.kind == "head" and not self.follow:
            raise ValueError("a head camera needs 'follow': the id of the asset it rides on")
        return self


class Light(Strict):
    """A light; a moving one orbits the Y axis, and its position is a control weight."""

    id: str
    kind: Literal["directional", "point"] = "directional"
    color: Vec3 = (1.0, 1.0, 1.0)
    intensity: float = Field(2.0, ge=0)
    position: Vec3 = (3.0, 6.0, 4.0)  # a directional light shines from here to the origin
    orbit_degrees_per_second: float = 0.0
    casts_shadows: bool = True


class Environment(Strict):
    """The lighting server and client share besides the lights: an ambient term, or
    with `ibl` an environment map (image-based lighting, as glTF viewers do; it replaces
    the ambient term): "sky" generates a sky over `ground_color`; otherwise the path,
    relative to the scene folder, of an equirectangular PNG or JPEG."""

    ambient_color: Vec3 = (1.0, 1.0, 1.0)
    ambient_intensity: float = Field(0.6, ge=0)
    sky_color: Vec3 = (0.62, 0.72, 0.85)
    ground_color: Vec3 = (0.42, 0.38, 0.33)
    ibl: str | None = None
    ibl_intensity: float = Field(1.0, ge=0)

    @field_validator("ibl")
    @classmethod
    def _a_map(cls, v: str | None) -> str | None:
        if v is None or v == SKY:
            return v
        if v.startswith(("/", "\\")) or ".." in v.split("/"):
            raise ValueError("ibl must be 'sky' or a path inside the scene folder")
        if not v.lower().endswith((".png", ".jpg", ".jpeg")):
            raise ValueError("ibl must be 'sky' or an equirectangular .png/.jpg")
        return v


class SceneSpec(Strict):
    format: Literal[1] = SCENE_FORMAT
    name: str = "scene"
    fps: int = Field(60, gt=0, le=480)
    frames: int = Field(600, gt=0, le=1_000_000)
    width: int = Field(640, gt=0, le=8192)
    height: int = Field(360, gt=0, le=8192)
    interval: int = Field(120, gt=0)  # frames per REVI decision interval (the paper's)
    assets: list[SceneAsset]
    camera: CameraPath = CameraPath()
    lights: list[Light] = [Light(id="sun")]
    environment: Environment = Environment()
    seed: int = 0

    @field_validator("assets")
    @classmethod
    def _unique_ids(cls, v: list[SceneAsset]) -> list[SceneAsset]:
        ids = [a.id for a in v]
        if len(set(ids)) != len(ids):
            raise ValueError(f"asset ids must be unique, got {ids}")
        return v

    @model_validator(mode="after")
    def _camera_follows_an_asset(self) -> SceneSpec:
        follow = self.camera.follow
        if self.camera.kind == "head" and follow not in {a.id for a in self.assets}:
            raise ValueError(f"camera.follow {follow!r} is not an asset of the scene")
        return self
