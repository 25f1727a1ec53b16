"""One streaming session on the server, apart from the network: its setup (renderer, CRF
search, estimator, first probe, encoders), the manifest of each interval, the client's
request checked against it, and each frame's media chunks.

The scene itself (state, codebooks, hash) is a `revi.scene.host.SceneHost` that all
sessions share. The pure parts are `revi.stream.negotiation` (manifests, requests) and
the rendering and encoding of frames is `revi.stream.producer`.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from revi import render
from revi.codec.mask import MASK_CRF
from revi.codec.video import VIDEO_CODECS, Recipe
from revi.measure.rate import RateChoice, visually_lossless
from revi.measure.split import host_view, static_shadows_reach
from revi.render.pool import RendererPool
from revi.render.view import SplitView
from revi.scene.host import SceneHost
from revi.stream.manifest import (
    MASK_METHODS,
    Accepted,
    AssetInfo,
    Manifest,
    Request,
    VideoRepresentation,
    Welcome,
)
from revi.stream.negotiation import (
    Estimates,
    RequestedSplit,
    RequestError,
    build_manifest,
    validate_request,
)
from revi.stream.pricing import ProbeJob, RateJob, run_job
from revi.stream.probe import (
    LIVE_PROBE_FRAMES,
    PRICES,
    PROBE_FRAMES,
    Probe,
    probe,
    probe_frames,
    smoothed_times,
)
from revi.stream.producer import FrameProducer, ProducedFrame
from revi.stream.wire import Chunk, ChunkType

__all__ = ["RequestError", "ServerSession", "StreamOptions"]
SERVER_RATES = ("composite", "scene")


# A live stream's keyframes come every this many intervals (a virtual-time session's
# every interval, where each interval's CRF search scores it from one): a keyframe is
# about 3x a P-frame (4,010 against 1,200-1,500 bytes on the netns scene), and the netns
# bandwidth cut, made at an interval's start, met one: 3 s on its 1.3 KB/s link, six frame
# periods, so five frames late before any reaction could help. Game streamers send
# keyframes on demand only; a resumed session, a new split or a new CRF still starts
# from one.
LIVE_GOP_INTERVALS = 8
# VMAF points more a search aims for when it runs on an earlier interval's frames for a
# later one (a live stream's next interval). Three frames coded from a keyframe score a
# whole later interval, coded on from P-frames, high where it matters: at CRF 34 on the
# demo by +0.8 on average over eight windows (+2.3 on the clip's first frames, which price
# its second interval), at CRF 32 by +0.1, at CRF 30 by -0.6 (`benchmarks/rate_ahead.py`).
# The live stream had scored 91-95 on the CRF such a search chose for 96.
AHEAD_MARGIN = 1.0


@dataclass
class StreamOptions:
    target_vmaf: float = 95.0
    # The CRF searches see a few probe frames only, so they aim a little higher: the full
    # scene's (the full-cloud reference) and, each interval, the server layer's.
    vmaf_margin: float = 1.0
    crf: int | None = None  # a fixed CRF for everything; None: the searches
    rate: str = "composite"  # the layer's CRF: "composite" (searched) or "scene" (inherited)
    preset: str = "ultrafast"
    refresh: int = 1  # intervals per manifest
    mask: str = "depth"  # compose by depth from poses, or "video": the coded mask stream
    mask_crf: int = MASK_CRF
    estimator: str | None = None  # a `revi estimate train` file: its b_vid and c
    # Without an estimator, the probe's prices: "marginal" (along the mode's order, ours)
    # or "alone" (each asset alone on grey, the paper's).
    prices: str = "marginal"  # or "live": marginal, refreshed a few sets an interval
    # Realtime: price the next interval beside the frames, in the pricer process, so that
    # no interval starts with a pause, and take the client's moves. Off by default: the
    # "live" prices it implies would price virtual-time sessions too.
    live_pricing: bool = False
    # Priced beside the frames, the next manifest's pricing starts only while the
    # pricer's CPU for the session is at most this share of the frames' (the server's
    # CPU while it made them): a manifest comes as often as that allows, every interval
    # with long intervals, every second or third with the demo's 1.2 s ones (inf: every
    # interval, whatever it costs). Pricing every interval cost the demo's server 1.09x
    # the plain full cloud (frames 0.77x, pricing 0.32x). At 0.25, three pairs of
    # `benchmarks/live.py` gave 0.936-1.007x (median 0.974, frames 0.80-0.84x, pricing
    # 0.16-0.17x) and one more 1.041x; at 0.15, 0.89-0.99x (median 0.905, pricing 2.4-2.5 s
    # a session against 4.0-4.3), saving 78.0-87.3% (median 85.9%, against 80.4%) and
    # VMAF 97.0 (97.4): the frames' own cost moves 0.81-0.90x from run to run, and the
    # share must leave room for that.
    pricing_share: float = 0.15


class SetupMemo:
    """What every session of a server's scene measures alike at its setup (whether
    static shadows reach dynamic assets, the whole scene's visually-lossless CRF, the
    first interval's probe), measured once and shared; the `size` most recent kept.

    Without it each session measured the same first interval again on the one render
    thread (about 4 s at 96x54), and a client's welcome waited behind every setup queued
    ahead of it; a server's later sessions now set up in the time of their encoders."""

    def __init__(self, size: int = 16):
        self.size = size
        self._items: OrderedDict = OrderedDict()

    def get(self, key, compute):
        """The value for `key`: remembered, or `compute()`d now and remembered."""
        if key in self._items:
            self._items.move_to_end(key)
            return self._items[key]
        value = self._items[key] = compute()
        while len(self._items) > self.size:
            self._items.popitem(last=False)
        return value


