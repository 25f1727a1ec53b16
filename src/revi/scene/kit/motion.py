"""The motion library: procedural joint rotations on the Mixamo rig, as glTF animations.

Seven kinds (idle, walk, run, wave, talk, dance, sit), each shaped by style parameters
(speed, amplitude, asymmetry) and smooth per-joint noise, so no two sequences are alike.
Like motion capture, every joint with a child moves on all three axes: on top of the
kind's main movement, each joint-axis follows harmonics of the kind's rhythm (shared by
the kind, so sequences of a kind move alike), the fingers of a hand curl together (one
grip per hand), and a little individual noise stays unique to the sequence.
Locomotion follows a path on the ground (root motion: the hips translate and turn). Every
joint angle is clamped to a joint limit, and the hips height is solved per frame so that
the lowest foot joint stays on the floor: feet never sink through it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revi.scene.asset import Asset
from revi.scene.kit.rig import mixamo_joints
from revi.scene.model import Animation, AnimationSampler, Channel, Document
from revi.scene.transforms import axis_angle_quaternion, quaternion_multiply

KEYS_PER_SECOND = 30
MOTION_KINDS = ("idle", "walk", "run", "wave", "talk", "dance", "sit")
PATHS = ("none", "line", "circle")
FOOT_JOINTS = tuple(f"{s}{j}" for s in ("Left", "Right") for j in ("Foot", "ToeBase", "Toe_End"))
FINGERS = ("Thumb", "Index", "Middle", "Ring", "Pinky")

# Joint limits: (min, max) radians for the X, Y and Z Euler angles (applied X, then Y, then
# Z). Left-side values; the right side mirrors Y and Z. Joints not listed: +-0.5 rad.
LIMITS = {
    "Hips": ((-0.5, 0.5), (-np.inf, np.inf), (-0.5, 0.5)),  # yaw follows the path
    "Spine": ((-0.5, 0.6), (-0.5, 0.5), (-0.4, 0.4)),
    "Spine1": ((-0.5, 0.6), (-0.5, 0.5), (-0.4, 0.4)),
    "Spine2": ((-0.5, 0.6), (-0.5, 0.5), (-0.4, 0.4)),
    "Neck": ((-0.6, 0.6), (-0.8, 0.8), (-0.4, 0.4)),
    "Head": ((-0.6, 0.6), (-0.8, 0.8), (-0.4, 0.4)),
    "Shoulder": ((-0.3, 0.3), (-0.3, 0.3), (-0.3, 0.3)),
    "Arm": ((-1.6, 1.6), (-1.2, 1.2), (-1.6, 1.6)),
    "ForeArm": ((-0.3, 0.3), (-2.6, 0.0), (-0.3, 2.0)),
    "Hand": ((-0.9, 0.9), (-0.6, 0.6), (-0.9, 0.9)),
    "UpLeg": ((-1.8, 0.7), (-0.5, 0.5), (-0.6, 0.6)),
    "Leg": ((0.0, 2.4), (-0.2, 0.2), (-0.2, 0.2)),
    "Foot": ((-0.7, 0.8), (-0.3, 0.3), (-0.3, 0.3)),
    "ToeBase": ((-0.5, 0.5), (-0.1, 0.1), (-0.1, 0.1)),
    "finger": ((-0.2, 0.2), (-0.3, 0.3), (-1.6, 0.15)),
}
DEFAULT_LIMIT = ((-0.5, 0.5), (-0.5, 0.5), (-0.5, 0.5))
# Secondary motion, as fractions of a joint's range of motion (capped at 1 rad): the
# rhythm's harmonics (first, second, third) and the sequence's own noise.
HARMONICS = (0.06, 0.03, 0.015)
INDIVIDUAL = 0.02


@dataclass(frozen=True)
class MotionSpec:
    """One sequence of the library."""

    name: str
    kind: str
    seed: int
    speed: float = 1.0
    amplitude: float = 1.0
    asymmetry: float = 0.0  # -1..1: which side leads and by how much
    path: str = "none"
    seconds: float = 10.0
    split: str = "train"  # the paper's 19 training / 2 held-out sequences

    @property
    def tags(self) -> tuple[str, ...]:
        return (self.kind, self.split, "locomotion" if self.path != "none" else "in-place")


def motion_library() -> list[MotionSpec]:
    """21 tagged sequences, 3 per kind; walk-3 and talk-3 are held out for testing."""
    specs = []
    for k, kind in enumerate(MOTION_KINDS):
        for v in range(3):
            rng = np.random.default_rng(1000 + 10 * k + v)
            path = "none"
            if kind in ("walk", "run"):
                path = ("line", "circle", "circle")[v]
            name = f"{kind}-{v + 1}"
            specs.append(
                MotionSpec(
                    name=name,
                    kind=kind,
                    seed=1000 + 10 * k + v,
                    speed=float(rng.uniform(0.8, 1.25)),
                    amplitude=float(rng.uniform(0.75, 1.2)),
                    asymmetry=float(rng.uniform(-0.6, 0.6)),
                    path=path,
                    split="test" if name in ("walk-3", "talk-3") else "train",
                )
            )
    return specs


def motion_spec(name: str) -> MotionSpec:
    by_name = {m.name: m for m in motion_library()}
    if name not in by_name:
        raise ValueError(f"unknown motion {name!r}; the library has {sorted(by_name)}")
    return by_name[name]


def _bare(name: str) -> tuple[str, float]:
    """Joint name without side, and the mirror sign (+1 left / centre, -1 right)."""
    if name.startswith("Right"):
        return name.removeprefix("Right"), -1.0
    return name.removeprefix("Left"), 1.0


def joint_limit(name: str) -> np.ndarray:
    """(3, 2) Euler limits of a joint, mirrored for the right side."""
    bare, sign = _bare(name)
    key = "finger" if bare.startswith("Hand") and bare != "Hand" else bare
    lim = np.array(LIMITS.get(key, DEFAULT_LIMIT), dtype=float)
    if sign < 0:  # mirroring across X flips the Y and Z rotations
        lim[1:] = -lim[1:, ::-1]
    return lim


def smooth_noise(rng: np.random.Generator, t: np.ndarray, cutoff_hz: float = 0.8) -> np.ndarray:
    """Band-limited noise in about [-1, 1]: a few sinusoids of random frequency and phase."""
    freqs = rng.uniform(0.1, cutoff_hz, 4)
    phases = rng.uniform(0, 2 * np.pi, 4)
    weights = rng.uniform(0.5, 1.0, 4)
    out = (weights[:, None] * np.sin(2 * np.pi * freqs[:, None] * t + phases[:, None])).sum(0)
    return out / weights.sum()


class _Pose:
    """Euler angles (K, 3) per joint name over key times, built up term by term."""

    def __init__(self, names: list[str], t: np.ndarray):
        self.t = t
        self.angles = {n: np.zeros((t.size, 3)) for n in names}

    def add(self, joint: str, axis: int, value) -> None:
        """Add to one Euler angle; for a Right joint, Y and Z are mirrored."""
        _, sign = _bare(joint)
        self.angles[joint][:, axis] += (sign if axis > 0 else 1.0) * np.broadcast_to(
            value, self.t.shape
        )

    def both(self, bare: str, axis: int, left, right=None) -> None:
        self.add(f"Left{bare}", axis, left)
        self.add(f"Right{bare}", axis, left if right is None else right)


def _kind_terms(pose: _Pose, spec: MotionSpec, rng: np.random.Generator) -> tuple[float, float]:
    """The kind's characteristic movement; returns (gait frequency, ground speed m/s)."""
    t, a, asym = pose.t, spec.amplitude, spec.asymmetry
    f = {"idle": 0.25, "walk": 0.9, "run": 1.4, "wave": 1.5, "talk": 1.0, "dance": 1.0,
         "sit": 0.25}[spec.kind] * spec.speed  # fmt: skip
    phi = 2 * np.pi * f * t
    ground = 0.0
    if spec.kind in ("walk", "run"):
        run = spec.kind == "run"
        stride, knee, swing = (0.65, 1.2, 0.6) if run else (0.45, 0.6, 0.35)
        pose.add("LeftUpLeg", 0, -stride * a * (1 + 0.2 * asym) * np.sin(phi))
        pose.add("RightUpLeg", 0, stride * a * (1 - 0.2 * asym) * np.sin(phi))
        pose.add("LeftLeg", 0, 0.1 + knee * a * np.clip(np.sin(phi + np.pi / 2), 0, None))
        pose.add("RightLeg", 0, 0.1 + knee * a * np.clip(-np.sin(phi + np.pi / 2), 0, None))
        pose.both("Foot", 0, -0.25 * np.sin(phi), 0.25 * np.sin(phi))
        pose.both("Arm", 0, swing * a * np.sin(phi), -swing * a * np.sin(phi))
        pose.add("Spine1", 1, 0.1 * a * np.sin(phi))
        pose.add("Hips", 1, -0.08 * a * np.sin(phi))
        if run:
            pose.add("Spine", 0, 0.25)
            pose.both("ForeArm", 1, -1.4)
        ground = (3.0 if run else 1.3) * spec.speed * a
    elif spec.kind == "wave":
        side = "Left" if asym >= 0 else "Right"
        wave = 0.45 * a * np.sin(phi)
        pose.add(f"{side}Arm", 2, 2.1)  # from hanging (-1.25) up to about 45 degrees
        pose.add(f"{side}ForeArm", 2, 1.3 + wave)
        pose.add(f"{side}Hand", 2, 0.3 * np.sin(phi + 0.6))
        pose.add("Spine1", 2, -0.08 * np.sign(asym or 1))
    elif spec.kind == "talk":
        for side in ("Left", "Right"):
            g = (1.0 + 0.3 * asym * (1 if side == "Left" else -1)) * a
            pose.add(f"{side}ForeArm", 1, -(0.9 + 0.5 * g * (1 + smooth_noise(rng, t, 1.5))) / 2)
            pose.add(f"{side}Arm", 0, 0.25 * g * smooth_noise(rng, t, 1.2))
            pose.add(f"{side}Arm", 2, 0.3 + 0.2 * g * smooth_noise(rng, t, 1.0))
            pose.add(f"{side}Hand", 0, 0.5 * g * smooth_noise(rng, t, 1.8))
        pose.add("Head", 0, 0.08 * np.sin(2 * np.pi * 1.2 * t) * a)
    elif spec.kind == "dance":
        bounce = 0.5 * (1 + np.sin(2 * phi))
        pose.both("UpLeg", 0, -0.35 * a * bounce)
        pose.both("Leg", 0, 0.7 * a * bounce)
        pose.add("Hips", 2, 0.15 * a * np.sin(phi))
        pose.add("Spine1", 2, -0.2 * a * np.sin(phi))
        pose.add("LeftArm", 2, 1.0 + 0.9 * a * np.sin(phi))
        pose.add("RightArm", 2, 1.0 + 0.9 * a * np.sin(phi + np.pi * (1 + asym) / 2))
        pose.both("ForeArm", 2, 0.6 + 0.4 * np.sin(2 * phi))
        pose.add("Head", 0, 0.12 * a * np.sin(2 * phi))
    elif spec.kind == "sit":
        pose.both("UpLeg", 0, -1.5)
        pose.both("Leg", 0, 1.5)
        pose.add("Spine", 0, -0.08)
        pose.both("Arm", 0, -0.6)
        pose.both("ForeArm", 1, -0.7)
        pose.add("Head", 1, 0.3 * a * smooth_noise(rng, t, 0.3))
    else:  # idle: weight shift and looking around
        pose.add("Hips", 2, 0.04 * a * np.sin(phi))
        pose.add("Spine", 2, -0.04 * a * np.sin(phi))
        pose.add("Head", 1, 0.35 * a * smooth_noise(rng, t, 0.25))
    return f, ground


