"""A live REVI session against the plain full cloud, in real time on this machine.

First it calibrates: the full cloud's server frame (render and encode everything) is
timed in process, and the sustained rate is 1000 / its median ms. Both sessions then
stream at `FRACTION` of that rate (`revi play --realtime --pace`): the plain full cloud
(`--full-cloud`: no probe, no map, no weights) and REVI (client-background, Theta 0.5,
pricing beside the stream), one after the other on one `revi serve --live-pricing`,
each `revi play` a process of its own on loopback, as a deployment runs them: the
server (its pricer too) on one half of the cores, the client on the other, two devices
on one machine (`revi.experiments.realtime.device_cores`; the calibration times the
server's frame on the server's half). It
prints, for each: late fraction, longest stall, latency p50/p95/p99 (due to display),
the median ms of each stage of the pipeline, the server's CPU seconds per streamed
second (its setup apart), bitrate and VMAF (mean, least, and least of the frames drawn
in their slot: a late frame shows the one before it); and REVI's ratios to the full
cloud, measured in the same run.

The demo scene by default; `--scene DIR` for another; `--quick` a small scene (the
streaming tests' stage, 96x54) for CI. `--json`: one object of the headline figures.
`--runs N`: N live pairs after one calibration, each figure's median printed (and the
server-CPU ratio of each run).
"""

from __future__ import annotations

import argparse
import json
import statistics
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
    parser.add_argument("--runs", type=int, default=1, help="live pairs; medians are printed")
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
        pairs = []
        for run in range(args.runs):  # one folder a pair when there are several
            pair = live_pair(scene, out / f"run-{run}" if args.runs > 1 else out, pace, serve)
            pairs.append({name: figures(summary, pace) for name, summary in pair.items()})
    full = _median([p["full-cloud"] for p in pairs])
    revi = _median([p["revi"] for p in pairs])
    over = _median([ratios(p["revi"], p["full-cloud"]) for p in pairs])
    period_ms = 1000 / pace
    if args.json:
        headline = {
            "fps": pace,
            "late_fraction": revi["late_fraction"],
            "stall_max_ms": revi["stall_max_ms"],
            "latency_ms": revi["latency_ms"],
            "server_cpu_ratio": over["server_cpu_ratio"],
            "saving": revi["saving"],
            "client_time": revi["client_time"],
            "vmaf": revi["vmaf"],
            "vmaf_min": revi["vmaf_min"],
            "vmaf_min_on_time": revi["vmaf_min_on_time"],
        }
        print(json.dumps(headline))
        return
    print_figures(
        {
            "calibration": calibration | {"frame_period_ms": round(period_ms, 1)},
            "full_cloud": full,
            "revi": revi,
            "revi_over_full_cloud": over,
            "runs": args.runs,
            "server_cpu_ratio_by_run": [
                ratios(p["revi"], p["full-cloud"])["server_cpu_ratio"] for p in pairs
            ],
        }
    )


def _median(figures: list[dict]) -> dict:
    """Each figure's median over the runs (dicts figure by figure; lists, such as k
    per interval, as the runs gave them)."""
    first = figures[0]
    out = {}
    for key, value in first.items():
        values = [f[key] for f in figures]
        if isinstance(value, dict):
            out[key] = _median(values)
        elif isinstance(value, list):
            out[key] = values if len(values) > 1 else value
        else:
            out[key] = round(statistics.median(values), 4)
    return out


def _quick_clip():
    from tests.conftest import STREAM_CLIP

    return STREAM_CLIP.model_copy(update={"name": "live-quick", "seconds": 24 / 30})


if __name__ == "__main__":
    main()
