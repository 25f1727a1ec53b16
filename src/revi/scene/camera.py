"""Camera paths: the camera pose at every frame of a clip."""

from __future__ import annotations

import numpy as np

from revi.scene.spec import CameraPath
from revi.scene.transforms import look_at, perspective


def camera_matrices(path: CameraPath, frames: np.ndarray, total_frames: int) -> np.ndarray:
    """Camera-to-world matrices (F, 4, 4) for frame indices `frames` of a clip."""
    progress = np.asarray(frames, dtype=np.float64) / max(total_frames - 1, 1)
    sweep = 0.0 if path.kind == "still" else path.sweep_degrees
    angle = np.radians(path.start_degrees + sweep * progress)
    radius = np.full_like(progress, path.radius)
    if path.kind == "orbit-zoom":
        radius = path.radius * (1 - (1 - path.zoom) * progress)
    target = np.asarray(path.target, dtype=np.float64)
    eye = np.stack(
        [
            target[0] + radius * np.sin(angle),
            np.full_like(angle, target[1] + path.height),
            target[2] + radius * np.cos(angle),
        ],
        axis=-1,
    )
    return look_at(eye, np.broadcast_to(target, eye.shape))


def projection_matrix(path: CameraPath, width: int, height: int) -> np.ndarray:
    return perspective(path.fov_degrees, width / height, path.near, path.far)
