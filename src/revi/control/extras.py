"""Beyond the paper, each off by default so the paper's behaviour stays the baseline.

Dithering: the splits are discrete, the target continuous, so water-filling alone
under- or overshoots (the spikes of the paper's Fig. 6). `Dither` alternates between the
water-filling split and the next larger one, in the proportion that meets theta on
average, by error diffusion (deterministic: no hidden random state).

Occlusion-aware splits: the prefix rule orders every pair of assets, but two assets whose
screen boxes do not overlap need no order. `occlusion_aware_split` searches every client
set that keeps the order only where boxes overlap (exactly, for up to 16 assets).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from revi.control.split import (
    AssetEstimate,
    Box,
    Split,
    boxes_overlap,
    ordered,
    prefix_split,
    waterfill,
)

EXACT_LIMIT = 16  # 2^16 client sets, vectorised; more assets fall back to prefixes


@dataclass
class Dither:
    carry: float = 0.0

    def choose(self, estimates: Sequence[AssetEstimate], theta: float, order: str) -> Split:
        sequence = ordered(estimates, order)
        split = waterfill(sequence, theta, order)
        if split.k == len(sequence):
            return split
        step = sequence[split.k].c
        share = (theta - split.predicted_c) / step if step > 0 else 0.0
        self.carry += min(max(share, 0.0), 1.0)
        if self.carry >= 1.0:
            self.carry -= 1.0
            return prefix_split(sequence, split.k + 1, order)
        return split


@dataclass(frozen=True)
class OcclusionSplit:
    client_ids: tuple[str, ...]
    predicted_c: float
    predicted_kbps: float
    prefix_kbps: float  # water-filling over prefixes, for comparison
    exact: bool  # False: too many assets, fell back to prefixes

    @property
    def saving_over_prefixes(self) -> float:
        return 1 - self.predicted_kbps / self.prefix_kbps if self.prefix_kbps else 0.0


def occlusion_aware_split(
    estimates: Sequence[AssetEstimate], boxes: dict[str, Box], theta: float, order: str
) -> OcclusionSplit:
    """Least kbps with client time <= theta over the client sets that respect the
    drawing order only between assets whose screen boxes overlap."""
    sequence = ordered(estimates, order)  # position = drawing precedence
    prefix = waterfill(sequence, theta, order)
    n = len(sequence)
    if n > EXACT_LIMIT:
        return OcclusionSplit(
            prefix.client_ids,
            prefix.predicted_c,
            prefix.predicted_kbps,
            prefix.predicted_kbps,
            False,
        )
    sets = np.arange(1 << n, dtype=np.int64)
    member = (sets[:, None] >> np.arange(n)) & 1  # (2^n, n)
    c = member @ np.array([e.c for e in sequence])
    kbps = member @ np.array([e.b_enc - e.b_vid for e in sequence]) + sum(e.b_vid for e in sequence)
    valid = c <= theta + 1e-9  # sums in another order than water-filling: round-off
    for i in range(n):
        for j in range(i + 1, n):  # i precedes j in the order
            a, b = sequence[i].id, sequence[j].id
            if a in boxes and b in boxes and not boxes_overlap(boxes[a], boxes[b]):
                continue
            valid &= ~((member[:, j] == 1) & (member[:, i] == 0))  # j on client needs i
    best = int(np.flatnonzero(valid)[np.argmin(kbps[valid])])
    ids = tuple(e.id for k, e in enumerate(sequence) if (best >> k) & 1)
    return OcclusionSplit(ids, float(c[best]), float(kbps[best]), prefix.predicted_kbps, True)
