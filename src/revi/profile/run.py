"""`revi profile`: plan the shards of every clip (one per interval), measure the missing
ones, and gather them into the trace tables (revi.profile.trace).

Each finished shard is written at once as TRACES/shards/CLIP/INTERVAL.json (to a
temporary name, then renamed), so an interrupted run loses at most the shards in flight,
and a rerun measures only what is missing.
"""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from revi.compaction.codebook import load_host
from revi.estimate.features import features_at, scene_features
from revi.estimate.models import Estimator
from revi.profile.measure import Shard, ShardResult, clip_name, measure
from revi.profile.trace import AssetRow, SplitRow, Trace
from revi.scene.host import scene_dirs
from revi.scene.scene import Scene


def plan(path: str | Path, out: str | Path | None = None) -> list[Shard]:
    """A shard per clip and interval; the clips' codebooks kept in OUT/codebooks."""
    codebooks = str(Path(out) / CODEBOOKS) if out is not None else None
    shards = []
    for folder in scene_dirs(path):
        scene = Scene.load(folder)
        clip = clip_name(folder)
        shards += [Shard(str(folder), clip, i, codebooks) for i in range(len(scene.intervals()))]
    return shards


CODEBOOKS = "codebooks"  # OUT/codebooks: each clip's fitted codebooks, by content hash


def shard_path(out: Path, shard: Shard) -> Path:
    return out / "shards" / f"{shard.name}.json"


def _write_shard(out: Path, shard: Shard, result: ShardResult) -> None:
    path = shard_path(out, shard)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = {"assets": [asdict(r) for r in result.assets]}
    rows["splits"] = [asdict(r) for r in result.splits]
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(rows))
    tmp.replace(path)


def profile(
    path: str | Path,
    out: str | Path,
    executor: str = "local",
    workers: int = 1,
    limit: int | None = None,
    progress: bool = True,
    address: str | None = None,
    estimator: str | Path | None = None,
) -> dict:
    """Measure the shards not yet on disk (at most `limit` of them), then write
    out/assets.csv and out/splits.csv from every finished shard, with an estimator's
    predictions (c_pred, kbps_pred) when one is given. Returns counts."""
    out = Path(out)
    shards = plan(path, out)
    todo = [s for s in shards if not shard_path(out, s).exists()]
    skipped = len(shards) - len(todo)
    todo = todo[:limit] if limit is not None else todo
    if executor == "local":
        from revi.exec.local import run_local

        results = run_local(measure, todo, workers)
    elif executor == "ray":
        from revi.exec.ray import run_ray

        results = run_ray(measure, todo, workers, address)
    else:
        raise ValueError(f"executor must be local or ray, got {executor!r}")
    done = 0
    with _progress(progress, len(todo)) as advance:
        for shard, result in results:
            _write_shard(out, shard, result)
            done += 1
            advance()
    complete = all(shard_path(out, s).exists() for s in shards)
    if complete:
        trace = gather(out, shards)
        if estimator is not None:
            trace = with_predictions(trace, shards, estimator, out / CODEBOOKS)
        trace.save(out)
    return {"shards": len(shards), "measured": done, "skipped": skipped, "complete": complete}


def gather(out: Path, shards: list[Shard]) -> Trace:
    assets, splits = [], []
    for s in shards:
        rows = json.loads(shard_path(out, s).read_text())
        assets += [AssetRow(**r) for r in rows["assets"]]
        splits += [SplitRow(**r) for r in rows["splits"]]
    return Trace(assets, splits)


def with_predictions(
    trace: Trace, shards: list[Shard], estimator: str | Path, codebooks: Path | None = None
) -> Trace:
    """The trace with each asset row's c_pred and kbps_pred from `estimator`, fed the
    features of the frames before its interval (what the server knows)."""
    est = Estimator.load(estimator)
    folders = {s.clip: s.scene_dir for s in shards}
    full_ms = {(r.clip, r.interval): r.full_scene_ms for r in trace.splits}
    hosts: dict = {}
    features: dict = {}  # (clip, asset) -> per-frame features of the whole clip
    rows = []
    for r in trace.assets:
        if r.clip not in hosts:
            hosts[r.clip] = load_host(folders[r.clip], codebooks)
        host = hosts[r.clip]
        if (r.clip, r.asset) not in features:
            features[(r.clip, r.asset)] = scene_features(host, r.asset)
        start = host.intervals()[r.interval][0]
        kbps, ms = est.predict(features_at(features[(r.clip, r.asset)], start)[None])[0]
        c_pred = float(ms) / full_ms[(r.clip, r.interval)]
        rows.append(replace(r, c_pred=c_pred, kbps_pred=float(np.float64(kbps))))
    return Trace(rows, trace.splits)


class _progress:
    """A rich progress bar (shards done, time left), or nothing."""

    def __init__(self, show: bool, total: int):
        self.show, self.total = show and total > 0, total

    def __enter__(self):
        if not self.show:
            return lambda: None
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TimeRemainingColumn,
        )

        self.bar = Progress(
            "shards", BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(), transient=True
        )
        self.bar.__enter__()
        task = self.bar.add_task("profile", total=self.total)
        return lambda: self.bar.advance(task)

    def __exit__(self, *exc):
        if self.show:
            self.bar.__exit__(*exc)
