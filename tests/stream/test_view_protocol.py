"""The split's view built from the protocol's messages alone: a client that knows only
the welcome, the models and the accepted split (no scene host, no server state) draws
and composes, pixel for pixel, the frames the server's measurement core scores when it
picks the layer's CRF."""

import numpy as np
import pytest

from revi.measure.split import composite_frames, host_view, render_client
from revi.render.view import draw_server
from revi.scene.scene import Scene
from revi.stream.client import ClientPipeline, PlayOptions
from revi.stream.manifest import Request
from revi.stream.session import StreamOptions
from revi.stream.wire import ChunkType

# (mode, mask method, how many of the mode's order the client takes)
SPLITS = [
    ("client-background", "depth", 2),  # the background and the farthest character
    ("client-foreground", "depth", 1),  # the nearest character
    ("client-background", "video", 2),  # the paper's coded mask
]


@pytest.mark.parametrize(("mode", "mask", "k"), SPLITS, ids=[f"{m}-{x}" for m, x, _ in SPLITS])
def test_a_client_from_the_messages_shows_what_the_server_scored(
    stream_host, stream_server, stream_scene, mode, mask, k
):
    server = stream_server(mode, StreamOptions(mask=mask), "v")
    # The client's own copy of the scene, loaded from its folder: no SceneHost.
    pipe = ClientPipeline(server.welcome(), Scene.load(stream_scene), PlayOptions(mode))
    try:
        for chunk in server.model_chunks():
            pipe.add_model(chunk)
        manifest = server.make_manifest(0)
        pipe.on_manifest(manifest)
        order = [a.id for a in sorted(manifest.assets, key=lambda a: a.distance)]
        if mode == "client-background":  # the farthest first
            order = order[::-1]
        client, rest = order[:k], order[k:]
        d = {a.id: a.d for a in manifest.assets if a.id in client and a.d}
        first = "farthest-first" if mode == "client-background" else "nearest-first"
        server.apply(Request(interval=0, client=client, server=rest, order=first, d=d))
        accepted = server.begin_interval(0)
        pipe.on_accepted(accepted)
        frames = [int(f) for f in stream_host.interval_frames(0)]
        for f in frames:
            for chunk in server.frame_chunks(f):
                pipe.on_chunk(chunk)

        # The view the client built from the welcome and the accepted message is the
        # server's, and both sides draw, and the map goes out.
        view = host_view(stream_host, client, rest, mask == "video", server.static_shadows)
        assert pipe.view == view
        assert view.client and view.server and view.masked
        sent = {t for rec in pipe.frames for t in rec.bytes}
        assert {ChunkType.VIDEO, ChunkType.MASK, ChunkType.STATE} <= sent

        # What the measurement core scores: the client's part as the client draws it,
        # the server's through its stream codecs at the accepted CRF.
        renderer = server.renderer
        layers = [render_client(renderer, f, view, stream_host, accepted.d) for f in frames]
        parts = [draw_server(renderer, f, view) for f in frames]
        frames_scored, _ = composite_frames(parts, layers, view, [], server.fps, server.recipe)
        scored, _ = frames_scored.shown(server.recipe.with_crf(accepted.crf))
        for f, (shown, want) in enumerate(zip(pipe.composites, scored, strict=True)):
            differ = np.any(shown != want, axis=2)
            assert not differ.any(), f"frame {f}: {int(differ.sum())} pixels differ"
    finally:
        server.close()
        pipe.close()
