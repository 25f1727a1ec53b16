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

import binascii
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


def _contexts(classes: int = 1) -> dict[str, list]:
    """Fresh adaptive probabilities: a zero flag and an exp-Golomb prefix per magnitude
    class (one class for the per-asset packets), a shared sign and suffix."""
    half = 1 << (PROB_BITS - 1)
    return {
        "zero": [half] * classes,
        "sign": [half],
        "prefix": [[half] * (MAX_PREFIX + 1) for _ in range(classes)],
        "suffix": [half] * (MAX_PREFIX + 1),
    }


def _encode_values(values: np.ndarray) -> bytes:
    enc = _Encoder()
    _put_values(enc, _contexts(), values)
    return enc.finish()


def _put_values(enc: _Encoder, ctx: dict, values: np.ndarray, classes=None) -> None:
    """values (int), each coded under its magnitude class (default: class 0)."""
    classes = classes if classes is not None else [0] * len(values)
    for v, k in zip(values.tolist(), classes, strict=True):
        enc.bit(ctx["zero"], k, int(v != 0))
        if v == 0:
            continue
        enc.bit(ctx["sign"], 0, int(v < 0))
        m = abs(v)  # >= 1: exp-Golomb of m, prefix in unary with a context per position
        n = m.bit_length() - 1
        if n > MAX_PREFIX:
            raise CodecError(f"value {v} too large for the weight stream (raise the step)")
        for b in range(n):
            enc.bit(ctx["prefix"][k], b, 1)
        if n < MAX_PREFIX:
            enc.bit(ctx["prefix"][k], n, 0)
        for b in range(n - 1, -1, -1):
            enc.bit(ctx["suffix"], n, (m >> b) & 1)


def _decode_values(payload: bytes, d: int) -> np.ndarray:
    return _get_values(_Decoder(payload), _contexts(), d)


def _get_values(dec: _Decoder, ctx: dict, d: int, classes=None) -> np.ndarray:
    classes = classes if classes is not None else [0] * d
    out = np.zeros(d, dtype=np.int64)
    for i, k in enumerate(classes):
        if not dec.bit(ctx["zero"], k):
            continue
        negative = dec.bit(ctx["sign"], 0)
        n = 0
        while n < MAX_PREFIX and dec.bit(ctx["prefix"][k], n):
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


def choose_step(Y: np.ndarray, bits: float = 10) -> float:
    """A per-asset step: the range of the latents (99.9th percentile) in 2^bits levels
    (bits need not be whole)."""
    spread = float(np.percentile(np.abs(Y), 99.9)) if Y.size else 1.0
    return max(spread, 1e-9) / 2.0 ** (bits - 1)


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


# ---- frame packets: every asset's latents of one frame in one packet ----------------
#
# A 2-byte header (tag, the stream's packet count mod 256; the chunk carries the frame),
# one range-coded payload for all entries, and a
# CRC-16: the per-asset packet's 22 bytes of header and CRC are paid once per frame, and
# the entry table (stream ids and d) costs one bit when it is the last frame's.
#
# The payload is coded with state both sides carry from packet to packet, as a video
# codec's CABAC contexts are: each latent of each stream keeps a running mean of its
# residuals' magnitude, and its residual is coded under that magnitude's class, so the
# leading latents (large motion) and the trailing ones (mostly zero) learn their own
# statistics. Each entry is predicted from its own previous frames by whichever of intra,
# delta (q - q[-1]) and linear (q - (2 q[-1] - q[-2])) is smallest; the steps are the
# codebooks' (both sides hold them). So a decoder must see every packet of its stream, in
# order, which the session's ordered transport gives; the packet count makes a lost or
# repeated packet a clear error instead of silently wrong poses.
FRAME_TAG = 0xA2  # a frame packet, version 2
FRAME_HEADER = struct.Struct("<BB")  # tag, packet count mod 256
FRAME_CRC = struct.Struct("<H")
LINEAR = 2
CLASSES = 12  # magnitude classes: bit length of the running |residual| (x4), capped
INTRA_CLASS = CLASSES - 1
SCALE_DECAY = 3  # the running mean forgets with weight 1/8 a frame


