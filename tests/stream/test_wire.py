import numpy as np
import pytest

from revi.scene.transforms import look_at
from revi.stream.wire import (
    HEADER,
    Chunk,
    ChunkType,
    ProtocolError,
    state_from_vector,
    state_vector,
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


def test_state_vector_gives_back_camera_and_lights():
    camera = look_at(np.array([3.0, 1.6, -4.0]), np.array([0.0, 1.0, 0.0]))
    lights = [np.array([1.0, 5.0, 2.0, 3.5])]
    back, lights_back = state_from_vector(state_vector(camera, lights), 1)
    np.testing.assert_allclose(back, camera, atol=1e-12)
    np.testing.assert_allclose(lights_back[0], lights[0])
    with pytest.raises(ProtocolError, match="expected 11"):
        state_from_vector(np.zeros(7), 1)
    with pytest.raises(ProtocolError):
        state_from_vector(np.full(11, np.nan), 1)
