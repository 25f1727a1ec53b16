"""The control-weight bitstream: a latent vector Y (size d) per frame, as bytes and back.

Per frame: uniform quantisation with the asset's step, then either the values themselves
(intra) or their differences from the previous frame's (delta), whichever is smaller,
entropy-coded with an adaptive binary range coder (LZMA's, 11-bit probabilities) over an
exp-Golomb binarisation. Each packet is self-contained given the previous frame's values:
its header carries d, the step, the frame index and the mode, so d can change between
frames (a change forces intra), and a CRC32 makes corruption a clear error.

Decoding gives exactly the quantised values the encoder used.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.errors import CodecError

MAGIC = b"RW"
VERSION = 1
HEADER = struct.Struct("<2sBBHfII")  # magic, version, mode, d, step, frame, payload length
INTRA, DELTA = 0, 1
PROB_BITS, MOVE_BITS = 11, 5
TOP = 1 << 24
MAX_PREFIX = 24  # exp-Golomb prefix bits: values up to 2^24 quantisation steps


class _Encoder:
    def __init__(self) -> None:
        self.low, self.range, self.cache, self.cache_size = 0, 0xFFFFFFFF, 0, 1
        self.out = bytearray()

    def bit(self, probs: list[int], i: int, bit: int) -> None:
        bound = (self.range >> PROB_BITS) * probs[i]
        if bit == 0:
            self.range = bound
            probs[i] += ((1 << PROB_BITS) - probs[i]) >> MOVE_BITS
        else:
            self.low += bound
            self.range -= bound
            probs[i] -= probs[i] >> MOVE_BITS
        while self.range < TOP:
            self.range = (self.range << 8) & 0xFFFFFFFF
            self._shift_low()

    def _shift_low(self) -> None:
        if self.low < 0xFF000000 or self.low >= 1 << 32:
            carry = self.low >> 32
            temp = self.cache
            while True:
                self.out.append((temp + carry) & 0xFF)
                temp = 0xFF
                self.cache_size -= 1
                if self.cache_size == 0:
                    break
            self.cache = (self.low >> 24) & 0xFF
        self.cache_size += 1
        self.low = (self.low << 8) & 0xFFFFFFFF

    def finish(self) -> bytes:
        for _ in range(5):
            self._shift_low()
        return bytes(self.out[1:])  # the first byte is always the initial cache (0)


class _Decoder:
    def __init__(self, data: bytes) -> None:
        self.data, self.pos = b"\0" + data, 1
        self.range, self.code = 0xFFFFFFFF, 0
        for _ in range(4):
            self.code = (self.code << 8) | self._byte()

    def _byte(self) -> int:
        if self.pos >= len(self.data):
            raise CodecError("weight packet payload ends early")
        b = self.data[self.pos]
        self.pos += 1
        return b

    def bit(self, probs: list[int], i: int) -> int:
        bound = (self.range >> PROB_BITS) * probs[i]
        if self.code < bound:
            self.range = bound
            probs[i] += ((1 << PROB_BITS) - probs[i]) >> MOVE_BITS
            bit = 0
        else:
            self.code -= bound
            self.range -= bound
            probs[i] -= probs[i] >> MOVE_BITS
            bit = 1
        while self.range < TOP:
            self.range = (self.range << 8) & 0xFFFFFFFF
            self.code = ((self.code << 8) | self._byte()) & 0xFFFFFFFF
        return bit


def _contexts() -> dict[str, list[int]]:
    half = 1 << (PROB_BITS - 1)
    return {
        "zero": [half],
        "sign": [half],
        "prefix": [half] * (MAX_PREFIX + 1),
        "suffix": [half] * (MAX_PREFIX + 1),
    }


def _encode_values(values: np.ndarray) -> bytes:
    enc, ctx = _Encoder(), _contexts()
    for v in values.tolist():
        enc.bit(ctx["zero"], 0, int(v != 0))
        if v == 0:
            continue
        enc.bit(ctx["sign"], 0, int(v < 0))
        m = abs(v)  # >= 1: exp-Golomb of m, prefix in unary with a context per position
        n = m.bit_length() - 1
        if n > MAX_PREFIX:
            raise CodecError(f"value {v} too large for the weight stream (raise the step)")
        for k in range(n):
            enc.bit(ctx["prefix"], k, 1)
        if n < MAX_PREFIX:
            enc.bit(ctx["prefix"], n, 0)
        for k in range(n - 1, -1, -1):
            enc.bit(ctx["suffix"], n, (m >> k) & 1)
    return enc.finish()


def _decode_values(payload: bytes, d: int) -> np.ndarray:
    dec, ctx = _Decoder(payload), _contexts()
    out = np.zeros(d, dtype=np.int64)
    for i in range(d):
        if not dec.bit(ctx["zero"], 0):
            continue
        negative = dec.bit(ctx["sign"], 0)
        n = 0
        while n < MAX_PREFIX and dec.bit(ctx["prefix"], n):
            n += 1
        m = 1
        for _ in range(n):
            m = (m << 1) | dec.bit(ctx["suffix"], n)
        out[i] = -m if negative else m
    return out


@dataclass(frozen=True)
class WeightPacket:
    data: bytes
    frame: int
    d: int

    @property
    def size(self) -> int:
        return len(self.data)


def choose_step(Y: np.ndarray, bits: int = 10) -> float:
    """A per-asset step: the range of the latents (99.9th percentile) in 2^bits levels."""
    spread = float(np.percentile(np.abs(Y), 99.9)) if Y.size else 1.0
    return max(spread, 1e-9) / (1 << (bits - 1))


def wire_step(step: float) -> float:
    """The step as a packet's header stores it (float32), so both sides use the same."""
    return float(np.float32(step))