def _predicted(q: np.ndarray, history: list[np.ndarray]) -> tuple[int, np.ndarray]:
    """(mode, residual) of the smallest prediction of q from its own past."""
    options = [(INTRA, q)]
    if history and history[-1].shape == q.shape:
        options.append((DELTA, q - history[-1]))
        if len(history) > 1 and history[-2].shape == q.shape:
            options.append((LINEAR, q - (2 * history[-1] - history[-2])))
    return min(options, key=lambda o: int(np.abs(o[1]).sum()))


def _restored(mode: int, residual: np.ndarray, history: list[np.ndarray], what: str):
    if mode == INTRA:
        return residual
    need = 1 if mode == DELTA else 2
    if len(history) < need or any(h.shape != residual.shape for h in history[-need:]):
        raise CodecError(f"{what} is predicted from frames the decoder does not have")
    if mode == DELTA:
        return residual + history[-1]
    return residual + 2 * history[-1] - history[-2]


class _PoseModel:
    """What encoder and decoder both keep across packets: each stream's last two
    quantised vectors and per-latent residual scale, the adaptive contexts, the last
    entry table."""

    def __init__(self, steps: dict[int, float]):
        self.steps = {i: wire_step(st) for i, st in steps.items()}
        self.history: dict[int, list[np.ndarray]] = {}
        self.scale: dict[int, list[int]] = {}
        half = 1 << (PROB_BITS - 1)
        self.ctx = _contexts(CLASSES) | {"mode": [half] * 2, "table": [half]}
        self.table: list[tuple[int, int]] = []
        self.count = 0  # packets coded so far

    def classes(self, i: int, mode: int, d: int) -> list[int]:
        scale = self.scale.get(i)
        if mode == INTRA or scale is None or len(scale) != d:
            return [INTRA_CLASS] * d
        return [min(s.bit_length(), INTRA_CLASS) for s in scale]

    def update(self, i: int, mode: int, q: np.ndarray, residual: np.ndarray) -> None:
        self.history[i] = [*self.history.get(i, [])[-1:], q]
        scale = self.scale.get(i)
        if scale is None or len(scale) != q.size:
            scale = [0] * q.size
        if mode != INTRA:
            r = np.minimum(np.abs(residual), 1 << 16).tolist()
            scale = [s - (s >> SCALE_DECAY) + v for s, v in zip(scale, r, strict=True)]
        self.scale[i] = scale

    def forget_all_but(self, present) -> None:
        """An asset absent from a frame loses its past: its next entry is intra."""
        for gone in set(self.history) - set(present):
            del self.history[gone]
            self.scale.pop(gone, None)


def _put_table(enc: _Encoder, model: _PoseModel, table: list[tuple[int, int]]) -> None:
    same = table == model.table
    enc.bit(model.ctx["table"], 0, int(not same))
    if not same:  # the count, then (id, d) pairs: rare, so with fresh contexts
        _put_values(enc, _contexts(), np.array([len(table), *np.ravel(table)], np.int64))
    model.table = table


def _get_table(dec: _Decoder, model: _PoseModel) -> list[tuple[int, int]]:
    if dec.bit(model.ctx["table"], 0):
        ctx = _contexts()
        count = int(_get_values(dec, ctx, 1)[0])
        if not 0 <= count <= 255:
            raise CodecError(f"frame packet announces {count} entries")
        flat = _get_values(dec, ctx, 2 * count).tolist()
        table = list(zip(flat[::2], flat[1::2], strict=True))
        # Found by benchmarks/fuzz.py: a corrupt d reached np.zeros (a negative one
        # raised numpy's ValueError; a large one would have allocated it).
        bad = [(i, d) for i, d in table if not (0 <= i <= 255 and 0 <= d <= 255)]
        if bad:
            raise CodecError(f"frame packet table entry out of range: stream, d = {bad[0]}")
        model.table = table
    return model.table