class ServerSession:
    def __init__(
        self,
        host: SceneHost,
        session_id: str,
        mode: str,
        options: StreamOptions,
        renderers: RendererPool | None = None,
        full_cloud: bool = False,
        memo: SetupMemo | None = None,
        codec: str = "hevc",
        realtime: bool = False,
    ):
        """The session's setup: seconds of rendering and encoding (run it off the event
        loop: revi.stream.server does). `renderers`: a pool to borrow the renderer from
        (a server's), else the session opens its own. `full_cloud`: the plain full-cloud
        stream, the baseline (everything at the visually-lossless CRF; no probe, no
        manifests). `memo`: the server's `SetupMemo`, so that what every session of
        the scene measures alike at its setup is measured once. `codec`: the video's, as the
        hello chose it (`revi.codec.video.VIDEO_CODECS`). `realtime`: a live stream, whose
        keyframes come every `LIVE_GOP_INTERVALS` intervals, not every interval, and whose
        encoders go on across intervals that keep the split and CRF."""
        for name, value, allowed in (
            ("mask", options.mask, MASK_METHODS),
            ("rate", options.rate, SERVER_RATES),
            ("prices", options.prices, PRICES),
            ("codec", codec, tuple(VIDEO_CODECS)),
        ):  # before seconds of rendering
            if value not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
        self.codec, self.realtime = codec, realtime
        self.host, self.id, self.mode, self.options = host, session_id, mode, options
        self.full_cloud = full_cloud
        self.fps = host.scene.fps
        self._renderers = renderers
        self._memo = memo or SetupMemo()  # a server's, shared by its sessions; else its own
        self.renderer = renderers.acquire() if renderers else render.open(host.scene)
        try:
            self._set_up(host, mode, options)
        except BaseException:
            self.close()
            raise

    def _set_up(self, host: SceneHost, mode: str, options: StreamOptions) -> None:
        self.width, self.height = self.renderer.size
        # The full cloud draws no split: no shadows to check, no prices to probe.
        memo = self._memo
        self.static_shadows = not self.full_cloud and memo.get(
            ("shadows",), lambda: static_shadows_reach(host, self.renderer)
        )
        first = probe_frames(*host.intervals()[0])
        gop = host.scene.spec.interval * (LIVE_GOP_INTERVALS if self.realtime else 1)
        recipe = Recipe(VIDEO_CODECS[self.codec], options.preset, gop=gop)
        crf = options.crf
        if crf is None:  # visually lossless on the whole scene's first frames
            target = options.target_vmaf + options.vmaf_margin

            def search() -> int:
                full = probe(self.renderer, host, first, recipe, prices=None)
                return visually_lossless(full.full_frames, self.fps, target, recipe).crf

            crf = memo.get(("crf", tuple(first), recipe, target), search)
        self.recipe = recipe.with_crf(crf)
        self.estimator = None
        self._features: dict[str, np.ndarray] = {}
        self._shares: dict[str, float] = {}  # each asset's c over the whole, smoothed
        if options.estimator:
            from revi.estimate.models import Estimator

            self.estimator = Estimator.load(options.estimator)
        self.layer_crf = int(crf)  # the server layer's CRF, searched from here each interval
        self._probe: Probe | None = None
        if not self.full_cloud:
            job = self._probe_job(first)
            self._probe = memo.get(("probe", job), lambda: self.run(job))
        self.producer = self._producer()
        self.rate_log: list[RateChoice] = []
        # Until the first request: the server renders everything (full cloud).
        self.split = RequestedSplit((), tuple(host.ids), {})
        full_cloud = self.view_of(self.split)
        self.producer.start_interval(full_cloud, {}, self.layer_crf)
        self._requested = -1
        self.manifest: Manifest | None = None

    def restart_streams(self) -> None:
        """Fresh encoders for every stream (a resumed session: the client lost the
        frames the old ones predicted from), the split kept until the next request."""
        view, d = self.producer.view, self.producer.d
        self.producer = self._producer()
        self.producer.start_interval(view, d, self.layer_crf)

    def _producer(self) -> FrameProducer:
        coded = self.options.mask == "video"
        return FrameProducer(self.host, self.renderer, self.recipe, self.options.mask_crf, coded)

    def view_of(self, split: RequestedSplit) -> SplitView:
        """What `split` looks like on this session's scene and mask."""
        coded = self.options.mask == "video"
        return host_view(self.host, split.client, split.server, coded, self.static_shadows)

    @property
    def client(self) -> tuple[str, ...]:
        return self.split.client

    @property
    def server(self) -> tuple[str, ...]:
        return self.split.server

    @property
    def render_seconds(self) -> list[float]:
        return self.producer.render_seconds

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
            video=self.video(),
            full_cloud=self.full_cloud,
            mode=self.mode,
            mask=self.options.mask,
            static_shadows=self.static_shadows,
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
        """Each dynamic asset's codebook, for the client to decode its poses with; none
        for the plain full cloud, which sends no poses (726 KB on the test scene that its
        client never used)."""
        if self.full_cloud:
            return []
        return [
            Chunk(ChunkType.MODEL, self.host.ids.index(a), 0, cb.to_bytes())
            for a, cb in self.host.codebooks.items()
        ]

    def video(self) -> VideoRepresentation:
        """The session's recipe, as the welcome and every manifest state it."""
        return VideoRepresentation(
            codec=self.producer.video_recipe.codec,
            width=self.width,
            height=self.height,
            fps=self.fps,
            preset=self.recipe.preset,
            crf=int(self.recipe.crf),
            gop=self.recipe.gop,
            target_vmaf=self.options.target_vmaf,
        )

    def make_manifest(self, index: int, measured: Probe | None = None) -> Manifest:
        """The manifest of interval `index`, from the previous interval's probe: the one
        `measured` (a live server measures it beside the stream: `probe_job`), else
        measured here and now."""
        if index > 0:
            self._probe = measured or self.run(self.probe_job(index - 1))
        estimates = self._estimates(index, self._probe)
        self.manifest = build_manifest(
            self.id, index, self.host, estimates, self.video(), self.options.refresh
        )
        return self.manifest

    def probe_job(self, interval: int, limit: int = PROBE_FRAMES) -> ProbeJob:
        """The probe of interval `interval`'s first frames (at most `limit`), as a job:
        `PROBE_FRAMES` of them, or `LIVE_PROBE_FRAMES` for live prices with a book."""
        count = LIVE_PROBE_FRAMES if self._book() is not None else PROBE_FRAMES
        return self._probe_job(probe_frames(*self.host.intervals()[interval], min(count, limit)))

    def _book(self):
        """The last probe's book, for "live" prices (None: the next probe is a full one)."""
        live = self.options.prices == "live" and self.estimator is None
        return self._probe.book if live and self._probe is not None else None

    def _probe_job(self, frames: list[int]) -> ProbeJob:
        """The probe of `frames` as a job: the whole scene always, each asset's price
        unless an estimator predicts them."""
        prices = None if self.estimator is not None else self.options.prices
        return ProbeJob(
            tuple(frames),
            self.recipe,
            prices,
            self.mode,
            self.layer_crf,
            self.static_shadows,
            self._book(),
        )

    def run(self, job: ProbeJob | RateJob):
        """A job on the session's own renderer (the frames wait for it)."""
        return run_job(self.renderer, self.host, job)

    @property
    def probe(self) -> Probe:
        """The last probe: the prices of the manifest most recently made."""
        return self._probe

    def measure(self, frames: list[int]) -> Probe:
        """The probe of `frames`, measured here and now."""
        return self.run(self._probe_job(frames))

    def _estimates(self, index: int, p: Probe) -> Estimates:
        """The probe's prices, or the estimator's from the features of the frames before
        the interval (the paper's REVI w/ RF)."""
        if self.estimator is None:
            source = f"previous-interval ({self.options.prices})"
            c_ms = p.c_ms
            # Ours only: a live book keeps its own past, and the paper's prices alone
            # (`--paper`) stay the previous interval's, as its REVI w/o RF.
            if self.options.prices == "marginal":
                c_ms, self._shares = smoothed_times(p, self._shares)
            return Estimates(c_ms, p.kbps_at_crf, p.full_ms, p.full_kbps, source, p.fixed_ms)
        from revi.estimate.features import features_at, scene_features

        if not self._features:  # per-frame features of the whole clip, once per session
            self._features = {a: scene_features(self.host, a) for a in self.host.ids}
        start = self.host.intervals()[index][0]
        X = np.stack([features_at(self._features[a], start) for a in self.host.ids])
        pred = self.estimator.predict(X)
        return Estimates(
            dict(zip(self.host.ids, pred[:, 1], strict=True)),
            dict(zip(self.host.ids, pred[:, 0], strict=True)),
            p.full_ms,
            p.full_kbps,
            self.estimator.kind,
        )

    def apply(self, request: Request) -> None:
        """Take the client's split; RequestError (and the split unchanged) if it does not
        fit the current manifest."""
        self.adopt(self.check(request), request.interval)

    def check(self, request: Request) -> RequestedSplit:
        """The client's split if it fits the current manifest, else RequestError."""
        return validate_request(self.manifest, request)

    def adopt(self, split: RequestedSplit, interval: int) -> None:
        """A checked split, for interval `interval` on."""
        self.split, self._requested = split, interval

    def begin_interval(self, index: int, choice: RateChoice | None = None) -> Accepted:
        """Start interval `index` on the current split: the client's view of it, the
        server layer's CRF (`choice`, searched beside a live stream by `rate_job`; else
        searched here on the interval's own first frames so that the composite meets the
        target), and the message saying what the frames follow."""
        split = self.split
        view = self.view_of(split)
        if choice is None:
            frames = self.host.interval_frames(index)
            choice = self.layer_rate(view, probe_frames(int(frames[0]), int(frames[-1]) + 1))
        self.layer_crf = choice.crf
        self.rate_log.append(choice)
        self.producer.start_interval(view, split.d, choice.crf, go_on=self.realtime)
        return Accepted(
            interval=index,
            client=list(split.client),
            server=list(split.server),
            d=dict(split.d),
            kept=self._requested != index,
            crf=choice.crf,
            rate_encodes=choice.encodes,
            rate_ms=choice.ms,
        )

    def layer_rate(self, view: SplitView, frames: list[int]) -> RateChoice:
        """The server layer's CRF for `view`, searched on `frames` here and now."""
        job = self.rate_job(view, frames)
        return self.run(job) if isinstance(job, RateJob) else job

    def rate_job(
        self,
        view: SplitView,
        frames: list[int],
        d: dict[str, int] | None = None,
        reference: tuple[np.ndarray, ...] | None = None,
        ahead: bool = False,
    ) -> RateJob | RateChoice:
        """The search for the server layer's CRF on the composite, from the last one, as
        a job (`reference`: the whole scene's renders of `frames`, when there are some;
        `ahead`: `frames` are an earlier interval's, `AHEAD_MARGIN` more aimed for);
        or the choice itself where there is nothing to search (a fixed CRF, the "scene"
        rule, nothing on the server, or nothing on the client: the layer is then the
        full cloud): the full scene's."""
        fixed = self.options.crf is not None or self.options.rate == "scene"
        if fixed or not view.server or not view.client:
            return RateChoice(int(self.recipe.crf), 0.0, 0.0, 0, False)
        target = self.options.target_vmaf + self.options.vmaf_margin
        return RateJob(
            view,
            tuple(frames),
            dict(self.split.d if d is None else d),
            self.recipe,
            target,
            self.options.target_vmaf,
            self.layer_crf,
            reference,
            AHEAD_MARGIN if ahead else 0.0,
        )

    def kept_rate(self) -> RateChoice:
        """The last interval's CRF, for an interval whose search did not finish in time."""
        return RateChoice(self.layer_crf, 0.0, 0.0, 0, False)

    def produce(self, frame: int) -> ProducedFrame:
        return self.producer.produce(frame)

    def frame_chunks(self, frame: int) -> list[Chunk]:
        """`frame`'s chunks, END last, its times counted from when it began (virtual
        time: a frame is due when the last one has been shown)."""
        made = self.produce(frame)
        return made.chunks(due=made.started, sent=time.monotonic())

    def close(self) -> None:
        """Give the renderer back to the pool it came from, or close the session's own."""
        if self._renderers is not None:
            self._renderers.release(self.renderer)
        else:
            self.renderer.close()
