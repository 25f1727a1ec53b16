"""A scene as a server or profiler holds it: the scene, its per-frame state for the whole
clip, its content hash, and (when asked for) each dynamic asset's weight codec; and where
scene folders are found."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from revi.scene.asset import Asset
from revi.scene.files import read_file, scene_root
from revi.scene.gltf_read import MAX_FILE_BYTES
from revi.scene.scene import MAX_SPEC_BYTES, SCENE_FILE, Scene
from revi.scene.state import SceneState, compute_state

# codebook(asset, clip_weights (F, n), fps, pixel_m) -> a weight codec
# (revi.compaction.fit_codebook); pixel_m: a pixel's size at the asset's nearest distance.
CodebookFitter = Callable[[Asset, np.ndarray, int, float], object]


def scene_dirs(path: str | Path) -> list[Path]:
    """A scene folder, or a suite folder of scene folders."""
    path = Path(path)
    if (path / SCENE_FILE).exists():
        return [path]
    found = sorted(p.parent for p in path.glob(f"*/{SCENE_FILE}"))
    if not found:
        raise ValueError(f"{path}: neither a scene folder nor a folder of scenes")
    return found


def scene_hash(folder: str | Path) -> str:
    """SHA-256 over scene.json and every file it names, so a client can check that its
    offline copy is the server's scene."""
    folder = Path(folder)
    scene = Scene.load(folder)
    digest = hashlib.sha256(read_file(folder / SCENE_FILE, folder, MAX_SPEC_BYTES))
    root = scene_root(folder)
    for entry in scene.spec.assets:
        digest.update(entry.source.encode())
        digest.update(read_file(folder / entry.source, root, MAX_FILE_BYTES))
    return digest.hexdigest()


@dataclass
class SceneHost:
    folder: Path
    scene: Scene
    state: SceneState
    hash: str
    ids: list[str] = field(default_factory=list)
    codebooks: dict = field(default_factory=dict)  # asset id -> weight codec

    @classmethod
    def load(cls, folder: str | Path, codebook: CodebookFitter | None = None) -> SceneHost:
        """The scene of `folder` with its state; with `codebook`, each dynamic asset's
        codec fitted from what it plays in the scene."""
        folder = Path(folder)
        scene = Scene.load(folder)
        state = compute_state(scene, np.arange(scene.frames))
        codebooks = {}
        for entry in scene.spec.assets if codebook else ():
            asset = scene.assets[entry.id]
            if asset.layout.dims:
                weights = state.assets[entry.id].weights
                pixel_m = state.pixel_size(entry.id, scene.spec.height)
                codebooks[entry.id] = codebook(asset, weights, scene.fps, pixel_m)
        ids = [a.id for a in scene.spec.assets]
        return cls(folder, scene, state, scene_hash(folder), ids, codebooks)

    def intervals(self) -> list[tuple[int, int]]:
        return [(r.start, r.stop) for r in self.scene.intervals()]

    def interval_frames(self, index: int) -> np.ndarray:
        start, stop = self.intervals()[index]
        return np.arange(start, stop)

    def background(self) -> set[str]:
        return {a.id for a in self.scene.spec.assets if a.kind == "background"}

    def distances(self, frames: np.ndarray) -> dict[str, float]:
        """Each asset's mean distance to the camera over `frames` (the split's order)."""
        return {a: self.state.assets[a].mean_distance(frames) for a in self.ids}
