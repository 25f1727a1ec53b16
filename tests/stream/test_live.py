"""Live streaming's parts: the plain full cloud (the baseline), the pricer process that
prices beside the stream, and frames the server dropped."""

from __future__ import annotations

import pytest

from revi.experiments.stream_report import plot_timing
from revi.stream.client import ClientPipeline, PlayOptions
from revi.stream.negotiation import RequestedSplit
from revi.stream.pricer import Pricer, PricerError
from revi.stream.pricing import ProbeJob
from revi.stream.session import ServerSession, StreamOptions
from revi.stream.wire import ChunkType

from .conftest import play_served


def test_the_full_cloud_streams_everything_as_one_video(stream_scene, tmp_path):
    """`--full-cloud`: no manifest, no map, no weights; everything in the video at the
    session's visually-lossless CRF, which is what the evaluation's full cloud is."""
    summary = play_served(stream_scene, tmp_path / "fc", PlayOptions(full_cloud=True))
    assert summary.full_cloud and summary.frames == 16 and summary.k == (0, 0)
    assert set(summary.kbps_by_stream) == {"state", "video"}
    # The same renders through the same encoder: only the camera's state stream is extra.
    assert abs(summary.bitrate_saving) < 0.05, summary.bitrate_saving
    assert summary.vmaf >= 93 and summary.mean_client_ms == 0
    assert summary.server_cpu_s > summary.server_setup_cpu_s > 0
    assert plot_timing(tmp_path / "fc", "virtual time") is None


def test_the_pricer_prices_as_the_session_does_and_skips_what_is_cancelled(stream_host):
    """A probe run in the pricer process gives the session's own kbps (the same renders
    and encoder, another process); a cancelled job is skipped; every job's CPU counts
    to its owner; a job that fails says why."""
    session = ServerSession(stream_host, "p", "client-background", StreamOptions())
    pricer = Pricer(stream_host)
    try:
        job = session.probe_job(0)
        here = session.run(job)
        first = pricer.submit(job, "p")
        queued = pricer.submit(job, "p")
        queued.cancel()
        there = first.result(timeout=300)
        assert there.kbps_at_crf.keys() == here.kbps_at_crf.keys()
        for asset, kbps in here.kbps_at_crf.items():
            assert there.kbps_at_crf[asset] == pytest.approx(kbps, rel=0.02, abs=0.05), asset
        assert there.full_kbps == pytest.approx(here.full_kbps, rel=0.02)
        broken = ProbeJob((10_000,), job.recipe, job.prices, job.mode, 30, True)
        with pytest.raises(PricerError, match="Error"):
            pricer.submit(broken, "p").result(timeout=300)
        assert queued.cancelled() and pricer.cpu_s["p"] > 0
    finally:
        pricer.close()
        session.close()
    assert not pricer.process.is_alive()


def test_frames_the_server_dropped_are_late_and_keep_the_last_picture(stream_host):
    """A frame the server could not make in time never comes: the client records it as
    dropped (late) and shows the last frame again, here and at the clip's very end."""
    server = ServerSession(stream_host, "d", "client-background", StreamOptions(crf=30))
    pipe = ClientPipeline(server.welcome(), stream_host.scene, PlayOptions())
    try:
        for chunk in server.model_chunks():
            pipe.add_model(chunk)
        server.apply(pipe.on_manifest(server.make_manifest(0)))
        pipe.on_accepted(server.begin_interval(0))
        for frame in (0, 1, 4):
            for chunk in server.frame_chunks(frame):
                pipe.on_chunk(chunk)
        assert [f.frame for f in pipe.frames] == [0, 1, 2, 3, 4]
        assert [f.dropped for f in pipe.frames] == [False, False, True, True, False]
        assert pipe.composites[2] is pipe.composites[1] and pipe.composites[3] is pipe.composites[1]
        assert all(f.server_times is not None for f in pipe.frames if not f.dropped)
        assert pipe.frames[0].decode_ms > 0 and pipe.frames[1].bytes[ChunkType.VIDEO] > 0
    finally:
        server.close()
        pipe.close()


@pytest.mark.parametrize("share", ["inf", "0"])
def test_live_pricing_runs_beside_the_frames(calibration, tmp_path, share):
    """`--live-pricing`: the next intervals are priced in the pricer process while the
    frames go out; its CPU is counted in the session's, and the session plays whole
    whether or not each pricing lands in time (a late one is counted, not waited for).
    `--pricing-share`: with no bound every interval is priced; with a share of 0 only the
    first pricing starts (it costs something), and no later one."""
    from revi.scene.scenarios import write_scene
    from tests.conftest import STREAM_CLIP

    scene = tmp_path / "scene"
    write_scene(calibration.clip(STREAM_CLIP, 32, "live"), scene, glb=False)
    options = PlayOptions("client-background", 0.5, realtime=True)
    server = ("--rate", "scene", "--live-pricing", "--pricing-share", share)
    summary = play_served(scene, tmp_path / "live", options, *server)
    print(f"\nlive pricing at {calibration.fps} fps, share {share}: {summary.to_json()}")
    assert summary.frames == 32 and summary.intervals == 4 and summary.errors == ()
    assert summary.pricing_cpu_s > 0 and summary.server_cpu_s > summary.pricing_cpu_s
    assert 0 <= summary.prices_missed <= 3 and summary.latency_ms["p50"] > 0
    # Three intervals have a next one to price: each is priced, unpriced or still
    # waiting for the pricing before it (missed).
    if share == "inf":
        assert summary.unpriced == 0
    else:
        assert summary.unpriced >= 1 and summary.unpriced + summary.prices_missed <= 2


def test_a_live_stream_goes_on_in_its_encoders_while_its_split_stays(stream_server):
    """A live session keeps its video encoder across an interval that keeps the split and
    CRF (a keyframe every LIVE_GOP_INTERVALS intervals, not every interval); a new split
    starts a fresh one, from a keyframe. A virtual-time session starts each interval on
    a fresh one, as its CRF search scores it."""
    from revi.stream.session import LIVE_GOP_INTERVALS

    for realtime in (True, False):
        session = stream_server("client-background", StreamOptions(crf=30), realtime=realtime)
        try:
            interval = session.host.scene.spec.interval
            assert session.recipe.gop == interval * (LIVE_GOP_INTERVALS if realtime else 1)
            session.begin_interval(0)
            first = session.producer.encoders[ChunkType.VIDEO]
            session.begin_interval(1)
            assert (session.producer.encoders[ChunkType.VIDEO] is first) == realtime
            ids = session.host.ids
            session.adopt(RequestedSplit((ids[0],), tuple(ids[1:]), {}), 1)
            session.begin_interval(1)
            assert session.producer.encoders[ChunkType.VIDEO] is not first
        finally:
            session.close()
