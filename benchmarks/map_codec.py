"""The exact map's bits and time: the range coder by context (`revi.codec.mask`, version 3)
against the map's packed bits deflated (what version 2 sent), on the maps a server sends.

Each clip (the demo scene, then `--suite N` clips of the medium suite drawn with a seeded
draw) is drawn at its own size for the frames of its first interval; the maps are the
server's (`revi.render.view.draw_server`) for three client-background splits (the
background and the farthest 1, 3 or 5 characters on the client) and one client-foreground
split (the nearest 2). Printed per clip and split: kbps of each coder at the clip's
rate, bits per pixel, the ratio, and the range coder's ms a frame each way (median).
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
import zlib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
from _timing import print_figures  # noqa: E402

from revi import render  # noqa: E402
from revi.codec.bitrate import kbps  # noqa: E402
from revi.codec.mask import MapState, decode_shown, encode_shown  # noqa: E402
from revi.control.split import MODE_ORDER, order_ids  # noqa: E402
from revi.experiments.demo import DEMO  # noqa: E402
from revi.render.view import draw_server, split_view  # noqa: E402
from revi.scene.host import SceneHost  # noqa: E402
from revi.scene.scenarios import make_scene, suite_clips  # noqa: E402

SPLITS = (("client-background", 1), ("client-background", 3), ("client-background", 5))
SPLITS += (("client-foreground", 2),)


def split_maps(host: SceneHost, session, frames, mode: str, k: int) -> list[np.ndarray] | None:
    """The maps the server sends for `frames` with the first `k` of the mode's order on
    the client (and the background, in client-background); None where the clip has no
    more than `k` characters (nothing left on the server: no map)."""
    background = host.background()
    order = order_ids(host.distances(frames), MODE_ORDER[mode])
    characters = [a for a in order if a not in background]
    if len(characters) <= k:
        return None
    ahead = tuple(sorted(background)) if mode == "client-background" else ()
    client = ahead + tuple(characters[:k])
    server = tuple(a for a in host.ids if a not in client)
    view = split_view(host.ids, background, {}, client, server, False, True)
    return [view.map_sent(draw_server(session, int(f), view)) for f in frames]


def coded(maps: list[np.ndarray], fps: int) -> dict:
    """Both coders on one stream of maps (the range coder's packets decoded and checked)."""
    deflated = sum(len(zlib.compress(np.packbits(m).tobytes(), 6)) for m in maps)
    sender, receiver = MapState(), MapState()
    enc_ms, dec_ms, size = [], [], 0
    for f, m in enumerate(maps):
        t0 = time.perf_counter()
        packet = encode_shown(m, f, sender)
        t1 = time.perf_counter()
        _, back = decode_shown(packet, m.shape, receiver)
        enc_ms.append(1000 * (t1 - t0))
        dec_ms.append(1000 * (time.perf_counter() - t1))
        assert np.array_equal(back, m), "the map did not round-trip"
        size += len(packet)
    pixels = maps[0].size * len(maps)
    return {
        "set_share": round(float(np.mean(maps)), 3),
        "deflate_kbps": round(kbps(deflated, len(maps), fps), 1),
        "range_kbps": round(kbps(size, len(maps), fps), 1),
        "deflate_bpp": round(8 * deflated / pixels, 4),
        "range_bpp": round(8 * size / pixels, 4),
        "deflate_over_range": round(deflated / size, 2),
        "encode_ms": round(statistics.median(enc_ms), 3),
        "decode_ms": round(statistics.median(dec_ms), 3),
    }


def clip_figures(scene, folder: Path) -> dict:
    host = SceneHost.load(scene.save(folder / scene.spec.name))
    frames = host.interval_frames(0)
    figures = {"size": f"{scene.spec.width}x{scene.spec.height}", "fps": scene.fps}
    with render.open(host.scene) as session:
        for mode, k in SPLITS:
            maps = split_maps(host, session, frames, mode, k)
            if maps is not None:
                figures[f"{mode} k={k}"] = coded(maps, scene.fps)
    return figures


if __name__ == "__main__":
    import tempfile

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--suite", type=int, default=2, help="medium-suite clips to add")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    clips = [DEMO.clip] + random.Random(args.seed).sample(suite_clips("medium"), args.suite)
    with tempfile.TemporaryDirectory() as tmp:
        figures = {clip.name: clip_figures(make_scene(clip), Path(tmp)) for clip in clips}
    print_figures(figures)