class FrameEncoder:
    """Latent vectors of several assets, one packet per frame. steps: stream id -> the
    asset's quantisation step (its codebook's)."""

    def __init__(self, steps: dict[int, float]):
        if not all(0 <= i < 256 and st > 0 for i, st in steps.items()):
            raise CodecError("frame packets take stream ids 0..255 with positive steps")
        self.model = _PoseModel(steps)

    def encode(self, latents: dict[int, np.ndarray]) -> bytes:
        """The next frame's packet; an asset absent from `latents` loses its history (its
        next entry is intra)."""
        model, enc = self.model, _Encoder()
        model.forget_all_but(latents)
        quantised = {i: quantise(y, model.steps[i]) for i, y in sorted(latents.items())}
        if any(q.size > 255 for q in quantised.values()):
            raise CodecError("frame packets carry at most 255 latents an asset")
        _put_table(enc, model, [(i, q.size) for i, q in quantised.items()])
        for i, q in quantised.items():
            mode, residual = _predicted(q, model.history.get(i, []))
            enc.bit(model.ctx["mode"], 0, int(mode != INTRA))
            if mode != INTRA:
                enc.bit(model.ctx["mode"], 1, int(mode == LINEAR))
            _put_values(enc, model.ctx, residual, model.classes(i, mode, q.size))
            model.update(i, mode, q, residual)
        body = FRAME_HEADER.pack(FRAME_TAG, model.count & 0xFF) + enc.finish()
        model.count += 1
        return body + FRAME_CRC.pack(binascii.crc_hqx(body, 0))


class FrameDecoder:
    def __init__(self, steps: dict[int, float]):
        self.model = _PoseModel(steps)

    def decode(self, packet: bytes, frame: int) -> dict[int, np.ndarray]:
        """Stream id -> dequantised latent, from the next packet (`frame`, the chunk's,
        names it in errors)."""
        if len(packet) < FRAME_HEADER.size + FRAME_CRC.size:
            raise CodecError(f"frame packet truncated: {len(packet)} bytes")
        body, (crc,) = packet[: -FRAME_CRC.size], FRAME_CRC.unpack(packet[-FRAME_CRC.size :])
        tag, count = FRAME_HEADER.unpack_from(body)
        if tag != FRAME_TAG:
            raise CodecError("not a REVI frame packet (bad tag or version)")
        if binascii.crc_hqx(body, 0) != crc:
            raise CodecError(f"frame packet for frame {frame} is corrupt (CRC mismatch)")
        model, dec = self.model, _Decoder(body[FRAME_HEADER.size :])
        if count != model.count & 0xFF:
            raise CodecError(
                f"frame {frame}: packet {count} of the stream where {model.count & 0xFF} was "
                "due (one was lost or repeated; the stream's coder state cannot go on)"
            )
        model.count += 1
        table = _get_table(dec, model)
        unknown = sorted({i for i, _ in table} - set(model.steps))
        if unknown:
            raise CodecError(f"frame packet for streams without a codebook: {unknown}")
        model.forget_all_but([i for i, _ in table])
        out = {}
        for i, d in table:
            mode = INTRA
            if dec.bit(model.ctx["mode"], 0):
                mode = LINEAR if dec.bit(model.ctx["mode"], 1) else DELTA
            residual = _get_values(dec, model.ctx, d, model.classes(i, mode, d))
            history = model.history.get(i, [])
            q = _restored(mode, residual, history, f"stream {i}, frame {frame}")
            model.update(i, mode, q, residual)
            out[i] = q * model.steps[i]
        return out


FRAME_OVERHEAD = FRAME_HEADER.size + FRAME_CRC.size  # a frame packet's header and CRC


def frame_packets_kbps(latents: dict[int, np.ndarray], steps: dict[int, float], fps: int) -> float:
    """kbps of the frame packets that carry `latents` (stream id -> (F, d)) over F frames."""
    if not latents:
        return 0.0
    enc = FrameEncoder({i: steps[i] for i in latents})
    frames = len(next(iter(latents.values())))
    total = sum(len(enc.encode({i: Y[f] for i, Y in latents.items()})) for f in range(frames))
    return kbps(total, frames, fps)
