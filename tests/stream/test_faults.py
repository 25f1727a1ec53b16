"""Faults a real client and a real server meet: a client killed mid-session leaves a
readable record, a client whose server vanishes exits with one clear line."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import time

import pytest

from revi.experiments.realtime import revi_command
from revi.stream.client import PlayOptions
from tests.fixtures.relay import Relay

from .conftest import start_server


def _play(url: str, scene_dir, out) -> subprocess.Popen:
    cmd = revi_command("play", url, "--scene", scene_dir, "--out", out, "--target-time", "0.5")
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _intervals(path) -> list[dict]:
    if not path.exists():
        return []
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    return [x for x in lines if x["kind"] == "interval"]


def _until_an_interval(client: subprocess.Popen, metrics, seconds: float = 120) -> None:
    start = time.perf_counter()
    while not _intervals(metrics):
        assert client.poll() is None, client.stderr.read()
        assert time.perf_counter() - start < seconds, "no interval was finished"
        time.sleep(0.02)


def test_a_killed_client_leaves_a_readable_record(stream_scene, tmp_path):
    server, url = start_server(stream_scene, "--crf", "30")
    try:
        client = _play(url, stream_scene, tmp_path / "play")
        metrics = tmp_path / "play" / "metrics.jsonl"
        _until_an_interval(client, metrics)
        os.kill(client.pid, signal.SIGKILL)
        client.wait(timeout=10)
    finally:
        server.terminate()
        server.wait(timeout=10)
    lines = [json.loads(x) for x in metrics.read_text().splitlines()]  # every line whole
    intervals = [x for x in lines if x["kind"] == "interval"]
    assert intervals and intervals[0]["interval"] == 0 and intervals[0]["measured_c"] > 0
    frames = [x for x in lines if x["kind"] == "frame" and x["interval"] == 0]
    assert frames and all(x["client_ms"] >= 0 for x in frames)
    assert not (tmp_path / "play" / "summary.json").exists()  # it never got to the end


def test_a_client_whose_server_vanishes_exits_with_one_clear_line(stream_scene, tmp_path):
    server, url = start_server(stream_scene, "--crf", "30", "--grace", "1")
    client = _play(url, stream_scene, tmp_path / "play")
    try:
        _until_an_interval(client, tmp_path / "play" / "metrics.jsonl")
        os.kill(server.pid, signal.SIGKILL)
        _, err = client.communicate(timeout=60)
    finally:
        server.kill()
        server.wait(timeout=10)
        client.kill()
    assert client.returncode not in (0, None)
    lines = [x for x in err.splitlines() if x.strip()]
    assert lines == [
        "revi: error: the connection dropped and the server could not be reached again within 1 s"
    ], err


async def _dropped_and_resumed(scene_dir, out, fault: str = "cut"):
    from aiohttp import web

    from revi.stream.play import play_async
    from revi.stream.server import Server, ServerConfig
    from revi.stream.session import StreamOptions

    server = Server(ServerConfig(scene_dir, options=StreamOptions(crf=30)))
    runner = server.runner()
    await runner.setup()
    site = web.TCPSite(runner, "127.0.0.1", 0)
    await site.start()
    relay = Relay(runner.addresses[0][1])
    port = await relay.start()
    try:
        play = asyncio.create_task(
            play_async(f"ws://127.0.0.1:{port}", scene_dir, out, PlayOptions("client-background"))
        )
        metrics = out / "metrics.jsonl"
        while not (metrics.exists() and '"interval"' in metrics.read_text()):
            await asyncio.sleep(0.05)
        getattr(relay, fault)()  # mid-session, after the first interval
        summary = await asyncio.wait_for(play, 300)
        return summary, dict(server.kept), server.admitted
    finally:
        relay.server.close()
        await runner.cleanup()
        server.worker.close()


@pytest.mark.parametrize("fault", ["cut", "freeze"])
def test_a_dropped_connection_resumes_at_the_next_interval(fault, tmp_path, caplog):
    """The connection fails mid-session, with a reset (`cut`) or silently (`freeze`:
    both ends notice by their heartbeats; before them, every resume within the grace
    was refused and the session ended at the 120 s silence timeout): the client
    connects again with its resume token and the server, which kept the session, goes
    on at the next interval; the frames in between are lost (late), every later one is
    shown."""
    from revi.scene.scenarios import write_scene
    from tests.conftest import STREAM_CLIP

    scene = tmp_path / "scene"
    write_scene(STREAM_CLIP.model_copy(update={"seconds": 24 / 30}), scene, glb=False)
    with caplog.at_level("INFO", logger="revi.stream.server"):
        summary, kept, admitted = asyncio.run(_dropped_and_resumed(scene, tmp_path / "play", fault))
    logged = [r.getMessage() for r in caplog.records]
    assert any("dropped" in x for x in logged) and any("resumed at interval" in x for x in logged)
    assert summary.frames == 24 and kept == {} and admitted == 0
    lines = [json.loads(x) for x in (tmp_path / "play" / "metrics.jsonl").read_text().splitlines()]
    frames = [x for x in lines if x["kind"] == "frame"]
    lost = [x["frame"] for x in frames if x["late"]]
    assert [x["frame"] for x in frames] == list(range(24))
    assert lost and max(lost) < 16  # the interval after the resume was shown
    assert summary.vmaf > 60  # the lost frames repeat the last one shown
