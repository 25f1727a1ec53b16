"""Sessions as a deployment runs them: `revi serve` and `revi play` as separate processes
on loopback, and live ones (`--realtime`) at a rate this machine sustains, beside the
plain full cloud (`--full-cloud`) at the same rate, so that every live figure has its
baseline from the same run. Used by `make demo` and `benchmarks/live.py`.

The rate: the full cloud's server frame (render and encode everything) is timed, and
both sessions stream at `FRACTION` of the rate it sustains: the full cloud then has a
fifth of each frame in hand for the scheduler's noise.

Two devices on one machine: the live pair's server (its pricer too) runs on one half of
this machine's cores and the client on the other (`device_cores`), and the calibration
times the server's frame on the server's half. Sharing every core, REVI's client drew
its set (55-80 ms a frame) on the cores the server's frame ran on, and the late share
went with the moment: 0-1.7% at 6 fps, 17.2% in a run calibrated to 7 fps (the server's
draw 121 ms of the 143 ms period), where the plain full cloud, whose client only
decodes, lost 2.8%. A REVI client is a device of its own, with a GPU of its own.
"""

from __future__ import annotations

import json
import math
import os
import shutil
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


def on_cores(cmd: list[str], cores: frozenset[int] | None) -> list[str]:
    """`cmd` run on `cores` only, if given (`taskset`: a fork's own affinity call would
    run Python between fork and exec, which a renderer thread's held lock can hang)."""
    if cores is None or shutil.which("taskset") is None:
        return cmd
    return ["taskset", "-c", ",".join(map(str, sorted(cores))), *cmd]


def revi_command(*args, cores: frozenset[int] | None = None) -> list[str]:
    """`revi ARGS` as this Python runs it (on `cores`, if given)."""
    return on_cores([sys.executable, "-m", "revi.cli", *map(str, args)], cores)


def device_cores() -> tuple[frozenset[int], frozenset[int]] | None:
    """This process's cores split in two, (the server's, the client's), the larger half
    the server's; None on one core."""
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        return None
    half = (len(cores) + 1) // 2
    return frozenset(cores[:half]), frozenset(cores[half:])


def start_server(
    scene_dir: Path, *args, stderr=None, cores: frozenset[int] | None = None
) -> tuple[subprocess.Popen, str]:
    """`revi serve SCENE --port 0 ARGS` in a process (on `cores`, if given): (the
    process, its ws:// URL); `stderr`: where its log goes (default: this process's)."""
    cmd = revi_command("serve", scene_dir, "--port", "0", *args, cores=cores)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=stderr, text=True)
    line = proc.stdout.readline()
    if not line:
        proc.kill()
        said = proc.stderr.read() if proc.stderr else "see its messages above"
        proc.wait()
        raise RuntimeError(f"revi serve did not start: {said}")
    return proc, json.loads(line)["listening"]


def play(url: str, scene_dir: Path, out: Path, *args, cores: frozenset[int] | None = None) -> dict:
    """`revi play --json URL` into `out` (replaced; on `cores`, if given): the run's
    summary as `summary.json` has it."""
    cmd = revi_command(
        "play", url, "--scene", scene_dir, "--out", out, "--overwrite", "--json", *args,
        cores=cores,
    )  # fmt: skip
    played = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if played.returncode:
        raise RuntimeError(f"revi play failed:\n{played.stderr[-2000:]}")
    return json.loads(played.stdout)


@contextmanager
def serving(
    scene_dir: Path, *args, stderr=None, cores: frozenset[int] | None = None
) -> Iterator[str]:
    """`revi serve SCENE ARGS` for the block (`start_server`): its ws:// URL; the server
    is stopped however the block ends."""
    server, url = start_server(scene_dir, *args, stderr=stderr, cores=cores)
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
    """The full cloud's server frame, timed in a process on the server's cores (all of
    them on one core): its median ms, the rate it sustains and the rate live runs use
    (`FRACTION` of it, whole frames a second)."""
    server, _ = device_cores() or (None, None)
    code = "import json, sys; from revi.experiments.realtime import calibrate_here as c; "
    code += "print(json.dumps(c(sys.argv[1])))"
    cmd = on_cores([sys.executable, "-c", code, str(scene_dir)], server)
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode:
        raise RuntimeError(f"the calibration failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def calibrate_here(scene_dir: str | Path) -> dict:
    """`calibrate`'s measurement, in this process, on whatever cores it has."""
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
    server, client = device_cores() or (None, None)
    with serving(scene_dir, "--live-pricing", *serve_args, cores=server) as url:
        return {
            "full-cloud": play(
                url, scene_dir, out / "full-cloud", *common, "--full-cloud", cores=client
            ),
            "revi": play(url, scene_dir, out / "revi", *common, cores=client),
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
        # What the saving cost the client: its render time over the full render's (the
        # target was THETA), without which a saving says little.
        "client_time": round(summary["mean_client_time"], 3),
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
