"""One shard of a profile: one interval of one clip, measured with the real renderer,
encoder and VMAF.

The splits are every prefix of both orders (nearest-first and farthest-first, the
background counted as the farthest): the client takes the first k assets. Their images
come from each asset drawn once per frame with its depth (`render_assets`), in two views:
exact poses (the server's) and decoded ones (the client's), every set's layer being their
depth composite. That is exact for this renderer and draws 2N layers a frame where
rendering every split drew about 4(N + 1). Each split's server layer is then encoded at
the CRF at which its composite is visually lossless, with its map, and scored against
the full render. The client sets are timed by rendering them, posed from decoded
weights, on every TIMING_STRIDE-th frame, each frame's sets and the full render in turn,
so that a slow spell of the machine slows all alike. Each asset also gets the paper's
alone measures: its render alone on a neutral grey, its own shadows only, timed; and its
pixels of the exact view on that grey, encoded visually lossless.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from revi.codec.quality import VMAF_TARGET, encoded_quality
from revi.codec.video import Recipe
from revi.compaction.codebook import load_host
from revi.control.split import ORDERS, order_ids
from revi.measure.layers import render_assets, render_frames
from revi.measure.rate import search_crf, visually_lossless
from revi.measure.split import (
    PROFILE_ENCODES,
    compose_client,
    compose_server,
    decoded_poses,
    host_view,
    received_state,
    render_client,
    score_split,
    weights_kbps,
)
from revi.profile.trace import AssetRow, SplitRow
from revi.render.view import SplitView
from revi.scene.alone import NEUTRAL_GREY
from revi.scene.host import SceneHost

TIMING_STRIDE = 3  # every third frame of an interval times the client sets


@dataclass(frozen=True)
class Shard:
    scene_dir: str
    clip: str
    interval: int
    codebooks: str | None = None  # where the clips' fitted codebooks are kept

    @property
    def name(self) -> str:
        return f"{self.clip}/{self.interval:04d}"


@dataclass(frozen=True)
class ShardResult:
    assets: list[AssetRow]
    splits: list[SplitRow]


@lru_cache(maxsize=4)
def _context(scene_dir: str, codebooks: str | None):
    """Per process: the scene (state, codebooks) and one renderer of it."""
    from revi import render

    host = load_host(scene_dir, codebooks)
    return host, render.open(host.scene)


def profile_recipe(host: SceneHost) -> Recipe:
    """The profiler's encoder recipe: the default one, a keyframe every interval."""
    return Recipe(gop=host.scene.spec.interval)


def prefix_views(host: SceneHost, frames: np.ndarray) -> dict[tuple[str, int], SplitView]:
    """Every prefix split of both orders over `frames`: (order, k) -> its view."""
    distances = host.distances(frames)
    views = {}
    for order in ORDERS:
        sequence = order_ids(distances, order)
        for k in range(len(sequence) + 1):
            views[(order, k)] = host_view(host, sequence[:k], sequence[k:])
    return views


def measure(shard: Shard) -> ShardResult:
    host, session = _context(shard.scene_dir, shard.codebooks)
    fps, recipe = host.scene.fps, profile_recipe(host)
    frames = host.interval_frames(shard.interval)
    views = prefix_views(host, frames)
    full = render_frames(session, frames)
    full_search = visually_lossless(full.rgb, fps, VMAF_TARGET, recipe)
    full_ms, client_ms, alone_ms = _timings(host, session, frames, views)
    exact = [render_assets(session, int(f)) for f in frames]
    dynamic = [a for a in host.ids if a in host.codebooks]
    # The client's view draws the static assets again too: they receive the shadows of
    # the decoded poses. The exact view's stage reused there had the exact poses' shadows
    # (on the tiny test scene 6-11 pixels a frame, up to 23 levels off): its composite
    # scored 96.905 where the client's own render scores 96.397.
    client_side = [
        render_assets(
            session, int(f), decoded_poses(host, dynamic, int(f)), received_state(host, int(f))
        )
        for f in frames
    ]
    scored: dict = {}  # client set -> outcome: k = 0 and k = N are the same in both orders
    splits = []
    for order in ORDERS:
        crf = full_search.crf  # each split's search starts from its neighbour's CRF
        for k in range(len(host.ids) + 1):
            view = views[(order, k)]
            key = frozenset(view.client)
            if key not in scored:
                client = [compose_client(c, view) for c in client_side]
                server = [compose_server(e, view) for e in exact] if view.server else None
                scored[key] = score_split(
                    client, server, view, full.rgb, fps, recipe, start_crf=crf
                )
            outcome = scored[key]
            crf = outcome.crf if outcome.crf is not None else crf
            splits.append(
                SplitRow(
                    clip=shard.clip,
                    interval=shard.interval,
                    order=order,
                    k=k,
                    server_kbps=outcome.server_kbps,
                    weights_kbps=weights_kbps(host, [*view.client, *view.posed], frames),
                    client_c=client_ms.get(key, 0.0) / full_ms,
                    full_cloud_kbps=full_search.kbps,
                    full_scene_ms=full_ms,
                    composite_vmaf=outcome.composite_vmaf,
                )
            )
    assets = _assets(shard, host, exact, frames, full_ms, alone_ms, full_search.crf)
    return ShardResult(assets, splits)


def _timings(host: SceneHost, session, frames: np.ndarray, views: dict):
    """(full render ms, client set -> ms, asset -> alone ms): medians over every
    TIMING_STRIDE-th frame, each frame's full render, client sets (posed from decoded
    weights, as the client poses them) and assets alone (the paper's measure: on a
    neutral grey, its own shadows) timed in turn."""
    sets = {frozenset(v.client): v for v in views.values() if v.client}
    full, drawn = [], {key: [] for key in sets}
    alone: dict = {a: [] for a in host.ids}
    for f in frames[::TIMING_STRIDE]:
        full.append(session.render(int(f)).seconds)
        for key, view in sets.items():
            drawn[key].append(render_client(session, int(f), view, host).seconds)
        for a in host.ids:
            alone[a].append(session.render(int(f), [a], [a], NEUTRAL_GREY).seconds)
    ms = {key: 1000 * float(np.median(t)) for key, t in drawn.items()}
    alone_ms = {a: 1000 * float(np.median(t)) for a, t in alone.items()}
    return 1000 * float(np.median(full)), ms, alone_ms


def _assets(
    shard: Shard,
    host: SceneHost,
    exact: list,
    frames: np.ndarray,
    full_ms: float,
    alone_ms: dict[str, float],
    start_crf: int,
) -> list[AssetRow]:
    """The paper's alone measures of each asset: its timed render alone, and its video
    alone on a neutral grey at its visually-lossless CRF (searched from the full
    scene's). The video's frames are the asset's pixels of the exact view, so the
    shadows other assets cast on it stay on it: a render per asset and frame saved."""
    fps, recipe = host.scene.fps, profile_recipe(host)
    rows = []
    for a in host.ids:
        rgb = [e.layer([a], NEUTRAL_GREY).rgb for e in exact]
        search = search_crf(
            lambda c, rgb=rgb: encoded_quality(rgb, fps, recipe.with_crf(c)),
            VMAF_TARGET,
            start_crf,
            PROFILE_ENCODES,
        )
        track, cb, asset = host.state.assets[a], host.codebooks.get(a), host.scene.assets[a]
        x0, y0, x1, y1 = track.box_over(frames)
        rows.append(
            AssetRow(
                clip=shard.clip,
                interval=shard.interval,
                asset=a,
                kind=track.kind,
                distance=track.mean_distance(frames),
                c_alone=alone_ms[a] / full_ms,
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
