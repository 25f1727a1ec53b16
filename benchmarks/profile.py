"""Profiling throughput (shards per minute) with 1 and 2 local workers, on a small kit
clip (3 characters on the stage, 96x54, one interval of 16 frames: 11 shards). The
1-worker run is the baseline of the ratio. Prints JSON."""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from _timing import print_figures  # noqa: E402

from revi.profile.run import profile  # noqa: E402
from revi.scene.scenarios import ClipSpec, write_scene  # noqa: E402

CLIP = ClipSpec(
    name="bench",
    scenario="tpv",
    background="stage",
    camera="orbit",
    characters=3,
    seconds=16 / 30,
    fps=30,
    width=96,
    height=54,
    seed=3,
    interval=16,
)


def main() -> None:
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "clip"
        write_scene(CLIP, scene, glb=False)
        for workers in (1, 2):
            t0 = time.perf_counter()
            counts = profile(scene, Path(tmp) / f"w{workers}", workers=workers, progress=False)
            minutes = (time.perf_counter() - t0) / 60
            figures[f"workers_{workers}_shards_per_minute"] = counts["measured"] / minutes
        figures["shards"] = counts["shards"]
        figures["speedup_2_vs_1"] = (
            figures["workers_2_shards_per_minute"] / figures["workers_1_shards_per_minute"]
        )
    print_figures(figures)


if __name__ == "__main__":
    main()