def _secondary_terms(pose: _Pose, spec: MotionSpec, frequency: float, rng) -> None:
    """Every joint with a child sways with the kind's rhythm on all three axes, plus a
    little noise of its own: the many small, correlated movements of captured motion."""
    kind_rng = np.random.default_rng(7000 + MOTION_KINDS.index(spec.kind))
    phi = 2 * np.pi * frequency * pose.t
    order = np.arange(1, 4)[:, None]  # first, second and third harmonics
    for joint in sorted(pose.angles):
        if _is_end(joint):
            continue
        lim = joint_limit(joint)
        span = np.minimum(lim[:, 1] - lim[:, 0], 1.0)
        for axis in range(3):
            amps = kind_rng.uniform(0.2, 1.0, 3) * HARMONICS
            phases = kind_rng.uniform(0, 2 * np.pi, 3)
            sway = (amps[:, None] * np.sin(order * phi + phases[:, None])).sum(axis=0)
            noise = INDIVIDUAL * smooth_noise(rng, pose.t, 1.0)
            pose.add(joint, axis, span[axis] * (spec.amplitude * sway + noise))


def _grip_terms(pose: _Pose, spec: MotionSpec, frequency: float, rng) -> None:
    """One grip per hand curls all its fingers together, more at the tips; it follows the
    rhythm and drifts a little."""
    phi = 2 * np.pi * frequency * pose.t
    for s, side in enumerate(("Left", "Right")):
        grip = 0.5 + 0.3 * np.sin(phi + np.pi * s) + 0.2 * smooth_noise(rng, pose.t, 0.5)
        for f, finger in enumerate(FINGERS):
            for k in range(1, 4):
                pose.add(f"{side}Hand{finger}{k}", 2, -(0.25 + 0.2 * k) * grip)
                if k == 1:  # fingers spread when the hand opens
                    pose.add(f"{side}Hand{finger}{k}", 1, 0.08 * (f - 2) * (1 - grip))


