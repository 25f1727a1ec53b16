"""Per-frame scene state, computed without rendering.

For each asset: its world transform, control weights `w`, world bounding box, distance to
the camera, in-view flag and screen-space box; and the camera pose. Everything is computed
for all frames at once, as arrays, so a 600-frame, 10-asset clip takes milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revi.scene.camera import camera_matrices, projection_matrix
from revi.scene.errors import SceneError
from revi.scene.scene import Scene, placement_matrix
from revi.scene.spec import Light
from revi.scene.transforms import box_corners, transform_points


@dataclass
class AssetTrack:
    """One asset over the frames of a `SceneState` (F frames)."""

    id: str
    kind: str
    world: np.ndarray  # (F, 4, 4) asset space -> world
    weights: np.ndarray  # (F, n)
    bounds: np.ndarray  # (F, 2, 3) world-space (min, max)
    distance: np.ndarray  # (F,) metres from the camera
    in_view: np.ndarray  # (F,) bool
    screen_box: np.ndarray  # (F, 4) x0, y0, x1, y1 in pixels (zeros when out of view)

    def mean_distance(self, frames: np.ndarray) -> float:
        """Mean distance to the camera over `frames`: what orders the assets of an
        interval."""
        return float(np.mean(self.distance[frames]))

    def box_over(self, frames: np.ndarray) -> tuple[float, float, float, float]:
        """The union of the screen boxes over `frames` (x0, y0, x1, y1, pixels)."""
        b = self.screen_box[frames]
        return (
            float(b[:, 0].min()),
            float(b[:, 1].min()),
            float(b[:, 2].max()),
            float(b[:, 3].max()),
        )


@dataclass
class SceneState:
    frames: np.ndarray  # (F,) frame indices
    camera: np.ndarray  # (F, 4, 4) camera-to-world
    projection: np.ndarray  # (4, 4)
    assets: dict[str, AssetTrack]
    lights: dict[str, np.ndarray]  # per light (F, 4): position x, y, z and intensity

    def pixel_size(self, asset: str, height: int) -> float:
        """The size (m) of one pixel of a `height`-pixel frame at the asset's nearest
        distance while in view (all frames if it never is; 0.1 m at least): how far a
        vertex can be off before it shows."""
        track = self.assets[asset]
        seen = track.distance[track.in_view] if track.in_view.any() else track.distance
        nearest = max(float(seen.min()), 0.1)
        return 2.0 * nearest / (float(self.projection[1, 1]) * height)

    def by_distance(self, frame: int) -> list[str]:
        """Ids of the assets in view at row `frame`, nearest first."""
        visible = [a for a in self.assets.values() if a.in_view[frame]]
        return [a.id for a in sorted(visible, key=lambda a: a.distance[frame])]


def light_weights(light: Light, times: np.ndarray) -> np.ndarray:
    """A light's control weights (F, 4) over time: its position and intensity."""
    angle = np.radians(light.orbit_degrees_per_second) * times
    x, y, z = light.position
    c, s = np.cos(angle), np.sin(angle)
    pos = np.stack([c * x + s * z, np.full_like(angle, y), -s * x + c * z], axis=-1)
    return np.concatenate([pos, np.full((times.size, 1), light.intensity)], axis=1)


@dataclass
class View:
    """What every renderer needs per frame besides the assets: camera and lights."""

    camera: np.ndarray  # (F, 4, 4) camera-to-world
    projection: np.ndarray  # (4, 4)
    lights: dict[str, np.ndarray]  # per light (F, 4): position x, y, z and intensity


def camera_and_lights(scene: Scene, frames: np.ndarray) -> View:
    frames = np.asarray(frames)
    if scene.spec.camera.kind == "head":
        camera = head_camera(scene, frames)
    else:
        camera = camera_matrices(scene.spec.camera, frames, scene.frames)
    projection = projection_matrix(scene.spec.camera, *scene.size)
    times = frames / scene.fps
    lights = {light.id: light_weights(light, times) for light in scene.spec.lights}
    return View(camera, projection, lights)


