"""Timing helpers for benchmarks: medians over repeated runs (this machine is noisy)."""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable


def median_seconds(fn: Callable[[], object], repeats: int = 5, warmup: int = 1) -> float:
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def print_figures(figures: dict) -> None:
    """Benchmarks print their figures as one JSON object, for scripts to read."""
    print(json.dumps(figures, indent=2))
