"""What profiling one interval of a clip costs: today's shard (each asset drawn once per
frame with its depth, every split composed by depth, `revi.profile.measure.measure`)
against the profiler before it, which rendered every split directly (`measure_split`
per split of both orders, its CRF search from a fixed start, and each asset's alone
search by bisection). The direct one is the baseline of the ratio, in the same run. A
kit clip: the room and 5 characters at 320x180, one interval of 12 frames; medians of
`--repeats` runs. Then the same shard with 2 local workers on 2 intervals (shards per
minute). Prints JSON."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
from _timing import median_seconds, print_figures  # noqa: E402

from revi import render  # noqa: E402
from revi.codec.quality import VMAF_TARGET, clear_search_cache  # noqa: E402
from revi.compaction.codebook import default_cache, load_host  # noqa: E402
from revi.measure.layers import render_alone, render_frames  # noqa: E402
from revi.measure.rate import visually_lossless  # noqa: E402
from revi.measure.split import measure_split, weights_kbps  # noqa: E402
from revi.profile.measure import Shard, measure, prefix_views, profile_recipe  # noqa: E402
from revi.profile.run import profile  # noqa: E402
from revi.scene.host import SceneHost  # noqa: E402
from revi.scene.scenarios import ClipSpec, write_scene  # noqa: E402

CLIP = ClipSpec(
    name="bench",
    scenario="tpv",
    background="room",
    camera="orbit",
    characters=5,
    seconds=24 / 30,
    fps=30,
    width=320,
    height=180,
    seed=3,
    interval=12,
)


def direct_shard(host: SceneHost, session, interval: int) -> None:
    """The interval as the previous profiler measured it: every split rendered."""
    frames = host.interval_frames(interval)
    fps, recipe = host.scene.fps, profile_recipe(host)
    full = render_frames(session, frames)
    visually_lossless(full.rgb, fps, VMAF_TARGET, recipe)
    for view in prefix_views(host, frames).values():
        measure_split(session, frames, view, full.rgb, fps, recipe, host=host)
        weights_kbps(host, [*view.client, *view.posed], frames)
    for a in host.ids:
        visually_lossless(render_alone(session, a, frames).rgb, fps, VMAF_TARGET, recipe)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "bench"
        write_scene(CLIP, folder, glb=False)
        host = load_host(folder, default_cache())
        with render.open(host.scene) as session:
            shard = Shard(str(folder), "bench", 0)

            def composed() -> None:
                clear_search_cache()  # the encodes cached by content: each run pays them all
                measure(shard)

            def direct() -> None:
                clear_search_cache()
                direct_shard(host, session, 0)

            composed_s = median_seconds(composed, repeats=args.repeats)
            direct_s = median_seconds(direct, repeats=args.repeats)
        figures = {
            "assets": len(host.ids),
            "splits": len(prefix_views(host, np.asarray(host.interval_frames(0)))),
            "frames": len(host.interval_frames(0)),
            "direct_s_per_interval": direct_s,
            "composed_s_per_interval": composed_s,
            "speedup": direct_s / composed_s,
        }
        for workers in (1, 2):
            t0 = time.perf_counter()
            counts = profile(folder, Path(tmp) / f"w{workers}", workers=workers, progress=False)
            figures[f"workers_{workers}_shards_per_minute"] = counts["measured"] / (
                (time.perf_counter() - t0) / 60
            )
    print_figures(figures)


if __name__ == "__main__":
    main()
