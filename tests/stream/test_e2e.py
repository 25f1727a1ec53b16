"""A real `revi serve` process and real clients on 127.0.0.1."""

from __future__ import annotations

import asyncio
import json

import aiohttp
import numpy as np
import pytest
from PIL import Image

from revi.experiments.stream_report import plot_timing
from revi.scene.scenarios import write_scene
from revi.stream.client import PlayOptions
from revi.stream.manifest import (
    Accepted,
    ErrorMessage,
    Hello,
    Manifest,
    Request,
    Welcome,
    parse_control,
)
from revi.stream.play import play, play_async
from revi.stream.wire import StreamError
from tests.conftest import STREAM_CLIP
from tests.fixtures.calibrate import SERVER_ARGS

from .conftest import play_served, start_server

TOKEN = "s3cret"


@pytest.fixture(scope="module")
def server(stream_scene):
    """`revi serve` on a free port, with a token and a short request timeout."""
    proc, url = start_server(stream_scene, "--token", TOKEN, "--request-timeout", "3")
    yield url
    proc.terminate()
    proc.wait(timeout=10)
    assert proc.returncode in (0, -15), proc.stderr.read()


def test_end_to_end_saves_bits_and_looks_like_the_full_render(server, stream_scene, tmp_path):
    out = tmp_path / "play"
    summary = play(server, stream_scene, out, PlayOptions("client-background", 0.5), token=TOKEN)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk == summary.to_json()
    assert on_disk["intervals"] == 2 and on_disk["frames"] == 16
    # The background on the client, the server's characters at their searched CRF and
    # the exact map: measured 78% here (42% before composing by depth).
    assert on_disk["bitrate_saving"] > 0.30
    assert on_disk["vmaf"] >= 95
    assert on_disk["errors"] == []
    lines = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    frames = [x for x in lines if x["kind"] == "frame"]
    intervals = [x for x in lines if x["kind"] == "interval"]
    assert len(frames) == 16 and len(intervals) == 2
    assert all(x["bytes"]["state"] > 0 for x in frames)
    assert all(x["measured_c"] > 0 and x["predicted_c"] > 0 for x in intervals)
    assert (out / "composite.mp4").stat().st_size > 0 and (out / "worst.png").exists()


def test_two_clients_at_once_get_their_own_sessions(server, stream_scene, tmp_path):
    async def both():
        return await asyncio.gather(
            play_async(
                server, stream_scene, tmp_path / "a", PlayOptions("client-foreground", 0.3), TOKEN
            ),
            play_async(
                server, stream_scene, tmp_path / "b", PlayOptions("client-background", 0.5), TOKEN
            ),
        )

    fg, bg = asyncio.run(both())
    assert (fg.mode, bg.mode) == ("client-foreground", "client-background")
    assert fg.vmaf >= 95 and bg.vmaf >= 95
    for run in (fg, bg):  # the exact map goes out whenever both sides draw something
        both_sides = any(0 < k < 4 for k in run.k)  # 4 assets: 3 characters, the stage
        assert ("mask" in run.kbps_by_stream) == both_sides, run.k
    assert fg.frames == bg.frames == 16


def test_a_wrong_token_is_refused(server, stream_scene, tmp_path):
    with pytest.raises(StreamError, match="401"):
        play(server, stream_scene, tmp_path / "x", PlayOptions(), token="wrong")
    with pytest.raises(StreamError, match="401"):
        play(server, stream_scene, tmp_path / "x", PlayOptions(), token=None)
    assert not (tmp_path / "x").exists()


async def _control(ws, kind):
    """The next control message of `kind`, skipping media."""
    while True:
        msg = await ws.receive(timeout=60)
        assert msg.type in (aiohttp.WSMsgType.TEXT, aiohttp.WSMsgType.BINARY), msg
        if msg.type == aiohttp.WSMsgType.TEXT:
            message = parse_control(msg.data)
            if isinstance(message, kind):
                return message


def test_a_bad_request_gets_an_error_and_the_session_goes_on(server):
    async def session():
        headers = {"Authorization": f"Bearer {TOKEN}"}
        async with (
            aiohttp.ClientSession() as http,
            http.ws_connect(server, headers=headers) as ws,
        ):
            await ws.send_str(Hello(mode="client-foreground").model_dump_json())
            welcome = await _control(ws, Welcome)
            m = await _control(ws, Manifest)
            ids = [a.id for a in m.assets]
            bad = Request(interval=0, client=["ghost"], server=ids, order="nearest-first")
            await ws.send_str(bad.model_dump_json())
            error = await _control(ws, ErrorMessage)
            kept = await _control(ws, Accepted)
            # The error, then the split the frames follow; leaving ends the session.
            return welcome, error, kept

    welcome, error, kept = asyncio.run(session())
    assert error.code == "unknown-asset" and "ghost" in error.message and not error.fatal
    assert kept.kept and kept.client == [] and len(kept.server) == len(welcome.assets)


