"""What a client run is worth, measured after the session: the composite against the full
render of the same frames (VMAF), the full-cloud bitrate (the full render through the
session's recipe), and the files of `revi play --out DIR`.

The reference is rendered by the client's own renderer from its scene copy with the
scene's true poses: evaluation only, never part of what is shown.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
from PIL import Image

from revi.codec.bitrate import kbps
from revi.codec.frames import write_mp4
from revi.codec.quality import vmaf
from revi.codec.video import DECODER_OF, VIDEO_CODECS, LowLatencyEncoder, Recipe
from revi.stream.client import ClientPipeline
from revi.stream.playout import latency_percentiles, longest_stall_ms
from revi.stream.wire import ChunkType, StreamError


@dataclass(frozen=True)
class RunSummary:
    """What one `revi play` run was worth: summary.json and `--json`, whose keys are the
    field names, in this order (docs/ and the tests read them)."""

    scene: str
    mode: str
    target_time: float | None  # None under a kbps budget
    target_kbps: float | None
    follow_link: bool
    frames: int
    late_frames: int
    intervals: int
    mean_kbps: float  # all the client received
    full_cloud_kbps: float  # the full render through the session's recipe
    bitrate_saving: float  # 1 - received bytes / the full cloud's
    kbps_by_stream: dict[str, float]  # "video", "mask", "weights", ...
    weights_kbps_per_client_character: float
    mean_client_time: float  # client render time / full render time, frames shown
    mean_client_ms: float
    client_full_render_ms: float  # the client's full render, median per frame
    server_full_render_ms: float
    vmaf: float  # the composite against the full render, mean
    vmaf_min: float
    vmaf_worst_frame: int
    k: tuple[int, ...]  # assets on the client, per interval
    crf: int | None
    wall_seconds: float
    errors: tuple[dict, ...]  # the server's non-fatal error messages
    # Shares of the frames scoring under 93 and under 90: the floor a mean can hide.
    vmaf_under_93: float | None = None
    vmaf_under_90: float | None = None
    # The least VMAF of the frames drawn in their slot: what the composition gives, apart
    # from the late frames, which show the picture before them (late_fraction counts
    # them; in virtual time none is late, and this is vmaf_min).
    vmaf_min_on_time: float | None = None
    # Live runs (--realtime), each frame timed (revi.stream.playout); None in virtual time.
    realtime: bool = False
    full_cloud: bool = False  # the plain full-cloud stream (--full-cloud), the baseline
    late_fraction: float = 0.0  # frames not drawn in time (late or dropped) / frames
    dropped_frames: int = 0  # of those, dropped by the server (never sent)
    held_frames: int = 0  # of those, dropped because the link still held an older frame
    moves: int = 0  # the client's moves (the rest of an interval on a new split) taken
    stall_max_ms: float | None = None  # the longest gap between two displayed frames
    latency_ms: dict[str, float] | None = None  # due to display: p50, p95, p99
    stage_ms: dict[str, float] | None = None  # median ms per stage of the pipeline
    server_cpu_s: float | None = None  # the server process's CPU, hello to bye
    server_setup_cpu_s: float | None = None  # of it, before the first frame
    pricing_cpu_s: float | None = None  # of it, the pricer's (live pricing beside the stream)
    prices_missed: int = 0  # intervals whose split or CRF was not ready in time
    unpriced: int = 0  # intervals whose next manifest was not priced (the pricing share)

    def to_json(self) -> dict:
        """The JSON object of summary.json and `--json` (plain dicts and lists)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        return out | {"k": list(self.k), "errors": [dict(e) for e in self.errors]}

    @classmethod
    def from_json(cls, data: dict) -> RunSummary:
        """A summary back from its JSON object (a summary.json, a `--json` line)."""
        return cls(**data | {"k": tuple(data["k"]), "errors": tuple(data["errors"])})


