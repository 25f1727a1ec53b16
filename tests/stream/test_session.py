import json

import numpy as np
import pytest

from revi.codec.mask import decode_shown
from revi.codec.quality import vmaf
from revi.codec.weights import FrameDecoder
from revi.stream.client import PlayOptions
from revi.stream.manifest import Request
from revi.stream.probe import PRICE_MEMORY
from revi.stream.session import RequestError, StreamOptions
from revi.stream.wire import ChunkType

from .conftest import run_in_process


@pytest.fixture()
def session(stream_server):
    s = stream_server("client-foreground", StreamOptions(crf=30))
    s.make_manifest(0)
    yield s
    s.close()


def _request(session, client, server=None, **kw):
    ids = [a.id for a in session.manifest.assets]
    server = [a for a in ids if a not in client] if server is None else server
    return Request(
        interval=kw.pop("interval", 0), client=client, server=server, order="nearest-first", **kw
    )


def test_manifest_describes_every_asset(session):
    m = session.manifest
    assert [a.order for a in sorted(m.assets, key=lambda a: a.distance)] == [0, 1, 2, 3]
    chars = [a for a in m.assets if a.kind == "character"]
    assert all(a.b_vid >= 0 and a.b_enc > 0 and a.c >= 0 and 1 <= a.d <= a.d_max for a in chars)
    assert sum(a.c for a in chars) > 0 and sum(a.b_vid for a in chars) > 0
    # Marginal prices: every asset on the client is the full render, timed in one chain.
    assert sum(a.c for a in m.assets) == pytest.approx(1.0)
    background = next(a for a in m.assets if a.kind == "background")
    assert (background.b_enc, background.d) == (0.0, 0)
    assert m.full_render_ms > 0 and m.full_cloud_kbps > 0
    assert (m.frame_start, m.frame_end, m.estimator) == (0, 8, "previous-interval (marginal)")


def test_a_manifest_averages_each_assets_share_with_the_probes_before(session):
    """The next manifest's c: each asset's share of the whole scene's time, between the
    last manifest's and its own probe's (one probe's are noisy); still the whole in sum."""
    first = {a.id: a.c for a in session.manifest.assets}
    session.make_manifest(1)
    probe = session.probe
    for a in session.manifest.assets:
        own = probe.c_ms[a.id] / probe.full_ms
        assert a.c == pytest.approx(PRICE_MEMORY * first[a.id] + (1 - PRICE_MEMORY) * own)
    assert sum(a.c for a in session.manifest.assets) == pytest.approx(1.0)
    assert session.manifest.full_render_ms == probe.full_ms


@pytest.mark.parametrize(
    "make, code",
    [
        (lambda s: _request(s, ["nobody"]), "unknown-asset"),
        (lambda s: _request(s, [s.host.ids[1]], server=[]), "bad-split"),
        (lambda s: _request(s, [s.host.ids[1], s.host.ids[1]]), "bad-split"),
        (lambda s: _request(s, [s.host.ids[1]], d={s.host.ids[1]: 10_000}), "bad-d"),
        (lambda s: _request(s, [], d={s.host.ids[1]: 2}), "bad-d"),
        (lambda s: _request(s, [s.host.ids[1]], interval=5), "wrong-interval"),
    ],
)
def test_bad_requests_are_refused_and_the_split_stays(session, make, code):
    before = (session.client, session.server)
    with pytest.raises(RequestError) as err:
        session.apply(make(session))
    assert err.value.code == code
    assert (session.client, session.server) == before
    assert session.begin_interval(0).kept


@pytest.mark.parametrize("mask", ["depth", "video"])
def test_frames_carry_what_the_split_needs(stream_server, mask):
    """Client-background: the server set's video and what it shows (the exact map, or the
    paper's coded mask), the client set's weights, the server set's poses (shadows)."""
    s = stream_server("client-background", StreamOptions(crf=30, mask=mask))
    try:
        assert s.welcome().mask == mask
        s.make_manifest(0)
        chars = [a for a in s.host.ids if a != "stage"]
        s.apply(
            Request(
                interval=0, client=["stage", chars[0]], server=chars[1:], order="farthest-first"
            )
        )
        s.begin_interval(0)
        chunks = s.frame_chunks(0)
    finally:
        s.close()
    types = [c.type for c in chunks]
    assert types[0] == ChunkType.STATE and types[-1] == ChunkType.END
    assert types.count(ChunkType.VIDEO) == 1
    assert types.count(ChunkType.MASK) == 1  # the exact map, or the coded mask
    assert _posed(s, chunks, ChunkType.WEIGHTS) == {chars[0]}  # one packet for the set
    assert _posed(s, chunks, ChunkType.SHADOW) == set(chars[1:])


