"""The mask streams: which pixels of the composite come from the server's video.

The paper's (client-background): the server's foreground coverage as luma-only HEVC, with
the same low-latency recipe as the colour. Ours (both modes): the exact map of the pixels
where a server asset is the nearest surface, range-coded by context. Their bits count in the
server's bitrate."""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from zlib import crc32

import numpy as np

from revi.codec import _bilevel
from revi.codec.errors import CodecError
from revi.codec.video import LowLatencyDecoder, LowLatencyEncoder, Recipe, kbps_per_interval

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
    units = LowLatencyEncoder(w, h, fps, mask_recipe(crf=crf)).encode_all(
        [to_luma(m) for m in masks]
    )
    decoded = LowLatencyDecoder(gray=True).decode_all(units)
    errors = [
        np.mean((d >= THRESHOLD) != np.asarray(m, bool))
        for d, m in zip(decoded, masks, strict=True)
    ]
    kbps = float(np.mean(kbps_per_interval(units, fps, len(masks))))
    return MaskStreamReport(kbps, float(np.mean(errors)), tuple(decoded))


# ---- the exact mask: which pixels the server's video shows, losslessly ---------------
#
# With the client's assets drawn into the server's depth as holdouts, the server knows per
# pixel whose surface is nearest. That bit plane goes out exact at every edge, each pixel
# range-coded from its causal neighbours and the previous frame's map around it
# (`revi.codec._bilevel`, in C: per pixel it is too slow in Python). Measured on the
# demo's maps (320x180, 30 fps, three client characters): 65 kbps, against 221 for the
# packed bits deflated (version 2) and 127 for CCITT G4; 0.5 ms a frame each way.
#
# A stream's packets depend on each other, as the video's do: the first of an encoder is
# intra (a fresh model, no previous map); each later one says the frame it predicts from,
# and a decoder that did not decode that frame refuses it. A packet also carries the CRC-32
# of its map, so corruption is a CodecError, and the decoder's state is unchanged by a
# packet it refused. A map with nothing set carries no body.
MAP_MAGIC = b"RM"
MAP_HEADER = struct.Struct("<2sBIHHBII")  # magic, version, frame, h, w, flags, ref, crc
MAP_VERSION = 3
MAP_SET = 1  # some pixel is set: the coded map follows
MAP_INTER = 2  # predicted from the map of frame `ref` (otherwise intra: ref is the frame)


def fresh_model() -> np.ndarray:
    """The coder's model before any frame: every context at one half."""
    return np.zeros(_bilevel.CONTEXTS, np.uint32)


@dataclass
class MapState:
    """What an end of a map stream carries from one packet to the next."""

    model: np.ndarray = field(default_factory=fresh_model)
    previous: bytes | None = None  # the last map, h*w bytes of 0/1
    frame: int | None = None  # its frame


def encode_shown(shown: np.ndarray, frame: int, state: MapState | None = None) -> bytes:
    """The boolean (H, W) exact map of a frame as one packet; with `state`, predicted
    from the map `state` last coded (and `state` advanced), else intra."""
    state = state if state is not None else MapState()
    h, w = shown.shape
    bits = np.ascontiguousarray(shown, bool)
    raw = bits.view(np.uint8).tobytes()
    inter = state.frame is not None
    flags = MAP_INTER if inter else 0
    body = b""
    if bits.any():
        flags |= MAP_SET
        body = _bilevel.encode(raw, state.model, state.previous, h, w)
    header = MAP_HEADER.pack(
        MAP_MAGIC, MAP_VERSION, frame, h, w, flags, state.frame if inter else frame, crc32(raw)
    )
    state.previous, state.frame = raw, frame
    return header + body


def decode_shown(
    packet: bytes, shape: tuple[int, int], state: MapState | None = None
) -> tuple[int, np.ndarray]:
    """(frame, the boolean map) of a packet; CodecError when it is not one of `shape`, or
    predicts from a map `state` did not decode last. `state` advances only on success."""
    state = state if state is not None else MapState()
    if len(packet) < MAP_HEADER.size:
        raise CodecError(f"mask packet truncated: {len(packet)} bytes")
    magic, version, frame, h, w, flags, ref, crc = MAP_HEADER.unpack_from(packet)
    if magic != MAP_MAGIC or version != MAP_VERSION:
        raise CodecError("not a REVI mask packet (bad magic or version)")
    if (h, w) != tuple(shape):
        raise CodecError(f"mask packet of {w}x{h}, the stream is {shape[1]}x{shape[0]}")
    body = memoryview(packet)[MAP_HEADER.size :]  # not copied: it may be megabytes
    if flags & ~(MAP_SET | MAP_INTER) or (not flags & MAP_SET and len(body)):
        raise CodecError(f"mask packet for frame {frame} is corrupt (bad flag or length)")
    inter = bool(flags & MAP_INTER)
    if inter and ref != state.frame:
        raise CodecError(
            f"mask packet for frame {frame} predicts from frame {ref}; "
            f"the last map decoded is {state.frame}"
        )
    model = state.model.copy() if inter else fresh_model()
    previous = state.previous if inter else None
    raw = _bilevel.decode(body, model, previous, h, w) if flags & MAP_SET else bytes(h * w)
    if crc32(raw) != crc:
        raise CodecError(f"mask packet for frame {frame} is corrupt (checksum)")
    state.model, state.previous, state.frame = model, raw, frame
    return frame, np.frombuffer(raw, np.uint8).reshape(h, w).astype(bool)
