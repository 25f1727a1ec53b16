"""Procedural motions on the Mixamo rig: smooth joint rotations as glTF animations."""

from __future__ import annotations

import numpy as np

from revi.scene.kit.rig import mixamo_joints
from revi.scene.model import Animation, AnimationSampler, Channel, Document
from revi.scene.transforms import axis_angle_quaternion, quaternion_multiply

X, Y, Z = np.eye(3)
KEYS_PER_SECOND = 30
MOTIONS = ("idle", "walk", "wave")


def _rot(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    return axis_angle_quaternion(np.broadcast_to(axis, np.shape(angle) + (3,)), angle)


def _curves(kind: str, t: np.ndarray, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Per joint name, its local rotation quaternions (K, 4) over key times t."""
    speed = rng.uniform(0.85, 1.15)
    amp = rng.uniform(0.8, 1.2)
    phase = 2 * np.pi * speed * t
    breathe = 0.03 * np.sin(2 * np.pi * 0.3 * t + rng.uniform(0, 6))
    # Arms hang down from the T-pose; walking swings them about X.
    swing = 0.35 * amp * np.sin(phase) if kind == "walk" else 0.05 * np.sin(phase / 3)
    curves = {
        "Spine": _rot(X, breathe),
        "Spine1": _rot(Y, 0.1 * amp * np.sin(phase) if kind == "walk" else breathe),
        "Neck": _rot(Y, 0.15 * np.sin(2 * np.pi * 0.2 * t)),
        "LeftArm": quaternion_multiply(_rot(X, swing), _rot(Z, np.full_like(t, -1.2))),
        "RightArm": quaternion_multiply(_rot(X, -swing), _rot(Z, np.full_like(t, 1.2))),
        "LeftForeArm": _rot(Y, np.full_like(t, 0.2)),
        "RightForeArm": _rot(Y, np.full_like(t, -0.2)),
    }
    if kind == "walk":
        stride = 0.45 * amp
        curves |= {
            "LeftUpLeg": _rot(X, -stride * np.sin(phase)),
            "RightUpLeg": _rot(X, stride * np.sin(phase)),
            "LeftLeg": _rot(X, 0.5 * amp * np.clip(np.sin(phase + np.pi / 2), 0, None)),
            "RightLeg": _rot(X, 0.5 * amp * np.clip(-np.sin(phase + np.pi / 2), 0, None)),
        }
    if kind == "wave":
        wave = 0.5 * np.sin(2 * np.pi * 1.5 * speed * t)
        curves["RightArm"] = _rot(Z, np.full_like(t, -0.3))
        curves["RightForeArm"] = _rot(Z, -1.2 + wave)
    return curves


def build_motion(doc: Document, kind: str, seconds: float, seed: int = 0) -> Animation:
    """A LINEAR animation of `kind` (one of MOTIONS) for a kit humanoid document."""
    if kind not in MOTIONS:
        raise ValueError(f"unknown motion {kind!r}; choose from {MOTIONS}")
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(seconds * KEYS_PER_SECOND)) + 1) / KEYS_PER_SECOND
    by_name = {n.name.split(":")[-1]: i for i, n in enumerate(doc.nodes)}
    channels = [
        Channel(by_name[name], "rotation", AnimationSampler(t, q, "LINEAR"))
        for name, q in _curves(kind, t, rng).items()
    ]
    hips = by_name["Hips"]
    rest = doc.nodes[hips].translation
    bob = 0.02 * np.abs(np.sin(2 * np.pi * t)) if kind == "walk" else np.zeros_like(t)
    hips_t = np.tile(rest, (t.size, 1))
    hips_t[:, 1] += bob
    channels.append(Channel(hips, "translation", AnimationSampler(t, hips_t, "LINEAR")))
    return Animation(kind, channels)


def joint_names() -> list[str]:
    return [j.name for j in mixamo_joints()]
