"""Frame quality: VMAF through libvmaf in PyAV's filter graph, and PSNR.

Frames are RGB uint8 arrays (H, W, 3) in memory. VMAF runs libvmaf with its default
(v0.6.1) model on the frames converted to yuv420p, as FFmpeg's own `-lavfi libvmaf` does;
no subprocess, no files but libvmaf's log, which it writes when the graph is freed.
"""

from __future__ import annotations

import gc
import hashlib
import json
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.errors import CodecError


@dataclass(frozen=True)
class Scores:
    """Per-frame scores and their pooled summaries."""

    per_frame: tuple[float, ...]

    @property
    def mean(self) -> float:
        return float(np.mean(self.per_frame))

    @property
    def harmonic_mean(self) -> float:
        v = np.maximum(np.asarray(self.per_frame, float), 1e-9)
        return float(len(v) / np.sum(1.0 / v))

    @property
    def min(self) -> float:
        return float(np.min(self.per_frame))


def _check(distorted: Sequence[np.ndarray], reference: Sequence[np.ndarray]) -> None:
    if len(distorted) != len(reference) or not reference:
        raise CodecError(
            f"need equal, non-empty frame lists (reference {len(reference)} vs "
            f"distorted {len(distorted)} frames)"
        )
    shape = reference[0].shape
    for f in (*distorted, *reference):
        if f.shape != shape or f.dtype != np.uint8 or f.ndim != 3 or f.shape[2] != 3:
            raise CodecError(f"frames must all be uint8 RGB of shape {shape}, got {f.shape}")


def psnr(distorted: Sequence[np.ndarray], reference: Sequence[np.ndarray]) -> Scores:
    """PSNR in dB over RGB, per frame (identical frames score 100)."""
    _check(distorted, reference)
    out = []
    for d, r in zip(distorted, reference, strict=True):
        mse = np.mean((d.astype(np.float64) - r.astype(np.float64)) ** 2)
        out.append(100.0 if mse == 0 else float(10 * np.log10(255.0**2 / mse)))
    return Scores(tuple(out))


def vmaf(distorted: Sequence[np.ndarray], reference: Sequence[np.ndarray], fps: int = 30) -> Scores:
    """VMAF (0-100) of each distorted frame against its reference."""
    return libvmaf_scores(distorted, reference, fps)["vmaf"]


def ssim(distorted: Sequence[np.ndarray], reference: Sequence[np.ndarray], fps: int = 30) -> Scores:
    """SSIM (0-1, on luma) of each distorted frame against its reference."""
    return libvmaf_scores(distorted, reference, fps)["ssim"]


def libvmaf_scores(
    distorted: Sequence[np.ndarray], reference: Sequence[np.ndarray], fps: int = 30
) -> dict[str, Scores]:
    """VMAF and SSIM from one libvmaf pass."""
    _check(distorted, reference)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "vmaf.json"
        _run_vmaf_graph(distorted, reference, fps, log)
        _free_graph(log)
        data = json.loads(log.read_text())
    frames = [f["metrics"] for f in data["frames"]]
    return {
        "vmaf": Scores(tuple(float(m["vmaf"]) for m in frames)),
        "ssim": Scores(tuple(float(m["float_ssim"]) for m in frames)),
    }


def _run_vmaf_graph(distorted, reference, fps: int, log: Path) -> None:
    """Push the frame pairs through buffer -> yuv420p -> libvmaf; every reference to the
    graph dies with this function, so the caller's collect() frees it and flushes the log."""
    import av
    from av.filter import Graph

    h, w = reference[0].shape[:2]
    graph = Graph()
    sources = [
        graph.add_buffer(width=w, height=h, format="rgb24", time_base=f"1/{fps}") for _ in range(2)
    ]
    scorer = graph.add(
        "libvmaf", f"log_path={log}:log_fmt=json:n_threads=2:feature=name=float_ssim"
    )
    for k, src in enumerate(sources):  # input 0: distorted, input 1: reference
        to_yuv = graph.add("format", "yuv420p")
        src.link_to(to_yuv)
        to_yuv.link_to(scorer, 0, k)
    sink = graph.add("buffersink")
    scorer.link_to(sink)
    graph.configure()
    for i, pair in enumerate(zip(distorted, reference, strict=True)):
        for src, frame in zip(sources, pair, strict=True):
            vf = av.VideoFrame.from_ndarray(np.ascontiguousarray(frame), format="rgb24")
            vf.pts = i
            src.push(vf)
        _drain(sink)
    for src in sources:
        src.push(None)
    _drain(sink)


def _free_graph(log: Path) -> None:
    """Free the dead graph, so that libvmaf writes its log: the graph's objects hold each
    other in cycles, which only the collector frees. The youngest generation first: a
    full collection took 81 ms a call in a profiler shard (its heap holds a scene and a
    renderer), a third of the shard's time."""
    for generation in (0, 1, 2):
        gc.collect(generation)
        if log.exists() and log.stat().st_size:
            return


def _drain(sink) -> None:
    import av

    while True:
        try:
            sink.pull()
        except (av.BlockingIOError, av.EOFError):
            return


# ---- encodes scored, cached by content (for the CRF searches of revi.measure.rate) ------

VMAF_TARGET = 95.0
_SEARCH_CACHE: dict[tuple, tuple[float, float]] = {}


def clear_search_cache() -> None:
    """Forget every (VMAF, kbps) kept by `encoded_quality`: a benchmark that times the
    searches makes each run pay its encodes."""
    _SEARCH_CACHE.clear()


def content_hash(frames: Sequence[np.ndarray]) -> str:
    digest = hashlib.sha256()
    for f in frames:
        digest.update(str(f.shape).encode())
        digest.update(np.ascontiguousarray(f).tobytes())
    return digest.hexdigest()


def encoded_quality(frames: Sequence[np.ndarray], fps: int, recipe) -> tuple[float, float]:
    """(VMAF mean, kbps) of `frames` through the recipe and back, cached by content."""
    from revi.codec.video import LowLatencyDecoder, LowLatencyEncoder

    key = (content_hash(frames), fps, recipe)
    if key not in _SEARCH_CACHE:
        h, w = frames[0].shape[:2]
        units = LowLatencyEncoder(w, h, fps, recipe).encode_all(frames)
        decoded = LowLatencyDecoder(codec=recipe.decoder).decode_all(units)
        if any(d is None for d in decoded):
            raise CodecError("the encoder produced units its own decoder rejects")
        rate = kbps(sum(u.size for u in units), len(frames), fps)
        _SEARCH_CACHE[key] = (vmaf(decoded, list(frames), fps).mean, rate)
    return _SEARCH_CACHE[key]


def quality_report(
    reference: Sequence[np.ndarray], distorted: Sequence[np.ndarray], fps: int = 60
) -> dict:
    """`revi vmaf`'s figures: VMAF mean and min, PSNR, SSIM, frame count (rounded)."""
    scores = libvmaf_scores(distorted, reference, fps)
    return {
        "vmaf_mean": round(scores["vmaf"].mean, 3),
        "vmaf_min": round(scores["vmaf"].min, 3),
        "psnr": round(psnr(distorted, reference).mean, 3),
        "ssim": round(scores["ssim"].mean, 5),
        "frames": len(reference),
    }
