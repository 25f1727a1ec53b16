"""Scenes: a validated description (`scene.json`) plus the assets it names, loaded once."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from revi.scene.asset import Asset, load_asset
from revi.scene.errors import SceneError, first_problem
from revi.scene.files import read_file, scene_root
from revi.scene.gltf_write import save_document
from revi.scene.merge import merge_documents, node_offsets
from revi.scene.model import Animation, AnimationSampler, Channel
from revi.scene.spec import Placement, SceneSpec
from revi.scene.transforms import axis_angle_quaternion, trs_matrices

SCENE_FILE = "scene.json"
MAX_SPEC_BYTES = 16 << 20  # a scene.json: a few KB for a scene of tens of assets


def placement_matrix(p: Placement) -> np.ndarray:
    q = axis_angle_quaternion(np.array([0.0, 1.0, 0.0]), np.radians(p.yaw_degrees))
    return trs_matrices(np.array(p.translation), q, np.full(3, p.scale))


@dataclass
class Scene:
    spec: SceneSpec
    assets: dict[str, Asset]  # by id, in spec order
    folder: Path | None = None

    @property
    def fps(self) -> int:
        return self.spec.fps

    @property
    def frames(self) -> int:
        return self.spec.frames

    @property
    def size(self) -> tuple[int, int]:
        return self.spec.width, self.spec.height

    def intervals(self) -> list[range]:
        """Frame ranges of the REVI decision intervals; the last may be shorter."""
        n, k = self.spec.frames, self.spec.interval
        return [range(s, min(s + k, n)) for s in range(0, n, k)]

    def weights(self, asset_id: str, frames: np.ndarray) -> np.ndarray:
        """Control weights (F, n) of one asset at the given frame indices (looping)."""
        entry = next(a for a in self.spec.assets if a.id == asset_id)
        asset = self.assets[asset_id]
        if entry.animation is None or not asset.animations:
            return asset.weights_at(None, np.zeros(len(frames)))
        anim = asset.animations[asset.animation_index(entry.animation)]
        t = entry.time_offset + entry.speed * np.asarray(frames, dtype=np.float64) / self.fps
        if anim.duration > 0:
            t = anim.start + np.mod(t, anim.duration)
        return asset.weights_at(entry.animation, t)

    # ---- files -----------------------------------------------------------------------
    @classmethod
    def load(cls, folder: str | Path) -> Scene:
        folder = Path(folder)
        spec = read_spec(folder / SCENE_FILE)
        root = scene_root(folder)
        assets = {
            a.id: load_asset(folder / a.source, kind=a.kind, asset_id=a.id, root=root)
            for a in spec.assets
        }
        for a in spec.assets:  # fail now, not at the first frame, on a missing animation
            if a.animation is not None and assets[a.id].animations:
                assets[a.id].animation_index(a.animation)
        return cls(spec, assets, folder)

    def save(self, folder: str | Path) -> Path:
        """Write `scene.json` and every asset (as `.glb`) into `folder`."""
        folder = Path(folder)
        entries = []
        for entry in self.spec.assets:
            source = f"assets/{entry.id}.glb"
            save_document(self.assets[entry.id].document, folder / source)
            entries.append(entry.model_copy(update={"source": source}))
        spec = self.spec.model_copy(update={"assets": entries})
        write_spec(spec, folder / SCENE_FILE)
        self.spec, self.folder = spec, folder
        return folder

    def export_glb(self, path: str | Path) -> Path:
        """The whole scene as one `.glb` (for Blender or three.js) whose single animation,
        "clip", replays every asset's control weights over the clip's frames."""
        docs = [self.assets[a.id].document for a in self.spec.assets]
        mats = [placement_matrix(a.placement) for a in self.spec.assets]
        names = [a.id for a in self.spec.assets]
        merged = merge_documents(docs, mats, names, keep_animations=False)
        merged.animations = [self._baked_clip(docs)]
        return save_document(merged, path)

    def _baked_clip(self, docs: list) -> Animation:
        """The clip's weights as keyframes (one per frame) on the merged document's nodes."""
        frames = np.arange(self.frames)
        times = frames / self.fps
        channels: list[Channel] = []
        for entry, doc, offset in zip(self.spec.assets, docs, node_offsets(docs), strict=True):
            asset = self.assets[entry.id]
            quats, trans, morphs = asset.layout.split(self.weights(entry.id, frames))
            for k, node in enumerate(asset.layout.node_ids):
                for path, values in (("rotation", quats[:, k]), ("translation", trans[:, k])):
                    if np.ptp(values, axis=0).max() > 0:  # constant: the node's own value
                        channels.append(Channel(node + offset, path, _keys(times, values)))
            start = 0
            for node in asset.layout.morph_nodes:
                count = doc.meshes[doc.nodes[node].mesh].target_count
                values = morphs[:, start : start + count]
                start += count
                if values.size and np.ptp(values, axis=0).max() > 0:
                    channels.append(Channel(node + offset, "weights", _keys(times, values)))
        return Animation("clip", channels)


def _keys(times: np.ndarray, values: np.ndarray) -> AnimationSampler:
    return AnimationSampler(times.copy(), np.ascontiguousarray(values), "LINEAR")


def read_spec(path: Path) -> SceneSpec:
    try:
        raw = json.loads(read_file(path, path.parent, MAX_SPEC_BYTES).decode())
    except json.JSONDecodeError as exc:
        raise SceneError(f"{path}: invalid JSON ({exc})") from None
    except UnicodeDecodeError as exc:  # found by benchmarks/fuzz.py
        raise SceneError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    try:
        return SceneSpec.model_validate(raw)
    except ValidationError as exc:
        raise SceneError(f"{path}: {first_problem(exc, 'scene')}") from None


def write_spec(spec: SceneSpec, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(spec.model_dump(mode="json"), indent=2, sort_keys=True) + "\n")
    tmp.replace(path)