def evaluate(
    pipe: ClientPipeline, seconds: float, reference_cache: Path | None = None
) -> tuple[RunSummary, list[np.ndarray]]:
    """(summary, the reference frames); `reference_cache`: a folder where the full renders
    of the same scene and frames are kept and reused (several runs of one scene)."""
    frames = [f.frame for f in pipe.frames]
    if not frames:
        raise ValueError("the session delivered no frames")
    video = pipe.welcome.video
    fps = pipe.welcome.fps
    ref_rgb, ref_ms = _reference(pipe, frames, reference_cache)
    # The full cloud in the session's codec (in software: the client may have no NVENC).
    codec = VIDEO_CODECS[DECODER_OF[video.codec]]
    recipe = Recipe(codec, video.preset, crf=video.crf, gop=video.gop)
    units = LowLatencyEncoder(pipe.welcome.width, pipe.welcome.height, fps, recipe).encode_all(
        ref_rgb
    )
    full_bytes = sum(u.size for u in units)
    revi_bytes = sum(sum(f.bytes.values()) for f in pipe.frames)
    scores = vmaf(pipe.composites, ref_rgb, fps)
    per_frame = np.asarray(scores.per_frame, float)
    for f, score in zip(pipe.frames, per_frame, strict=True):
        f.vmaf = float(score)
    interval = pipe.welcome.interval
    per_interval_full = {}
    for f, u in zip(frames, units, strict=True):
        per_interval_full[f // interval] = per_interval_full.get(f // interval, 0) + u.size
    for rec in pipe.intervals:
        n = sum(1 for f in frames if f // interval == rec.interval)
        if n:
            rec.full_cloud_kbps_measured = kbps(per_interval_full[rec.interval], n, fps)
    full_ms = 1000 * float(np.median(ref_ms))
    shown = [f for f in pipe.frames if not f.late]
    rel = [
        f.client_ms / i.full_render_ms
        for f in shown
        for i in pipe.intervals
        if i.interval == f.interval and i.full_render_ms > 0
    ]
    worst = int(np.argmin(scores.per_frame))
    return RunSummary(
        scene=pipe.welcome.scene,
        mode=pipe.options.mode,
        target_time=None if pipe.control.budget == "kbps" else pipe.options.target_time,
        target_kbps=pipe.options.target_kbps,
        follow_link=pipe.options.follow_link,
        frames=len(frames),
        late_frames=len(frames) - len(shown),
        intervals=len(pipe.intervals),
        mean_kbps=kbps(revi_bytes, len(frames), fps),
        full_cloud_kbps=kbps(full_bytes, len(frames), fps),
        bitrate_saving=1 - revi_bytes / full_bytes,
        kbps_by_stream=_kbps_by_stream(pipe, len(frames), fps),
        weights_kbps_per_client_character=_weights_per_character(pipe, fps),
        mean_client_time=float(np.mean(rel)) if rel else 0.0,
        mean_client_ms=float(np.mean([f.client_ms for f in shown])) if shown else 0.0,
        client_full_render_ms=full_ms,
        server_full_render_ms=float(np.mean([i.full_render_ms for i in pipe.intervals])),
        vmaf=scores.mean,
        vmaf_min=scores.min,
        vmaf_worst_frame=frames[worst],
        vmaf_under_93=float(np.mean(per_frame < 93)),
        vmaf_under_90=float(np.mean(per_frame < 90)),
        vmaf_min_on_time=min((f.vmaf for f in shown), default=None),
        k=tuple(len(i.client) for i in pipe.intervals),
        crf=video.crf,
        wall_seconds=seconds,
        errors=tuple(e.model_dump() for e in pipe.errors),
        **_live_figures(pipe),
    ), ref_rgb


def _live_figures(pipe: ClientPipeline) -> dict:
    """The summary's per-frame timing figures (`RunSummary`'s live fields)."""
    frames, bye = pipe.frames, pipe.bye
    out = {
        "realtime": pipe.options.realtime,
        "full_cloud": pipe.welcome.full_cloud,
        "late_fraction": sum(f.late for f in frames) / len(frames),
        "dropped_frames": sum(f.dropped for f in frames),
        "held_frames": bye.held_frames if bye else 0,
        "moves": bye.moves if bye else 0,
        "server_cpu_s": bye.server_cpu_s if bye else None,
        "server_setup_cpu_s": bye.server_setup_cpu_s if bye else None,
        "pricing_cpu_s": bye.pricing_cpu_s if bye else None,
        "prices_missed": bye.prices_missed if bye else 0,
        "unpriced": bye.unpriced if bye else 0,
    }
    if not pipe.options.realtime:
        return out
    shown = [f for f in frames if f.display_s is not None]
    return out | {
        "stall_max_ms": longest_stall_ms([f.display_s for f in shown]),
        "latency_ms": latency_percentiles([f.latency_ms for f in shown]),
        "stage_ms": stage_medians(frames),
    }


def stage_medians(frames) -> dict[str, float]:
    """Median ms of each stage a frame goes through, server to screen: the server's
    draw (its set, map and poses) and encode, its wait to send, the way to the client
    (network and the client's queue, from the server's send to the END's arrival, with
    the first frame's taken as nought), and the client's decode, render and compose."""
    timed = [f for f in frames if f.server_times is not None and f.arrival_s is not None]
    stages: dict[str, list[float]] = {
        "server_wait": [],  # due to the start of the frame's render
        "server_draw": [],
        "server_encode": [],
        "server_send": [],
        "transit": [],
        "decode": [],
        "client_render": [],
        "compose": [],
    }
    for f in timed:
        t = f.server_times
        stages["server_wait"].append(t.render_start_ms)
        stages["server_draw"].append(t.render_end_ms - t.render_start_ms)
        stages["server_encode"].append(t.encode_end_ms - t.render_end_ms)
        stages["server_send"].append(t.send_ms - t.encode_end_ms)
        stages["transit"].append(1000 * f.arrival_s - (1000 * f.due_s + t.send_ms))
        stages["decode"].append(f.decode_ms)
        if not f.late:
            stages["client_render"].append(f.client_ms)
            stages["compose"].append(f.compose_ms)
    return {k: float(np.median(v)) for k, v in stages.items() if v}


def _reference(
    pipe: ClientPipeline, frames: list[int], cache: Path | None
) -> tuple[list[np.ndarray], np.ndarray]:
    """The full render of `frames` and its seconds per frame, from `cache` when a run of
    the same scene (content hash), size and frames left them there."""
    w = pipe.welcome
    path = None
    if cache is not None:
        key = f"{w.scene_hash[:16]}-{w.width}x{w.height}-{frames[0]}-{frames[-1]}-{len(frames)}"
        path = Path(cache) / f"{key}.npz"
        if path.exists():
            with np.load(path) as z:
                return list(z["rgb"]), z["seconds"]
    layers = [pipe.renderer.render(f) for f in frames]
    rgb, seconds = [x.rgb for x in layers], np.array([x.seconds for x in layers])
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, rgb=np.stack(rgb), seconds=seconds)
    return rgb, seconds


def _weights_per_character(pipe: ClientPipeline, fps: int) -> float:
    """The client set's pose packets in kbps per character-second of client rendering
    (0 when the client rendered no character)."""
    dynamic = set(pipe.codebooks)
    char_frames = sum(len(dynamic & set(f.client)) for f in pipe.frames)
    return kbps(sum(f.bytes.get(ChunkType.WEIGHTS, 0) for f in pipe.frames), char_frames, fps)


def _kbps_by_stream(pipe: ClientPipeline, frames: int, fps: int) -> dict[str, float]:
    totals: dict[str, int] = {}
    for f in pipe.frames:
        for stream, size in f.bytes.items():
            kind = stream.name.lower()
            totals[kind] = totals.get(kind, 0) + size
    return {k: kbps(v, frames, fps) for k, v in sorted(totals.items())}


RUN_FILES = ("summary.json", "metrics.jsonl", "composite.mp4", "worst.png", "timing.png")


def claim_run_folder(out: Path, overwrite: bool) -> None:
    """`out` ready for a new run, before it begins: a folder that holds a run's files is
    refused (two runs' files once mixed there, and a rerun emptied metrics.jsonl at its
    start) unless `overwrite`, which removes that run's files and nothing else."""
    held = [name for name in RUN_FILES if (Path(out) / name).exists()]
    if held and not overwrite:
        raise StreamError(
            f"{out} holds a run ({', '.join(held)}): give another --out, or --overwrite"
        )
    for name in held:
        (Path(out) / name).unlink()


def write_outputs(pipe: ClientPipeline, summary: RunSummary, reference: list, out: Path) -> Path:
    """DIR/composite.mp4, DIR/metrics.jsonl (frames, then intervals), DIR/summary.json,
    and DIR/worst.png: the composite, the reference and their difference (x4) at the
    frame of lowest VMAF. Written to temporary names and renamed, so an interrupted run
    leaves no half files."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    i = [f.frame for f in pipe.frames].index(summary.vmaf_worst_frame)
    diff = np.abs(pipe.composites[i].astype(int) - reference[i].astype(int)) * 4
    strip = np.concatenate([pipe.composites[i], reference[i], np.clip(diff, 0, 255)], axis=1)
    Image.fromarray(strip.astype(np.uint8)).save(out / "worst.png")
    tmp = out / ".composite.mp4.part"
    write_mp4(pipe.composites, tmp, pipe.welcome.fps)
    tmp.replace(out / "composite.mp4")
    _write_text(out / "metrics.jsonl", metrics_lines(pipe.frames, pipe.intervals))
    _write_text(out / "summary.json", json.dumps(summary.to_json(), indent=2) + "\n")
    return out


def metrics_lines(frames, intervals) -> str:
    """metrics.jsonl's lines: one JSON object per frame record, then per interval."""
    lines = [json.dumps({"kind": "frame", **_plain(asdict(f))}) for f in frames]
    lines += [json.dumps({"kind": "interval", **_plain(asdict(i))}) for i in intervals]
    return "".join(line + "\n" for line in lines)


class MetricsLog:
    """metrics.jsonl written as the session goes: each interval's frames and record,
    flushed when the interval ends, so a client killed mid-session leaves a readable
    record of every interval it finished. `write_outputs` replaces it with the whole
    file at the end."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.file = path.open("w")

    def interval(self, pipe: ClientPipeline, interval: int | None = None) -> None:
        """Interval `interval`'s frames and record (default: the last interval's)."""
        record = pipe.intervals[-1]
        if interval is not None:
            record = next((r for r in pipe.intervals if r.interval == interval), None)
            if record is None:
                return
        frames = [f for f in pipe.frames if f.interval == record.interval]
        self.file.write(metrics_lines(frames, [record]))
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def _plain(record: dict) -> dict:
    """A record as JSON takes it: tuples as lists, streams by name."""
    return {k: _plain_value(v) for k, v in record.items()}


def _plain_value(v):
    if isinstance(v, tuple):
        return list(v)
    if isinstance(v, dict):
        return {k.name.lower() if isinstance(k, ChunkType) else k: x for k, x in v.items()}
    return v


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.part")
    tmp.write_text(text)
    tmp.replace(path)
