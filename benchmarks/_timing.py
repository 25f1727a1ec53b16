"""Helpers for benchmarks: medians over repeated runs (this machine is noisy), the
figures printed, and the scene a benchmark runs on."""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path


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


def scene_or_demo(scene: Path | None, folder: Path) -> Path:
    """`scene` (a `--scene DIR`), or the demo's scene written into `folder`."""
    if scene is not None:
        return scene
    from revi.experiments.demo import DEMO
    from revi.scene.scenarios import write_scene

    scene = Path(folder) / "scene"
    write_scene(DEMO.clip, scene, glb=False)
    return scene
