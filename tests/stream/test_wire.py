import pytest

from revi.stream.wire import (
    HEADER,
    Chunk,
    ChunkType,
    ProtocolError,
    unpack,
)


def test_chunks_round_trip():
    chunk = Chunk(ChunkType.WEIGHTS, 3, 1234, b"\x00\x01payload")
    assert unpack(chunk.pack()) == chunk
    assert len(chunk.pack()) == HEADER.size + 9


@pytest.mark.parametrize(
    "mangle, message",
    [
        (lambda b: b[:10], "truncated chunk"),
        (lambda b: b[:-1], "truncated WEIGHTS chunk"),
        (lambda b: b + b"x", "truncated WEIGHTS chunk"),
        (lambda b: b"XX" + b[2:], "not a REVI chunk"),
        (lambda b: b[:2] + bytes([9]) + b[3:], "wire version 9"),
        (lambda b: b[:3] + bytes([99]) + b[4:], "unknown chunk type 99"),
    ],
)
def test_bad_chunks_are_clear_errors(mangle, message):
    data = Chunk(ChunkType.WEIGHTS, 1, 5, b"abcdef").pack()
    with pytest.raises(ProtocolError, match=message):
        unpack(mangle(data))