def _posed(session, chunks, kind) -> set[str]:
    """The assets a frame's pose packet of `kind` carries, decoded as the client does."""
    host = session.host
    steps = {host.ids.index(a): cb.step for a, cb in host.codebooks.items()}
    (chunk,) = [c for c in chunks if c.type == kind]
    return {host.ids[i] for i in FrameDecoder(steps).decode(chunk.payload, chunk.frame)}


def test_client_foreground_sends_the_exact_map_and_the_server_poses(stream_server):
    """The server knows per pixel where the client's character is in front (it draws it
    as a holdout): the map marks only where a server asset hides it, so the silhouettes
    cost no bits. The server characters' poses go too: their shadows fall on the client's
    character."""
    s = stream_server("client-foreground", StreamOptions(crf=30))
    try:
        s.make_manifest(0)
        chars = [a for a in s.host.ids if a != "stage"]
        client, server = chars[:1], ["stage", *chars[1:]]
        s.apply(Request(interval=0, client=client, server=server, order="nearest-first"))
        s.begin_interval(0)
        chunks = s.frame_chunks(0)
        alone = s.renderer.render(0, visible=client, background=None)
    finally:
        s.close()
    assert _posed(s, chunks, ChunkType.SHADOW) == set(chars[1:])
    (packet,) = [c.payload for c in chunks if c.type == ChunkType.MASK]
    frame, hidden = decode_shown(packet, (54, 96))
    assert frame == 0 and alone.mask.any()
    assert not (hidden & ~alone.mask).any()  # only pixels the client's asset covers
    assert hidden.sum() < alone.mask.sum()  # the character is in view, not all hidden


@pytest.mark.parametrize("mode", ["client-foreground", "client-background"])
def test_in_process_session_composes_what_the_full_render_shows(stream_host, stream_server, mode):
    pipe = run_in_process(stream_server(mode, StreamOptions()), PlayOptions(mode, 0.5))
    frames = stream_host.scene.frames
    assert len(pipe.composites) == frames and not any(f.late for f in pipe.frames)
    reference = [pipe.renderer.render(f).rgb for f in range(frames)]
    score = vmaf(pipe.composites, reference, 30).mean
    # The server's CRF search aims at 96 on the composite the client shows (its layer drawn
    # from the decoded poses and STATE, tests/stream/test_view_protocol.py). Drawn from the
    # exact camera instead, the search saw 0.9-1.8 points more than was shown (94.78 under
    # GALLIUM_NOSSE=1). A composite a frame late scores 26.7, the server's video without
    # the client's layer 9.0.
    print(f"\n{mode}: composite VMAF {score:.2f}")
    assert score >= 95, score
    # Theta = 0.5 buys client assets (how many, per interval, rests on measured times)
    assert all(rec.measured_c > 0 for rec in pipe.intervals if rec.client)
    assert any(rec.client for rec in pipe.intervals)
    pipe.close()


def test_an_h264_session_composes_as_an_hevc_one(stream_host, stream_server):
    """The browser's codec through the same measurement core: x264 at the CRF its own
    search picks, the composite visually lossless."""
    server = stream_server("client-background", StreamOptions(), codec="h264")
    assert server.welcome().video.codec == "libx264"
    pipe = run_in_process(server, PlayOptions("client-background", 0.5, codec="h264"))
    frames = stream_host.scene.frames
    reference = [pipe.renderer.render(f).rgb for f in range(frames)]
    score = vmaf(pipe.composites, reference, 30).mean
    print(f"\nh264, client-background: composite VMAF {score:.2f}")
    assert len(pipe.composites) == frames and score >= 95, score
    assert any(rec.client for rec in pipe.intervals)
    pipe.close()


def test_the_client_follows_its_target(stream_server):
    """A tiny target keeps (almost) everything on the server; the client's theta rises
    only while its measured time is under the target."""
    server = stream_server("client-foreground", StreamOptions())
    pipe = run_in_process(server, PlayOptions(mode="client-foreground", target_time=0.01))
    assert all(rec.client == () for rec in pipe.intervals)
    assert np.all(np.array([f.client_ms for f in pipe.frames]) == 0)
    pipe.close()


def test_the_evaluation_reuses_the_full_renders_of_another_run(stream_server, tmp_path):
    """A second run of the same scene and frames scores against the renders the first
    left in the cache, without rendering them again, and gets the same summary."""
    from revi.stream.evaluate import RunSummary, evaluate

    server = stream_server("client-background", StreamOptions())
    pipe = run_in_process(server, PlayOptions(mode="client-background", target_time=0.5))
    first, reference = evaluate(pipe, 1.0, tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    assert RunSummary.from_json(json.loads(json.dumps(first.to_json()))) == first

    def no_render(*args, **kwargs):
        raise AssertionError("rendered the reference again")

    pipe.renderer.render = no_render
    second, again = evaluate(pipe, 1.0, tmp_path)
    assert second == first
    assert all((a == b).all() for a, b in zip(reference, again, strict=True))
    pipe.close()
