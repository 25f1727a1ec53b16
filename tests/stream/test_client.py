import numpy as np
import pytest

from revi.codec.weights import FrameEncoder
from revi.stream.client import ClientPipeline, PlayOptions
from revi.stream.session import StreamOptions
from revi.stream.wire import Chunk, ChunkType, ProtocolError


@pytest.fixture()
def pair(stream_host, stream_server):
    server = stream_server("client-foreground", StreamOptions(crf=30))
    # A target no split exceeds: the client takes every character, whatever times it measures.
    options = PlayOptions("client-foreground", target_time=10.0)
    pipe = ClientPipeline(server.welcome(), stream_host.scene, options)
    for chunk in server.model_chunks():
        pipe.add_model(chunk)
    yield server, pipe
    server.close()
    pipe.close()


def _start(server, pipe):
    server.apply(pipe.on_manifest(server.make_manifest(0)))
    pipe.on_accepted(server.begin_interval(0))


def test_frames_before_a_manifest_are_refused(pair):
    server, pipe = pair
    with pytest.raises(ProtocolError, match="before any manifest"):
        for chunk in server.frame_chunks(0):
            pipe.on_chunk(chunk)


def test_chunks_of_two_frames_do_not_mix(pair):
    server, pipe = pair
    _start(server, pipe)
    first = server.frame_chunks(0)
    pipe.on_chunk(first[0])
    with pytest.raises(ProtocolError, match="chunk of frame 1 inside frame 0"):
        pipe.on_chunk(server.frame_chunks(1)[0])


def test_corrupt_weights_and_unknown_streams_are_clear_errors(pair):
    server, pipe = pair
    _start(server, pipe)
    chunks = server.frame_chunks(0)
    weights = next(c for c in chunks if c.type == ChunkType.WEIGHTS)
    broken = Chunk(weights.type, weights.stream, 0, weights.payload[:-3])
    for c in chunks:
        pipe.on_chunk(broken if c is weights else c) if c.type != ChunkType.END else None
    with pytest.raises(ProtocolError, match="truncated|corrupt"):
        pipe.on_chunk(chunks[-1])
    stranger = FrameEncoder({99: 0.01}).encode({99: np.zeros(4)})  # a well-formed packet
    with pytest.raises(ProtocolError, match="without a codebook: \\[99\\]"):
        pipe.on_chunk(server.frame_chunks(1)[0])  # frame 1's state
        pipe.on_chunk(Chunk(ChunkType.WEIGHTS, 0, 1, stranger))
        pipe.on_chunk(Chunk(ChunkType.END, 0, 1, b""))


def test_a_model_that_is_not_one_is_refused(pair):
    _server, pipe = pair
    with pytest.raises(ProtocolError, match="not a codebook"):
        pipe.add_model(Chunk(ChunkType.MODEL, 1, 0, b"not an npz"))
    with pytest.raises(ProtocolError, match="no such asset"):
        pipe.add_model(Chunk(ChunkType.MODEL, 42, 0, b""))


def test_a_scene_of_another_size_is_refused(stream_host, stream_server):
    server = stream_server("client-foreground", StreamOptions(crf=30))
    welcome = server.welcome().model_copy(update={"width": 640})
    server.close()
    with pytest.raises(ProtocolError, match="local scene"):
        ClientPipeline(welcome, stream_host.scene, PlayOptions())


def test_a_frame_without_the_poses_it_draws_is_refused(pair):
    """A client never poses an asset from its own copy of the scene: a frame whose pose
    packet is missing is a clear error, not a silently exact render."""
    server, pipe = pair
    _start(server, pipe)
    assert pipe.view.client
    with pytest.raises(ProtocolError, match="no poses for"):
        for chunk in server.frame_chunks(0):
            if chunk.type != ChunkType.WEIGHTS:
                pipe.on_chunk(chunk)


def test_an_interval_with_no_manifest_keeps_the_last_prediction(pair):
    """A live server may start an interval with no manifest of its own (its pricing over
    its share): the split goes on, and so does what was predicted for it (the record
    had said 0 kbps, and the report drew it)."""
    server, pipe = pair
    _start(server, pipe)
    for chunk in server.frame_chunks(0):
        pipe.on_chunk(chunk)
    pipe.on_interval_end()
    pipe.on_accepted(server.begin_interval(1, server.kept_rate()))
    first, second = pipe.intervals
    assert second.interval == 1 and (second.client, second.server) == (first.client, first.server)
    assert second.predicted_kbps == first.predicted_kbps > 0
    assert second.predicted_c == first.predicted_c
