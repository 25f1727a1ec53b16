"""Rate picks by measurement, all through the one monotone search
(`revi.compaction.rate.monotone_search`): a clip's visually-lossless CRF (the `b_vid`
truth), the server layer's CRF at which the composite (its decoded layer with the
client's render) is visually lossless against the full render, instead of the layer
inheriting the full scene's CRF, and the paper's perceptual rate search over d (eq. 1).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.quality import VMAF_TARGET, encoded_quality, vmaf
from revi.codec.streams import VideoDecoder, VideoEncoder
from revi.codec.video import LowLatencyEncoder, Recipe
from revi.codec.weights import WeightDecoder, WeightEncoder, choose_step, packets_kbps, round_trip
from revi.compaction.rate import monotone_search, smallest_d
from revi.render.compose import composite
from revi.render.layer import Layer
from revi.scene.alone import alone_scene
from revi.scene.asset import Asset

CRF_RANGE = (0, 51)
MAX_ENCODES = 6  # one interval's search: from the last CRF, then doubling steps, bisection
# VMAF points the layer's codec may take under the uncompressed composite: about what the
# full cloud's codec takes at its own visually-lossless CRF (99.2 -> 96 on the demo).
CEILING_MARGIN = 3.0
MIN_HEADROOM = 0.5  # VMAF points a target always leaves under the uncompressed composite


@dataclass(frozen=True)
class RateChoice:
    crf: int
    vmaf: float  # the composite's mean VMAF at crf over the frames searched
    kbps: float  # the server layer's kbps at crf over those frames
    encodes: int  # how many CRFs the search tried
    hit_limit: bool  # no CRF tried reached the target (crf is the best quality tried)
    ms: float = 0.0  # what the search cost, rendering included (filled in by its caller)


@dataclass(frozen=True)
class CompositeFrames:
    """A split's frames as rate control scores them: the server layer's video frames,
    the client's layers (its exact render), where the video shows (alpha; None: the
    client's assets over the video), and the full render to score against."""

    server: Sequence[np.ndarray]
    client: Sequence[Layer | None]
    alphas: Sequence[np.ndarray | None]
    reference: Sequence[np.ndarray]
    fps: int

    def shown(self, recipe: Recipe | None = None) -> tuple[list[np.ndarray], float]:
        """(the frames the viewer sees, the layer's kbps): the layer through `recipe`
        from a keyframe and back (as an interval's stream starts), or uncompressed."""
        decoded, rate = list(self.server), 0.0
        if recipe is not None:
            h, w = self.server[0].shape[:2]
            encoder = VideoEncoder(w, h, self.fps, recipe)
            decoder = VideoDecoder(codec=recipe.decoder)
            units = [encoder.encode(x, i) for i, x in enumerate(self.server)]
            decoded = [decoder.decode(u, i) for i, u in enumerate(units)]
            rate = kbps(sum(len(u) for u in units), len(units), self.fps)
        parts = zip(decoded, self.client, self.alphas, strict=True)
        return [composite(d, layer, a) for d, layer, a in parts], rate

    def quality(self, recipe: Recipe | None = None) -> tuple[float, float]:
        """(VMAF mean of `shown(recipe)` against the full render, the layer's kbps)."""
        shown, rate = self.shown(recipe)
        return vmaf(shown, list(self.reference), self.fps).mean, rate


def reachable_target(
    target: float,
    frames: CompositeFrames,
    floor: float | None = None,
    margin: float = CEILING_MARGIN,
    optimism: float = 0.0,
) -> float:
    """`target`, or less where the client's part already costs quality (its decoded
    poses are a little off): at most `margin` under the composite with the server layer
    uncompressed, but never under `floor` (the nominal target, when `target` carries a
    safety margin). VMAF losses do not add: where the client's part costs 1.3 points, a
    layer that keeps the composite at the full cloud's score must be near-lossless (CRF 10
    where the full cloud takes 14 on the still camera), and no CRF buys the error back.
    `optimism`: VMAF points the frames searched score above the frames the choice will
    stream, added to the aim (within what is reachable)."""
    best, _ = frames.quality()
    aim = min(target, max(best - margin, floor) if floor is not None else best - margin)
    aim += optimism
    # Where even the floor is out of reach (five near characters decoded), aim just under
    # what is reachable: a search for the unreachable ends at CRF 0 (3,999 kbps, against
    # the full cloud's 2,828).
    return min(aim, best - MIN_HEADROOM)


def search_crf(
    score: Callable[[int], tuple[float, float]],
    target: float,
    start: int,
    max_encodes: int = MAX_ENCODES,
) -> RateChoice:
    """The largest CRF whose score (VMAF, kbps) reaches `target`, assuming quality falls
    as CRF rises: from `start` (the last interval's CRF) in doubling steps until the
    target is crossed, then bisection, at most `max_encodes` encodes. Where none reaches
    it, the best quality tried."""
    search = monotone_search(
        score, lambda s: s[0] >= target, *CRF_RANGE, start=start, step=2, max_tries=max_encodes
    )
    quality, rate = search.score
    return RateChoice(search.value, quality, rate, len(search.tried), search.hit_limit)


def layer_crf(
    frames: CompositeFrames,
    recipe: Recipe,
    target: float,
    start: int,
    floor: float | None = None,
    max_encodes: int = MAX_ENCODES,
    optimism: float = 0.0,
) -> RateChoice:
    """The server layer's CRF: the largest at which the composite reaches `target`, or
    what `reachable_target` lowers it to (not under `floor`; raised by `optimism`),
    searched from `start`."""
    aim = reachable_target(target, frames, floor, optimism=optimism)
    return search_crf(lambda crf: frames.quality(recipe.with_crf(crf)), aim, start, max_encodes)


