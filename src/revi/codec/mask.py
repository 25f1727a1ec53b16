"""The mask streams: which pixels of the composite come from the server's video.

The paper's (client-background): the server's foreground coverage as luma-only HEVC, with
the same low-latency recipe as the colour. Ours (both modes): the exact map of the pixels
where a server asset is the nearest surface, packed and deflated. Their bits count in the
server's bitrate."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from revi.codec.bounded import inflate
from revi.codec.errors import CodecError
from revi.codec.video import HevcDecoder, HevcEncoder, Recipe, kbps_per_interval

MASK_CRF = 26  # chosen: kit masks decode with no flipped pixel at 160x90 (tests: < 1%)
THRESHOLD = 128


def mask_recipe(recipe: Recipe | None = None, crf: int = MASK_CRF) -> Recipe:
    """The colour stream's recipe, luma-only, at the mask's CRF."""
    return replace((recipe or Recipe()).with_crf(crf), pix_fmt="gray")


def to_luma(mask: np.ndarray) -> np.ndarray:
    return np.where(np.asarray(mask, bool), 255, 0).astype(np.uint8)


@dataclass(frozen=True)
class MaskStreamReport:
    kbps: float
    pixel_error: float  # fraction of pixels whose thresholded value flipped
    decoded: tuple[np.ndarray, ...]  # the 8-bit luma, for soft compositing


def mask_stream(
    masks: Sequence[np.ndarray], fps: int = 60, crf: int = MASK_CRF
) -> MaskStreamReport:
    """Encode boolean masks, decode them, and measure bits and pixel error."""
    h, w = masks[0].shape
    units = HevcEncoder(w, h, fps, mask_recipe(crf=crf)).encode_all([to_luma(m) for m in masks])
    decoded = HevcDecoder(gray=True).decode_all(units)
    errors = [
        np.mean((d >= THRESHOLD) != np.asarray(m, bool))
        for d, m in zip(decoded, masks, strict=True)
    ]
    kbps = float(np.mean(kbps_per_interval(units, fps, len(masks))))
    return MaskStreamReport(kbps, float(np.mean(errors)), tuple(decoded))


# ---- the exact mask: which pixels the server's video shows, losslessly ---------------
#
# With the client's assets drawn into the server's depth as holdouts, the server knows per
# pixel whose surface is nearest. That bit plane goes out packed and deflated: exact at
# every edge, and on the demo's room about a third of what the luma stream cost (measured:
# 329 kbps against 1,054 at 320x180). Corruption is a CodecError (zlib's own checksum).
# A map with nothing set (client-foreground's usual frame: nothing hides the client's
# assets) is its header and one byte.
DEPTH_MAGIC = b"RM"
DEPTH_HEADER = struct.Struct("<2sBIHHB")  # magic, version, frame, height, width, set
DEPTH_VERSION = 2


def encode_shown(shown: np.ndarray, frame: int) -> bytes:
    """The boolean (H, W) exact map of a frame as one packet."""
    h, w = shown.shape
    shown = np.asarray(shown, bool)
    if not shown.any():
        return DEPTH_HEADER.pack(DEPTH_MAGIC, DEPTH_VERSION, frame, h, w, 0)
    body = zlib.compress(np.packbits(shown).tobytes(), 6)
    return DEPTH_HEADER.pack(DEPTH_MAGIC, DEPTH_VERSION, frame, h, w, 1) + body


def decode_shown(packet: bytes, shape: tuple[int, int]) -> tuple[int, np.ndarray]:
    """(frame, the boolean map) of a packet; CodecError when it is not one of `shape`."""
    if len(packet) < DEPTH_HEADER.size:
        raise CodecError(f"mask packet truncated: {len(packet)} bytes")
    magic, version, frame, h, w, anything = DEPTH_HEADER.unpack_from(packet)
    if magic != DEPTH_MAGIC or version != DEPTH_VERSION:
        raise CodecError("not a REVI mask packet (bad magic or version)")
    if (h, w) != tuple(shape):
        raise CodecError(f"mask packet of {w}x{h}, the stream is {shape[1]}x{shape[0]}")
    if anything not in (0, 1) or (anything == 0 and len(packet) != DEPTH_HEADER.size):
        raise CodecError(f"mask packet for frame {frame} is corrupt (bad flag or length)")
    if not anything:
        return frame, np.zeros((h, w), bool)
    size = (h * w + 7) // 8  # its bits: what the frame allows, inflated no further
    body = inflate(packet[DEPTH_HEADER.size :], size, f"mask packet for frame {frame}")
    bits = np.frombuffer(body, np.uint8)
    if bits.size != (h * w + 7) // 8:
        raise CodecError(f"mask packet for frame {frame} has {bits.size} bytes of bits")
    return frame, np.unpackbits(bits)[: h * w].reshape(h, w).astype(bool)
