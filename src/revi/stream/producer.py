"""The server's frame producer: per frame, the media chunks of the interval's split (the
state, the server set's video (and coded mask, the paper's way), the client set's weights,
and the poses of the server assets the client draws as holdouts and shadow casters),
rendered and encoded at the interval's CRF."""

from __future__ import annotations

from dataclasses import replace

from revi.codec.mask import encode_shown, mask_recipe, to_luma
from revi.codec.video import HevcEncoder, Recipe
from revi.codec.weights import FrameEncoder, WeightEncoder
from revi.measure.split import ClientView, latents, render_server
from revi.render.layer import RenderSession
from revi.scene.host import SceneHost
from revi.stream.wire import STATE_STEP, Chunk, ChunkType, state_vector


class FrameProducer:
    def __init__(self, host: SceneHost, renderer: RenderSession, recipe: Recipe, mask_crf: int):
        self.host, self.renderer, self.recipe = host, renderer, recipe
        w, h = renderer.size
        self.video = HevcEncoder(w, h, host.scene.fps, recipe)
        self.mask = HevcEncoder(w, h, host.scene.fps, mask_recipe(recipe, mask_crf))
        steps = {host.ids.index(a): cb.step for a, cb in host.codebooks.items()}
        # One pose packet per frame for the client set, one for the server assets whose
        # poses the client needs (holdouts, shadows).
        self.poses = {ChunkType.WEIGHTS: FrameEncoder(steps), ChunkType.SHADOW: FrameEncoder(steps)}
        self.state = WeightEncoder(STATE_STEP)
        self.render_seconds: list[float] = []
        self.view: ClientView | None = None
        self.d: dict[str, int] = {}

    def start_interval(self, view: ClientView, d: dict[str, int], crf: int) -> None:
        """The interval's split and the server layer's CRF: a new layer encoder when the
        CRF changes (the interval starts on a keyframe, whose headers the decoder takes
        as a clean restart)."""
        self.view, self.d = view, d
        if crf != self.video.recipe.crf:
            w, h = self.renderer.size
            self.video = HevcEncoder(w, h, self.host.scene.fps, replace(self.recipe, crf=crf))

    def chunks(self, frame: int) -> list[Chunk]:
        """Everything the client needs to show `frame`, in order, END last."""
        view = self.view
        chunks = [self._state_chunk(frame)]
        if view.server:
            part = render_server(self.renderer, frame, view)
            layer = part.layer
            self.render_seconds.append(layer.seconds)
            chunks.append(Chunk(ChunkType.VIDEO, 0, frame, self.video.encode(part.video).data))
            if part.sent is not None:
                chunks.append(Chunk(ChunkType.MASK, 0, frame, encode_shown(part.sent, frame)))
            elif view.masked:
                unit = self.mask.encode(to_luma(layer.mask))
                chunks.append(Chunk(ChunkType.MASK, 0, frame, unit.data))
        for kind, assets in ((ChunkType.WEIGHTS, view.client), (ChunkType.SHADOW, view.posed)):
            latents = self._latents(assets, frame)
            if latents:
                chunks.append(Chunk(kind, 0, frame, self.poses[kind].encode(latents)))
        chunks.append(Chunk(ChunkType.END, 0, frame, b""))
        return chunks

    def _latents(self, assets, frame: int) -> dict[int, object]:
        """Stream id -> latent at the client's d (the offered d for the others)."""
        return {
            self.host.ids.index(a): latents(self.host, a, frame, self.d.get(a))[0]
            for a in assets
            if a in self.host.codebooks
        }

    def _state_chunk(self, frame: int) -> Chunk:
        lights = [self.host.state.lights[light.id][frame] for light in self.host.scene.spec.lights]
        packet = self.state.encode(state_vector(self.host.state.camera[frame], lights), frame)
        return Chunk(ChunkType.STATE, 0, frame, packet.data)
