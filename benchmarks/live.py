"""A live REVI session against the plain full cloud, in real time on this machine.

First it calibrates: the full cloud's server frame (render and encode everything) is
timed in process, and the sustained rate is 1000 / its median ms. Both sessions then
stream at `FRACTION` of that rate (`revi play --realtime --pace`): the plain full cloud
(`--full-cloud`: no probe, no map, no weights) and REVI (client-background, Theta 0.5,
pricing beside the stream), one after the other on one `revi serve --live-pricing`,
each `revi play` a process of its own on loopback, as a deployment runs them. It
prints, for each: late fraction, longest stall, latency p50/p95/p99 (due to display),
the median ms of each stage of the pipeline, the server's CPU seconds per streamed
second (its setup apart), bitrate and VMAF; and REVI's ratios to the full cloud,
measured in the same run.

The demo scene by default; `--scene DIR` for another; `--quick` a small scene (the
streaming tests' stage, 96x54) for CI. `--json`: one object of the headline figures.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))

from _timing import print_figures  # noqa: E402

from revi.experiments.demo import DEMO  # noqa: E402
from revi.experiments.realtime import calibrate, figures, live_pair, ratios  # noqa: E402
from revi.scene.scenarios import write_scene  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", type=Path, help="a scene folder (default: the demo's)")
    parser.add_argument("--quick", action="store_true", help="a small scene, for CI")
    parser.add_argument("--json", action="store_true", help="one object of the headlines")
    parser.add_argument("--out", type=Path, help="keep the runs' folders here")
    parser.add_argument(
        "--prices", help="REVI's `revi serve --prices` (default: live; marginal: the full probe)"
    )
    parser.add_argument("--pricing-share", help="REVI's `revi serve --pricing-share`")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        scene = args.scene
        if scene is None:
            scene = out / "scene"
            if not scene.exists():
                write_scene(_quick_clip() if args.quick else DEMO.clip, scene, glb=False)
        calibration = calibrate(scene)
        pace = calibration["fps"]
        serve = ["--prices", args.prices] if args.prices else []
        if args.pricing_share is not None:
            serve += ["--pricing-share", args.pricing_share]
        runs = live_pair(scene, out, pace, serve)
        full, revi = figures(runs["full-cloud"], pace), figures(runs["revi"], pace)
    over = ratios(revi, full)
    period_ms = 1000 / pace
    if args.json:
        headline = {
            "fps": pace,
            "late_fraction": revi["late_fraction"],
            "stall_max_ms": revi["stall_max_ms"],
            "latency_ms": revi["latency_ms"],
            "server_cpu_ratio": over["server_cpu_ratio"],
            "saving": revi["saving"],
            "vmaf": revi["vmaf"],
            "vmaf_min": revi["vmaf_min"],
        }
        print(json.dumps(headline))
        return
    print_figures(
        {
            "calibration": calibration | {"frame_period_ms": round(period_ms, 1)},
            "full_cloud": full,
            "revi": revi,
            "revi_over_full_cloud": over,
        }
    )


def _quick_clip():
    from tests.conftest import STREAM_CLIP

    return STREAM_CLIP.model_copy(update={"name": "live-quick", "seconds": 24 / 30})


if __name__ == "__main__":
    main()