def _is_end(joint: str) -> bool:
    """End joints (head top, toe ends, finger tips) carry no motion, as in Mixamo rigs."""
    return joint.endswith("_End") or (joint[:-1].endswith(FINGERS) and joint[-1] == "4")


def _euler_quaternions(angles: np.ndarray) -> np.ndarray:
    """(K, 3) Euler angles applied X, then Y, then Z, to (K, 4) quaternions."""
    qx = axis_angle_quaternion(np.broadcast_to([1.0, 0, 0], angles.shape), angles[:, 0])
    qy = axis_angle_quaternion(np.broadcast_to([0, 1.0, 0], angles.shape), angles[:, 1])
    qz = axis_angle_quaternion(np.broadcast_to([0, 0, 1.0], angles.shape), angles[:, 2])
    return quaternion_multiply(qz, quaternion_multiply(qy, qx))


def _path(spec: MotionSpec, t: np.ndarray, ground: float, rng: np.random.Generator):
    """Ground positions (K, 2) as (x, z) and headings (K,) in radians about +Y."""
    if spec.path == "line" or ground == 0.0:
        heading = np.zeros_like(t)
        xz = np.stack([np.zeros_like(t), ground * t], axis=1)
    else:  # circle: radius from the seed, turning left or right
        radius = rng.uniform(1.5, 3.0)
        turn = 1.0 if spec.asymmetry >= 0 else -1.0
        theta = ground * t / radius
        xz = np.stack([turn * radius * (1 - np.cos(theta)), radius * np.sin(theta)], axis=1)
        heading = turn * theta
    return xz, heading


