"""One shard of a profile, measured with the real renderer, encoder and VMAF.

A split shard (clip, interval, order, k): the client takes the first k assets of the
order (nearest-first or farthest-first, the background counted as the farthest). The
server set is rendered (transparent, with its mask stream, when the background is on the
client) and encoded at its visually-lossless CRF; the client set is rendered and timed;
the composite of the decoded server video and the client render is scored against the
full render. An asset shard (clip, interval): each asset alone on a neutral background,
its own shadows only, timed and encoded visually lossless (the paper's alone measures).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from revi.codec.quality import VMAF_TARGET, visually_lossless
from revi.codec.video import Recipe
from revi.compaction.codebook import fit_codebook
from revi.control.split import order_ids
from revi.measure.layers import render_alone, render_frames
from revi.measure.split import client_view, measure_split, weights_kbps
from revi.profile.trace import AssetRow, SplitRow
from revi.scene.host import SceneHost


@dataclass(frozen=True)
class Shard:
    scene_dir: str
    clip: str
    interval: int
    order: str | None = None  # None: the asset shard of the interval
    k: int = 0

    @property
    def name(self) -> str:
        if self.order is None:
            return f"{self.clip}/{self.interval:04d}-assets"
        return f"{self.clip}/{self.interval:04d}-{self.order}-{self.k:02d}"


@lru_cache(maxsize=4)
def _context(scene_dir: str):
    """Per process: the scene (state, codebooks) and one renderer of it."""
    from revi import render

    host = SceneHost.load(scene_dir, fit_codebook)
    return host, render.open(host.scene)


@lru_cache(maxsize=16)
def _full(scene_dir: str, interval: int) -> tuple[tuple, float, float]:
    """The whole scene over the interval: (frames, median ms, visually-lossless kbps)."""
    host, renderer = _context(scene_dir)
    full = render_frames(renderer, host.interval_frames(interval))
    kbps = visually_lossless(full.rgb, host.scene.fps, VMAF_TARGET, _recipe(host)).kbps
    return full.rgb, full.ms, kbps


def _recipe(host: SceneHost) -> Recipe:
    return Recipe(gop=host.scene.spec.interval)


def measure(shard: Shard) -> list[AssetRow] | SplitRow:
    return _assets(shard) if shard.order is None else _split(shard)


def _split(shard: Shard) -> SplitRow:
    host, renderer = _context(shard.scene_dir)
    frames = host.interval_frames(shard.interval)
    full, full_ms, full_kbps = _full(shard.scene_dir, shard.interval)
    seq = order_ids(host.distances(frames), shard.order)
    client, server = seq[: shard.k], seq[shard.k :]
    view = client_view(host, client, server)
    outcome = measure_split(renderer, frames, view, full, host.scene.fps, _recipe(host), host=host)
    return SplitRow(
        clip=shard.clip,
        interval=shard.interval,
        order=shard.order,
        k=shard.k,
        server_kbps=outcome.server_kbps,
        weights_kbps=weights_kbps(host, [*client, *view.posed], frames),
        client_c=outcome.client_ms / full_ms,
        full_cloud_kbps=full_kbps,
        full_scene_ms=full_ms,
        composite_vmaf=outcome.composite_vmaf,
    )


def _assets(shard: Shard) -> list[AssetRow]:
    host, renderer = _context(shard.scene_dir)
    fps, frames = host.scene.fps, host.interval_frames(shard.interval)
    _, full_ms, _ = _full(shard.scene_dir, shard.interval)
    rows = []
    for a in host.ids:
        alone = render_alone(renderer, a, frames)
        search = visually_lossless(alone.rgb, fps, VMAF_TARGET, _recipe(host))
        track, cb, asset = host.state.assets[a], host.codebooks.get(a), host.scene.assets[a]
        x0, y0, x1, y1 = track.box_over(frames)
        rows.append(
            AssetRow(
                clip=shard.clip,
                interval=shard.interval,
                asset=a,
                kind=track.kind,
                distance=track.mean_distance(frames),
                c_alone=alone.ms / full_ms,
                kbps_alone=search.kbps,
                kbps_weights=cb.kbps(asset, track.weights[frames], fps) if cb else 0.0,
                box_x0=x0,
                box_y0=y0,
                box_x1=x1,
                box_y1=y1,
            )
        )
    return rows


def clip_name(scene_dir: str | Path) -> str:
    return Path(scene_dir).name
