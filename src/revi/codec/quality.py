"""Frame quality: VMAF through libvmaf in PyAV's filter graph, and PSNR.

Frames are RGB uint8 arrays (H, W, 3) in memory. VMAF runs libvmaf with its default
(v0.6.1) model on the frames converted to yuv420p, as FFmpeg's own `-lavfi libvmaf` does;
no subprocess, no files but libvmaf's log, which it writes when the graph is freed.
"""

from __future__ import annotations

import gc
import json
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np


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
        raise ValueError(
            f"need equal, non-empty frame lists ({len(distorted)} vs {len(reference)})"
        )
    shape = reference[0].shape
    for f in (*distorted, *reference):
        if f.shape != shape or f.dtype != np.uint8 or f.ndim != 3 or f.shape[2] != 3:
            raise ValueError(f"frames must all be uint8 RGB of shape {shape}, got {f.shape}")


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
    _check(distorted, reference)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "vmaf.json"
        _run_vmaf_graph(distorted, reference, fps, log)
        gc.collect()  # libvmaf writes its log when the graph is freed
        data = json.loads(log.read_text())
    return Scores(tuple(float(f["metrics"]["vmaf"]) for f in data["frames"]))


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
    scorer = graph.add("libvmaf", f"log_path={log}:log_fmt=json:n_threads=2")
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


def _drain(sink) -> None:
    import av

    while True:
        try:
            sink.pull()
        except (av.BlockingIOError, av.EOFError):
            return
