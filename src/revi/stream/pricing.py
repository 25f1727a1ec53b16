"""What a server session measures besides its frames, as jobs: the probe that prices the
next manifest (`ProbeJob`) and the search for the server layer's CRF on the requested
split (`RateJob`). A job is plain data, so the same function runs it on the session's
own renderer (virtual time: at the interval's start, where the client waits for it) or
in the pricer process beside a live stream (`revi.stream.pricer`), where it takes only
the CPU the frames leave.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from revi.codec.video import Recipe
from revi.measure.rate import CompositeFrames, RateChoice, layer_crf
from revi.measure.split import composite_frames, render_client
from revi.render.layer import RenderSession
from revi.render.view import SplitView, draw_server
from revi.scene.host import SceneHost
from revi.stream.probe import probe
from revi.stream.rolling import PriceBook


@dataclass(frozen=True)
class ProbeJob:
    """The manifest's prices, measured on `frames` (see `revi.stream.probe.probe`)."""

    frames: tuple[int, ...]
    recipe: Recipe
    prices: str | None
    mode: str
    layer_crf: int
    static_shadows: bool
    book: PriceBook | None = field(default=None, compare=False)  # "live" prices' last


@dataclass(frozen=True)
class RateJob:
    """The server layer's CRF for `view` (its client set posed at `d`), searched on
    `frames` from `start_crf` so that the composite reaches `target`, not under `floor`,
    `optimism` points more where `frames` score above what the choice streams."""

    view: SplitView
    frames: tuple[int, ...]
    d: dict[str, int]
    recipe: Recipe
    target: float
    floor: float
    start_crf: int
    # The whole scene's renders of `frames`, when the caller has them (a live probe of
    # the same frames just rendered them): the search then draws only the split.
    reference: tuple[np.ndarray, ...] | None = field(default=None, compare=False)
    optimism: float = 0.0


def run_job(renderer: RenderSession, host: SceneHost, job: ProbeJob | RateJob):
    """The job's result: a `Probe` or a `RateChoice` (its `ms` what it took)."""
    if isinstance(job, ProbeJob):
        return probe(
            renderer,
            host,
            list(job.frames),
            job.recipe,
            job.prices,
            job.mode,
            job.layer_crf,
            job.static_shadows,
            job.book,
        )
    return layer_rate(renderer, host, job)


def layer_rate(renderer: RenderSession, host: SceneHost, job: RateJob) -> RateChoice:
    """The rate search: `split_frames` composed and scored at each CRF tried."""
    started = time.perf_counter()
    scored = split_frames(renderer, host, job.view, job.frames, job.d, job.recipe, job.reference)
    choice = layer_crf(
        scored, job.recipe, job.target, job.start_crf, job.floor, optimism=job.optimism
    )
    return replace(choice, ms=1000 * (time.perf_counter() - started))


def split_frames(
    renderer: RenderSession,
    host: SceneHost,
    view: SplitView,
    frames: Sequence[int],
    d: dict[str, int],
    recipe: Recipe,
    reference: Sequence[np.ndarray] | None = None,
) -> CompositeFrames:
    """`view`'s frames as the rate search scores them: the full render (`reference`, when
    the caller has it), the client's part as the client draws it (posed from the decoded
    weights) and the server's."""
    reference = reference or [renderer.render(f).rgb for f in frames]
    client = [render_client(renderer, f, view, host, d) for f in frames]
    parts = [draw_server(renderer, f, view) for f in frames]
    scored, _ = composite_frames(parts, client, view, reference, host.scene.fps, recipe)
    return scored
