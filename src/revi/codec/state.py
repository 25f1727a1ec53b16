"""The frame's view as a stream: the camera and the dynamic lights travel as one more
control-weight stream (the paper counts moving lights among the control weights): camera
position (3), camera rotation (quaternion, 4), then x, y, z, intensity per light,
quantised to STATE_STEP. `received` is that view as the client decodes it, which the
server's measurement core renders the client's part with, so that it scores the client's
own pixels."""

from __future__ import annotations

import numpy as np

from revi.codec.errors import CodecError
from revi.codec.weights import round_trip

STATE_STEP = 1e-4


def state_vector(camera: np.ndarray, lights: list[np.ndarray]) -> np.ndarray:
    from revi.scene.transforms import matrix_to_quaternion

    camera = np.asarray(camera, np.float64)
    parts = [camera[:3, 3], matrix_to_quaternion(camera[:3, :3])]
    return np.concatenate(parts + [np.asarray(x, np.float64).reshape(4) for x in lights])


def state_from_vector(v: np.ndarray, lights: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """(camera-to-world 4x4, [x, y, z, intensity] per light); CodecError when `v` is not
    a state of `lights` lights."""
    from revi.scene.transforms import trs_matrices

    if v.shape != (7 + 4 * lights,) or not np.all(np.isfinite(v)):
        raise CodecError(f"state vector has {v.size} numbers, expected {7 + 4 * lights}")
    camera = trs_matrices(v[:3], v[3:7], np.ones(3))
    return camera, list(v[7:].reshape(lights, 4))


def received(camera: np.ndarray, lights: list[np.ndarray]) -> tuple[np.ndarray, list]:
    """The camera and lights as the client decodes them from the state stream."""
    return state_from_vector(round_trip(state_vector(camera, lights), STATE_STEP), len(lights))
