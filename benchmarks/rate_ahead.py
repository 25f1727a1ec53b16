"""How well a live CRF search predicts the interval it prices.

A live server searches the server layer's CRF for interval i+1 on a few frames of
interval i, coded from a keyframe, while interval i+1 streams on from P-frames (a
keyframe every 8 intervals). This scores one split at a few fixed CRFs on short
windows (as the search codes them) and on whole later intervals (as the stream codes
them), and prints each window's VMAF minus the intervals' mean: the search's bias, which
`revi.stream.session.AHEAD_MARGIN` covers.

The demo scene by default (`--scene DIR` for another); the split is the client-
background one the live demo streams most (the room and four characters on the client).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))

from _timing import scene_or_demo  # noqa: E402

from revi import render  # noqa: E402
from revi.codec.quality import vmaf  # noqa: E402
from revi.codec.video import VIDEO_CODECS, Recipe  # noqa: E402
from revi.measure.split import host_view  # noqa: E402
from revi.scene.host import SceneHost  # noqa: E402
from revi.stream.pricing import split_frames  # noqa: E402
from revi.stream.probe import LIVE_PROBE_FRAMES  # noqa: E402
from revi.stream.session import LIVE_GOP_INTERVALS  # noqa: E402

CLIENT = ("room", "eli", "ben", "dev", "gus")
CRFS = (30, 32, 34)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", type=Path, help="a scene folder (default: the demo's)")
    parser.add_argument("--client", nargs="+", default=list(CLIENT), help="the client's set")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        host = SceneHost.load(scene_or_demo(args.scene, Path(tmp)))
        table = bias_table(host, tuple(args.client))
    print("crf  window        vmaf   minus the intervals' mean")
    for crf, rows in table.items():
        later = np.mean([v for name, v in rows if name.startswith("interval")])
        for name, value in rows:
            print(f"{crf:>3}  {name:<12} {value:6.2f}   {value - later:+.2f}")
        bias = np.mean([v - later for name, v in rows if not name.startswith("interval")])
        print(f"{crf:>3}  the windows' mean bias: {bias:+.2f}")


def bias_table(host: SceneHost, client: tuple[str, ...]) -> dict[int, list[tuple[str, float]]]:
    """{crf: [(window, composite VMAF)]}: windows of `LIVE_PROBE_FRAMES` at a quarter
    of each interval but the last, then each later interval whole."""
    renderer = render.open(host.scene)
    server = tuple(a for a in host.ids if a not in client)
    view = host_view(host, client, server, False, True)
    interval = host.scene.spec.interval
    recipe = Recipe(VIDEO_CODECS["hevc"], "ultrafast", gop=interval * LIVE_GOP_INTERVALS)
    spans = host.intervals()
    windows = {}
    for start, stop in spans[:-1]:
        for at in (start, start + (stop - start) // 4):
            windows[f"{at}-{at + LIVE_PROBE_FRAMES - 1}"] = range(at, at + LIVE_PROBE_FRAMES)
    for start, stop in spans[1:3]:
        windows[f"interval {start}"] = range(start, stop)
    scored = {
        name: split_frames(renderer, host, view, list(frames), {}, recipe)
        for name, frames in windows.items()
    }
    table = {}
    for crf in CRFS:
        rows = []
        for name, frames in scored.items():
            shown, _ = frames.shown(recipe.with_crf(crf))
            rows.append((name, vmaf(shown, list(frames.reference), host.scene.fps).mean))
        table[crf] = rows
    return table


if __name__ == "__main__":
    main()
