"""The server's side of one streaming session, apart from the network: the manifest of
each interval, the client's request checked against it, and each frame's media chunks.

A `SceneHost` holds what all sessions share (the scene, its per-frame state, the weight
codebooks); a `ServerSession` owns its renderer, encoders and split.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from revi.codec.mask import MASK_CRF, mask_recipe, to_luma
from revi.codec.quality import visually_lossless
from revi.codec.video import HevcEncoder, Recipe
from revi.codec.weights import WeightEncoder
from revi.scene.scene import Scene
from revi.scene.state import SceneState, compute_state
from revi.stream.codebook import Codebook, fit_codebook
from revi.stream.manifest import (
    Accepted,
    AssetInfo,
    AssetOffer,
    Manifest,
    Request,
    VideoRepresentation,
    Welcome,
)
from revi.stream.probe import Probe, probe, probe_frames
from revi.stream.wire import STATE_STEP, Chunk, ChunkType, state_vector


class RequestError(ValueError):
    """A request that does not fit its manifest; `code` names the kind of mistake."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


def scene_hash(folder: str | Path) -> str:
    """SHA-256 over scene.json and every file it names, so a client can check that its
    offline copy is the server's scene."""
    folder = Path(folder)
    scene = Scene.load(folder)
    digest = hashlib.sha256((folder / "scene.json").read_bytes())
    for entry in scene.spec.assets:
        digest.update(entry.source.encode())
        digest.update((folder / entry.source).read_bytes())
    return digest.hexdigest()


@dataclass
class StreamOptions:
    target_vmaf: float = 95.0
    # The CRF search sees only the first probe's frames of the whole scene, and a
    # composite loses VMAF at the seams between exact client renders and decoded video
    # (measured at 96x54: full-cloud video 95.1, its composite 93.7), so it aims higher.
    vmaf_margin: float = 2.0
    crf: int | None = None  # None: the visually-lossless search on the first probe
    preset: str = "ultrafast"
    refresh: int = 1  # intervals per manifest
    mask_crf: int = MASK_CRF
    estimator: str | None = None  # a `revi estimate train` file: its b_vid and c


@dataclass
class SceneHost:
    folder: Path
    scene: Scene
    state: SceneState
    codebooks: dict[str, Codebook]
    hash: str
    ids: list[str] = field(default_factory=list)

    @classmethod
    def load(cls, folder: str | Path) -> SceneHost:
        folder = Path(folder)
        scene = Scene.load(folder)
        frames = np.arange(scene.frames)
        state = compute_state(scene, frames)
        codebooks = {}
        for entry in scene.spec.assets:
            asset = scene.assets[entry.id]
            if asset.layout.dims:
                codebooks[entry.id] = fit_codebook(
                    asset, state.assets[entry.id].weights, scene.spec.fps
                )
        ids = [a.id for a in scene.spec.assets]
        return cls(folder, scene, state, codebooks, scene_hash(folder), ids)

    def intervals(self) -> list[tuple[int, int]]:
        return [(r.start, r.stop) for r in self.scene.intervals()]

    def background(self) -> set[str]:
        return {a.id for a in self.scene.spec.assets if a.kind == "background"}


