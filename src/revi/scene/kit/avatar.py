"""Head avatars: a ~7k-vertex face with 52 ARKit-named blendshapes and talking animations.

The stand-in for the paper's Multiface heads (n = 3 x vertices, about 21k). The face is a
sculpted sphere grid; each blendshape is a smooth displacement around facial landmarks.
The jaw opens by rotating about a hinge, which no linear blendshape reproduces, so a set
of corrective targets (the jaw's quadratic term and pairwise combination shapes, whose
weights are products of the base weights) make the per-vertex data non-linear in the
weights, as real captured faces are. Talking animations combine visemes, blinks, brow
motion, gaze and head rotation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revi.scene.kit.builder import DocumentBuilder, primitive
from revi.scene.kit.motion import smooth_noise
from revi.scene.kit.shapes import Piece, sphere
from revi.scene.kit.textures import TextureSet, texture_set, value_noise
from revi.scene.model import Animation, AnimationSampler, Channel, Document, MorphTarget, Node
from revi.scene.transforms import axis_angle_quaternion, quaternion_multiply

ARKIT_SHAPES = (
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft",
    "eyeSquintLeft", "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight",
    "eyeLookOutRight", "eyeLookUpRight", "eyeSquintRight", "eyeWideRight", "jawForward",
    "jawLeft", "jawRight", "jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthLeft",
    "mouthRight", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
    "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
    "mouthPressLeft", "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight",
    "mouthUpperUpLeft", "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp",
    "browOuterUpLeft", "browOuterUpRight", "cheekPuff", "cheekSquintLeft", "cheekSquintRight",
    "noseSneerLeft", "noseSneerRight", "tongueOut",
)  # fmt: skip
# Corrective targets: (name, the base shapes whose product drives it).
CORRECTIVES = (
    ("jawOpen_jawOpen", ("jawOpen", "jawOpen")),
    ("jawOpen_mouthFunnel", ("jawOpen", "mouthFunnel")),
    ("jawOpen_mouthPucker", ("jawOpen", "mouthPucker")),
    ("jawOpen_mouthSmileLeft", ("jawOpen", "mouthSmileLeft")),
    ("jawOpen_mouthSmileRight", ("jawOpen", "mouthSmileRight")),
    ("eyeBlinkLeft_eyeSquintLeft", ("eyeBlinkLeft", "eyeSquintLeft")),
    ("eyeBlinkRight_eyeSquintRight", ("eyeBlinkRight", "eyeSquintRight")),
    ("mouthSmileLeft_mouthSmileRight", ("mouthSmileLeft", "mouthSmileRight")),
)
JAW_ANGLE = 0.35  # radians at jawOpen = 1
# Visemes: weights of the mouth shapes for a class of speech sounds.
VISEMES = (
    {},  # silence
    {"jawOpen": 0.55, "mouthLowerDownLeft": 0.3, "mouthLowerDownRight": 0.3},  # a
    {"jawOpen": 0.25, "mouthStretchLeft": 0.5, "mouthStretchRight": 0.5},  # e, i
    {"jawOpen": 0.3, "mouthFunnel": 0.7},  # o
    {"jawOpen": 0.1, "mouthPucker": 0.8},  # u, w
    {"mouthClose": 0.6, "mouthPressLeft": 0.4, "mouthPressRight": 0.4},  # m, b, p
    {"jawOpen": 0.15, "mouthRollLower": 0.5, "mouthUpperUpLeft": 0.3, "mouthUpperUpRight": 0.3},
    {"jawOpen": 0.2, "tongueOut": 0.3, "mouthShrugUpper": 0.3},  # th, l
)
KEYS_PER_SECOND = 30


@dataclass(frozen=True)
class AvatarSpec:
    name: str
    seed: int


def avatar_catalog() -> list[AvatarSpec]:
    """The kit's 5 head avatars (the paper's 5 Multiface heads)."""
    return [AvatarSpec(f"head{k + 1}", 500 + k) for k in range(5)]


@dataclass
class _Face:
    positions: np.ndarray  # (V, 3) head-local metres, face towards +Z
    landmarks: dict[str, np.ndarray]
    radii: np.ndarray


def _sculpt(rng: np.random.Generator, rings: int, sides: int) -> tuple[Piece, _Face]:
    """A head from a sphere grid: face shape, nose, brow, cheeks, eye sockets, chin."""
    radii = np.array([0.078, 0.112, 0.096]) * rng.uniform(0.93, 1.07, 3)
    piece = sphere(np.zeros(3), radii, rings, sides)
    p = piece.positions.copy()
    d = p / radii  # unit directions

    def bump(centre_dir, width, height, along=None):
        c = np.asarray(centre_dir, float)
        c /= np.linalg.norm(c)
        g = np.exp(-np.sum((d - c) ** 2, axis=1) / (2 * width**2))
        direction = d if along is None else np.asarray(along, float)
        return g[:, None] * height * direction

    nose = rng.uniform(0.8, 1.3)
    p += bump((0, -0.05, 1), 0.12, 0.022 * nose, (0, 0, 1))  # nose
    p += bump((0, 0.22, 1), 0.25, 0.006)  # brow ridge
    for s in (-1, 1):
        p += bump((0.38 * s, 0.16, 0.9), 0.13, -0.012)  # eye sockets
        p += bump((0.5 * s, -0.15, 0.8), 0.2, 0.006 * rng.uniform(0.5, 1.5))  # cheeks
    jaw = rng.uniform(0.85, 1.1)
    lower = np.clip(-d[:, 1], 0, 1) ** 2
    p[:, 0] *= 1 - 0.25 * lower * (2 - jaw)  # jaw narrows towards the chin
    p += bump((0, -0.75, 0.65), 0.15, 0.01, (0, -0.3, 1))  # chin
    p += bump((0, -0.42, 0.95), 0.06, -0.004, (0, 0, 1))  # mouth line
    piece.positions = p.astype(np.float32)

    def on_surface(direction):
        c = np.asarray(direction, float)
        c /= np.linalg.norm(c)
        return p[np.argmin(np.sum((d - c) ** 2, axis=1))]

    marks = {
        "mouth": on_surface((0, -0.42, 0.95)),
        "upper_lip": on_surface((0, -0.36, 0.95)),
        "lower_lip": on_surface((0, -0.5, 0.93)),
        "chin": on_surface((0, -0.75, 0.65)),
        "nose": on_surface((0, -0.05, 1)),
        "brow": on_surface((0, 0.3, 0.95)),
    }
    for s, side in ((1, "L"), (-1, "R")):  # the character's left is +X
        marks[f"corner_{side}"] = on_surface((0.28 * s, -0.42, 0.9))
        marks[f"eye_{side}"] = on_surface((0.38 * s, 0.16, 0.9))
        marks[f"lid_{side}"] = on_surface((0.38 * s, 0.24, 0.9))
        marks[f"brow_in_{side}"] = on_surface((0.15 * s, 0.32, 0.95))
        marks[f"brow_out_{side}"] = on_surface((0.55 * s, 0.3, 0.8))
        marks[f"cheek_{side}"] = on_surface((0.5 * s, -0.15, 0.8))
        marks[f"nostril_{side}"] = on_surface((0.12 * s, -0.12, 0.98))
        marks[f"jaw_{side}"] = on_surface((0.7 * s, -0.55, 0.45))
    return piece, _Face(p, marks, radii)


def _falloff(p: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    return np.exp(-np.sum((p - centre) ** 2, axis=1) / (2 * radius**2))[:, None]


def _jaw_rotation(face: _Face, angle: float) -> np.ndarray:
    """Displacement of the lower face when the jaw turns `angle` about its hinge."""
    p = face.positions
    hinge = np.array([0.0, face.landmarks["nose"][1] - 0.01, -0.01])
    mask = 1 / (1 + np.exp(-(face.landmarks["mouth"][1] - 0.004 - p[:, 1]) / 0.006))
    mask *= np.clip((p[:, 2] + 0.03) / 0.06, 0, 1)  # the front of the face only
    c, s = np.cos(angle), np.sin(angle)
    rel = p - hinge
    turned = np.stack([rel[:, 0], c * rel[:, 1] - s * rel[:, 2], s * rel[:, 1] + c * rel[:, 2]], 1)
    return (turned - rel) * mask[:, None]


def _shape_deltas(face: _Face) -> dict[str, np.ndarray]:
    """Per-vertex displacement (V, 3) of each ARKit shape at weight 1."""
    p, m = face.positions, face.landmarks
    up, fwd = np.array([0, 1.0, 0]), np.array([0, 0, 1.0])
    out: dict[str, np.ndarray] = {}
    for side, s, arkit in (("L", 1.0, "Left"), ("R", -1.0, "Right")):
        out_dir = np.array([s, 0, 0])
        eye, lid, corner = m[f"eye_{side}"], m[f"lid_{side}"], m[f"corner_{side}"]
        out[f"eyeBlink{arkit}"] = _falloff(p, lid, 0.012) * (-0.012 * up)
        out[f"eyeSquint{arkit}"] = _falloff(p, eye - 0.008 * up, 0.012) * (0.006 * up)
        out[f"eyeWide{arkit}"] = _falloff(p, lid, 0.012) * (0.004 * up)
        out[f"eyeLookDown{arkit}"] = _falloff(p, lid, 0.01) * (-0.003 * up)
        out[f"eyeLookUp{arkit}"] = _falloff(p, lid, 0.01) * (0.003 * up)
        out[f"eyeLookIn{arkit}"] = _falloff(p, eye, 0.008) * (-0.002 * out_dir)
        out[f"eyeLookOut{arkit}"] = _falloff(p, eye, 0.008) * (0.002 * out_dir)
        out[f"mouthSmile{arkit}"] = _falloff(p, corner, 0.014) * (0.006 * up + 0.006 * out_dir)
        out[f"mouthFrown{arkit}"] = _falloff(p, corner, 0.014) * (-0.006 * up)
        out[f"mouthDimple{arkit}"] = _falloff(p, corner + 0.01 * out_dir, 0.01) * (-0.004 * fwd)
        out[f"mouthStretch{arkit}"] = _falloff(p, corner, 0.016) * (0.008 * out_dir)
        out[f"mouthPress{arkit}"] = _falloff(p, corner - 0.006 * out_dir, 0.01) * (-0.002 * up)
        out[f"mouthLowerDown{arkit}"] = _falloff(p, m["lower_lip"] + 0.01 * s * out_dir, 0.01) * (
            -0.005 * up
        )
        out[f"mouthUpperUp{arkit}"] = _falloff(p, m["upper_lip"] + 0.01 * s * out_dir, 0.01) * (
            0.004 * up
        )
        out[f"browDown{arkit}"] = _falloff(p, m[f"brow_in_{side}"], 0.015) * (-0.006 * up)
        out[f"browOuterUp{arkit}"] = _falloff(p, m[f"brow_out_{side}"], 0.015) * (0.007 * up)
        out[f"cheekSquint{arkit}"] = _falloff(p, m[f"cheek_{side}"], 0.015) * (0.004 * up)
        out[f"noseSneer{arkit}"] = _falloff(p, m[f"nostril_{side}"], 0.01) * (0.004 * up)
    mouth, ll, ul = m["mouth"], m["lower_lip"], m["upper_lip"]
    out["browInnerUp"] = (
        _falloff(p, m["brow_in_L"], 0.012) + _falloff(p, m["brow_in_R"], 0.012)
    ) * (0.007 * up)
    out["jawOpen"] = _jaw_rotation(face, JAW_ANGLE)
    out["jawForward"] = _falloff(p, m["chin"], 0.03) * (0.008 * fwd)
    out["jawLeft"] = _falloff(p, m["chin"], 0.03) * np.array([0.008, 0, 0])
    out["jawRight"] = _falloff(p, m["chin"], 0.03) * np.array([-0.008, 0, 0])
    out["mouthClose"] = _falloff(p, ll, 0.01) * (0.004 * up)
    lips = _falloff(p, mouth, 0.015)
    out["mouthFunnel"] = lips * (0.008 * fwd) + (mouth - p) * lips * 0.2
    out["mouthPucker"] = lips * (0.01 * fwd) + (mouth - p) * lips * 0.35
    out["mouthLeft"] = lips * np.array([0.006, 0, 0])
    out["mouthRight"] = lips * np.array([-0.006, 0, 0])
    out["mouthRollLower"] = _falloff(p, ll, 0.008) * (-0.004 * fwd + 0.002 * up)
    out["mouthRollUpper"] = _falloff(p, ul, 0.008) * (-0.004 * fwd - 0.002 * up)
    out["mouthShrugLower"] = _falloff(p, ll, 0.012) * (0.004 * up)
    out["mouthShrugUpper"] = _falloff(p, ul, 0.012) * (0.003 * up)
    out["cheekPuff"] = (_falloff(p, m["cheek_L"], 0.02) + _falloff(p, m["cheek_R"], 0.02)) * (
        0.006 * (p / face.radii) / np.linalg.norm(p / face.radii, axis=1, keepdims=True)
    )
    out["tongueOut"] = _falloff(p, ll, 0.006) * (0.006 * fwd - 0.003 * up)
    return out


def _corrective_deltas(face: _Face, base: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Targets that, driven by products of weights, add what linear shapes miss."""
    # The jaw: its true path is a rotation; at weight w the linear shape gives w * R(a) and
    # the rotation R(w a). Fit the difference as c * w^2 (exact at w = 1/2 and 1).
    half = _jaw_rotation(face, JAW_ANGLE / 2) - 0.5 * base["jawOpen"]
    out = {"jawOpen_jawOpen": 4 * half}
    lips = _falloff(face.positions, face.landmarks["mouth"], 0.015)
    for name, (a, b) in CORRECTIVES[1:]:
        # Combination shapes: opening while rounding or smiling stretches the lips further.
        out[name] = -0.35 * (base[a] + base[b]) * lips if "jaw" in name else -0.3 * base[b]
    return out


