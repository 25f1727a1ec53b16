"""A live REVI session against the plain full cloud, in real time on this machine.

First it calibrates: the full cloud's server frame (render and encode everything) is
timed in process, and the sustained rate is 1000 / its median ms. Both sessions then
stream at `FRACTION` of that rate (`revi play --realtime --pace`): the plain full cloud
(`--full-cloud`: no probe, no map, no weights) and REVI (client-background, Theta 0.5,
pricing beside the stream), each with `revi serve` and `revi play` as separate
processes on loopback, as a deployment runs them. It prints, for each: late fraction,
longest stall, latency p50/p95/p99 (due to display), the median ms of each stage of the
pipeline, the server's CPU seconds per streamed second (its setup apart), bitrate and
VMAF; and REVI's ratios to the full cloud, measured in the same run.

The demo scene by default; `--scene DIR` for another; `--quick` a small scene (the
streaming tests' stage, 96x54) for CI. `--json`: one object of the headline figures.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))

from _timing import print_figures  # noqa: E402

from revi.compaction.codebook import default_cache, load_host  # noqa: E402
from revi.experiments.demo import DEMO  # noqa: E402
from revi.scene.scenarios import write_scene  # noqa: E402
from revi.stream.session import ServerSession, StreamOptions  # noqa: E402

# The share of the full cloud's sustained rate both sessions stream at: the full cloud
# then has a fifth of each frame in hand for the scheduler's noise, and REVI's client
# (which shares this machine's cores with the server) has what the server saves.
FRACTION = 0.8
WARMUP_FRAMES = 3  # the first frames compile pipelines and fill the encoder


def calibrate(scene: Path) -> dict:
    """The full cloud's server frame, timed in this process: its median ms and the
    sustained frame rate it allows."""
    host = load_host(scene, default_cache())
    session = ServerSession(host, "calibrate", "client-background", StreamOptions(), None, True)
    try:
        ms = []
        for frame in range(min(host.scene.frames, 40)):
            made = session.produce(frame)
            ms.append(1000 * (made.encoded - made.started))
    finally:
        session.close()
    median = statistics.median(ms[WARMUP_FRAMES:])
    return {"server_frame_ms": round(median, 1), "sustained_fps": round(1000 / median, 2)}


def run(scene: Path, out: Path, pace: float, full_cloud: bool, prices: str | None = None) -> dict:
    """One live session, server and client each in its own process: its summary
    (`prices`: the server's `--prices`, default its own for live pricing)."""
    revi = [sys.executable, "-m", "revi.cli"]
    serve = [*revi, "serve", str(scene), "--port", "0", "--live-pricing"]
    server = subprocess.Popen(
        [*serve, *(["--prices", prices] if prices else [])],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        url = json.loads(server.stdout.readline())["listening"]
        args = ["--realtime", "--pace", str(pace), "--json", "--target-time", "0.5", "--overwrite"]
        if full_cloud:
            args.append("--full-cloud")
        played = subprocess.run(
            [*revi, "play", url, "--scene", str(scene), "--out", str(out), *args],
            capture_output=True,
            text=True,
            check=False,
        )
    finally:
        server.terminate()
        server.wait(timeout=30)
    if played.returncode:
        raise SystemExit(f"revi play failed:\n{played.stderr[-2000:]}")
    return json.loads(played.stdout)


def figures(summary: dict, pace: float) -> dict:
    streamed_s = summary["frames"] / pace
    cpu = summary["server_cpu_s"] - summary["server_setup_cpu_s"]
    return {
        "late_fraction": round(summary["late_fraction"], 4),
        "dropped_frames": summary["dropped_frames"],
        "stall_max_ms": round(summary["stall_max_ms"], 1),
        "latency_ms": {k: round(v, 1) for k, v in summary["latency_ms"].items()},
        "stage_ms": {k: round(v, 2) for k, v in summary["stage_ms"].items()},
        "server_cpu_per_s": round(cpu / streamed_s, 3),
        "server_setup_cpu_s": round(summary["server_setup_cpu_s"], 2),
        "pricing_cpu_s": round(summary["pricing_cpu_s"] or 0.0, 2),
        "prices_missed": summary["prices_missed"],
        "kbps": round(summary["mean_kbps"], 1),
        "saving": round(summary["bitrate_saving"], 4),
        "vmaf": round(summary["vmaf"], 2),
        "vmaf_min": round(summary["vmaf_min"], 2),
        "k": summary["k"],
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", type=Path, help="a scene folder (default: the demo's)")
    parser.add_argument("--quick", action="store_true", help="a small scene, for CI")
    parser.add_argument("--json", action="store_true", help="one object of the headlines")
    parser.add_argument("--out", type=Path, help="keep the runs' folders here")
    parser.add_argument(
        "--prices", help="REVI's `revi serve --prices` (default: live; marginal: the full probe)"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        scene = args.scene
        if scene is None:
            scene = out / "scene"
            if not scene.exists():
                write_scene(_quick_clip() if args.quick else DEMO.clip, scene, glb=False)
        calibration = calibrate(scene)
        pace = max(1, math.floor(FRACTION * calibration["sustained_fps"]))
        full = figures(run(scene, out / "full-cloud", pace, True), pace)
        revi = figures(run(scene, out / "revi", pace, False, args.prices), pace)
    ratios = {
        "server_cpu_ratio": round(revi["server_cpu_per_s"] / full["server_cpu_per_s"], 3),
        "latency_p95_ratio": round(revi["latency_ms"]["p95"] / full["latency_ms"]["p95"], 3),
    }
    period_ms = 1000 / pace
    if args.json:
        headline = {
            "fps": pace,
            "late_fraction": revi["late_fraction"],
            "stall_max_ms": revi["stall_max_ms"],
            "latency_ms": revi["latency_ms"],
            "server_cpu_ratio": ratios["server_cpu_ratio"],
            "saving": revi["saving"],
            "vmaf": revi["vmaf"],
            "vmaf_min": revi["vmaf_min"],
        }
        print(json.dumps(headline))
        return
    print_figures(
        {
            "calibration": calibration | {"fps": pace, "frame_period_ms": round(period_ms, 1)},
            "full_cloud": full,
            "revi": revi,
            "revi_over_full_cloud": ratios,
        }
    )


def _quick_clip():
    from tests.conftest import STREAM_CLIP

    return STREAM_CLIP.model_copy(update={"name": "live-quick", "seconds": 24 / 30})


if __name__ == "__main__":
    main()