class ServerSession:
    def __init__(self, host: SceneHost, session_id: str, mode: str, options: StreamOptions):
        from revi import render

        self.host, self.id, self.mode, self.options = host, session_id, mode, options
        scene = host.scene
        self.fps = scene.spec.fps
        self.renderer = render.open(scene)
        self.width, self.height = self.renderer.size
        first = probe_frames(0, host.intervals()[0][1])
        recipe = Recipe(preset=options.preset, gop=scene.spec.interval)
        crf = options.crf
        if crf is None:  # visually lossless on the whole scene's first frames
            full = probe(self.renderer, host.ids, first, recipe, self.fps, alone=False)
            target = options.target_vmaf + options.vmaf_margin
            crf = visually_lossless(full.full_frames, self.fps, target, recipe).crf
        self.recipe = recipe.with_crf(crf)
        self.estimator = None
        self._features: dict[str, np.ndarray] = {}
        if options.estimator:
            from revi.estimate.models import Estimator

            self.estimator = Estimator.load(options.estimator)
        self._probe = self._measure(first)
        self.video = HevcEncoder(self.width, self.height, self.fps, self.recipe)
        self.mask = HevcEncoder(
            self.width, self.height, self.fps, mask_recipe(self.recipe, options.mask_crf)
        )
        self.weights = {a: WeightEncoder(cb.step) for a, cb in host.codebooks.items()}
        self.state = WeightEncoder(STATE_STEP)
        # Until the first request: the server renders everything (full cloud).
        self.client: tuple[str, ...] = ()
        self.server: tuple[str, ...] = tuple(host.ids)
        self.d: dict[str, int] = {}
        self._requested = -1
        self.manifest: Manifest | None = None
        self.render_seconds: list[float] = []

    def welcome(self) -> Welcome:
        spec = self.host.scene.spec
        return Welcome(
            session=self.id,
            scene=spec.name,
            scene_hash=self.host.hash,
            frames=self.host.scene.frames,
            fps=self.fps,
            width=self.width,
            height=self.height,
            interval=spec.interval,
            mode=self.mode,
            lights=[light.id for light in spec.lights],
            assets=[
                AssetInfo(
                    id=a,
                    kind=self.host.scene.assets[a].kind,
                    dims=self.host.scene.assets[a].layout.dims,
                )
                for a in self.host.ids
            ],
        )

    def model_chunks(self) -> list[Chunk]:
        return [
            Chunk(ChunkType.MODEL, self.host.ids.index(a), 0, cb.to_bytes())
            for a, cb in self.host.codebooks.items()
        ]

    def make_manifest(self, index: int) -> Manifest:
        """The manifest of interval `index`, from the previous interval's probe."""
        start, end = self.host.intervals()[index]
        if index > 0:
            self._probe = self._measure(probe_frames(*self.host.intervals()[index - 1]))
        self.manifest = self._manifest(index, start, end, self._probe)
        return self.manifest

    def _measure(self, frames: list[int]) -> Probe:
        """The probe: whole scene always, assets alone unless an estimator predicts them."""
        alone = self.estimator is None
        return probe(self.renderer, self.host.ids, frames, self.recipe, self.fps, alone)

    def _estimates(self, start: int, p: Probe) -> tuple[dict, dict]:
        """(c_ms, b_vid) per asset: the probe's, or the estimator's from the features of
        the frames before the interval (the paper's REVI w/ RF)."""
        if self.estimator is None:
            return p.c_ms, p.b_vid
        from revi.estimate.features import features_at, scene_features

        if not self._features:  # per-frame features of the whole clip, once per session
            self._features = {a: scene_features(self.host, a) for a in self.host.ids}
        X = np.stack([features_at(self._features[a], start) for a in self.host.ids])
        pred = self.estimator.predict(X)
        return dict(zip(self.host.ids, pred[:, 1], strict=True)), dict(
            zip(self.host.ids, pred[:, 0], strict=True)
        )

    def _manifest(self, index: int, start: int, end: int, p: Probe) -> Manifest:
        frames = np.arange(start, end)
        c_ms, b_vid = self._estimates(start, p)
        rank = sorted(self.host.ids, key=lambda a: (self._distance(a, frames), a))
        offers = []
        for a in self.host.ids:
            track = self.host.state.assets[a]
            cb = self.host.codebooks.get(a)
            boxes = track.screen_box[frames]
            offers.append(
                AssetOffer(
                    id=a,
                    kind=track.kind,
                    distance=self._distance(a, frames),
                    order=rank.index(a),
                    b_vid=float(b_vid[a]),
                    b_enc=self._weights_kbps(a, frames) if cb else 0.0,
                    c=float(c_ms[a]) / p.full_ms,
                    c_ms=float(c_ms[a]),
                    box=(
                        float(boxes[:, 0].min()),
                        float(boxes[:, 1].min()),
                        float(boxes[:, 2].max()),
                        float(boxes[:, 3].max()),
                    ),
                    d=cb.d if cb else 0,
                    d_max=cb.d_max if cb else 0,
                )
            )
        video = VideoRepresentation(
            codec=self.video.recipe.codec,
            width=self.width,
            height=self.height,
            fps=self.fps,
            preset=self.recipe.preset,
            crf=int(self.recipe.crf),
            gop=self.recipe.gop,
            target_vmaf=self.options.target_vmaf,
        )
        return Manifest(
            session=self.id,
            interval=index,
            frame_start=start,
            frame_end=end,
            fps=self.fps,
            video=video,
            assets=offers,
            full_cloud_kbps=p.full_kbps,
            full_render_ms=p.full_ms,
            estimator=self.estimator.kind if self.estimator else "previous-interval",
            refresh=self.options.refresh,
        )

    def _distance(self, asset_id: str, frames: np.ndarray) -> float:
        track = self.host.state.assets[asset_id]
        return float(np.mean(track.distance[frames]))

    def _weights_kbps(self, asset_id: str, frames: np.ndarray) -> float:
        """The interval's weights at the offered d (exact: the server knows the state)."""
        W = self.host.state.assets[asset_id].weights[frames]
        return self.host.codebooks[asset_id].kbps(self.host.scene.assets[asset_id], W, self.fps)

    def apply(self, request: Request) -> None:
        """Take the client's split; RequestError (and the split unchanged) if it does not
        fit the current manifest."""
        m = self.manifest
        if m is None or request.interval != m.interval:
            raise RequestError(
                "wrong-interval",
                f"request for interval {request.interval}, "
                f"the current manifest is {None if m is None else m.interval}",
            )
        offered = {a.id: a for a in m.assets}
        named = list(request.client) + list(request.server)
        unknown = sorted(set(named) - set(offered))
        if unknown:
            raise RequestError("unknown-asset", f"assets not in the manifest: {unknown}")
        twice = sorted({a for a in named if named.count(a) > 1})
        missing = sorted(set(offered) - set(named))
        if twice or missing:
            raise RequestError(
                "bad-split", f"every asset once: repeated {twice}, missing {missing}"
            )
        d = {}
        for a in request.client:
            offer = offered[a]
            want = request.d.get(a, offer.d)
            if offer.d_max and not 1 <= want <= offer.d_max:
                raise RequestError("bad-d", f"{a}: d must be within 1..{offer.d_max}, got {want}")
            if offer.d_max:
                d[a] = want
        if set(request.d) - set(request.client):
            raise RequestError(
                "bad-d",
                "d given for assets the client does not render: "
                f"{sorted(set(request.d) - set(request.client))}",
            )
        self.client, self.server, self.d = tuple(request.client), tuple(request.server), d
        self._requested = request.interval

    def accepted(self, index: int) -> Accepted:
        """The split the frames of interval `index` follow."""
        return Accepted(
            interval=index,
            client=list(self.client),
            server=list(self.server),
            d=dict(self.d),
            kept=self._requested != index,
        )

    def background_on_client(self) -> bool:
        return bool(self.host.background() & set(self.client))

    def frame_chunks(self, frame: int) -> list[Chunk]:
        """Everything the client needs to show `frame`, in order, END last."""
        chunks = [self._state_chunk(frame)]
        if self.server:
            transparent = self.background_on_client()
            layer = self.renderer.render(
                frame, visible=self.server, background=None if transparent else "scene"
            )
            self.render_seconds.append(layer.seconds)
            chunks.append(Chunk(ChunkType.VIDEO, 0, frame, self.video.encode(layer.rgb).data))
            if transparent:
                unit = self.mask.encode(to_luma(layer.mask))
                chunks.append(Chunk(ChunkType.MASK, 0, frame, unit.data))
        shadows = self.server if self.background_on_client() else ()
        for kind, assets in ((ChunkType.WEIGHTS, self.client), (ChunkType.SHADOW, shadows)):
            for a in assets:
                if a in self.host.codebooks:
                    chunks.append(self._weight_chunk(kind, a, frame))
        chunks.append(Chunk(ChunkType.END, 0, frame, b""))
        return chunks

    def _weight_chunk(self, kind: ChunkType, asset_id: str, frame: int) -> Chunk:
        cb = self.host.codebooks[asset_id]
        d = self.d.get(asset_id, cb.d)
        w = self.host.state.assets[asset_id].weights[frame]
        y = cb.latents(self.host.scene.assets[asset_id], w, d)[0]
        packet = self.weights[asset_id].encode(y, frame)
        return Chunk(kind, self.host.ids.index(asset_id), frame, packet.data)

    def _state_chunk(self, frame: int) -> Chunk:
        lights = [self.host.state.lights[light.id][frame] for light in self.host.scene.spec.lights]
        packet = self.state.encode(state_vector(self.host.state.camera[frame], lights), frame)
        return Chunk(ChunkType.STATE, 0, frame, packet.data)

    def close(self) -> None:
        self.renderer.close()