def _local(delta: np.ndarray) -> np.ndarray:
    """Displacements under a micrometre are zero: shapes stay local (and store sparse)."""
    out = delta.astype(np.float32)
    out[np.linalg.norm(delta, axis=1) < 1e-6] = 0.0
    return out


def _skin_texture(rng: np.random.Generator, size: int, face: Piece) -> TextureSet:
    """Skin with lips, brows and hair painted in the sphere's (azimuth, polar) uv space."""
    tone = np.array(((236, 188, 160), (214, 160, 120), (180, 125, 90), (120, 80, 55),
                     (90, 60, 45))[int(rng.integers(5))], float)  # fmt: skip
    v, u = np.mgrid[0:size, 0:size] / size  # u: azimuth / 2pi (0 at +X), v: polar / pi
    blotch = value_noise(rng, size, 8)
    rgb = tone * (0.9 + 0.15 * blotch[..., None])
    front = np.abs(((u - 0.25 + 0.5) % 1) - 0.5)  # distance in azimuth from the face's front
    lips = (np.abs(v - 0.64) < 0.025) & (front < 0.06)
    rgb[lips] = tone * np.array([0.85, 0.5, 0.5])
    brows = (np.abs(v - 0.39) < 0.012) & (front > 0.02) & (front < 0.12)
    hair_colour = rng.integers(20, 110, 3).astype(float)
    rgb[brows] = hair_colour
    hair = (v < 0.22 + 0.05 * value_noise(rng, size, 4)) | ((front > 0.28) & (v < 0.55))
    rgb[hair] = hair_colour * (0.7 + 0.4 * blotch[hair][:, None])
    return texture_set("face", rgb, 0.5 * blotch, 0.5 + 0.3 * hair)


