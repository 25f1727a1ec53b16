"""Sessions as a deployment runs them: `revi serve` and `revi play` as separate processes
on loopback, and live ones (`--realtime`) at a rate this machine sustains, beside the
plain full cloud (`--full-cloud`) at the same rate, so that every live figure has its
baseline from the same run. Used by `make demo` and `benchmarks/live.py`.

The rate: the full cloud's server frame (render and encode everything) is timed in
process, and both sessions stream at `FRACTION` of the rate it sustains: the full cloud
then has a fifth of each frame in hand for the scheduler's noise, and REVI's client
(which shares this machine's cores with the server) has what the server saves.
"""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

FRACTION = 0.8
WARMUP_FRAMES = 3  # the first frames compile pipelines and fill the encoder
CALIBRATION_FRAMES = 40
THETA = 0.5  # REVI's live run: client-background at this target


def revi_command(*args) -> list[str]:
    """`revi ARGS` as this Python runs it."""
    return [sys.executable, "-m", "revi.cli", *map(str, args)]


def start_server(scene_dir: Path, *args, stderr=None) -> tuple[subprocess.Popen, str]:
    """`revi serve SCENE --port 0 ARGS` in a process: (the process, its ws:// URL);
    `stderr`: where its log goes (default: this process's)."""
    cmd = revi_command("serve", scene_dir, "--port", "0", *args)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=stderr, text=True)
    line = proc.stdout.readline()
    if not line:
        proc.kill()
        said = proc.stderr.read() if proc.stderr else "see its messages above"
        proc.wait()
        raise RuntimeError(f"revi serve did not start: {said}")
    return proc, json.loads(line)["listening"]


def play(url: str, scene_dir: Path, out: Path, *args) -> dict:
    """`revi play --json URL` into `out` (replaced): the run's summary as `summary.json`
    has it."""
    cmd = revi_command(
        "play", url, "--scene", scene_dir, "--out", out, "--overwrite", "--json", *args
    )
    played = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if played.returncode:
        raise RuntimeError(f"revi play failed:\n{played.stderr[-2000:]}")
    return json.loads(played.stdout)


@contextmanager
def serving(scene_dir: Path, *args, stderr=None) -> Iterator[str]:
    """`revi serve SCENE ARGS` for the block (`start_server`): its ws:// URL; the server
    is stopped however the block ends."""
    server, url = start_server(scene_dir, *args, stderr=stderr)
    try:
        yield url
    finally:
        server.terminate()
        server.wait(timeout=30)


def serve_and_play(scene_dir: Path, out: Path, serve_args=(), play_args=()) -> dict:
    """One `revi serve` with one `revi play` of it into `out`: the run's summary (the
    server's log goes to this stderr)."""
    with serving(scene_dir, *serve_args) as url:
        return play(url, scene_dir, out, *play_args)


def calibrate(scene_dir: Path) -> dict:
    """The full cloud's server frame, timed in this process: its median ms, the rate it
    sustains and the rate live runs use (`FRACTION` of it, whole frames a second)."""
    from revi.compaction.codebook import default_cache, load_host
    from revi.stream.session import ServerSession, StreamOptions

    host = load_host(scene_dir, default_cache())
    session = ServerSession(host, "calibrate", "client-background", StreamOptions(), None, True)
    try:
        ms = []
        for frame in range(min(host.scene.frames, CALIBRATION_FRAMES)):
            made = session.produce(frame)
            ms.append(1000 * (made.encoded - made.started))
    finally:
        session.close()
    median = statistics.median(ms[WARMUP_FRAMES:])
    sustained = 1000 / median
    return {
        "server_frame_ms": round(median, 1),
        "sustained_fps": round(sustained, 2),
        "fps": max(1, math.floor(FRACTION * sustained)),
    }


def live_pair(
    scene_dir: Path,
    out: Path,
    fps: int,
    serve_args=(),
    reference_cache: Path | None = None,
) -> dict[str, dict]:
    """The plain full cloud, then REVI client-background at `THETA`, live at `fps`, one
    after the other on one `revi serve --live-pricing SERVE_ARGS`, as a deployment serves
    both kinds of client: their summaries, by name (`out/full-cloud`, `out/revi`)."""
    common = ["--realtime", "--pace", fps, "--target-time", THETA]
    if reference_cache is not None:
        common += ["--reference-cache", reference_cache]
    with serving(scene_dir, "--live-pricing", *serve_args) as url:
        return {
            "full-cloud": play(url, scene_dir, out / "full-cloud", *common, "--full-cloud"),
            "revi": play(url, scene_dir, out / "revi", *common),
        }


def figures(summary: dict, fps: int) -> dict:
    """A live run's headline figures; the server's CPU per streamed second (its setup
    apart, which a long session pays once)."""
    streamed_s = summary["frames"] / fps
    cpu = summary["server_cpu_s"] - summary["server_setup_cpu_s"]
    return {
        "late_fraction": round(summary["late_fraction"], 4),
        "dropped_frames": summary["dropped_frames"],
        "held_frames": summary["held_frames"],
        "moves": summary["moves"],
        "stall_max_ms": round(summary["stall_max_ms"], 1),
        "latency_ms": {k: round(v, 1) for k, v in summary["latency_ms"].items()},
        "stage_ms": {k: round(v, 2) for k, v in summary["stage_ms"].items()},
        "server_cpu_per_s": round(cpu / streamed_s, 3),
        "server_setup_cpu_s": round(summary["server_setup_cpu_s"], 2),
        "pricing_cpu_s": round(summary["pricing_cpu_s"] or 0.0, 2),
        "prices_missed": summary["prices_missed"],
        "unpriced": summary["unpriced"],
        "kbps": round(summary["mean_kbps"], 1),
        "saving": round(summary["bitrate_saving"], 4),
        "vmaf": round(summary["vmaf"], 2),
        "vmaf_min": round(summary["vmaf_min"], 2),
        "vmaf_min_on_time": round(summary["vmaf_min_on_time"], 2),
        "k": summary["k"],
    }


def ratios(revi: dict, full: dict) -> dict:
    """REVI's live figures over the plain full cloud's, from the same run."""
    return {
        "server_cpu_ratio": round(revi["server_cpu_per_s"] / full["server_cpu_per_s"], 3),
        "latency_p95_ratio": round(revi["latency_ms"]["p95"] / full["latency_ms"]["p95"], 3),
    }
