"""Training sets for the estimators, as the paper builds them: each asset rendered alone
in front of a neutral background, over varied camera distances, heights and orbits and
over its animations, and the frames encoded with the recipe.

A sample is a frame t of such a clip: features over the frames t-5..t-1 (what the server
knows), targets over the next interval [t, t + interval): mean video kbps of the clip's
stream at its visually-lossless CRF, and mean render ms. Samples carry their clip's name
so evaluation can keep training clips out.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.quality import VMAF_TARGET
from revi.codec.video import LowLatencyEncoder, Recipe
from revi.compaction.codebook import fit_codebook
from revi.estimate.features import LATENTS, WINDOW, frame_features, windowed
from revi.measure.rate import visually_lossless
from revi.scene.alone import alone_scene
from revi.scene.host import scene_dirs
from revi.scene.scene import Scene
from revi.scene.spec import FRAMING_CAMERAS, CameraPath
from revi.scene.state import compute_state

TARGETS = ("kbps", "c_ms")


@dataclass
class Dataset:
    X: np.ndarray  # (S, D)
    y: np.ndarray  # (S, 2): kbps, c_ms
    clips: np.ndarray  # (S,) clip name of each sample
    assets: np.ndarray  # (S,) asset id
    frames: np.ndarray  # (S,) t
    interval: int  # frames per interval (the targets' window)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as fh:  # a file object: numpy adds no suffix
            arrays = {"X": self.X, "y": self.y, "clips": self.clips, "assets": self.assets}
            np.savez(fh, **arrays, frames=self.frames, interval=np.int64(self.interval))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Dataset:
        try:
            with np.load(Path(path), allow_pickle=False) as z:
                data = cls(
                    *(z[k] for k in ("X", "y", "clips", "assets", "frames")), int(z["interval"])
                )
        except (OSError, KeyError, ValueError) as err:
            raise ValueError(f"{path}: not an estimator dataset ({err})") from None
        if data.y.ndim != 2 or data.y.shape[1] != 2 or len(data.X) != len(data.y):
            raise ValueError(f"{path}: not an estimator dataset (inconsistent shapes)")
        return data

    def concat(self, other: Dataset) -> Dataset:
        if other.interval != self.interval:
            raise ValueError(f"intervals differ: {self.interval} and {other.interval}")
        mine = (self.X, self.y, self.clips, self.assets, self.frames)
        theirs = (other.X, other.y, other.clips, other.assets, other.frames)
        joined = [np.concatenate([a, b]) for a, b in zip(mine, theirs, strict=True)]
        return Dataset(*joined, self.interval)


def camera_variant(rng: np.random.Generator, target, extent: float) -> CameraPath:
    """A random path (still, orbit, orbit-zoom), distance, height, start and sweep."""
    return CameraPath(
        kind=str(rng.choice(FRAMING_CAMERAS)),
        target=tuple(float(v) for v in target),
        radius=float(rng.uniform(1.2, 4.0) * extent + 0.3),
        height=float(rng.uniform(-0.1, 0.6) * extent),
        start_degrees=float(rng.uniform(0, 360)),
        sweep_degrees=float(rng.choice([-1, 1]) * rng.uniform(30, 180)),
        far=max(200.0, 10 * extent),
    )


def alone_clip(scene: Scene, asset_id: str, frames: int, variant: int, seed: int) -> Scene:
    """Asset `asset_id` of `scene` alone, with camera and animation variant `variant`."""
    rng = np.random.default_rng([seed, variant, sum(map(ord, asset_id))])
    asset = scene.assets[asset_id]
    lo, hi = asset.rest_bounds()
    anims = [a.name for a in asset.animations]
    return alone_scene(
        asset,
        scene.size,
        camera_variant(rng, (lo + hi) / 2, float(np.max(hi - lo))),
        fps=scene.spec.fps,
        frames=frames,
        interval=scene.spec.interval,
        animation=anims[variant % len(anims)] if anims else None,
        lights=scene.spec.lights,
        name=f"{asset_id}-alone-{variant}",
    )


def clip_samples(clip: Scene, name: str, stride: int) -> Dataset:
    """Render and encode one alone clip (at the first interval's visually-lossless CRF);
    its samples every `stride` frames."""
    from revi import render

    (asset_id,) = clip.assets
    fps, interval = clip.spec.fps, clip.spec.interval
    with render.open(clip) as session:
        layers = [session.render(f) for f in range(clip.frames)]
    rgb = [layer.rgb for layer in layers]
    recipe = Recipe(gop=interval)
    crf = visually_lossless(rgb[:interval], fps, VMAF_TARGET, recipe).crf
    sizes = np.array(
        [u.size for u in LowLatencyEncoder(*clip.size, fps, recipe.with_crf(crf)).encode_all(rgb)],
        float,
    )
    ms = np.array([1000 * layer.seconds for layer in layers])
    state = compute_state(clip)
    track = state.assets[asset_id]
    asset = clip.assets[asset_id]
    if asset.layout.dims:
        cb = fit_codebook(asset, track.weights, fps, state.pixel_size(asset_id, clip.size[1]))
        latents = cb.latents(asset, track.weights, min(LATENTS, cb.d_max))
    else:
        latents = np.zeros((clip.frames, 0))
    per_frame = frame_features(track, state.camera, latents, clip.size)
    t = np.arange(WINDOW, clip.frames - interval + 1, stride)
    X = windowed(per_frame, t - 1)  # the past WINDOW frames, up to t - 1
    rate = np.array([kbps(sizes[s : s + interval].sum(), interval, fps) for s in t])
    c_ms = np.array([ms[s : s + interval].mean() for s in t])
    y = np.stack([rate, c_ms], axis=1)
    return Dataset(X, y, np.full(len(t), name), np.full(len(t), asset_id), t, interval)


def build_dataset(
    scene_dir: str | Path,
    variants: int = 4,
    intervals: int = 2,
    samples: int = 6,
    seed: int = 0,
    progress=None,
) -> Dataset:
    """Every asset of the scene(s) alone in `variants` clips of `intervals` + 1 intervals,
    `samples` per interval (a stride that divides the interval, so each sample has one
    exactly an interval earlier for the previous-interval baseline)."""
    data = None
    for folder in scene_dirs(scene_dir):
        scene = Scene.load(folder)
        frames = (intervals + 1) * scene.spec.interval
        stride = max(1, scene.spec.interval // samples)
        for asset_id in scene.assets:
            for v in range(variants):
                clip = alone_clip(scene, asset_id, frames, v, seed)
                part = clip_samples(clip, f"{Path(folder).name}/{clip.spec.name}", stride)
                data = part if data is None else data.concat(part)
                if progress:
                    progress(clip.spec.name)
    if data is None:
        raise ValueError(f"{scene_dir}: no assets")
    return data
