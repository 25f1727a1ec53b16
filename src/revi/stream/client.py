"""The client's side of a session: the decision loop (revi.control.Controller: tracker,
AIMD, resource adapter, water-filling) on each manifest, and per frame: decode the
video, mask and weights, render the client set with its own renderer, compose, and time
the rendering.

`ClientPipeline` does the work on messages; `play` runs it over a WebSocket.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.errors import CodecError
from revi.codec.state import state_from_vector
from revi.codec.streams import (
    Decoder,
    ExactMapDecoder,
    PoseDecoder,
    StateDecoder,
    VideoDecoder,
)
from revi.codec.video import DECODER_OF
from revi.compaction.codebook import Codebook
from revi.control.controller import Controller
from revi.control.split import MODE_ORDER, AssetEstimate, fixed_k, set_time
from revi.render.view import SplitView, split_view
from revi.scene.scene import Scene
from revi.stream.link import LinkMeter
from revi.stream.manifest import Accepted, Bye, Manifest, Request, Welcome
from revi.stream.wire import MEDIA, POSES, Chunk, ChunkType, ProtocolError, ServerTimes


@dataclass
class PlayOptions:
    mode: str = "client-background"
    target_time: float | None = 0.5  # normalised client render time (Theta)
    target_kbps: float | None = None  # the dual scenario: a bitrate target instead
    realtime: bool = False
    tracker: str = "moving-average"
    dither: bool = False  # alternate between neighbouring splits to meet theta on average
    ceiling: bool = True  # theta never above the target (off: the paper's AIMD)
    deadline: bool = False  # hold the target per interval, not on average (Deadline)
    # Realtime: the kbps budget follows the link's measured throughput (`LinkMeter`),
    # capped by target_kbps if given; when the link narrows, work moves to the client.
    follow_link: bool = False
    full_cloud: bool = False  # the baseline: ask for a plain full-cloud stream
    pace: float | None = None  # realtime: frames per second (default: the scene's fps)
    codec: str = "hevc"  # the video codec asked for (revi.codec.video.VIDEO_CODECS)


@dataclass
class FrameRecord:
    frame: int
    interval: int
    bytes: dict[ChunkType, int]  # payload bytes per stream
    client_ms: float
    theta: float
    client: tuple[str, ...]
    late: bool = False  # not drawn: it came too late, or never (dropped)
    arrival_s: float | None = None  # real time only: its END's arrival on the due clock
    dropped: bool = False  # the server dropped it: it could not be made in time
    server_times: ServerTimes | None = None  # when the server made it (its END's)
    decode_ms: float = 0.0  # every stream of the frame decoded
    compose_ms: float = 0.0  # the client's layer composed with the video
    due_s: float | None = None  # real time: when it was due, on the due clock
    display_s: float | None = None  # real time: when it was on screen (drawn frames)
    latency_ms: float | None = None  # real time: display - due
    vmaf: float | None = None  # the composite against the full render (the evaluation's)


@dataclass
class IntervalRecord:
    interval: int
    theta: float
    client: tuple[str, ...]
    server: tuple[str, ...]
    predicted_c: float
    predicted_kbps: float
    full_cloud_kbps: float
    full_render_ms: float
    measured_c: float = 0.0
    measured_kbps: float = 0.0
    full_cloud_kbps_measured: float = 0.0  # filled in by the evaluation
    b_enc_offered: dict[str, float] = field(default_factory=dict)
    c_offered: dict[str, float] = field(default_factory=dict)  # the manifest's, every asset
    device_factor: float = 1.0  # the adapter's measured / predicted when it decided
    weights_kbps: float = 0.0  # the client set's pose packets, measured
    layer_crf: int | None = None  # the server layer's CRF (the server's composite search)
    rate_encodes: int = 0
    rate_ms: float = 0.0
    link_kbps: float = 0.0  # follow_link: the budget after this interval (0: unbounded)
    moved_at: int | None = None  # a move: the first frame on the split it moved to
    decided: bool = True  # decided at theta from its own manifest (False: the last split)


class ClientPipeline:
    def __init__(self, welcome: Welcome, scene: Scene, options: PlayOptions, renderer=None):
        """renderer: the client's render session of `scene` (opened here when None; open
        it before connecting, as `play` does, so the server never waits for it). A
        full-cloud client draws nothing live: it opens one only when first asked."""
        if (welcome.width, welcome.height) != scene.size or welcome.frames != scene.frames:
            raise ProtocolError(
                f"the local scene is {scene.size} x {scene.frames} frames, the server's "
                f"{(welcome.width, welcome.height)} x {welcome.frames}"
            )
        self.welcome, self.scene, self.options = welcome, scene, options
        self.ids = [a.id for a in welcome.assets]
        self.background = {a.id for a in welcome.assets if a.kind == "background"}
        self._renderer = renderer
        self._owns_renderer = False  # close only what it opened
        if renderer is None and not options.full_cloud:
            self._open_renderer()
        self.dynamic = [a.id for a in welcome.assets if a.dims]  # those with control weights
        self.codebooks: dict[str, Codebook] = {}
        self.decoders: dict[ChunkType, Decoder] = self._decoders()
        by_time = options.target_kbps is None and not options.follow_link
        ceiling = options.target_kbps if options.target_kbps is not None else math.inf
        self.link = LinkMeter(ceiling=ceiling, budget=ceiling) if options.follow_link else None
        # The exact depth map composes any client set; the coded mask (the paper's) only
        # the prefixes of the occlusion order.
        any_set = by_time and welcome.mask == "depth" and not options.dither
        deadline = by_time and options.deadline
        self.control = Controller(
            MODE_ORDER[options.mode],
            options.target_time if by_time else 1.0,
            budget="deadline" if deadline else "time" if by_time else "kbps",
            tracker=options.tracker,
            dither=options.dither and by_time and not deadline,
            sets="any" if any_set else "prefixes",
            ceiling=options.ceiling and not deadline,
        )
        self.manifest: Manifest | None = None
        self.request: Request | None = None
        self.active: Accepted | None = None  # the split the server confirmed
        self.view: SplitView | None = None  # what the active split looks like
        self.frames: list[FrameRecord] = []
        self.intervals: list[IntervalRecord] = []
        self.composites: list[np.ndarray] = []
        self.errors: list = []  # the server's non-fatal error messages, in order
        self.bye: Bye | None = None  # the server's last word: its CPU, its drops
        self._pending: list[Chunk] = []
        self._last: dict[ChunkType, object] = {}  # the video and map last received
        self.moved: int | None = None  # the interval of the last move asked for
        self._move_prediction = (0.0, 0.0)  # its client time and kbps, as priced

    def resume(self, welcome: Welcome) -> None:
        """The session goes on at `welcome.resumed_at` after a dropped connection: the
        frames in between were lost (recorded as late: the last frame stays on screen),
        and every stream restarts on fresh coders, as the server's do."""
        if welcome.session != self.welcome.session or welcome.resumed_at is None:
            raise ProtocolError("the server did not resume this session")
        first = welcome.resumed_at * self.welcome.interval
        w, h = self.welcome.width, self.welcome.height
        for frame in range(len(self.frames), min(first, self.welcome.frames)):
            shown = self.composites[-1] if self.composites else np.zeros((h, w, 3), np.uint8)
            self.composites.append(shown)
            interval = frame // self.welcome.interval
            self.frames.append(FrameRecord(frame, interval, {}, 0.0, self.control.theta, (), True))
        self.decoders = self._decoders()
        self._pending = []

    def _decoders(self) -> dict[ChunkType, Decoder]:
        """A decoder per media stream (the pose streams' once the models are in)."""
        shape = (self.welcome.height, self.welcome.width)
        coded = self.welcome.mask == "video"
        codec = DECODER_OF.get(self.welcome.video.codec)
        if codec is None:
            raise ProtocolError(f"the server streams {self.welcome.video.codec!r}: no decoder")
        table: dict[ChunkType, Decoder] = {
            ChunkType.STATE: StateDecoder(),
            ChunkType.VIDEO: VideoDecoder(codec=codec),
            ChunkType.MASK: (
                VideoDecoder(gray=True, codec=codec) if coded else ExactMapDecoder(shape)
            ),
        }
        return table | self._pose_decoders()

    def _pose_decoders(self) -> dict[ChunkType, Decoder]:
        """The pose streams' decoders, over the models received so far (none before)."""
        if not self.codebooks:
            return {}
        steps = {self.ids.index(a): cb.step for a, cb in self.codebooks.items()}
        return {kind: PoseDecoder(steps) for kind in POSES}

    # ---- offline part: decoders ----
    def add_model(self, chunk: Chunk) -> None:
        if not 0 <= chunk.stream < len(self.ids):
            raise ProtocolError(f"model for stream {chunk.stream}: no such asset")
        try:
            asset = self.ids[chunk.stream]
            dims = self.scene.assets[asset].layout.dims
            self.codebooks[asset] = Codebook.from_bytes(chunk.payload, dims)
        except ValueError as err:
            raise ProtocolError(f"model of {self.ids[chunk.stream]}: {err}") from None
        self.decoders |= self._pose_decoders()  # the video and map decoders stay

    # ---- per interval: the decision ----
    @staticmethod
    def _estimates(m: Manifest) -> list[AssetEstimate]:
        return [
            AssetEstimate(a.id, a.distance, a.c, a.b_vid, a.b_enc, a.kind == "background")
            for a in m.assets
        ]

    def on_manifest(self, m: Manifest) -> Request:
        offered = [a.id for a in m.assets]
        if len(set(offered)) != len(offered) or not set(offered) <= set(self.ids):
            raise ProtocolError("a manifest offers assets twice or assets not in the welcome")
        self.manifest = m
        estimates = self._estimates(m)
        if self.link is not None and not math.isfinite(self.link.budget):
            # No bound on the link yet: the full cloud, the least client time. A kbps
            # budget of the full cloud's would refuse it whenever the sets' marginal video
            # prices sum past the full cloud's kbps, as a full probe's did (the netns
            # runs kept the room on the client for two intervals, then dropped it).
            split = fixed_k(estimates, 0, self.control.order)
        else:
            split = self.control.decide(estimates, m.full_cloud_kbps, m.c_fixed)
        raw_c = set_time(estimates, split.client_ids, self.control.order, m.c_fixed)
        # A live server takes a manifest's split at the first interval start after it is
        # ready: one that comes once its interval has begun decides the next one.
        begun = self.active.interval + 1 if self.active is not None else 0
        self.intervals.append(
            IntervalRecord(
                max(m.interval, begun),
                self.control.theta,
                split.client_ids,
                split.server_ids,
                raw_c,
                split.predicted_kbps,
                m.full_cloud_kbps,
                m.full_render_ms,
                b_enc_offered={a.id: a.b_enc for a in m.assets if a.id in split.client_ids},
                c_offered={a.id: a.c for a in m.assets},
                device_factor=self.control.adapter.factor,
            )
        )
        self.request = Request(
            interval=m.interval,
            client=list(split.client_ids),
            server=list(split.server_ids),
            order=split.order,
            d={a.id: a.d for a in m.assets if a.id in split.client_ids and a.d},
        )
        return self.request

    def on_arrival(self, record: FrameRecord) -> Request | None:
        """Realtime, following the link, with a server that takes moves: a move when
        `record`'s arrival says the link cannot carry the stream now (`LinkMeter.frame`):
        the controller decides again at the lower budget, on the latest manifest, for
        the rest of the interval (one move an interval). Waiting for the interval's end
        made every frame of it late (the netns bandwidth cut: 8 of 8)."""
        times, active, m = record.server_times, self.active, self.manifest
        if self.link is None or not self.welcome.moves or times is None or m is None:
            return None
        if record.arrival_s is None or record.due_s is None or self.moved == active.interval:
            return None
        on_split = [
            f
            for f in self.frames
            if f.interval == record.interval and f.client == record.client and not f.dropped
        ]
        stream = kbps(sum(sum(f.bytes.values()) for f in on_split), len(on_split), self.welcome.fps)
        before = self.frames[-2] if len(self.frames) > 1 else None
        budget = self.link.frame(
            sum(record.bytes.values()),
            record.arrival_s - record.due_s - times.send_ms / 1000,
            before is not None and before.dropped and before.interval == record.interval,
            stream,
            self.options.pace or self.welcome.fps,
        )
        if budget is None:
            return None
        self.control.clamp(budget / m.full_cloud_kbps)
        split = self.control.decide(self._estimates(m), m.full_cloud_kbps, m.c_fixed)
        if set(split.client_ids) == set(active.client):
            return None
        self.moved = active.interval
        c = set_time(self._estimates(m), split.client_ids, self.control.order, m.c_fixed)
        self._move_prediction = (c, split.predicted_kbps)
        return Request(
            interval=active.interval,
            client=list(split.client_ids),
            server=list(split.server_ids),
            order=split.order,
            d={a.id: a.d for a in m.assets if a.id in split.client_ids and a.d},
            move=True,
        )

    def on_accepted(self, accepted: Accepted) -> None:
        """The server's word on the split; a kept split (a refused or late request) is
        what the frames follow, so the record follows it too. A move (`start` set)
        changes the split of the interval streaming now from that frame on."""
        self.active = accepted
        w = self.welcome
        self.view = split_view(
            self.ids,
            self.background,
            self.dynamic,
            accepted.client,
            accepted.server,
            w.mask == "video",
            w.static_shadows,
        )
        split = (tuple(accepted.client), tuple(accepted.server))
        if accepted.start is not None:
            rec = next((r for r in self.intervals if r.interval == accepted.interval), None)
            if rec is not None:
                rec.client, rec.server = split
                rec.moved_at = accepted.start
                rec.predicted_c, rec.predicted_kbps = self._move_prediction
            return
        rec = self.intervals[-1] if self.intervals else None
        if rec is None or rec.interval != accepted.interval:
            m = self.manifest  # None: a full-cloud stream, which has no manifests
            last = rec
            rec = IntervalRecord(
                accepted.interval,
                self.control.theta,
                (),
                (),
                0.0,
                0.0,
                m.full_cloud_kbps if m else 0.0,
                m.full_render_ms if m else 0.0,
                decided=False,  # no manifest of its own: the last decision's split
            )
            if last is not None and (last.client, last.server) == split:
                rec.client, rec.server = split
                rec.predicted_c, rec.predicted_kbps = last.predicted_c, last.predicted_kbps
            self.intervals.append(rec)
        rec.layer_crf, rec.rate_encodes, rec.rate_ms = (
            accepted.crf,
            accepted.rate_encodes,
            accepted.rate_ms,
        )
        if split != (rec.client, rec.server):
            rec.client, rec.server = split
            if self.manifest is None:  # the full cloud: nothing was predicted
                return
            rec.predicted_c = set_time(
                self._estimates(self.manifest),
                rec.client,
                self.control.order,
                self.manifest.c_fixed,
            )

    def on_interval_end(self, interval: int | None = None) -> None:
        """Feed interval `interval`'s measurements (default: the last one's) back to the
        controller. A live client may have decided the next interval already."""
        rec = self.intervals[-1]
        if interval is not None:
            rec = next((r for r in self.intervals if r.interval == interval), None)
            if rec is None:
                return
        frames = [f for f in self.frames if f.interval == rec.interval]
        if not frames:
            return
        n, fps = len(frames), self.welcome.fps
        rec.measured_kbps = kbps(sum(sum(f.bytes.values()) for f in frames), n, fps)
        if self.welcome.full_cloud:  # nothing to decide: the client draws nothing
            return
        # A moved interval's client time: its frames on the split it moved to, the one
        # the record names (the adapter learns from what that split cost).
        drawn = [f for f in frames if rec.moved_at is None or f.frame >= rec.moved_at] or frames
        rec.measured_c = float(np.mean([f.client_ms for f in drawn])) / rec.full_render_ms
        rec.weights_kbps = kbps(sum(f.bytes.get(ChunkType.WEIGHTS, 0) for f in frames), n, fps)
        if self.link is not None:
            timed = [f for f in frames if f.arrival_s is not None]
            budget = self.link.observe(
                [f.frame for f in timed],
                [sum(f.bytes.values()) for f in timed],
                [f.arrival_s for f in timed],
                self.options.pace or fps,
            )
            if not math.isfinite(budget):  # no bound yet: the full cloud, least client time
                return
            rec.link_kbps = budget
            measured = rec.measured_kbps / rec.full_cloud_kbps
            target = budget / rec.full_cloud_kbps
            self.control.observe(measured, target, rec.predicted_c, rec.measured_c)
            self.control.clamp(target)
            return
        if self.options.target_kbps is None:
            measured, target = rec.measured_c, self.options.target_time
        else:
            measured = rec.measured_kbps / rec.full_cloud_kbps
            target = self.options.target_kbps / rec.full_cloud_kbps
        self.control.observe(measured, target, rec.predicted_c, rec.measured_c, rec.decided)

    # ---- per frame ----
    def on_chunk(
        self, chunk: Chunk, late: bool = False, arrival_s: float | None = None
    ) -> FrameRecord | None:
        """Collect a frame's chunks; at its END, decode and (unless late) show it."""
        if chunk.type == ChunkType.END:
            chunks, self._pending = self._pending, []
            record = self._frame(chunk.frame, chunks, late)
            record.arrival_s = arrival_s
            record.server_times = ServerTimes.unpack(chunk.payload)
            return record
        if chunk.type not in MEDIA:
            raise ProtocolError(f"unexpected {chunk.type.name} chunk during frame {chunk.frame}")
        if self._pending and self._pending[0].frame != chunk.frame:
            raise ProtocolError(
                f"chunk of frame {chunk.frame} inside frame {self._pending[0].frame}"
            )
        self._pending.append(chunk)
        return None

    def _frame(self, frame: int, chunks: list[Chunk], late: bool) -> FrameRecord:
        if self.active is None or (self.manifest is None and not self.welcome.full_cloud):
            raise ProtocolError(f"frame {frame} before any manifest and split")
        if frame // self.welcome.interval != self.active.interval:
            raise ProtocolError(f"frame {frame} outside interval {self.active.interval}")
        self._fill_dropped(frame)
        sizes = {c.type: len(c.payload) for c in chunks}
        started = time.perf_counter()
        got = {c.type: self._decode(c) for c in chunks}
        decode_ms = 1000 * (time.perf_counter() - started)
        if ChunkType.STATE not in got:
            raise ProtocolError(f"frame {frame} has no state chunk")
        self._last |= {k: v for k, v in got.items() if k in (ChunkType.VIDEO, ChunkType.MASK)}
        poses = {}
        for kind in POSES:
            poses |= got.get(kind, {})
        client = tuple(self.active.client)
        ms = compose_ms = 0.0
        late = late and bool(self.composites)  # the first frame is always shown
        if late:  # skipped, never queued: the last frame stays on screen
            self.composites.append(self.composites[-1])
        else:
            started = time.perf_counter()
            out, ms = self._show(frame, got[ChunkType.STATE], poses)
            compose_ms = 1000 * (time.perf_counter() - started) - ms
            self.composites.append(out)
        record = FrameRecord(
            frame, self.active.interval, sizes, ms, self.control.theta, client, late
        )
        record.decode_ms, record.compose_ms = decode_ms, max(compose_ms, 0.0)
        self.frames.append(record)
        return record

    def on_bye(self, bye: Bye) -> None:
        """The session's end: the frames the server dropped at its very end filled in,
        and a decision for an interval that never came (a late manifest's) let go."""
        self.bye = bye
        self._fill_dropped(bye.frames)
        streamed = {f.interval for f in self.frames}
        self.intervals = [r for r in self.intervals if r.interval in streamed]

    def _fill_dropped(self, frame: int) -> None:
        """The frames the server dropped before `frame` (it could not make them in time):
        never received, recorded as late; the last frame stays on screen."""
        if not self.frames:
            return
        for missing in range(self.frames[-1].frame + 1, frame):
            self.composites.append(self.composites[-1])
            interval = missing // self.welcome.interval
            self.frames.append(
                FrameRecord(missing, interval, {}, 0.0, self.control.theta, (), True, dropped=True)
            )

    def _decode(self, chunk: Chunk):
        """A media chunk through its stream's decoder; the state as (camera, lights) and
        pose packets as control weights by asset."""
        what = chunk.type.name.lower()
        decoder = self.decoders.get(chunk.type)
        if decoder is None:
            raise ProtocolError(f"{what} chunk of frame {chunk.frame} before any model")
        try:
            value = decoder.decode(chunk.payload, chunk.frame)
            if chunk.type == ChunkType.STATE:
                return state_from_vector(value, len(self.welcome.lights))
        except CodecError as err:
            raise ProtocolError(f"{what}: {err}") from None
        if chunk.type in POSES:
            return {
                self.ids[i]: self.codebooks[self.ids[i]].weights(y)[0] for i, y in value.items()
            }
        return value

    def _show(self, frame: int, state, poses: dict) -> tuple[np.ndarray, float]:
        """The frame as the split's view composes it: the client's set drawn from the
        poses and view it received, over or under the server's last video."""
        camera, lights = state
        view = self.view
        video, shown_map = self._last.get(ChunkType.VIDEO), self._last.get(ChunkType.MASK)
        if view.server and video is None:
            raise ProtocolError(f"frame {frame}: the server set has no video")
        if view.masked and shown_map is None:
            raise ProtocolError(f"frame {frame}: the split needs the mask stream")
        if not view.client:
            return video.copy(), 0.0
        missing = [a for a in (*view.client, *view.posed) if a in self.dynamic and a not in poses]
        if missing:
            raise ProtocolError(f"frame {frame}: no poses for {missing}")
        layer = self.renderer.render(
            frame,
            **view.client_draw(),
            weights=poses,
            camera=camera,
            lights=dict(zip(self.welcome.lights, lights, strict=True)),
        )
        return view.compose(video, layer, shown_map), layer.seconds * 1000

    @property
    def renderer(self):
        """The client's render session, opened here at first use when it was given none.
        A full-cloud client (a plain video client) first needs one for the evaluation's
        reference: before that it holds no renderer, 150 MB and 1.5 s less (lavapipe)."""
        if self._renderer is None:
            self._open_renderer()
        return self._renderer

    def _open_renderer(self) -> None:
        from revi import render

        self._renderer, self._owns_renderer = render.open(self.scene), True

    def close(self) -> None:
        if self._owns_renderer:
            self._renderer.close()
            self._renderer, self._owns_renderer = None, False


def clock() -> float:
    """The real clock, used only under --realtime (virtual time never reads it)."""
    return time.perf_counter()
