"""The server's estimates of b_vid and c without a trained estimator: measurements of the
previous interval (the paper's "REVI w/o RF").

A probe renders a few consecutive frames of an interval through the measurement core:
the whole scene, and each asset's price, in one of two ways:
- "marginal" (ours): what each asset costs the client and saves the server's layer where
  the session's mode hands it to the client, measured along the chain of the client's
  prefix sets (`measure.split.marginal_prices`), at the server layer's current CRF;
- "alone" (the paper's): each asset alone, its own shadows only, on the neutral grey, at
  the full scene's CRF.
- "live": "marginal", kept in a book and refreshed a few sets an interval
  (`revi.stream.rolling`): the first probe of a session measures the whole chain, the
  later ones a few renders.
All price video in steady state (one keyframe per GOP). That is `kbps_at_crf`; the
profiler's `kbps_alone` is another quantity, each asset's own visually-lossless kbps over
the whole interval.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.video import Recipe
from revi.measure.layers import kbps_at_crf, render_alone, render_frames
from revi.measure.split import marginal_prices
from revi.render.layer import RenderSession
from revi.scene.host import SceneHost
from revi.stream.rolling import PriceBook, live_prices, seed_book

PROBE_FRAMES = 8
CHAIN_FRAMES = 4  # the marginal chain renders every prefix set: on the first 4 frames
LIVE_PROBE_FRAMES = 3  # the live probe's whole-scene frames (the CRF search's reference)
PRICES = ("marginal", "alone", "live")
# The weight of the probes before in an asset's share of the whole scene's time. One
# probe's shares are noisy (4 frames, a cost model fitted to them): the demo's room, in
# every client-background set, was priced at 0.29 in one interval and 0.39 in the next,
# and its client took 5 characters, then 2, then 5 (the least kbps within theta each
# time): such a mix meets theta on average at more kbps than the sets between (the
# server's layer costs 3x with 2 characters off it as with 5). Measured on the demo's
# client-background run at theta 0.5, three runs each: saving 79.1-81.7% without the
# memory, 81.9-83.1% with this one, client time 0.46-0.50 in both.
PRICE_MEMORY = 0.5


@dataclass(frozen=True)
class Probe:
    c_ms: dict[str, float]  # per asset alone, median ms per frame
    kbps_at_crf: dict[str, float]  # per asset alone, at the session's CRF
    full_ms: float  # the whole scene, median ms per frame
    full_kbps: float  # the whole scene at the session's CRF
    full_frames: tuple[np.ndarray, ...]  # the whole scene's renders (for the CRF search)
    fixed_ms: float = 0.0  # of the first asset's c_ms in the chain, what any client set pays
    book: PriceBook | None = None  # "live" prices: what the next probe refreshes


def probe_frames(start: int, end: int, count: int = PROBE_FRAMES) -> list[int]:
    return list(range(start, min(end, start + count)))


def probe(
    session: RenderSession,
    host: SceneHost,
    frames: Sequence[int],
    recipe: Recipe,
    prices: str | None = "marginal",
    mode: str = "client-background",
    layer_crf: int | None = None,
    static_shadows: bool = True,
    book: PriceBook | None = None,
) -> Probe:
    """prices: "marginal" (along `mode`'s order, video at `layer_crf`), "alone", "live"
    ("marginal" refreshed from `book`; the whole chain without one), or None for the
    whole scene only (a trained estimator gives the rest)."""
    if prices not in (*PRICES, None):
        raise ValueError(f"prices must be one of {PRICES}, got {prices!r}")
    fps, c_ms, kbps, fixed_ms = host.scene.fps, {}, {}, 0.0
    crf = recipe.crf if layer_crf is None else layer_crf
    rolling = prices == "live" and book is not None
    if rolling:  # the live probe renders the whole scene with its own sets
        live = live_prices(host, session, frames, mode, recipe.with_crf(crf), book, static_shadows)
        c_ms, kbps, fixed_ms, book, full = live.c_ms, live.kbps, live.fixed_ms, live.book, live.full
        full_ms = live.full_ms
    else:
        full = render_frames(session, frames, host.ids, host.ids)
        full_ms = full.ms
    if prices in ("marginal", "live") and not rolling:
        chain = marginal_prices(
            host,
            session,
            frames[:CHAIN_FRAMES],
            mode,
            recipe.with_crf(crf),
            static_shadows,
            full.rgb[:CHAIN_FRAMES],
        )
        c_ms, kbps, fixed_ms = chain.c_ms, chain.kbps, chain.fixed_ms
        # The chain ends with every asset on the client: the full render, timed with the
        # rest of the chain. Normalising by it keeps the prices' ratios free of the
        # machine's speed between two sets of renders (a slow spell during the separate
        # full render had priced the whole scene at 0.66 of itself).
        full_ms = sum(c_ms.values())
        book = seed_book(host, chain, frames[:CHAIN_FRAMES]) if prices == "live" else None
    for a in host.ids if prices == "alone" else ():
        measured = render_alone(session, a, frames)
        c_ms[a], kbps[a] = measured.ms, kbps_at_crf(measured.rgb, fps, recipe)
    full_kbps = kbps_at_crf(full.rgb, fps, recipe)
    return Probe(c_ms, kbps, full_ms, full_kbps, full.rgb, fixed_ms, book)


def smoothed_times(
    p: Probe, past: dict[str, float], memory: float = PRICE_MEMORY
) -> tuple[dict[str, float], dict[str, float]]:
    """The probe's client times with each asset's share of the whole scene's time
    averaged with its `past` share (`memory` its weight; an asset new to the probes
    takes its own): (client ms per asset, at the probe's whole-scene ms; the shares, for
    the next probe)."""
    if p.full_ms <= 0:
        return dict(p.c_ms), dict(past)
    own = {a: ms / p.full_ms for a, ms in p.c_ms.items()}
    shares = {a: memory * past.get(a, x) + (1 - memory) * x for a, x in own.items()}
    return {a: share * p.full_ms for a, share in shares.items()}, {**past, **shares}