def compute_state(scene: Scene, frames: np.ndarray | range | None = None) -> SceneState:
    frames = np.arange(scene.frames) if frames is None else np.asarray(frames)
    width, height = scene.size
    view = camera_and_lights(scene, frames)
    camera, projection = view.camera, view.projection
    view_proj = projection @ np.linalg.inv(camera)  # (F, 4, 4)
    eye = camera[:, :3, 3]
    tracks = {}
    for entry in scene.spec.assets:
        asset = scene.assets[entry.id]
        w = scene.weights(entry.id, frames)
        place = placement_matrix(entry.placement)
        local = asset.bounds(w)
        corners = transform_points(place, box_corners(local[:, 0], local[:, 1]))  # (F, 8, 3)
        bounds = np.stack([corners.min(axis=1), corners.max(axis=1)], axis=1)
        if entry.kind == "background":
            # The background is the farthest layer (the paper): use its farthest corner.
            distance = np.linalg.norm(corners - eye[:, None], axis=-1).max(axis=1)
        else:
            distance = np.linalg.norm(bounds.mean(axis=1) - eye, axis=-1)
        in_view, box = _screen_boxes(corners, view_proj, width, height)
        tracks[entry.id] = AssetTrack(
            entry.id,
            entry.kind,
            np.broadcast_to(place, (frames.size, 4, 4)),
            w,
            bounds,
            distance,
            in_view,
            box,
        )
    return SceneState(frames, camera, projection, tracks, view.lights)


def head_camera(scene: Scene, frames: np.ndarray) -> np.ndarray:
    """First-person camera: on the followed asset's head joint, looking where it looks."""
    path = scene.spec.camera
    entry = next(a for a in scene.spec.assets if a.id == path.follow)
    asset = scene.assets[entry.id]
    names = [n.name for n in asset.document.nodes]
    matches = [i for i, n in enumerate(names) if n == path.joint or n.endswith(":" + path.joint)]
    if not matches:
        raise SceneError(f"camera.joint {path.joint!r} is not a node of asset {entry.id!r}")
    head = asset.node_matrices(scene.weights(entry.id, frames))[:, matches[0]]
    world = placement_matrix(entry.placement) @ head
    # Keep only the rotation's direction: a joint's own scale (0.01 in a Mixamo rig) must
    # not shrink the camera. Heads look down +Z; cameras look down -Z, so turn half round.
    rot = world[:, :3, :3] / np.linalg.norm(world[:, :3, :3], axis=1, keepdims=True)
    cam = np.zeros_like(world)
    cam[:, :3, 0], cam[:, :3, 1], cam[:, :3, 2] = -rot[:, :, 0], rot[:, :, 1], -rot[:, :, 2]
    cam[:, :3, 3] = world[:, :3, 3] + path.forward * rot[:, :, 2]
    cam[:, 3, 3] = 1.0
    return cam


def _screen_boxes(
    corners: np.ndarray, view_proj: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """Project world boxes' corners (F, 8, 3); pixel boxes clipped to the image."""
    homo = np.concatenate([corners, np.ones(corners.shape[:-1] + (1,))], axis=-1)
    clip = homo @ np.swapaxes(view_proj, -1, -2)  # (F, 8, 4)
    w = clip[..., 3]
    in_front = w > 1e-6
    # Corners behind the camera: the box may reach any edge, so treat them as unbounded.
    ndc = clip[..., :2] / np.where(in_front, w, 1e-6)[..., None]
    ndc = np.where(in_front[..., None], ndc, np.sign(ndc) * 1e6)
    lo, hi = ndc.min(axis=1), ndc.max(axis=1)
    lo, hi = np.clip(lo, -1, 1), np.clip(hi, -1, 1)
    visible = in_front.any(axis=1) & np.all(hi > lo, axis=1)
    # NDC y points up; pixel rows count down from the top.
    x0 = (lo[:, 0] + 1) / 2 * width
    x1 = (hi[:, 0] + 1) / 2 * width
    y0 = (1 - hi[:, 1]) / 2 * height
    y1 = (1 - lo[:, 1]) / 2 * height
    box = np.stack([x0, y0, x1, y1], axis=1)
    return visible, np.where(visible[:, None], box, 0.0)
