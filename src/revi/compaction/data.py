"""Training data for compaction: control-weight sequences of kit assets.

Rig: the kit's 21-sequence motion library on a 65-joint character (n = 455), split as
the library tags it: 19 sequences for training, 2 held out (the paper's Fig. 3a setup).
Quaternions are made canonical (w >= 0), since q and -q are one rotation and a model
should not have to learn the sign.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revi.scene.asset import Asset
from revi.scene.kit.humanoid import build_humanoid, character_catalog
from revi.scene.kit.motion import build_motion, motion_library
from revi.scene.transforms import canonical_quaternions


@dataclass
class WeightSet:
    train: np.ndarray  # (F, n)
    test: np.ndarray
    train_names: tuple[str, ...]
    test_names: tuple[str, ...]
    labels: tuple[str, ...]  # what each of the n numbers is


def canonical_weights(asset: Asset, w: np.ndarray) -> np.ndarray:
    quats, trans, morphs = asset.layout.split(w)
    return asset.layout.join(canonical_quaternions(quats), trans, morphs)


def rig_weights(
    seconds: float = 10.0,
    fps: int = 30,
    character: int = 9,
    motions: list | None = None,
    in_place: bool = True,
) -> WeightSet:
    """The motion library sampled at `fps` on one kit character, in place by default."""
    spec = character_catalog()[character]
    doc = build_humanoid(spec.seed, spec.vertices, spec.name)
    library = motions or motion_library()
    doc.animations += [build_motion(doc, m, seconds, in_place) for m in library]
    asset = Asset(spec.name, "character", doc)
    t = np.arange(int(seconds * fps)) / fps
    train, test, train_names, test_names = [], [], [], []
    for m in library:
        w = canonical_weights(asset, asset.weights_at(m.name, t))
        (test if m.split == "test" else train).append(w)
        (test_names if m.split == "test" else train_names).append(m.name)
    return WeightSet(
        np.concatenate(train),
        np.concatenate(test),
        tuple(train_names),
        tuple(test_names),
        tuple(asset.layout.labels()),
    )


def animation_weights(asset: Asset, fps: int = 30) -> list[np.ndarray]:
    """Every animation of `asset` sampled at `fps`, canonical quaternions: (F_i, n) each."""
    sets = []
    for anim in asset.animations:
        t = anim.start + np.arange(max(2, int(anim.duration * fps))) / fps
        sets.append(canonical_weights(asset, asset.weights_at(anim.name, t)))
    return sets


def asset_weights(path, fps: int = 30) -> WeightSet:
    """A user's glTF asset: every animation sampled at `fps`; the last one is held out."""
    from revi.scene.asset import load_asset

    asset = load_asset(path)
    if len(asset.animations) < 2:
        raise ValueError(f"{path}: needs at least two animations (one is held out)")
    sets = animation_weights(asset, fps)
    names = tuple(a.name for a in asset.animations)
    return WeightSet(
        np.concatenate(sets[:-1]), sets[-1], names[:-1], names[-1:], tuple(asset.layout.labels())
    )


def avatar_weights(
    avatar: int = 0, seconds: float = 10.0, fps: int = 30, sequences: int = 3, rings: int = 84
) -> tuple[Asset, WeightSet]:
    """A kit head avatar's per-vertex positions (n = 3 x vertices, the paper's Fig. 3b
    data) over `sequences` talking animations; the last is held out."""
    from revi.scene.kit.avatar import avatar_catalog, build_head_avatar, talking_animation

    spec = avatar_catalog()[avatar]
    doc = build_head_avatar(spec.seed, spec.name, rings=rings, sides=rings)
    for k in range(sequences):
        doc.animations.append(talking_animation(doc, seconds, spec.seed * 10 + k, f"talk-{k}"))
    asset = Asset(spec.name, "avatar", doc)
    t = np.arange(int(seconds * fps)) / fps
    sets = []
    for anim in asset.animations:
        w = asset.weights_at(anim.name, t)
        sets.append(np.stack([asset.vertex_controls(x) for x in w]).astype(np.float32))
    names = tuple(a.name for a in asset.animations)
    return asset, WeightSet(
        np.concatenate(sets[:-1]),
        sets[-1],
        names[:-1],
        names[-1:],
        tuple(f"v{i // 3}.{'xyz'[i % 3]}" for i in range(sets[0].shape[1])),
    )


def load_weights(source: str) -> WeightSet:
    """`rig` (the kit's motion library), `avatar` (a kit head, per vertex) or a glTF file."""
    if source == "rig":
        return rig_weights()
    if source == "avatar":
        return avatar_weights()[1]
    return asset_weights(source)


def load_asset_weights(source: str) -> tuple[Asset, WeightSet]:
    """The asset and its weights, for searches that render: `avatar` or a glTF file."""
    if source == "avatar":
        return avatar_weights()
    from revi.scene.asset import load_asset

    return load_asset(source), asset_weights(source)
