"""The live probe: an interval priced in a few renders, where the full probe
(`revi.stream.probe`) renders every prefix set of the mode's chain, for the client and
for the server (about 100 renders an interval on the demo, against the 36 frames the
interval streams: a live server then cost more than streaming the full frame).

It keeps what it measured in a `PriceBook` and refreshes it in turn. Each interval, on
its first frames:
- the whole scene: its time normalises the client's prices (their ratios; their scale is
  the seeding probe's whole-scene time, see `PriceBook.full_ms`), its frames are the CRF
  search's reference, its kbps the server layer's whole (the chain's start);
- the server's layer without the chain's first asset (in client-background the room,
  the largest step) and without its first k, k in turn: the anchors the book's kbps
  steps are scaled to agree with (first by each asset's screen box, the background's by
  the whole layer), and kept so;
- `STEPS` client sets timed, in turn: a prefix of the mode's order or one of the
  lightest assets' first sets (which pin the fixed cost), points of the cost model.
Every prefix's client time comes from that cost model (fixed + per triangle + per
covered pixel, as the full probe fits it) over the book's points; a set's covered
pixels are the union of its assets' screen boxes times the fill (covered over box
pixels) its timed sets measured. The book is plain data: the session keeps it and
sends it with each job, so the pricer process holds no session's state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from revi.codec.video import Recipe
from revi.control.split import MODE_ORDER, order_ids
from revi.measure.layers import Rendered, kbps_at_crf
from revi.measure.split import (
    MarginalPrices,
    calibration_sets,
    chain_steps,
    fit_cost_model,
    host_view,
    render_client,
    server_set_layer,
)
from revi.render.layer import RenderSession
from revi.scene.host import SceneHost

STEPS = 1  # chain slots refreshed an interval (one: it is timed beside the whole scene)
TIMED_FRAMES = 2  # frames a slot's client set is timed on
# The weight of a slot's last point in its refreshed one: one refresh is two frames'
# renders on cores shared with the frames streamed, and it replaced the slot's point
# outright: the room alone swung 0.40 -> 0.27 of the whole scene between two probes.
POINT_MEMORY = 0.5
KBPS_FRAMES = 3  # frames the server's layers are encoded on (2 priced them 1.4x as far off)


@dataclass(frozen=True)
class Point:
    """A timed client set: its time over the whole scene's (measured in the same job),
    its triangles, covered pixels and box pixels (the union of its screen boxes)."""

    c: float
    triangles: float
    covered: float
    boxed: float


@dataclass(frozen=True)
class PriceBook:
    # asset -> (kbps its step saved, then the whole scene's layer kbps and its box pixels)
    saved: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    points: dict[int, Point] = field(default_factory=dict)  # slot -> its last timed set
    turn: int = 0  # the next slot to refresh
    # The whole scene's ms per frame as the seeding full probe timed it, at the session's
    # setup, before any frame streamed: the scale of every live price and of the
    # manifest's full render. A live probe's renders share the cores with the frames
    # being streamed and read slower (175 against 110 ms on the demo): scaled by them,
    # the client's 62 ms read 0.36 of the full render where they were 0.57, and the
    # client took two assets more than Θ allowed. The live probes measure ratios only.
    full_ms: float = 0.0


@dataclass(frozen=True)
class LivePrices:
    c_ms: dict[str, float]
    kbps: dict[str, float]
    fixed_ms: float
    full_ms: float  # the whole scene's ms per frame the prices are scaled to (the book's)
    full: Rendered  # the whole scene on the probe's frames (the CRF search's reference)
    book: PriceBook


def box_pixels(host: SceneHost, assets: Sequence[str], frames: Sequence[int]) -> float:
    """Mean pixels of the union of `assets`' screen boxes over `frames` (the host's
    state has a row per frame of the clip)."""
    w, h = host.scene.size
    total = 0.0
    for row in frames:
        covered = np.zeros((h, w), bool)
        for a in assets:
            track = host.state.assets[a]
            if track.in_view[row]:
                x0, y0, x1, y1 = (int(round(v)) for v in track.screen_box[row])
                covered[max(y0, 0) : y1, max(x0, 0) : x1] = True
        total += covered.sum()
    return total / max(len(frames), 1)


def _triangles(host: SceneHost, assets: Sequence[str]) -> float:
    return float(sum(host.scene.assets[a].triangle_count for a in assets))


def seed_book(host: SceneHost, chain: MarginalPrices, frames: Sequence[int]) -> PriceBook:
    """A book from a full probe's chain: every step's kbps and every timed set."""
    full_ms = sum(chain.c_ms.values())
    saved = {
        a: (kbps, chain.layer_kbps, box_pixels(host, [a], frames)) for a, kbps in chain.kbps.items()
    }
    points = {
        slot: Point(ms / full_ms, _triangles(host, s), covered, box_pixels(host, s, frames))
        for slot, (s, ms, covered) in enumerate(chain.timed)
    }
    return PriceBook(saved, points, 0, full_ms)


def live_prices(
    host: SceneHost,
    session: RenderSession,
    frames: Sequence[int],
    mode: str,
    recipe: Recipe,
    book: PriceBook,
    static_shadows: bool = True,
) -> LivePrices:
    """Prices of every asset along `mode`'s order from `book`, `STEPS` of its slots
    refreshed on `frames` (video at `recipe`'s CRF), and the whole scene's renders."""
    frames = list(frames)
    timed_frames, kbps_frames = frames[:TIMED_FRAMES], frames[:KBPS_FRAMES]
    sequence = order_ids(host.distances(np.asarray(frames)), MODE_ORDER[mode])
    n = len(sequence)
    slots = [sequence[:k] for k in range(1, n + 1)] + calibration_sets(host, sequence)
    # The server's layer measured now without the chain's first asset (every interval:
    # in client-background the room, the largest step) and without its first k, k in
    # turn; the book's steps are scaled to agree with them and kept so.
    anchors = [1] + ([2 + (book.turn // STEPS) % (n - 2)] if n > 2 else [])
    slot = book.turn % len(slots)  # the client set timed now, in turn
    s = slots[slot]
    view = host_view(host, s, [a for a in host.ids if a not in s], static_shadows=static_shadows)
    full, layers, drawn = _whole_and_anchors(
        host, session, frames, kbps_frames, sequence, anchors, view, timed_frames
    )
    fps = host.scene.fps
    layer_kbps = kbps_at_crf(list(full.rgb[:KBPS_FRAMES]), fps, recipe)
    kbps_of = {0: layer_kbps, n: 0.0}  # the server's layer without the first k assets
    kbps_of |= {k: kbps_at_crf(rgb, fps, recipe) for k, rgb in layers.items()}
    saved, points = dict(book.saved), dict(book.points)
    boxes = {a: box_pixels(host, [a], kbps_frames) for a in sequence}

    # Its time over the whole scene's, frame by frame (each pair drawn back to back, at
    # the same moment of the cores' load), blended with the slot's last point.
    ratio = float(np.median([layer.seconds / whole for layer, whole in drawn]))
    covered = float(np.mean([layer.mask.sum() for layer, _ in drawn]))
    last = points.get(slot)
    c = ratio if last is None else POINT_MEMORY * last.c + (1 - POINT_MEMORY) * ratio
    points[slot] = Point(c, _triangles(host, s), covered, box_pixels(host, s, timed_frames))
    stale = [_scaled(saved[a], layer_kbps, boxes[a], a in host.background()) for a in sequence]
    steps_kbps = _anchored(stale, kbps_of)
    kbps = dict(zip(sequence, steps_kbps, strict=True))
    saved = {a: (kbps[a], layer_kbps, boxes[a]) for a in sequence}
    model = fit_cost_model([(p.triangles, p.covered, p.c) for p in points.values()])
    fill = float(np.median([p.covered / p.boxed for p in points.values() if p.boxed > 0] or [1]))
    prefix_boxes = [fill * box_pixels(host, s, timed_frames) for s in slots[:n]]
    triangles = [host.scene.assets[a].triangle_count for a in sequence]
    steps = chain_steps(model, triangles, prefix_boxes)
    # Shares of the whole scene's time, as the full probe's prices are of its chain's,
    # scaled to the quiet whole-scene time the book keeps.
    total = max(sum(steps), 1e-9)
    full_ms = book.full_ms or full.ms
    c_ms = {a: full_ms * x / total for a, x in zip(sequence, steps, strict=True)}
    turn = (book.turn + STEPS) % len(slots)
    new_book = PriceBook(saved, points, turn, full_ms)
    return LivePrices(c_ms, kbps, full_ms * model[0] / total, full_ms, full, new_book)


def _whole_and_anchors(host, session, frames, kbps_frames, sequence, anchors, view, timed):
    """The whole scene on `frames`, the server's layer without the first k assets on
    `kbps_frames` for each anchor k, and `view`'s client set on `timed` frames (each
    with the whole scene's seconds that frame): frame by frame, so that every render of
    a frame shares its poses (the renderer keeps a frame's; set by set, each render
    posed every asset again, a fifth of the probe)."""
    whole, layers, drawn = [], {k: [] for k in anchors}, []
    for f in frames:
        whole.append(session.render(f, visible=host.ids, shadow_casters=host.ids))
        if f in timed:
            drawn.append((render_client(session, f, view, host), whole[-1].seconds))
        for k in anchors if f in kbps_frames else ():
            layers[k].append(server_set_layer(host, session, f, sequence[k:]).rgb)
    return Rendered.of(whole), layers, drawn


def _scaled(entry: tuple[float, float, float], layer_kbps: float, box: float, background: bool):
    """A step's kbps measured earlier, now: a background's as the whole layer's moved
    (it fills the frame), another asset's as its screen box grew or shrank."""
    kbps, layer_then, box_then = entry
    if background or box_then <= 0:
        return kbps * layer_kbps / max(layer_then, 1e-9)
    return kbps * box / box_then


def _anchored(steps: Sequence[float], measured: dict[int, float]) -> list[float]:
    """The chain's steps made to agree with the layers measured now: between two
    measured sets k0 < k1 (the server's layer without the first k assets), the steps
    k0+1..k1 scaled to add up to kbps(k0) - kbps(k1) (shared equally if they add to 0)."""
    out = list(steps)
    anchors = sorted(measured)
    for k0, k1 in zip(anchors, anchors[1:], strict=False):
        target = max(measured[k0] - measured[k1], 0.0)
        total = sum(steps[k0:k1])
        for j in range(k0, k1):
            out[j] = steps[j] * target / total if total > 0 else target / (k1 - k0)
    return out
