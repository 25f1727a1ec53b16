"""An asset's control-weight codec for streaming: the compaction model both sides hold,
the bitstream's quantisation step, and the latent size d the server offers.

The model is PCA fitted on all of the asset's own animations (the offline part: it ships
with the asset) and sent to the client once per session as a plain .npz. It is fitted in
a vertex metric: each control number weighted by how far a unit of it moves the mesh, so
the latents, and one quantisation step for all of them, spend their precision where the
mesh moves. The step is the coarsest, and then d the smallest, whose decoded, quantised
weights pose the asset within `TOLERANCE_PX` pixels of the true pose at every checked
frame, a pixel measured at the asset's nearest distance in view (a geometric stand-in for
the perceptual rate search, which renders and costs seconds per asset; `revi weights
rate` runs that one).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.bounded import load_npz
from revi.codec.weights import (
    FRAME_OVERHEAD,
    choose_step,
    frame_packets_kbps,
    round_trip,
    wire_step,
)
from revi.compaction.data import animation_weights, canonical_weights
from revi.compaction.models import PCA, model_bytes_limit
from revi.compaction.rate import smallest_d
from revi.scene.asset import Asset
from revi.scene.files import read_file
from revi.scene.host import SceneHost

D_MAX = 80
BITS = 6  # quantisation levels (2^bits over the latents' range), raised as needed
BITS_STEP = 0.25
MAX_BITS = 16
# A quarter of a pixel at the nearest distance. With all 9 of the demo's characters
# decoded, the orbit's frame scored VMAF 99.5-99.8 against the true poses at 0.5 px,
# 98.2-99.0 at 1 px and 95.1-96.8 at 2 px. The still camera's characters stand nearer and
# a client-foreground composite holds several: with the layer uncompressed, 3, 6 and 8 of
# them decoded scored 98.58, 96.57 and 95.95 at 0.5 px, 99.11, 97.82 and 97.44 at
# 0.35 px, and 99.46, 98.46 and 98.15 at 0.25 px, for 2.0, 1.56 and 1.42 kbps a
# character at 0.5 px against 2.39, 1.97 and 1.82 at 0.25 px. Tried twice and reverted:
# 0.125 px. On the sets the demo's runs took (the layer's CRF searched on each interval's
# first 8 frames), the still camera's layer needed CRF 16-17 where it needed 15 in two of
# five intervals (2,127 -> 1,978 and 2,053 -> 1,753 kbps), and five demo runs saved
# 38.4-46.8% there (30.0-40.0% at 0.25); but the pose packets grow 35% (122 -> 165 bytes
# a frame for the netns scene's three characters), and under the netns bandwidth cut
# (1.1 KB/s) they took the slack the interval's manifest needed: a frame after the cut
# was dropped behind it (4 of 72 late, the 5% is 3), even with the manifest at
# four digits (1.34 -> 0.97 KB). Deflating the wire (permessage-deflate from the Python
# client) fixed that (3 of 72), but under the netns jitter the link follower then bit in
# 3 of 4 runs at 3 fps (4-6 of 48 late; without it 0 of 2 here, and none in the last
# stop's five). A client on a narrow link should ask for a smaller d.
TOLERANCE_PX = 0.25
TOLERANCE_M = 1e-3  # without a camera (pixel_m unknown): 1 mm
METRIC_STEP = 1e-3  # finite-difference step of the vertex metric
CHECK_FRAMES = 24
TRAIN_RATE = 4


@dataclass
class Codebook:
    model: PCA
    step: float  # quantisation step of the bitstream
    d: int  # the latent size offered in the manifest
    tolerance_m: float = TOLERANCE_M  # the largest vertex error the offered d keeps to

    @property
    def d_max(self) -> int:
        return self.model.d_max

    def latents(self, asset: Asset, W: np.ndarray, d: int) -> np.ndarray:
        return self.model.encode(canonical_weights(asset, np.atleast_2d(W)), d)

    def weights(self, Y: np.ndarray) -> np.ndarray:
        return self.model.decode(np.atleast_2d(Y))

    def kbps(self, asset: Asset, W: np.ndarray, fps: int, d: int | None = None) -> float:
        """What the frames W (F, n) at d (default: the offered d) add to a frame's pose
        packet: the asset's entry and payload, the packet's own header and CRC aside."""
        Y = self.latents(asset, W, d or self.d)
        alone = frame_packets_kbps({0: Y}, {0: self.step}, fps)
        return alone - kbps(FRAME_OVERHEAD * len(W), len(W), fps)

    def to_bytes(self) -> bytes:
        buf = io.BytesIO()
        np.savez(
            buf,
            model=np.frombuffer(self.model.to_bytes(), np.uint8),
            step=np.float64(self.step),
            d=np.int64(self.d),
            tolerance_m=np.float64(self.tolerance_m),
        )
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes, dims: int | None = None) -> Codebook:
        """ValueError when `data` is not a codebook (of an asset of `dims` weights, if
        given: its arrays then inflate to no more than such a model's)."""
        limit = model_bytes_limit(dims)
        z = load_npz(data, limit, "not a codebook")
        try:
            model_bytes, step, d = z["model"].tobytes(), float(z["step"]), int(z["d"])
            tolerance = float(z["tolerance_m"])
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f"not a codebook: {err}") from None
        model = PCA.from_bytes(model_bytes, limit)
        if not (step > 0 and 1 <= d <= model.d_max):
            raise ValueError(f"not a codebook: step {step}, d {d}")
        return cls(model, step, d, tolerance)


