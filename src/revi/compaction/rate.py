"""The perceptual rate search (the paper's eq. 1): the smallest d whose rendered
reconstruction is visually lossless, VMAF(render(decode(encode(w, d)))) >= q against
render(w), on frames kept apart from training.

Search: d = 1, 2, 4, ... until the target is met (logarithmic, as the paper proposes),
then bisection between the last miss and the first hit, then a local check that d - 1
misses. Each d costs one decode, one render pass and one VMAF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revi.codec.quality import vmaf
from revi.codec.weights import (
    WeightDecoder,
    WeightEncoder,
    choose_step,
    packets_kbps,
    round_trip,
)
from revi.scene.alone import alone_scene
from revi.scene.asset import Asset


@dataclass(frozen=True)
class RateResult:
    d: int
    n: int
    vmaf: float
    kbps: float  # the weight bitstream at d
    curve: tuple[tuple[int, float], ...]  # (d, VMAF) in the order tried
    hit_limit: bool  # even d_max missed the target

    @property
    def compaction(self) -> float:
        return self.n / self.d

    def to_json(self) -> dict:
        return {
            "d": self.d,
            "n": self.n,
            "compaction": round(self.compaction, 2),
            "kbps": round(self.kbps, 2),
            "vmaf": round(self.vmaf, 3),
            "hit_limit": self.hit_limit,
            "curve": [[d, round(v, 3)] for d, v in sorted(self.curve)],
        }


def rate_search(
    asset: Asset,
    model,
    W: np.ndarray,
    q: float = 95.0,
    size: tuple[int, int] = (256, 256),
    fps: int = 30,
    bits: int = 10,
) -> RateResult:
    """W: (F, n) vectors of `asset` in the layout the model was trained on (control
    weights or per-vertex positions), frames not used in training."""
    from revi import render

    scene = alone_scene(asset, size)
    lo, hi = asset.rest_bounds()
    extent = float(np.max(hi - lo))
    cam = scene.spec.camera.model_copy(update={"radius": 2.2 * extent, "height": 0.0})
    scene.spec = scene.spec.model_copy(update={"camera": cam})
    scores: dict[int, float] = {}
    with render.open(scene, size) as session:
        reference = [session.render(0, weights={asset.id: w}).rgb for w in W]

        def score(d: int) -> float:
            if d not in scores:  # through the bitstream's quantisation, as the client sees it
                Y = model.encode(W, d)
                W_hat = model.decode(round_trip(Y, choose_step(Y, bits)))
                frames = [session.render(0, weights={asset.id: w}).rgb for w in W_hat]
                scores[d] = vmaf(frames, reference, fps).mean
            return scores[d]

        d, hit_limit = smallest_d(model.d_max, lambda d: score(d) >= q)
    return _result(asset, model, W, d, scores, fps, bits, hit_limit=hit_limit)


def held_out_rate(
    data: str, model_path, q: float = 95.0, frames: int = 60, size: tuple[int, int] = (256, 256)
) -> RateResult:
    """`revi weights rate`: rate_search on `frames` held-out frames, evenly spaced, of
    `data` (a source of load_asset_weights) with the model saved at `model_path`."""
    from revi.compaction.data import load_asset_weights
    from revi.compaction.models import load_model

    asset, weights = load_asset_weights(data)
    test = weights.test[:: max(1, len(weights.test) // frames)][:frames]
    return rate_search(asset, load_model(model_path), test, q=q, size=size)


def smallest_d(d_max: int, passes) -> tuple[int, bool]:
    """The smallest d in 1..d_max with passes(d), assuming passing is monotone in d:
    d = 1, 2, 4, ... until one passes (logarithmic, as the paper proposes), bisection
    between the last miss and the first pass, then the local check that d - 1 misses
    (bisection already tried it unless d is the first power of two tried).
    Returns (d, hit_limit); hit_limit means even d_max missed, and d is d_max."""
    d, miss = 1, 0
    while d < d_max and not passes(d):
        miss, d = d, min(2 * d, d_max)
    if not passes(d):
        return d, True
    lo_d, hi_d = miss, d  # lo_d misses (or is 0), hi_d passes
    while hi_d - lo_d > 1:
        mid = (lo_d + hi_d) // 2
        lo_d, hi_d = (lo_d, mid) if passes(mid) else (mid, hi_d)
    if hi_d > 1:
        passes(hi_d - 1)  # the local check: one fewer must miss
    return hi_d, False


def _result(asset, model, W, d, scores, fps, bits, hit_limit) -> RateResult:
    Y = model.encode(W, d)
    enc, dec = WeightEncoder(choose_step(Y, bits)), WeightDecoder()
    packets = [enc.encode(y, i) for i, y in enumerate(Y)]
    for p in packets:  # the stream must decode: this is what the client would receive
        dec.decode(p.data)
    return RateResult(
        d, W.shape[1], scores[d], packets_kbps(packets, fps), tuple(scores.items()), hit_limit
    )
