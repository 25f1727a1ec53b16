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
    seconds: float = 10.0, fps: int = 30, character: int = 9, motions: list | None = None
) -> WeightSet:
    """The motion library sampled at `fps` on one kit character."""
    spec = character_catalog()[character]
    doc = build_humanoid(spec.seed, spec.vertices, spec.name)
    library = motions or motion_library()
    doc.animations += [build_motion(doc, m, seconds) for m in library]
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


def asset_weights(path, fps: int = 30) -> WeightSet:
    """A user's glTF asset: every animation sampled at `fps`; the last one is held out."""
    from revi.scene.asset import load_asset

    asset = load_asset(path)
    if len(asset.animations) < 2:
        raise ValueError(f"{path}: needs at least two animations (one is held out)")
    sets = []
    for anim in asset.animations:
        t = anim.start + np.arange(max(2, int(anim.duration * fps))) / fps
        sets.append(canonical_weights(asset, asset.weights_at(anim.name, t)))
    names = tuple(a.name for a in asset.animations)
    return WeightSet(
        np.concatenate(sets[:-1]), sets[-1], names[:-1], names[-1:], tuple(asset.layout.labels())
    )


def load_weights(source: str) -> WeightSet:
    """`rig` (the kit's motion library) or a glTF file."""
    return rig_weights() if source == "rig" else asset_weights(source)