def fit_codebook(
    asset: Asset,
    clip_weights: np.ndarray,
    fps: int,
    pixel_m: float | None = None,
    tolerance_m: float | None = None,
) -> Codebook:
    """The codebook of a dynamic asset; `clip_weights` (F, n) is what it plays in the
    scene, used to check the offered d (and to train when the asset has no animations).
    The tolerance: `tolerance_m` if given, else `TOLERANCE_PX` pixels of `pixel_m`."""
    if tolerance_m is None:
        tolerance_m = TOLERANCE_PX * pixel_m if pixel_m else TOLERANCE_M
    # The animations sampled at TRAIN_RATE x the scene's rate: a scene plays them at any
    # time offset, between the scene rate's samples, where poses at the bare rate fell
    # out of PCA's span (a 0.53 s talk sampled at 30 fps: 5.7 mm off at every d).
    train = animation_weights(asset, TRAIN_RATE * fps) if asset.animations else []
    W = np.concatenate(train) if train else canonical_weights(asset, clip_weights)
    model = PCA(d_max=min(D_MAX, asset.layout.dims)).fit(W, _vertex_metric(asset, W))
    model.d_max = len(model.components_)  # the data's rank may be lower
    Y_train = model.encode(W, model.d_max)
    picks = np.linspace(0, len(clip_weights) - 1, min(CHECK_FRAMES, len(clip_weights)))
    check = clip_weights[np.round(picks).astype(int)]
    truth = asset.positions(check)

    def close_enough(d: int, step: float) -> bool:
        Y = round_trip(model.encode(canonical_weights(asset, check), d), step)
        return np.max(np.abs(asset.positions(model.decode(Y)) - truth)) <= tolerance_m

    # The coarsest step that quantisation alone keeps within the tolerance at d_max (a
    # root that walks metres needs more levels than a joint that turns a little), in
    # quarter-bit steps: a whole bit finer than needed costs a bit for every latent.
    for bits in np.arange(BITS, MAX_BITS + BITS_STEP / 2, BITS_STEP):
        step = wire_step(choose_step(Y_train, bits))
        if close_enough(model.d_max, step):
            break
    d, _ = smallest_d(model.d_max, lambda d: close_enough(d, step))
    return Codebook(model, step, d, tolerance_m)


def _vertex_metric(asset: Asset, W: np.ndarray) -> np.ndarray:
    """Per control number, the RMS vertex motion (m) per unit of it, at the middle
    training pose (finite differences; numbers that move nothing get a thousandth of the
    largest weight, so PCA still sees them)."""
    motion = asset.control_motion(W[len(W) // 2], METRIC_STEP) / METRIC_STEP
    return np.maximum(motion, 1e-3 * max(float(motion.max()), 1e-12))


# What a cached codebook depends on besides the scene: the code that fits it (this
# module, the models, and the posing it measures vertices with); a change fits again.
_SOURCES = (
    Path(__file__),
    Path(__file__).with_name("models.py"),
    Path(__file__).parents[1] / "scene" / "asset.py",
)
_FIT_DIGEST = hashlib.sha256(b"".join(p.read_bytes() for p in _SOURCES)).hexdigest()[:12]


def default_cache() -> Path:
    """Where `revi serve` and the demo keep fitted codebooks: $REVI_CACHE, else the
    user's cache folder ($XDG_CACHE_HOME or ~/.cache) /revi, each under codebooks/."""
    root = os.environ.get("REVI_CACHE") or Path(
        os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache", "revi"
    )
    return Path(root) / "codebooks"


def load_host(folder: str | Path, cache: str | Path | None = None) -> SceneHost:
    """The scene of `folder` with a codebook per dynamic asset (`fit_codebook`), kept in
    `cache` by the scene's content hash: fitting the codebooks is most of a load (17 s
    of 24 for a 9-character clip at 160x90; 12 s of a `revi serve` start on the 3
    characters of the tests' streaming scene), and servers, a profiler's workers and the
    experiments load each clip many times. A cache that cannot be read or written is
    passed by: the codebooks are fitted."""
    if cache is None:
        return SceneHost.load(folder, fit_codebook)
    host = SceneHost.load(folder)
    path = Path(cache) / f"{host.hash[:24]}-{_FIT_DIGEST}.npz"
    try:
        host.codebooks = _read_cached(path, host)
        return host
    except (OSError, ValueError, KeyError):
        pass  # not cached yet (or unreadable): fit and keep
    host = SceneHost.load(folder, fit_codebook)
    with contextlib.suppress(OSError):  # a read-only cache: the next load fits again
        _write_cached(path, host.codebooks)
    return host


def _read_cached(path: Path, host: SceneHost) -> dict[str, Codebook]:
    """The codebooks kept at `path`, read as the client reads them from a server: each
    bounded by its asset's model size, and every dynamic asset's present."""
    dims = {a: host.scene.assets[a].layout.dims for a in host.ids}
    dynamic = {a: d for a, d in dims.items() if d}
    limit = sum(model_bytes_limit(d) for d in dynamic.values())
    arrays = load_npz(read_file(path, path.parent, limit + (64 << 10)), limit, "codebook cache")
    return {a: Codebook.from_bytes(arrays[a].tobytes(), d) for a, d in dynamic.items()}


def _write_cached(path: Path, codebooks: dict[str, Codebook]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.part")
    try:
        with tmp.open("wb") as fh:
            arrays = {a: np.frombuffer(cb.to_bytes(), np.uint8) for a, cb in codebooks.items()}
            np.savez(fh, **arrays)
        tmp.replace(path)  # whole or not at all: a reader never sees half a file
    finally:
        tmp.unlink(missing_ok=True)
