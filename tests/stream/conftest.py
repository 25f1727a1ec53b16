"""A small streaming scene on disk, and an in-process loop of server session and client
pipeline (the same code the network carries, minus the sockets)."""

from __future__ import annotations

from pathlib import Path

import pytest

from revi.compaction.codebook import fit_codebook
from revi.scene.host import SceneHost
from revi.scene.scenarios import ClipSpec, write_scene
from revi.stream.client import ClientPipeline, PlayOptions
from revi.stream.session import ServerSession, StreamOptions
from revi.stream.wire import unpack

# Three characters on the stage, an orbiting camera, 96x54 pixels, 16 frames in two
# intervals of 8: small, yet big enough that the characters are what the bits pay for.
STREAM_CLIP = ClipSpec(
    name="stream",
    scenario="tpv",
    background="stage",
    camera="orbit",
    characters=3,
    seconds=16 / 30,
    fps=30,
    width=96,
    height=54,
    seed=3,
    interval=8,
)


def write_stream_scene(folder: Path) -> Path:
    write_scene(STREAM_CLIP, folder, glb=False)
    return folder


@pytest.fixture(scope="session")
def stream_scene(tmp_path_factory) -> Path:
    return write_stream_scene(tmp_path_factory.mktemp("stream") / "scene")


@pytest.fixture(scope="session")
def stream_host(stream_scene) -> SceneHost:
    return SceneHost.load(stream_scene, fit_codebook)


def run_in_process(host: SceneHost, options: PlayOptions) -> ClientPipeline:
    """One whole session, every chunk through pack/unpack as on the wire."""
    server = ServerSession(host, "local", options.mode, StreamOptions())
    pipe = ClientPipeline(server.welcome(), host.scene, options)
    for chunk in server.model_chunks():
        pipe.add_model(unpack(chunk.pack()))
    for index, (start, end) in enumerate(host.intervals()):
        server.apply(pipe.on_manifest(server.make_manifest(index)))
        pipe.on_accepted(server.accepted(index))
        for frame in range(start, end):
            for chunk in server.frame_chunks(frame):
                pipe.on_chunk(unpack(chunk.pack()))
        pipe.on_interval_end()
    server.close()
    return pipe
