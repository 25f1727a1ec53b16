"""The paper's Fig. 1 for one scene: every prefix split in both modes' orders, priced by
the measurement core on a window of frames, and REVI's runs on the same axes.

A point is a split: the client renders its set (k = how many assets, the background
counted), and the viewer receives the server layer at the composite rule's CRF, the
exact map of what it shows, and the pose packets (the client set's weights and the server
characters' poses). Client time is normalised by the full render's over the window, timed
beside each split. The full cloud (k = 0) is the whole scene at its own visually-lossless
CRF.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from revi.codec.quality import VMAF_TARGET
from revi.codec.video import Recipe
from revi.control.split import MODES, mode_split, order_ids
from revi.experiments.plots import figure
from revi.measure.layers import render_frames
from revi.measure.rate import visually_lossless
from revi.measure.split import PROFILE_START_CRF, host_view, measure_split, weights_kbps
from revi.render.layer import RenderSession
from revi.scene.host import SceneHost

WINDOW = 6  # frames, in the middle of the clip (20 splits a scene: about a minute here)


@dataclass(frozen=True)
class TradeoffPoint:
    mode: str
    k: int  # assets the client renders
    kbps: float  # all the viewer receives
    client_time: float  # client render time / full render time
    vmaf: float  # the composite against the full render


def window(host: SceneHost, frames: int = WINDOW) -> list[int]:
    start = max(0, (host.scene.frames - frames) // 2)
    return list(range(start, min(host.scene.frames, start + frames)))


def measure_tradeoff(
    host: SceneHost, session: RenderSession, frames: Sequence[int], static_shadows: bool = True
) -> list[TradeoffPoint]:
    """Every prefix split of both modes over `frames`, full cloud included."""
    frames = list(frames)
    fps = host.scene.fps
    recipe = Recipe(gop=host.scene.spec.interval)
    full = render_frames(session, frames)
    full_kbps = visually_lossless(full.rgb, fps, VMAF_TARGET, recipe).kbps
    nearest = order_ids(host.distances(np.asarray(frames)), "nearest-first")
    background = sorted(host.background())
    movable = len([a for a in nearest if a not in background])
    points = [TradeoffPoint("full cloud", 0, full_kbps, 0.0, 100.0)]
    for mode in MODES:
        crf = PROFILE_START_CRF
        for k in range(movable + 1):
            client, server = mode_split(nearest, background, k, mode)
            if not client:
                continue  # the full cloud
            view = host_view(host, client, server, static_shadows=static_shadows)
            # The full render timed again beside each split: this machine's speed drifts
            # over a minute (everything on the client once read 0.67 of a full render
            # timed at the start).
            full_ms = render_frames(session, frames).ms
            outcome = measure_split(
                session, frames, view, full.rgb, fps, recipe, host=host, start_crf=crf
            )
            crf = outcome.crf if outcome.crf is not None else crf
            poses = weights_kbps(host, [*client, *view.posed], frames)
            points.append(
                TradeoffPoint(
                    mode,
                    len(client),
                    outcome.server_kbps + poses,
                    outcome.client_ms / full_ms,
                    outcome.composite_vmaf,
                )
            )
    return points


def write_csv(points: Sequence[TradeoffPoint], path: Path) -> Path:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(asdict(points[0])))
        writer.writeheader()
        for p in points:
            writer.writerow(
                {k: round(v, 4) if isinstance(v, float) else v for k, v in asdict(p).items()}
            )
    return path


def plot_tradeoff(
    points: Sequence[TradeoffPoint],
    runs: dict[str, tuple[float, float]],
    path: Path,
    title: str,
) -> Path:
    """kbps against client time per mode, k at each point; each run (name -> its mean
    client time and kbps over the clip) as a star."""
    full = next(p for p in points if p.mode == "full cloud")
    with figure(path, figsize=(7, 4.5)) as (_, ax):
        for mode, style in zip(MODES, ("o-", "s-"), strict=True):
            line = sorted((p for p in points if p.mode == mode), key=lambda p: p.k)
            x, y = [0.0] + [p.client_time for p in line], [full.kbps] + [p.kbps for p in line]
            ax.plot(x, y, style, label=f"{mode} prefixes", alpha=0.8)
            for p in line:
                ax.annotate(
                    str(p.k),
                    (p.client_time, p.kbps),
                    textcoords="offset points",
                    xytext=(4, 4),
                    fontsize=8,
                )
        for name, (client_time, kbps) in runs.items():
            ax.plot(
                client_time,
                kbps,
                "*",
                markersize=13,
                label=f"{name} (whole clip)",
            )
        ax.axhline(full.kbps, color="grey", linestyle=":", linewidth=1)
        ax.set(xlabel="client render time / full render time", ylabel="kbps received", title=title)
        ax.legend(fontsize=8)
    return path
