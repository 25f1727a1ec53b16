"""The server's frame producer: per frame, the media chunks of the interval's split,
drawn as its view says (`revi.render.view`) and encoded by a table of stream codecs
(`revi.codec.streams`), one per chunk type: the state (camera and lights), the server
set's video, its map (exact, or the paper's coded mask), the client set's weights, and
the poses of the server assets whose shadows the client casts."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from revi.codec.state import state_vector
from revi.codec.streams import (
    CodedMaskEncoder,
    Encoder,
    ExactMapEncoder,
    PoseEncoder,
    StateEncoder,
    VideoEncoder,
)
from revi.codec.video import Recipe
from revi.measure.split import latents
from revi.render.layer import RenderSession
from revi.render.view import SplitView, draw_server
from revi.scene.host import SceneHost
from revi.stream.wire import MEDIA, Chunk, ChunkType, ServerTimes


@dataclass(frozen=True)
class ProducedFrame:
    """A frame's media chunks and when they were made (`time.monotonic()`)."""

    frame: int
    media: list[Chunk]
    started: float
    drawn: float  # the server set drawn, its map and poses taken
    encoded: float

    def chunks(self, due: float, sent: float) -> list[Chunk]:
        """The frame's chunks in order, END last carrying the times after `due`, the
        frame's due time, and `sent`, when it goes out (both on the same clock)."""
        times = ServerTimes(
            *(1000 * (t - due) for t in (self.started, self.drawn, self.encoded, sent))
        )
        return [*self.media, Chunk(ChunkType.END, 0, self.frame, times.pack())]


class FrameProducer:
    def __init__(
        self,
        host: SceneHost,
        renderer: RenderSession,
        recipe: Recipe,
        mask_crf: int,
        coded_mask: bool = False,
    ):
        self.host, self.renderer, self.recipe = host, renderer, recipe
        self.mask_crf, self.coded_mask = mask_crf, coded_mask
        steps = {host.ids.index(a): cb.step for a, cb in host.codebooks.items()}
        # One pose packet per frame for the client set, one for the server assets whose
        # poses the client needs (shadows); both keep their coder state across intervals.
        self.encoders: dict[ChunkType, Encoder] = {
            ChunkType.STATE: StateEncoder(),
            ChunkType.WEIGHTS: PoseEncoder(steps),
            ChunkType.SHADOW: PoseEncoder(steps),
        }
        self.render_seconds: list[float] = []
        self.view: SplitView | None = None
        self.d: dict[str, int] = {}
        self.crf: int | None = None
        # A viewer's camera (camera-to-world), set by a realtime client: every frame from
        # then on is drawn from it and its state stamped with it; None: the clip's.
        self.camera: np.ndarray | None = None

    def start_interval(
        self, view: SplitView, d: dict[str, int], crf: int, go_on: bool = False
    ) -> None:
        """The interval's split and the server layer's CRF. The video (and coded mask)
        start on fresh encoders, from a keyframe, as the measurement core's encodes of
        the interval do (`revi.measure.rate.CompositeFrames.shown`), so the stream is the
        one whose composite the server scored; the decoder takes the keyframe's headers
        as a clean restart. `go_on`: a split and CRF the same as the last interval's go
        on in the same encoders, without a keyframe (a live stream's)."""
        if go_on and (view, crf) == (self.view, self.crf):
            self.d = d
            return
        self.view, self.d, self.crf = view, d, crf
        w, h = self.renderer.size
        fps = self.host.scene.fps
        self.encoders[ChunkType.VIDEO] = VideoEncoder(w, h, fps, self.recipe.with_crf(crf))
        self.encoders[ChunkType.MASK] = (
            CodedMaskEncoder(w, h, fps, self.recipe, self.mask_crf)
            if self.coded_mask
            else ExactMapEncoder()
        )

    def produce(self, frame: int) -> ProducedFrame:
        """Everything the client needs to show `frame`, with when it was made."""
        started = time.monotonic()
        values = self._values(frame)
        drawn = time.monotonic()
        media = [
            Chunk(kind, 0, frame, self.encoders[kind].encode(values[kind], frame))
            for kind in MEDIA
            if kind in values
        ]
        return ProducedFrame(frame, media, started, drawn, time.monotonic())

    def _values(self, frame: int) -> dict[ChunkType, object]:
        """What each stream carries at `frame` (a stream with nothing is absent)."""
        view, host = self.view, self.host
        lights = [host.state.lights[light.id][frame] for light in host.scene.spec.lights]
        camera = host.state.camera[frame] if self.camera is None else self.camera
        values: dict[ChunkType, object] = {ChunkType.STATE: state_vector(camera, lights)}
        if view.server:
            part = draw_server(self.renderer, frame, view, self.camera)
            self.render_seconds.append(part.layer.seconds)
            values[ChunkType.VIDEO] = part.video
            if view.masked:
                values[ChunkType.MASK] = view.map_sent(part)
        for kind, assets in ((ChunkType.WEIGHTS, view.client), (ChunkType.SHADOW, view.posed)):
            poses = self._latents(assets, frame)
            if poses:
                values[kind] = poses
        return values

    def _latents(self, assets, frame: int) -> dict[int, object]:
        """Stream id -> latent at the client's d (the offered d for the others)."""
        return {
            self.host.ids.index(a): latents(self.host, a, frame, self.d.get(a))[0]
            for a in assets
            if a in self.host.codebooks
        }

    @property
    def video_recipe(self) -> Recipe:
        """The video's recipe this interval (its codec resolved where it was "auto")."""
        return self.encoders[ChunkType.VIDEO].recipe
