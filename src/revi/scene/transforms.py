"""Vectorised rigid-transform math: quaternions (x, y, z, w) and 4x4 matrices.

Every function takes arrays with any leading batch shape, so a whole clip (frames x joints)
is one call.
"""

from __future__ import annotations

import numpy as np


def normalize_quaternions(q: np.ndarray) -> np.ndarray:
    """Unit quaternions; a (near) zero quaternion becomes the identity rotation."""
    q = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    identity = np.zeros_like(q)
    identity[..., 3] = 1.0
    safe = np.where(norm > 1e-12, norm, 1.0)
    return np.where(norm > 1e-12, q / safe, identity)


def canonical_quaternions(q: np.ndarray) -> np.ndarray:
    """Unit quaternions with w >= 0: q and -q are one rotation, this picks one of them."""
    q = normalize_quaternions(q)
    return np.where(q[..., 3:4] < 0, -q, q)


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions to (..., 3, 3) rotation matrices; quadratic, so q and -q agree."""
    q = normalize_quaternions(q)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def matrix_to_quaternion(m: np.ndarray) -> np.ndarray:
    """A (3, 3) rotation matrix to its unit quaternion (x, y, z, w), w >= 0 (Shepperd's
    method: divide by the largest of the four candidate terms, never by a small one)."""
    m = np.asarray(m, dtype=np.float64)
    trace = np.trace(m)
    diag = np.diag(m)
    i = int(np.argmax([*diag, trace]))
    if i == 3:
        r = np.sqrt(1.0 + trace) * 2
        q = [(m[2, 1] - m[1, 2]) / r, (m[0, 2] - m[2, 0]) / r, (m[1, 0] - m[0, 1]) / r, r / 4]
    else:
        j, k = (i + 1) % 3, (i + 2) % 3
        r = np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2
        q = [0.0] * 4
        q[i], q[j], q[k] = r / 4, (m[j, i] + m[i, j]) / r, (m[k, i] + m[i, k]) / r
        q[3] = (m[k, j] - m[j, k]) / r
    q = np.asarray(q)
    return canonical_quaternions(q / np.linalg.norm(q))


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (apply b, then a)."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def axis_angle_quaternion(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions for rotations by `angle` radians about unit `axis` (broadcasts)."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    half = np.asarray(angle, dtype=np.float64)[..., None] / 2
    return np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation along the shorter arc; t has the batch shape of a and b."""
    a = normalize_quaternions(a)
    b = normalize_quaternions(b)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    close = dot > 0.9995  # nearly parallel: lerp is exact enough and avoids 0/0
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.where(close, 1.0, np.sin(theta))
    wa = np.where(close, 1 - t, np.sin((1 - t) * theta) / sin)
    wb = np.where(close, t, np.sin(t * theta) / sin)
    return normalize_quaternions(wa * a + wb * b)


def trs_matrices(t: np.ndarray, q: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(..., 4, 4) matrices T * R * S from translations, quaternions and scales."""
    rot = quaternion_to_matrix(q) * np.asarray(s, dtype=np.float64)[..., None, :]
    m = np.zeros(rot.shape[:-2] + (4, 4))
    m[..., :3, :3] = rot
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def transform_points(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Apply (..., 4, 4) matrices to (..., P, 3) points."""
    return p @ np.swapaxes(m[..., :3, :3], -1, -2) + m[..., None, :3, 3]


def transform_boxes(m: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds of boxes (lo, hi: (..., 3)) under (..., 4, 4) matrices.

    Exact for the transformed box, and 4x cheaper than transforming its 8 corners: the
    centre moves with the matrix, the half-extent grows by the absolute rotation part.
    """
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    rot = m[..., :3, :3]
    c = np.einsum("...ij,...j->...i", rot, centre) + m[..., :3, 3]
    e = np.einsum("...ij,...j->...i", np.abs(rot), half)
    return c - e, c + e


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 8 corners (..., 8, 3) of axis-aligned boxes given by (..., 3) bounds."""
    bits = np.array([[(i >> k) & 1 for k in range(3)] for i in range(8)], dtype=bool)
    return np.where(bits, hi[..., None, :], lo[..., None, :])


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """Camera-to-world matrices (..., 4, 4); the camera looks down its -Z axis (glTF)."""
    eye = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward, axis=-1, keepdims=True)
    right = np.cross(forward, np.broadcast_to(np.asarray(up, dtype=np.float64), forward.shape))
    right /= np.linalg.norm(right, axis=-1, keepdims=True)
    true_up = np.cross(right, forward)
    m = np.zeros(eye.shape[:-1] + (4, 4))
    m[..., :3, 0] = right
    m[..., :3, 1] = true_up
    m[..., :3, 2] = -forward
    m[..., :3, 3] = eye
    m[..., 3, 3] = 1.0
    return m


def perspective(fov_y_degrees: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL-style projection matrix (clip z in -w..w)."""
    f = 1.0 / np.tan(np.radians(fov_y_degrees) / 2)
    return np.array(
        [
            [f / aspect, 0, 0, 0],
            [0, f, 0, 0],
            [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
            [0, 0, -1, 0],
        ]
    )