def build_head_avatar(
    seed: int = 0, name: str = "head", rings: int = 84, sides: int = 84
) -> Document:
    """A head avatar of rings x sides (+ eyes) vertices with 60 morph targets."""
    rng = np.random.default_rng(seed)
    piece, face = _sculpt(rng, rings, sides)
    base = _shape_deltas(face)
    corr = _corrective_deltas(face, base)
    names = list(ARKIT_SHAPES) + [c for c, _ in CORRECTIVES]
    deltas = {**base, **corr}
    b = DocumentBuilder()
    skin_mat = b.material("skin", _skin_texture(rng, 256, piece))
    eye_mat = b.material("eyes", texture_set(
        "eye", np.full((16, 16, 3), 235.0), np.zeros((16, 16)), np.full((16, 16), 0.2)
    ))  # fmt: skip
    head = primitive(piece, skin_mat)
    head.targets = [MorphTarget(_local(deltas[n])) for n in names]
    eyes = []
    for side in ("L", "R"):
        centre = face.landmarks[f"eye_{side}"] - np.array([0, 0, 0.007])
        eyes.append(sphere(centre, np.full(3, 0.012), 8, 12))
    eye_piece = Piece(
        np.concatenate([e.positions for e in eyes]), np.concatenate([e.normals for e in eyes]),
        np.concatenate([e.uvs for e in eyes]),
        np.concatenate([eyes[0].indices, eyes[1].indices + len(eyes[0].positions)]),
        np.zeros(sum(len(e.positions) for e in eyes)),
    )  # fmt: skip
    eye_prim = primitive(eye_piece, eye_mat)
    look = {"eyeLookUp": (0, 1, 0), "eyeLookDown": (0, -1, 0)}
    eye_targets = []
    for n in names:  # the eyeballs follow the gaze shapes, nothing else moves them
        d = np.zeros_like(eye_piece.positions)
        for key, direction in look.items():
            if n.startswith(key):
                d[:] = 0.003 * np.asarray(direction)
        eye_targets.append(MorphTarget(d.astype(np.float32)))
    eye_prim.targets = eye_targets
    mesh = b.mesh(name, [head, eye_prim])
    b.doc.meshes[mesh].target_names = names
    b.doc.meshes[mesh].default_weights = np.zeros(len(names))
    b.node(Node(name=name, mesh=mesh, translation=np.array([0.0, 0.0, 0.0])))
    return b.doc


