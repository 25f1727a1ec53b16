"""Per-frame features of an asset (the paper's Section 6): over the past WINDOW frames, its
screen box, world location and rotation, its first control-weight latents, and the
camera's location and rotation."""

from __future__ import annotations

import numpy as np

from revi.scene.state import AssetTrack
from revi.scene.transforms import matrix_to_quaternion

WINDOW = 5
LATENTS = 8  # leading PCA latents of the control weights (zeros for static assets)
# box 4, location 3, rotation 4, latents, camera location 3 and rotation 4
PER_FRAME = 4 + 3 + 4 + LATENTS + 3 + 4


def frame_features(
    track: AssetTrack, camera: np.ndarray, latents: np.ndarray, size: tuple[int, int]
) -> np.ndarray:
    """(F, D) features of each frame alone: box (normalised by the image size), world
    location, world rotation quaternion, latents, camera location and rotation."""
    w, h = size
    box = track.screen_box / np.array([w, h, w, h], float)
    location = track.world[:, :3, 3]
    rotation = np.stack([matrix_to_quaternion(_unscaled(m[:3, :3])) for m in track.world])
    cam_loc = camera[:, :3, 3]
    cam_rot = np.stack([matrix_to_quaternion(m[:3, :3]) for m in camera])
    lat = np.zeros((len(box), LATENTS))
    lat[:, : min(LATENTS, latents.shape[1])] = latents[:, :LATENTS]
    return np.concatenate([box, location, rotation, lat, cam_loc, cam_rot], axis=1)


def windowed(per_frame: np.ndarray, frames: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """(len(frames), window * D): the features of each frame and the window - 1 before it
    (the first frame repeated where the clip has no past yet)."""
    idx = np.clip(frames[:, None] - np.arange(window)[None, ::-1], 0, None)
    return per_frame[idx].reshape(len(frames), -1)


def _unscaled(m: np.ndarray) -> np.ndarray:
    return m / np.maximum(np.linalg.norm(m, axis=0, keepdims=True), 1e-12)


def scene_features(host, asset_id: str) -> np.ndarray:
    """Per-frame features (F, PER_FRAME) of an asset of a streamed scene (a
    `revi.scene.host.SceneHost` with codebooks), for the whole clip: computed once,
    windowed per interval."""
    track = host.state.assets[asset_id]
    cb = host.codebooks.get(asset_id)
    asset = host.scene.assets[asset_id]
    if cb is None:
        latents = np.zeros((len(track.distance), 0))
    else:
        latents = cb.latents(asset, track.weights, min(LATENTS, cb.d_max))
    return frame_features(track, host.state.camera, latents, host.scene.size)


def features_at(per_frame: np.ndarray, frame: int) -> np.ndarray:
    """The estimator's input at the start of an interval: the windowed features of the
    frames before `frame`."""
    return windowed(per_frame, np.array([max(frame - 1, 0)]))[0]