def test_the_hello_picks_the_video_codec(server):
    """A browser asks for H.264 (WebCodecs in Chromium on Linux has no HEVC): the server
    streams its first choice with x264; a codec it does not know is a clear error."""

    async def welcome_for(codecs: list[str]):
        headers = {"Authorization": f"Bearer {TOKEN}"}
        hello = {"type": "hello", "version": 1, "mode": "client-background", "codecs": codecs}
        async with (
            aiohttp.ClientSession() as http,
            http.ws_connect(server, headers=headers) as ws,
        ):
            await ws.send_str(json.dumps(hello))
            return parse_control((await ws.receive()).data)

    assert asyncio.run(welcome_for(["h264", "hevc"])).video.codec == "libx264"
    assert asyncio.run(welcome_for(["hevc"])).video.codec == "libx265"
    refused = asyncio.run(welcome_for(["vp9"]))
    assert isinstance(refused, ErrorMessage) and "codecs" in refused.message, refused


def test_the_server_outlives_a_client_that_vanishes(server, stream_scene, tmp_path):
    async def vanish():
        headers = {"Authorization": f"Bearer {TOKEN}"}
        async with aiohttp.ClientSession() as http:
            ws = await http.ws_connect(server, headers=headers)
            await ws.send_str(Hello(mode="client-background").model_dump_json())
            await _control(ws, Manifest)
            await ws.close()  # gone mid-session, before its request

    asyncio.run(vanish())
    summary = play(
        server, stream_scene, tmp_path / "after", PlayOptions("client-foreground", 0.5), token=TOKEN
    )
    assert summary.frames == 16


def test_real_time_paces_and_counts_late_frames(calibration, tmp_path):
    """At the frame rate this machine was just measured to sustain (twice this one), the
    server paces the frames and the client counts late only what the playout clock
    says is late: at most the first frame after an interval's start (the server's pause,
    its probe)."""
    fps, scene = calibration.fps, tmp_path / "scene"
    write_scene(calibration.clip(STREAM_CLIP, 16, "realtime"), scene, glb=False)
    options = PlayOptions("client-background", 0.5, realtime=True)
    summary = play_served(scene, tmp_path / "rt", options, *SERVER_ARGS)
    lines = [json.loads(x) for x in (tmp_path / "rt" / "metrics.jsonl").read_text().splitlines()]
    frames = [x for x in lines if x["kind"] == "frame"]
    late = [sum(f["late"] for f in frames if f["interval"] == i) for i in (0, 1)]
    report = {"late_by_interval": late, **summary.to_json()}
    print(f"\nrealtime at {fps} fps: {json.dumps(report)}")
    assert summary.frames == 16 and summary.late_frames == sum(late)
    assert late[0] == 0 and late[1] <= 1, late
    arrivals = [f["arrival_s"] for f in frames]
    # Paced: interval 0 starts on the setup's probe, within a frame of the clock, so its
    # frames keep the clip's rate (unpaced, they came at the machine's, twice as fast).
    assert arrivals[7] - arrivals[0] >= 6 / fps, arrivals
    # Every frame timed end to end, on the due clock: the first one arrives when the
    # server sent it after its due time, and a frame is never shown before it was sent.
    first = frames[0]["server_times"]
    assert abs(arrivals[0] - first["send_ms"] / 1000) < 1e-6
    for f in frames:
        t = f["server_times"]
        assert t["render_start_ms"] <= t["render_end_ms"] <= t["encode_end_ms"] <= t["send_ms"]
        if not f["late"]:
            assert f["latency_ms"] >= t["send_ms"] and f["display_s"] >= f["arrival_s"]
    assert summary.latency_ms["p50"] <= summary.latency_ms["p95"] <= summary.latency_ms["p99"]
    assert summary.stall_max_ms >= 1000 / fps * 0.9 and summary.server_cpu_s > 0
    # The report draws each frame's due and display times, and no plot for virtual time.
    picture = plot_timing(tmp_path / "rt", "realtime")
    assert picture.stat().st_size > 10_000
    assert np.asarray(Image.open(picture)).std() > 10  # not a blank canvas
