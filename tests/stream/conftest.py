"""An in-process loop of server session and client pipeline (the same code the network
carries, minus the sockets); the streaming scene is tests/conftest.py's."""

from __future__ import annotations

import subprocess

import pytest

from revi.experiments import realtime
from revi.render.pool import RendererPool
from revi.stream.client import ClientPipeline, PlayOptions
from revi.stream.session import ServerSession, SetupMemo, StreamOptions
from revi.stream.wire import unpack
from tests.fixtures.calibrate import FRACTION, Calibration, calibrate


@pytest.fixture(scope="session")
def stream_server(stream_host):
    """In-process sessions of the streaming scene built as a server builds its sessions:
    from one renderer pool and one `SetupMemo`, so that a test's session sets up as a
    server's later sessions do (its encoders), not with seconds of renders (7-8 s each
    at 96x54: a test's own renderer, shadows check and first probe).
    `stream_server(mode, options, session_id="t", **kw)` -> ServerSession."""
    pool, memo = RendererPool(stream_host.scene), SetupMemo()

    def session(mode: str, options: StreamOptions, session_id: str = "t", **kw):
        return ServerSession(stream_host, session_id, mode, options, pool, memo=memo, **kw)

    yield session
    pool.close()


def run_in_process(server: ServerSession, options: PlayOptions) -> ClientPipeline:
    """One whole session of `server`, every chunk through pack/unpack as on the wire."""
    host = server.host
    pipe = ClientPipeline(server.welcome(), host.scene, options)
    for chunk in server.model_chunks():
        pipe.add_model(unpack(chunk.pack()))
    for index, (start, end) in enumerate(host.intervals()):
        server.apply(pipe.on_manifest(server.make_manifest(index)))
        pipe.on_accepted(server.begin_interval(index))
        for frame in range(start, end):
            for chunk in server.frame_chunks(frame):
                pipe.on_chunk(unpack(chunk.pack()))
        pipe.on_interval_end()
    server.close()
    return pipe


def start_server(scene_dir, *args: str) -> tuple[subprocess.Popen, str]:
    """`revi serve SCENE --port 0 ARGS` in a process, its log kept for the failure
    message: (the process, its session URL)."""
    return realtime.start_server(scene_dir, *args, stderr=subprocess.PIPE)


def play_served(scene_dir, out, options: PlayOptions, *server_args: str):
    """`revi serve SCENE ARGS` in a process, one `revi play` of it: its summary."""
    from revi.stream.play import play

    with realtime.serving(scene_dir, *server_args, stderr=subprocess.PIPE) as url:
        return play(url, scene_dir, out, options)


@pytest.fixture(scope="module")
def calibration(stream_host) -> Calibration:
    """This machine's frame rate for the module's realtime sessions, measured first."""
    measured = calibrate(stream_host)
    print(f"\ncalibration: {measured.show()}")
    if measured.fps > FRACTION * measured.sustained_fps:
        why = f"this machine sustains {measured.sustained_fps} fps now: under {1 / FRACTION:g}"
        pytest.skip(f"{why}, too slow to stream at {FRACTION:g} of it")
    return measured
