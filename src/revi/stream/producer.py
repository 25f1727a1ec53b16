"""The server's frame producer: per frame, the media chunks of the current split (the
state, the server set's video and mask, the client set's weights, the shadow casters'
poses), rendered and encoded."""

from __future__ import annotations

from revi.codec.mask import mask_recipe, to_luma
from revi.codec.video import HevcEncoder, Recipe
from revi.codec.weights import WeightEncoder
from revi.render.layer import RenderSession
from revi.scene.host import SceneHost
from revi.stream.negotiation import RequestedSplit
from revi.stream.wire import STATE_STEP, Chunk, ChunkType, state_vector


class FrameProducer:
    def __init__(self, host: SceneHost, renderer: RenderSession, recipe: Recipe, mask_crf: int):
        self.host, self.renderer = host, renderer
        w, h = renderer.size
        fps = host.scene.fps
        self.video = HevcEncoder(w, h, fps, recipe)
        self.mask = HevcEncoder(w, h, fps, mask_recipe(recipe, mask_crf))
        self.weights = {a: WeightEncoder(cb.step) for a, cb in host.codebooks.items()}
        self.state = WeightEncoder(STATE_STEP)
        self.render_seconds: list[float] = []

    def chunks(self, frame: int, split: RequestedSplit) -> list[Chunk]:
        """Everything the client needs to show `frame`, in order, END last."""
        chunks = [self._state_chunk(frame)]
        background_on_client = bool(self.host.background() & set(split.client))
        if split.server:
            layer = self.renderer.render(
                frame,
                visible=split.server,
                background=None if background_on_client else "scene",
            )
            self.render_seconds.append(layer.seconds)
            chunks.append(Chunk(ChunkType.VIDEO, 0, frame, self.video.encode(layer.rgb).data))
            if background_on_client:
                unit = self.mask.encode(to_luma(layer.mask))
                chunks.append(Chunk(ChunkType.MASK, 0, frame, unit.data))
        shadows = split.server if background_on_client else ()
        for kind, assets in ((ChunkType.WEIGHTS, split.client), (ChunkType.SHADOW, shadows)):
            for a in assets:
                if a in self.host.codebooks:
                    chunks.append(self._weight_chunk(kind, a, frame, split.d))
        chunks.append(Chunk(ChunkType.END, 0, frame, b""))
        return chunks

    def _weight_chunk(self, kind: ChunkType, asset_id: str, frame: int, d: dict) -> Chunk:
        cb = self.host.codebooks[asset_id]
        w = self.host.state.assets[asset_id].weights[frame]
        y = cb.latents(self.host.scene.assets[asset_id], w, d.get(asset_id, cb.d))[0]
        packet = self.weights[asset_id].encode(y, frame)
        return Chunk(kind, self.host.ids.index(asset_id), frame, packet.data)

    def _state_chunk(self, frame: int) -> Chunk:
        lights = [self.host.state.lights[light.id][frame] for light in self.host.scene.spec.lights]
        packet = self.state.encode(state_vector(self.host.state.camera[frame], lights), frame)
        return Chunk(ChunkType.STATE, 0, frame, packet.data)
