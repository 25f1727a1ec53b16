"""Sampling glTF animation channels at arbitrary times (LINEAR, STEP, CUBICSPLINE)."""

from __future__ import annotations

import numpy as np

from revi.scene.model import AnimationSampler
from revi.scene.transforms import normalize_quaternions, slerp


def sample(sampler: AnimationSampler, times: np.ndarray, rotation: bool = False) -> np.ndarray:
    """Values (F, C) of `sampler` at `times` (F,) in seconds, held constant past either end.

    Rotations interpolate by slerp (LINEAR) or by a normalised Hermite spline (CUBICSPLINE),
    per the glTF 2.0 spec.
    """
    keys = sampler.times
    times = np.asarray(times, dtype=np.float64)
    cubic = sampler.interpolation == "CUBICSPLINE"
    values = sampler.values[:, 1] if cubic else sampler.values
    if keys.size == 1:
        return np.repeat(values[:1], times.size, axis=0)
    t = np.clip(times, keys[0], keys[-1])
    i = np.clip(np.searchsorted(keys, t, side="right") - 1, 0, keys.size - 2)
    dt = keys[i + 1] - keys[i]
    u = np.where(dt > 0, (t - keys[i]) / np.where(dt > 0, dt, 1.0), 0.0)
    if sampler.interpolation == "STEP":
        # At (or past) the next key the next value holds.
        return np.where((u >= 1.0)[:, None], values[i + 1], values[i])
    if cubic:
        out = _hermite(sampler.values, i, u, dt)
        return normalize_quaternions(out) if rotation else out
    if rotation:
        return slerp(values[i], values[i + 1], u)
    return values[i] + (values[i + 1] - values[i]) * u[:, None]


def _hermite(values: np.ndarray, i: np.ndarray, u: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """glTF cubic spline: values[k] = (in-tangent, value, out-tangent)."""
    p0, m0 = values[i, 1], values[i, 2] * dt[:, None]
    p1, m1 = values[i + 1, 1], values[i + 1, 0] * dt[:, None]
    u = u[:, None]
    u2, u3 = u * u, u * u * u
    return (
        (2 * u3 - 3 * u2 + 1) * p0
        + (u3 - 2 * u2 + u) * m0
        + (-2 * u3 + 3 * u2) * p1
        + (u3 - u2) * m1
    )