def quantise(Y: np.ndarray, step: float) -> np.ndarray:
    """Latents as integer multiples of `step`: what a packet carries."""
    return np.round(np.asarray(Y, dtype=np.float64) / step).astype(np.int64)


def round_trip(Y: np.ndarray, step: float) -> np.ndarray:
    """Y as the decoder gives it back: quantised at the header's step."""
    step = wire_step(step)
    return quantise(Y, step) * step


class WeightEncoder:
    def __init__(self, step: float):
        if not step > 0:
            raise CodecError(f"the quantisation step must be positive, got {step}")
        self.step = wire_step(step)
        self._previous: np.ndarray | None = None

    def encode(self, y: np.ndarray, frame: int) -> WeightPacket:
        q = quantise(y, self.step)
        prev = self._previous
        mode, values = INTRA, q
        if prev is not None and prev.shape == q.shape:
            delta = q - prev
            if np.abs(delta).sum() < np.abs(q).sum():  # temporal prediction where it helps
                mode, values = DELTA, delta
        payload = _encode_values(values)
        header = HEADER.pack(MAGIC, VERSION, mode, q.size, self.step, frame, len(payload))
        body = header + payload
        self._previous = q
        return WeightPacket(body + struct.pack("<I", zlib.crc32(body)), frame, int(q.size))


class WeightDecoder:
    def __init__(self) -> None:
        self._previous: np.ndarray | None = None

    def decode(self, packet: bytes) -> tuple[np.ndarray, int]:
        """(dequantised latent, frame index) of one packet."""
        if len(packet) < HEADER.size + 4:
            raise CodecError(f"weight packet truncated: {len(packet)} bytes")
        body, crc = packet[:-4], struct.unpack("<I", packet[-4:])[0]
        magic, version, mode, d, step, frame, length = HEADER.unpack_from(body)
        if magic != MAGIC or version != VERSION:
            raise CodecError("not a REVI weight packet (bad magic or version)")
        if len(body) != HEADER.size + length:
            raise CodecError(
                f"weight packet truncated: payload {len(body) - HEADER.size} of {length}"
            )
        if zlib.crc32(body) != crc:
            raise CodecError(f"weight packet for frame {frame} is corrupt (CRC mismatch)")
        values = _decode_values(body[HEADER.size :], d)
        if mode == DELTA:
            if self._previous is None or self._previous.size != d:
                raise CodecError(f"frame {frame} is a delta but the previous frame is missing")
            values = values + self._previous
        self._previous = values
        return values * step, frame


def packets_kbps(packets: Sequence[WeightPacket], fps: int) -> float:
    return kbps(sum(p.size for p in packets), len(packets), fps)
