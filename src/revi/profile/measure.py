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

import numpy as np

from revi.codec.mask import mask_stream
from revi.codec.quality import VMAF_TARGET, visually_lossless, vmaf
from revi.codec.video import HevcDecoder, HevcEncoder, Recipe
from revi.control.trace import AssetRow, SplitRow
from revi.render.compose import client_background, client_foreground
from revi.stream.probe import NEUTRAL
from revi.stream.session import SceneHost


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

    host = SceneHost.load(scene_dir)
    return host, render.open(host.scene)


@lru_cache(maxsize=16)
def _full(scene_dir: str, interval: int) -> tuple[tuple[np.ndarray, ...], float, float]:
    """The whole scene over the interval: (frames, median ms, visually-lossless kbps)."""
    host, renderer = _context(scene_dir)
    layers = [renderer.render(f) for f in _frames(host, interval)]
    rgb = tuple(layer.rgb for layer in layers)
    ms = 1000 * float(np.median([layer.seconds for layer in layers]))
    return rgb, ms, visually_lossless(rgb, host.scene.spec.fps, VMAF_TARGET, _recipe(host)).kbps


def _frames(host: SceneHost, interval: int) -> range:
    start, end = host.intervals()[interval]
    return range(start, end)


def _recipe(host: SceneHost) -> Recipe:
    return Recipe(gop=host.scene.spec.interval)


def sequence(host: SceneHost, interval: int, order: str) -> list[str]:
    """Asset ids in the order the client takes them (mean distance over the interval)."""
    frames = np.asarray(_frames(host, interval))
    dist = {a: float(np.mean(host.state.assets[a].distance[frames])) for a in host.ids}
    sign = 1.0 if order == "nearest-first" else -1.0
    return sorted(host.ids, key=lambda a: (sign * dist[a], a))


def measure(shard: Shard) -> list[AssetRow] | SplitRow:
    return _assets(shard) if shard.order is None else _split(shard)


def _split(shard: Shard) -> SplitRow:
    host, renderer = _context(shard.scene_dir)
    fps, frames = host.scene.spec.fps, _frames(host, shard.interval)
    full, full_ms, full_kbps = _full(shard.scene_dir, shard.interval)
    seq = sequence(host, shard.interval, shard.order)
    client, server = seq[: shard.k], seq[shard.k :]
    bg_client = bool(host.background() & set(client))
    server_kbps, decoded, masks = 0.0, [None] * len(frames), [None] * len(frames)
    if server:
        layers = [
            renderer.render(f, visible=server, background=None if bg_client else "scene")
            for f in frames
        ]
        rgb = [layer.rgb for layer in layers]
        search = visually_lossless(rgb, fps, VMAF_TARGET, _recipe(host))
        units = HevcEncoder(*renderer.size, fps, _recipe(host).with_crf(search.crf)).encode_all(rgb)
        decoded = HevcDecoder().decode_all(units)
        server_kbps = search.kbps
        if bg_client:
            report = mask_stream([layer.mask for layer in layers], fps)
            server_kbps += report.kbps
            masks = list(report.decoded)
    client_ms, shown = [], []
    for i, f in enumerate(frames):
        if not client:
            shown.append(decoded[i])
            continue
        layer = renderer.render(f, visible=client, background="scene" if bg_client else None)
        client_ms.append(1000 * layer.seconds)
        if not server:
            shown.append(layer.rgb)
        elif bg_client:
            shown.append(client_background(layer.rgb, decoded[i], masks[i]))
        else:
            shown.append(client_foreground(decoded[i], layer))
    weights_kbps = sum(
        host.codebooks[a].kbps(host.scene.assets[a], host.state.assets[a].weights[frames], fps)
        for a in client
        if a in host.codebooks
    )
    return SplitRow(
        clip=shard.clip,
        interval=shard.interval,
        order=shard.order,
        k=shard.k,
        server_kbps=server_kbps,
        weights_kbps=weights_kbps,
        client_c=float(np.mean(client_ms)) / full_ms if client_ms else 0.0,
        full_cloud_kbps=full_kbps,
        full_scene_ms=full_ms,
        composite_vmaf=vmaf(shown, list(full), fps).mean,
    )


def _assets(shard: Shard) -> list[AssetRow]:
    host, renderer = _context(shard.scene_dir)
    fps, frames = host.scene.spec.fps, _frames(host, shard.interval)
    _, full_ms, _ = _full(shard.scene_dir, shard.interval)
    idx = np.asarray(frames)
    rows = []
    for a in host.ids:
        layers = [
            renderer.render(f, visible=[a], shadow_casters=[a], background=NEUTRAL) for f in frames
        ]
        search = visually_lossless([x.rgb for x in layers], fps, VMAF_TARGET, _recipe(host))
        track = host.state.assets[a]
        boxes = track.screen_box[idx]
        cb = host.codebooks.get(a)
        rows.append(
            AssetRow(
                clip=shard.clip,
                interval=shard.interval,
                asset=a,
                kind=track.kind,
                distance=float(np.mean(track.distance[idx])),
                c_alone=1000 * float(np.median([x.seconds for x in layers])) / full_ms,
                kbps_alone=search.kbps,
                kbps_weights=cb.kbps(host.scene.assets[a], track.weights[idx], fps) if cb else 0.0,
                box_x0=float(boxes[:, 0].min()),
                box_y0=float(boxes[:, 1].min()),
                box_x1=float(boxes[:, 2].max()),
                box_y1=float(boxes[:, 3].max()),
            )
        )
    return rows


def clip_name(scene_dir: str | Path) -> str:
    return Path(scene_dir).name
