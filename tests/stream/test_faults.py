"""Faults a real client and a real server meet: a client killed mid-session leaves a
readable record, a client whose server vanishes exits with one clear line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

from .conftest import revi_command, start_server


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
    server, url = start_server(stream_scene, "--crf", "30")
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
    assert lines == ["revi: error: the server closed the session before its end"], err