# ---- visually-lossless CRF ------------------------------------------------------------


@dataclass(frozen=True)
class VisuallyLossless:
    """The least-bits CRF whose VMAF reaches the target, for one interval."""

    crf: int
    kbps: float
    vmaf: float
    hit_limit: bool  # the search ran into the end of the CRF range
    tried: tuple[tuple[int, float, float], ...]  # (crf, vmaf, kbps) in search order


def visually_lossless(
    frames: Sequence[np.ndarray],
    fps: int = 60,
    target_vmaf: float = VMAF_TARGET,
    recipe: Recipe | None = None,
    crf_range: tuple[int, int] = CRF_RANGE,
) -> VisuallyLossless:
    """Bisection over the integer CRF for the largest (least-bits) CRF with VMAF >= target,
    each encode cached by content (`revi.codec.quality.encoded_quality`).

    VMAF falls as CRF rises (checked by the tests on renders), so the feasible CRFs are a
    prefix of the range and bisection finds its end in about log2(52) = 6 encodes. Where
    even the best quality misses the target, the range's first CRF."""
    recipe = recipe or Recipe()
    search = monotone_search(
        lambda crf: encoded_quality(frames, fps, recipe.with_crf(crf)),
        lambda s: s[0] >= target_vmaf,
        *crf_range,
    )
    quality, rate = search.score
    tried = tuple((crf, round(q, 3), round(r, 3)) for crf, (q, r) in search.tried)
    limit = search.hit_limit or search.value == crf_range[1]
    return VisuallyLossless(search.value, rate, quality, limit, tried)


def interval_report(
    frames: Sequence[np.ndarray],
    fps: int = 60,
    target_vmaf: float = VMAF_TARGET,
    interval: int = 120,
    preset: str = "ultrafast",
) -> dict:
    """`revi encode`: the visually-lossless CRF, kbps and VMAF of each interval of
    `frames` (cropped to even sizes, as 4:2:0 needs), the total kbps and the speed of one
    encode of the whole clip at the recipe (frames per second)."""
    import time

    h, w = frames[0].shape[:2]
    frames = [f[: h - h % 2, : w - w % 2] for f in frames]
    recipe = Recipe(preset=preset, gop=interval)
    rows = []
    for k, start in enumerate(range(0, len(frames), interval)):
        r = visually_lossless(frames[start : start + interval], fps, target_vmaf, recipe)
        rows.append(
            {
                "interval": k,
                "crf": r.crf,
                "kbps": round(r.kbps, 2),
                "vmaf": round(r.vmaf, 3),
                "hit_limit": r.hit_limit,
            }
        )
    t0 = time.perf_counter()
    LowLatencyEncoder(frames[0].shape[1], frames[0].shape[0], fps, recipe).encode_all(frames)
    speed = len(frames) / (time.perf_counter() - t0)
    total_kbits = sum(
        r["kbps"] * min(interval, len(frames) - r["interval"] * interval) / fps for r in rows
    )
    return {
        "intervals": rows,
        "frames": len(frames),
        "kbps": round(total_kbits / (len(frames) / fps), 2),
        "encode_fps": round(speed, 1),
    }


# ---- the perceptual rate search over d (the paper's eq. 1) ------------------------------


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
    """The smallest d whose rendered reconstruction is visually lossless,
    VMAF(render(decode(encode(w, d)))) >= q against render(w) (`smallest_d`: d = 1, 2,
    4, ... then bisection; each d one decode, one render pass and one VMAF). W: (F, n)
    vectors of `asset` in the layout the model was trained on (control weights or
    per-vertex positions), frames not used in training."""
    from revi import render

    scene = alone_scene(asset, size)
    lo, hi = asset.rest_bounds()
    extent = float(np.max(hi - lo))
    cam = scene.spec.camera.model_copy(update={"radius": 2.2 * extent, "height": 0.0})
    scene.spec = scene.spec.model_copy(update={"camera": cam})
    with render.open(scene, size) as session:
        reference = [session.render(0, weights={asset.id: w}).rgb for w in W]
        scores: dict[int, float] = {}

        def score(d: int) -> float:
            if d not in scores:  # through the bitstream's quantisation, as the client sees it
                Y = model.encode(W, d)
                W_hat = model.decode(round_trip(Y, choose_step(Y, bits)))
                frames = [session.render(0, weights={asset.id: w}).rgb for w in W_hat]
                scores[d] = vmaf(frames, reference, fps).mean
            return scores[d]

        d, hit_limit = smallest_d(model.d_max, lambda d: score(d) >= q)
    return _rate_result(W, model, d, scores, fps, bits, hit_limit)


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


def _rate_result(W, model, d, scores, fps, bits, hit_limit) -> RateResult:
    Y = model.encode(W, d)
    enc, dec = WeightEncoder(choose_step(Y, bits)), WeightDecoder()
    packets = [enc.encode(y, i) for i, y in enumerate(Y)]
    for p in packets:  # the stream must decode: this is what the client would receive
        dec.decode(p.data)
    return RateResult(
        d, W.shape[1], scores[d], packets_kbps(packets, fps), tuple(scores.items()), hit_limit
    )