def talking_animation(doc: Document, seconds: float, seed: int, name: str = "talk") -> Animation:
    """Speech: visemes at 8-12 per second in phrases, blinks, brows, gaze, head motion."""
    rng = np.random.default_rng(seed)
    names = doc.meshes[0].target_names
    index = {n: i for i, n in enumerate(names)}
    t = np.arange(int(round(seconds * KEYS_PER_SECOND)) + 1) / KEYS_PER_SECOND
    w = np.zeros((t.size, len(names)))
    # Visemes: a key per sound; phrases of 1-3 s separated by pauses.
    times, shapes = [0.0], [0]
    now = 0.0
    while now < seconds:
        phrase_end = now + rng.uniform(1.0, 3.0)
        while now < min(phrase_end, seconds):
            now += 1 / rng.uniform(8, 12)
            times.append(now)
            shapes.append(int(rng.integers(1, len(VISEMES))))
        now += rng.uniform(0.3, 0.8)
        times.append(now)
        shapes.append(0)
    loudness = 0.7 + 0.3 * smooth_noise(rng, np.asarray(times), 0.5)
    for shape_name in {k for v in VISEMES for k in v}:
        keys = [VISEMES[s].get(shape_name, 0.0) * g for s, g in zip(shapes, loudness, strict=True)]
        w[:, index[shape_name]] = np.interp(t, times, keys)
    for _ in range(int(seconds / 2) + 1):  # blinks every 2-6 s, 0.15 s long
        at = rng.uniform(0, seconds)
        blink = np.clip(1 - np.abs(t - at) / 0.075, 0, 1)
        w[:, index["eyeBlinkLeft"]] = np.maximum(w[:, index["eyeBlinkLeft"]], blink)
        w[:, index["eyeBlinkRight"]] = np.maximum(w[:, index["eyeBlinkRight"]], blink)
    emphasis = np.clip(smooth_noise(rng, t, 0.6), 0, None)
    w[:, index["browInnerUp"]] = 0.6 * emphasis
    w[:, index["browOuterUpLeft"]] = 0.4 * emphasis
    w[:, index["browOuterUpRight"]] = 0.4 * emphasis
    smile = np.clip(0.3 + 0.4 * smooth_noise(rng, t, 0.2), 0, 1)
    w[:, index["mouthSmileLeft"]] = smile
    w[:, index["mouthSmileRight"]] = smile * rng.uniform(0.8, 1.0)
    gaze = smooth_noise(rng, t, 0.4)
    for side in ("Left", "Right"):
        w[:, index[f"eyeLookUp{side}"]] = np.clip(gaze, 0, 1)
        w[:, index[f"eyeLookDown{side}"]] = np.clip(-gaze, 0, 1)
    w[:, : len(ARKIT_SHAPES)] = np.clip(w[:, : len(ARKIT_SHAPES)], 0, 1)
    for corrective, (a, b) in CORRECTIVES:
        w[:, index[corrective]] = w[:, index[a]] * w[:, index[b]]
    yaw = 0.18 * smooth_noise(rng, t, 0.3)
    pitch = 0.08 * smooth_noise(rng, t, 0.5) + 0.03 * np.sin(2 * np.pi * 1.1 * t)
    roll = 0.05 * smooth_noise(rng, t, 0.3)
    q = quaternion_multiply(
        axis_angle_quaternion(np.broadcast_to([0, 1.0, 0], (t.size, 3)), yaw),
        quaternion_multiply(
            axis_angle_quaternion(np.broadcast_to([1.0, 0, 0], (t.size, 3)), pitch),
            axis_angle_quaternion(np.broadcast_to([0, 0, 1.0], (t.size, 3)), roll),
        ),
    )
    node = next(i for i, n in enumerate(doc.nodes) if n.mesh is not None)
    return Animation(name, [
        Channel(node, "weights", AnimationSampler(t, w, "LINEAR")),
        Channel(node, "rotation", AnimationSampler(t, q, "LINEAR")),
    ])  # fmt: skip