def build_motion(
    doc: Document, spec: MotionSpec | str, seconds: float | None = None, in_place: bool = False
) -> Animation:
    """The animation of `spec` (a MotionSpec or a library name) for a kit humanoid.
    `in_place` drops the path (ground travel and turning), like Mixamo's "In Place"."""
    spec = motion_spec(spec) if isinstance(spec, str) else spec
    rng = np.random.default_rng(spec.seed)
    duration = seconds if seconds is not None else spec.seconds
    t = np.arange(int(round(duration * KEYS_PER_SECOND)) + 1) / KEYS_PER_SECOND
    by_name = {n.name.split(":")[-1]: i for i, n in enumerate(doc.nodes)}
    joints = [n for n in by_name if n in _joint_names()]
    pose = _Pose(joints, t)
    # Arms hang from the T-pose, elbows and fingers slightly bent.
    pose.both("Arm", 2, -1.25)
    pose.both("ForeArm", 1, -0.15)
    for side in ("Left", "Right"):
        for finger in FINGERS:
            for k in range(1, 4):
                pose.add(f"{side}Hand{finger}{k}", 2, -0.25 - 0.15 * smooth_noise(rng, t, 0.3))
    frequency, ground = _kind_terms(pose, spec, rng)
    _secondary_terms(pose, spec, frequency, rng)
    _grip_terms(pose, spec, frequency, rng)
    for joint in (
        "Spine",
        "Spine1",
        "Neck",
        "Head",
        "LeftArm",
        "RightArm",
        "LeftHand",
        "RightHand",
    ):
        for axis in range(3):
            pose.add(joint, axis, 0.04 * spec.amplitude * smooth_noise(rng, t, 0.6))
    xz, heading = _path(spec, t, ground, rng)
    if in_place:
        xz, heading = np.zeros_like(xz), np.zeros_like(heading)
    channels = []
    for joint, angles in pose.angles.items():
        if joint != "Hips" and not np.any(angles):
            continue  # at rest throughout: no channel, as exporters do
        lim = joint_limit(joint)
        angles = np.clip(angles, lim[:, 0], lim[:, 1])
        q = _euler_quaternions(angles)
        if joint == "Hips":
            q = quaternion_multiply(axis_angle_quaternion(np.array([0, 1.0, 0]), heading), q)
        channels.append(Channel(by_name[joint], "rotation", AnimationSampler(t, q, "LINEAR")))
    hips = by_name["Hips"]
    hips_t = np.tile(doc.nodes[hips].translation, (t.size, 1))
    hips_t[:, [0, 2]] += xz
    hips_channel = Channel(hips, "translation", AnimationSampler(t, hips_t, "LINEAR"))
    channels.append(hips_channel)
    anim = Animation(spec.name, channels)
    _plant_feet(Asset("motion", "character", _with_animation(doc, anim)), hips_channel, by_name)
    return anim


def _joint_names() -> set[str]:
    return {j.name for j in mixamo_joints()}


def _with_animation(doc: Document, anim: Animation) -> Document:
    return Document(doc.nodes, doc.roots, doc.meshes, doc.skins, animations=[anim])


def _plant_feet(asset: Asset, hips_channel: Channel, by_name: dict[str, int]) -> None:
    """Shift the hips vertically, per key, so the lowest foot joint is at its rest height."""
    feet = [by_name[j] for j in FOOT_JOINTS]
    rest = asset.node_matrices(asset.rest_weights[None])[0]
    floor = rest[feet, 1, 3].min()
    w = asset.weights_at(0, hips_channel.sampler.times)
    lowest = asset.node_matrices(w)[:, feet, 1, 3].min(axis=1)
    # The Armature may scale the hips' parent space; convert metres back to it.
    parent = asset.document.parents()[hips_channel.node]
    scale = np.linalg.norm(rest[parent, :3, 1]) if parent >= 0 else 1.0
    hips_channel.sampler.values[:, 1] += (floor - lowest) / scale
