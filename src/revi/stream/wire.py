"""The binary half of the wire protocol: media chunks, one per WebSocket binary message.

Every chunk starts with a 16-byte header (big-endian):

    magic  b"RV"   2 bytes
    version        1 byte   (WIRE_VERSION)
    type           1 byte   (ChunkType)
    stream id      4 bytes  (the asset's index in the welcome message's asset list; 0 for
                            the video, mask and state streams)
    frame          4 bytes  (the frame index the payload belongs to)
    length         4 bytes  (payload bytes that follow)

Control messages (manifest, request, ...) travel as JSON text messages; see
`revi.stream.manifest` and docs/protocol.md.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum

MAGIC = b"RV"
WIRE_VERSION = 1
HEADER = struct.Struct(">2sBBIII")
MAX_PAYLOAD = 64 << 20  # a chunk never carries more than a 64 MiB payload
# A control message from the server is a few KB (a manifest: ~0.3 KB per asset); longer
# ones end the session before they are parsed (a fake server's 200k-asset manifest took
# the client 16 s and 902 MB).
MAX_CONTROL_TEXT = 1 << 20
# Both ends ping after HEARTBEAT s without data and drop a connection whose pong does
# not come within half of it: a link that dies without a FIN or RST is noticed within
# 1.5 HEARTBEAT, and the session resumes. At 4 s (a 2 s pong) a loaded 2-core machine
# dropped sound connections: a process busy rendering answered a ping too late.
HEARTBEAT = 10.0


class ProtocolError(Exception):
    """A message that does not follow the protocol (names what is wrong)."""


class StreamError(Exception):
    """A session that could not run: refused, a scene mismatch, a server error."""


class ChunkType(IntEnum):
    VIDEO = 1  # an HEVC access unit of the server set
    MASK = 2  # an HEVC (luma) access unit of the server set's coverage mask
    WEIGHTS = 3  # a control-weight packet of a client-rendered asset
    SHADOW = 4  # a control-weight packet of a server-rendered asset (its shadows only)
    STATE = 5  # camera-to-world (16 float32) then x, y, z, intensity per light (float32)
    END = 6  # the frame is complete; its payload: the server's times (`ServerTimes`)
    MODEL = 7  # an asset's weight decoder (npz, sent once after the welcome)


# The media streams, in the order a frame's chunks go out (END follows them).
MEDIA = (ChunkType.STATE, ChunkType.VIDEO, ChunkType.MASK, ChunkType.WEIGHTS, ChunkType.SHADOW)
POSES = (ChunkType.WEIGHTS, ChunkType.SHADOW)  # the pose packets' streams


@dataclass(frozen=True)
class ServerTimes:
    """When the server made a frame, in ms after the frame was due on the server's clock
    (its stream's start + frame / fps): the END chunk's payload, so the client measures
    each frame's lateness and latency instead of inferring them."""

    render_start_ms: float
    render_end_ms: float  # the server set drawn (and its map, its poses)
    encode_end_ms: float  # every stream encoded
    send_ms: float  # the frame's first chunk handed to the socket

    FORMAT = struct.Struct(">4f")

    def pack(self) -> bytes:
        return self.FORMAT.pack(
            self.render_start_ms, self.render_end_ms, self.encode_end_ms, self.send_ms
        )

    @classmethod
    def unpack(cls, payload: bytes) -> ServerTimes | None:
        """The times an END chunk carries (None: it carries none, an empty payload)."""
        if not payload:
            return None
        if len(payload) != cls.FORMAT.size:
            raise ProtocolError(
                f"END chunk of {len(payload)} bytes: the server's times take {cls.FORMAT.size}"
            )
        return cls(*cls.FORMAT.unpack(payload))


@dataclass(frozen=True)
class Chunk:
    type: ChunkType
    stream: int
    frame: int
    payload: bytes

    def pack(self) -> bytes:
        return (
            HEADER.pack(MAGIC, WIRE_VERSION, self.type, self.stream, self.frame, len(self.payload))
            + self.payload
        )


def unpack(message: bytes) -> Chunk:
    """One binary message to a chunk; ProtocolError when it is not a whole, valid chunk."""
    if len(message) < HEADER.size:
        raise ProtocolError(f"truncated chunk: {len(message)} bytes, header needs {HEADER.size}")
    magic, version, kind, stream, frame, length = HEADER.unpack_from(message)
    if magic != MAGIC:
        raise ProtocolError(f"not a REVI chunk (magic {magic!r})")
    if version != WIRE_VERSION:
        raise ProtocolError(f"wire version {version} is not supported (this is {WIRE_VERSION})")
    try:
        kind = ChunkType(kind)
    except ValueError:
        raise ProtocolError(f"unknown chunk type {kind}") from None
    if length > MAX_PAYLOAD or len(message) != HEADER.size + length:
        raise ProtocolError(
            f"truncated {kind.name} chunk for frame {frame}: header says {length} bytes, "
            f"{len(message) - HEADER.size} arrived"
        )
    return Chunk(kind, stream, frame, bytes(message[HEADER.size :]))
