"""One interface for every media stream of a session, in the manner of aiortc's
`codecs/base.py`: an `Encoder` turns one frame's value into one packet, a `Decoder` turns
the packet back (or raises CodecError for one it cannot take). The server's producer and
the client each keep a table of them by stream kind and loop over it; a new codec (H.264
for browsers) is one more pair.

| stream      | encoder takes                   | decoder gives                  |
|-------------|---------------------------------|--------------------------------|
| video       | the layer, (H, W, 3) uint8      | the decoded frame, same shape  |
| exact map   | where the video shows, (H, W) bool | the same map, exactly       |
| coded mask  | the server's coverage, (H, W) bool | the decoded luma, (H, W) uint8 (the paper's) |
| poses       | {stream id: latent}             | {stream id: dequantised latent} |
| state       | camera and lights as a vector   | the dequantised vector         |
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from revi.codec.errors import CodecError
from revi.codec.mask import MapState, decode_shown, encode_shown, mask_recipe, to_luma
from revi.codec.state import STATE_STEP
from revi.codec.video import AccessUnit, LowLatencyDecoder, LowLatencyEncoder, Recipe
from revi.codec.weights import FrameDecoder, FrameEncoder, WeightDecoder, WeightEncoder


class Encoder(ABC):
    @abstractmethod
    def encode(self, value, frame: int) -> bytes:
        """The packet of `frame`'s value."""


class Decoder(ABC):
    @abstractmethod
    def decode(self, payload: bytes, frame: int):
        """The value of `frame`'s packet; CodecError when it is not one."""


class VideoEncoder(Encoder):
    """A layer as low-latency video, one access unit a frame (`revi.codec.video`)."""

    def __init__(self, width: int, height: int, fps: int, recipe: Recipe):
        self.coder = LowLatencyEncoder(width, height, fps, recipe)

    @property
    def recipe(self) -> Recipe:
        return self.coder.recipe

    def encode(self, value: np.ndarray, frame: int) -> bytes:
        return self.coder.encode(value).data


class VideoDecoder(Decoder):
    def __init__(self, gray: bool = False, codec: str = "hevc"):
        self.coder = LowLatencyDecoder(gray=gray, codec=codec)

    def decode(self, payload: bytes, frame: int) -> np.ndarray:
        image = self.coder.decode(AccessUnit(payload, frame, False))
        if image is None:
            raise CodecError(f"frame {frame}: the access unit did not decode")
        return image


class ExactMapEncoder(Encoder):
    """Ours: the map of where the server's video shows, each packet predicted from the
    last (`revi.codec.mask`); a new encoder starts intra."""

    def __init__(self):
        self.state = MapState()

    def encode(self, value: np.ndarray, frame: int) -> bytes:
        return encode_shown(value, frame, self.state)


class ExactMapDecoder(Decoder):
    def __init__(self, shape: tuple[int, int]):
        self.shape = shape
        self.state = MapState()

    def decode(self, payload: bytes, frame: int) -> np.ndarray:
        packet_frame, shown = decode_shown(payload, self.shape, self.state)
        if packet_frame != frame:
            raise CodecError(f"packet of frame {packet_frame} in the chunk of frame {frame}")
        return shown


class CodedMaskEncoder(Encoder):
    """The paper's: the server's coverage as luma-only video at the mask's CRF."""

    def __init__(self, width: int, height: int, fps: int, recipe: Recipe, crf: int):
        self.coder = LowLatencyEncoder(width, height, fps, mask_recipe(recipe, crf))

    def encode(self, value: np.ndarray, frame: int) -> bytes:
        return self.coder.encode(to_luma(value)).data


class PoseEncoder(Encoder):
    """Every asset's latents of a frame in one packet (`revi.codec.weights`); steps:
    stream id -> its codebook's quantisation step."""

    def __init__(self, steps: dict[int, float]):
        self.coder = FrameEncoder(steps)

    def encode(self, value: dict[int, np.ndarray], frame: int) -> bytes:
        return self.coder.encode(value)


class PoseDecoder(Decoder):
    def __init__(self, steps: dict[int, float]):
        self.coder = FrameDecoder(steps)

    def decode(self, payload: bytes, frame: int) -> dict[int, np.ndarray]:
        return self.coder.decode(payload, frame)


class StateEncoder(Encoder):
    """The camera and lights (`revi.codec.state`) as a weight stream."""

    def __init__(self):
        self.coder = WeightEncoder(STATE_STEP)

    def encode(self, value: np.ndarray, frame: int) -> bytes:
        return self.coder.encode(value, frame).data


class StateDecoder(Decoder):
    def __init__(self):
        self.coder = WeightDecoder()

    def decode(self, payload: bytes, frame: int) -> np.ndarray:
        y, packet_frame = self.coder.decode(payload)
        if packet_frame != frame:
            raise CodecError(f"packet of frame {packet_frame} in the chunk of frame {frame}")
        return y
