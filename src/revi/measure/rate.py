"""Rate control on what the viewer sees: the server layer's CRF chosen so that the
composite (its decoded layer with the client's render) is visually lossless against the
full render, instead of the layer inheriting the full scene's CRF."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from revi.codec.bitrate import kbps
from revi.codec.quality import vmaf
from revi.codec.video import HevcDecoder, HevcEncoder, Recipe
from revi.render.compose import composite
from revi.render.layer import Layer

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


def composite_quality(
    server_rgb: Sequence[np.ndarray],
    client: Sequence[Layer | None],
    alphas: Sequence[np.ndarray | None],
    reference: Sequence[np.ndarray],
    fps: int,
    recipe: Recipe,
) -> tuple[float, float]:
    """(VMAF mean of the composite, the server layer's kbps) with the layer through
    `recipe` and back; the client's layers are exact (its own render), `alphas` where the
    video shows."""
    h, w = server_rgb[0].shape[:2]
    units = HevcEncoder(w, h, fps, recipe).encode_all(list(server_rgb))
    decoded = HevcDecoder().decode_all(units)
    shown = [composite(d, layer, a) for d, layer, a in zip(decoded, client, alphas, strict=True)]
    return vmaf(shown, list(reference), fps).mean, kbps(sum(u.size for u in units), len(units), fps)


def reachable_target(
    target: float,
    server_rgb: Sequence[np.ndarray],
    client: Sequence[Layer | None],
    alphas: Sequence[np.ndarray | None],
    reference: Sequence[np.ndarray],
    fps: int,
    floor: float | None = None,
    margin: float = CEILING_MARGIN,
) -> float:
    """`target`, or less where the client's part already costs quality (its decoded
    poses are a little off): at most `margin` under the composite with the server layer
    uncompressed, but never under `floor` (the nominal target, when `target` carries a
    safety margin). VMAF losses do not add: where the client's part costs 1.3 points, a
    layer that keeps the composite at the full cloud's score must be near-lossless (CRF 10
    where the full cloud takes 14 on the still camera), and no CRF buys the error back."""
    shown = [composite(s, layer, a) for s, layer, a in zip(server_rgb, client, alphas, strict=True)]
    best = vmaf(shown, list(reference), fps).mean
    aim = min(target, max(best - margin, floor) if floor is not None else best - margin)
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
    """The largest CRF whose score reaches `target`, assuming quality falls as CRF rises:
    from `start` (the last interval's CRF) in doubling steps until the target is crossed,
    then bisection, at most `max_encodes` encodes."""
    lo_crf, hi_crf = CRF_RANGE
    tried: dict[int, tuple[float, float]] = {}

    def passes(crf: int) -> bool:
        if crf not in tried:
            tried[crf] = score(crf)
        return tried[crf][0] >= target

    start = min(max(start, lo_crf), hi_crf)
    good, bad = (start, None) if passes(start) else (None, start)
    step = 2
    while (good is None or bad is None) and len(tried) < max_encodes:
        if good is None:  # go down to better quality
            if bad == lo_crf:
                break
            crf = max(bad - step, lo_crf)
            good, bad = (crf, bad) if passes(crf) else (None, crf)
        else:  # go up while it still passes
            if good == hi_crf:
                break
            crf = min(good + step, hi_crf)
            good, bad = (crf, None) if passes(crf) else (good, crf)
        step *= 2
    while good is not None and bad is not None and bad - good > 1 and len(tried) < max_encodes:
        mid = (good + bad) // 2
        good, bad = (mid, bad) if passes(mid) else (good, mid)
    hit = good is None
    crf = min(tried) if hit else good
    return RateChoice(crf, tried[crf][0], tried[crf][1], len(tried), hit)
