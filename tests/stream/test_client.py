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


def test_a_frame_the_link_held_moves_the_rest_of_the_interval(stream_host, stream_server):
    """Following the link with a server that takes moves: a frame that waited 3 periods
    in the link asks, for the rest of the interval streaming now, for a split that fits
    the rate it came at; the server's move changes the interval's record from its first
    frame on, and its client time is measured on the frames of that split."""
    server = stream_server("client-background", StreamOptions(crf=30))
    welcome = server.welcome().model_copy(update={"moves": True})
    options = PlayOptions("client-background", realtime=True, follow_link=True)
    pipe = ClientPipeline(welcome, stream_host.scene, options)
    try:
        for chunk in server.model_chunks():
            pipe.add_model(chunk)
        _start(server, pipe)  # no bound on the link yet: the full cloud
        assert pipe.active.client == []
        period = 1 / welcome.fps
        for frame in (0, 1):
            for chunk in server.frame_chunks(frame):
                record = pipe.on_chunk(chunk)
            record.due_s = frame * period
            waited = 3 * period if frame == 1 else 0.0  # the link held frame 1
            record.arrival_s = record.due_s + record.server_times.send_ms / 1000 + waited
            move = pipe.on_arrival(record)
            assert (move is None) == (frame == 0)
        assert move.move and move.interval == 0 and move.client
        assert pipe.link.budget < pipe.manifest.full_cloud_kbps
        assert pipe.on_arrival(record) is None  # one move an interval
        server.apply(move)
        moved = server.begin_interval(0).model_copy(update={"start": 2})
        pipe.on_accepted(moved)
        for frame in (2, 3):
            for chunk in server.frame_chunks(frame):
                pipe.on_chunk(chunk)
        rec = pipe.intervals[0]
        assert rec.moved_at == 2 and rec.client == tuple(move.client)
        assert [f.client for f in pipe.frames] == [(), (), *[tuple(move.client)] * 2]
        pipe.on_interval_end(0)
        assert rec.measured_c > 0  # frames 2 and 3 drew; frames 0 and 1 did not
    finally:
        server.close()
        pipe.close()
