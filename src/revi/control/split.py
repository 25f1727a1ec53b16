"""Splitting the assets in view between client and server (the paper's Section 5).

Assets are ordered by distance to the camera, nearest first for client-foreground or
farthest first for client-background, and the client renders a prefix of that order (the
paper's occlusion rule makes the prefixes the feasible family). Composed by the exact
depth map, any set composes, so `subset_split` picks among all of them: the client draws
the background first or never, as its mode says, and any of the other assets. Costs: `c`
is the client's render time of an asset (normalised by the server's full-scene time),
`b_vid` its video kbps if the server renders it, `b_enc` its control-weight kbps if the
client does.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

ORDERS = ("nearest-first", "farthest-first")
MODES = ("client-foreground", "client-background")
# The order in which each mode's client takes assets (the paper's occlusion rule): the
# nearest first when the client draws over the server's frame, the farthest (the
# background) first when the server's foreground is laid over the client's frame.
MODE_ORDER: dict[str, str] = {
    "client-foreground": "nearest-first",
    "client-background": "farthest-first",
}


@dataclass(frozen=True)
class AssetEstimate:
    id: str
    distance: float
    c: float  # client render time (normalised)
    b_vid: float  # kbps as server-rendered video
    b_enc: float  # kbps as control weights
    background: bool = False  # first in client-background, never in client-foreground


@dataclass(frozen=True)
class Split:
    client_ids: tuple[str, ...]
    server_ids: tuple[str, ...]
    predicted_c: float
    predicted_kbps: float
    order: str

    @property
    def k(self) -> int:
        return len(self.client_ids)


@dataclass(frozen=True)
class BestSplit:
    split: Split
    waterfill_is_optimal: bool  # guaranteed when no asset violates b_enc < b_vid
    violations: tuple[str, ...]  # assets with b_enc >= b_vid


def order_ids(distances: Mapping[str, float], order: str) -> list[str]:
    """Asset ids in the order the client takes them, by distance (ties broken by id:
    deterministic). Every stage that orders assets calls this."""
    if order not in ORDERS:
        raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
    sign = 1.0 if order == "nearest-first" else -1.0
    return sorted(distances, key=lambda a: (sign * distances[a], a))


def ordered(estimates: Sequence[AssetEstimate], order: str) -> list[AssetEstimate]:
    """Estimates in the order the client takes them."""
    by_id = {e.id: e for e in estimates}
    return [by_id[a] for a in order_ids({e.id: e.distance for e in estimates}, order)]


Box = tuple[float, float, float, float]  # screen box x0, y0, x1, y1 (pixels)


def boxes_overlap(a: Box, b: Box) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def mode_split(
    nearest_first: Sequence[str], background: Sequence[str], k: int, mode: str
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(client, server) ids when the k nearest non-background assets go to the client
    (client-foreground) or to the server (client-background); everything else, the
    background included, goes to the other side."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    movable = [a for a in nearest_first if a not in background]
    if not 0 <= k <= len(movable):
        raise ValueError(f"k={k} outside 0..{len(movable)}")
    near, far = tuple(movable[:k]), tuple(movable[k:]) + tuple(background)
    return (near, far) if mode == "client-foreground" else (far, near)


def prefix_split(sequence: Sequence[AssetEstimate], k: int, order: str) -> Split:
    """The client takes the first k assets of an ordered sequence."""
    client, server = sequence[:k], sequence[k:]
    return Split(
        client_ids=tuple(e.id for e in client),
        server_ids=tuple(e.id for e in server),
        predicted_c=sum(e.c for e in client),
        predicted_kbps=sum(e.b_enc for e in client) + sum(e.b_vid for e in server),
        order=order,
    )


def all_prefixes(estimates: Sequence[AssetEstimate], order: str) -> list[Split]:
    sequence = ordered(estimates, order)
    return [prefix_split(sequence, k, order) for k in range(len(sequence) + 1)]


def _prefix_costs(sequence: Sequence[AssetEstimate]) -> tuple[np.ndarray, np.ndarray]:
    """Client time and total kbps of every prefix k = 0..N, in O(N) by cumulative sums."""
    c = np.concatenate([[0.0], np.cumsum([e.c for e in sequence])])
    enc = np.concatenate([[0.0], np.cumsum([e.b_enc for e in sequence])])
    vid = np.concatenate([[0.0], np.cumsum([e.b_vid for e in sequence])])
    return c, enc + (vid[-1] - vid)


def _pick(primary: np.ndarray, secondary: np.ndarray, allowed: np.ndarray) -> int:
    """The allowed index with the least (primary, secondary)."""
    candidates = np.flatnonzero(allowed)
    return int(candidates[np.lexsort((secondary[candidates], primary[candidates]))[0]])


def waterfill(
    estimates: Sequence[AssetEstimate], theta: float, order: str = "nearest-first"
) -> Split:
    """Algorithm 1: take assets in order while the running client time stays <= theta;
    stop at the first that does not fit."""
    sequence = ordered(estimates, order)
    total, k = 0.0, 0
    for e in sequence:
        if total + e.c > theta:
            break
        total += e.c
        k += 1
    return prefix_split(sequence, k, order)


def best_split(
    estimates: Sequence[AssetEstimate], theta: float, order: str = "nearest-first"
) -> BestSplit:
    """The exact optimum of problem (2) over the prefixes, by enumeration: least kbps with
    client time <= theta (ties: less client time)."""
    sequence = ordered(estimates, order)
    c, kbps = _prefix_costs(sequence)
    k = _pick(kbps, c, c <= theta)  # cumsum adds in the order water-filling does
    violations = tuple(sorted(e.id for e in estimates if e.b_enc >= e.b_vid))
    return BestSplit(prefix_split(sequence, k, order), not violations, violations)


def dual_split(
    estimates: Sequence[AssetEstimate], kbps_budget: float, order: str = "nearest-first"
) -> Split:
    """The paper's second scenario: least client time with kbps <= budget; when no prefix
    fits the budget, the least-kbps prefix."""
    sequence = ordered(estimates, order)
    c, kbps = _prefix_costs(sequence)
    within = kbps <= kbps_budget
    k = _pick(c, kbps, within) if within.any() else _pick(kbps, c, np.ones_like(within))
    return prefix_split(sequence, k, order)


def fixed_k(estimates: Sequence[AssetEstimate], k: int, order: str = "nearest-first") -> Split:
    """The non-adaptive baseline: the client always renders the k first assets."""
    sequence = ordered(estimates, order)
    return prefix_split(sequence, min(max(k, 0), len(sequence)), order)


def set_time(
    estimates: Sequence[AssetEstimate], client_ids, order: str, fixed: float = 0.0
) -> float:
    """The predicted client time of any client set: its assets' c, the first asset's
    (in `order`) less the fixed cost, and the fixed cost once if the set holds anything."""
    client = set(client_ids)
    if not client:
        return 0.0
    first = ordered(estimates, order)[0].id
    return fixed + sum(e.c - (fixed if e.id == first else 0.0) for e in estimates if e.id in client)


SUBSET_LIMIT = 16  # 2^16 client sets, vectorised; more movable assets: greedy by value


def subset_split(
    estimates: Sequence[AssetEstimate], theta: float, order: str, fixed: float = 0.0
) -> Split:
    """Least kbps with client time <= theta over every client set the depth map composes
    (ties: less client time). In client-background ("farthest-first") the client draws
    the background before anything else; in client-foreground ("nearest-first") never.
    `fixed`: the part of the first asset's c (in `order`) that is the cost of drawing
    anything at all; any nonempty set pays it, whichever assets it holds.
    The paper's prefixes are among these sets: where the nearest character is the
    costliest to draw and the cheapest in bits (the still camera's, at the frame's edge:
    0.41 of the full render for 7% of its bits), the prefixes cannot skip it."""
    sequence = ordered(estimates, order)
    if sequence and fixed > 0:  # the first asset's own price, the fixed cost apart
        first = sequence[0]
        sequence[0] = replace(first, c=max(first.c - fixed, 0.0))
    background = [e for e in sequence if e.background] if order == "farthest-first" else []
    movable = [e for e in sequence if not e.background]
    budget = theta - fixed - sum(e.c for e in background)
    if budget < 0:  # the background (or anything at all) does not fit
        return prefix_split(sequence, 0, order)
    enumerable = len(movable) <= SUBSET_LIMIT
    take = _best_set(movable, budget) if enumerable else _greedy_set(movable, budget)
    client = [*background, *(e for e, taken in zip(movable, take, strict=True) if taken)]
    return set_split(estimates, [e.id for e in client], order, fixed)


def set_split(
    estimates: Sequence[AssetEstimate], client_ids, order: str, fixed: float = 0.0
) -> Split:
    """The split in which the client draws `client_ids` (in `order`), priced."""
    sequence = ordered(estimates, order)
    client = [e for e in sequence if e.id in set(client_ids)]
    server = [e for e in sequence if e.id not in set(client_ids)]
    return Split(
        client_ids=tuple(e.id for e in client),
        server_ids=tuple(e.id for e in server),
        predicted_c=set_time(estimates, client_ids, order, fixed),
        predicted_kbps=sum(e.b_enc for e in client) + sum(e.b_vid for e in server),
        order=order,
    )


def _best_set(movable: Sequence[AssetEstimate], budget: float) -> list[bool]:
    """Which movable assets the client takes: the least-kbps set within `budget`, by
    enumeration of all 2^n (kbps saved = b_vid - b_enc of each taken)."""
    n = len(movable)
    sets = (np.arange(1 << n)[:, None] >> np.arange(n)) & 1  # (2^n, n) membership
    c = sets @ np.array([e.c for e in movable], float)
    saved = sets @ np.array([e.b_vid - e.b_enc for e in movable], float)
    fits = c <= budget
    best = _pick(-saved, c, fits) if fits.any() else 0
    return [bool(x) for x in sets[best]]


def _greedy_set(movable: Sequence[AssetEstimate], budget: float) -> list[bool]:
    """Too many to enumerate: by kbps saved per unit of client time, taking each that
    still fits."""
    rank = sorted(range(len(movable)), key=lambda i: -_value(movable[i]))
    take, spent = [False] * len(movable), 0.0
    for i in rank:
        e = movable[i]
        if e.b_vid > e.b_enc and spent + e.c <= budget:
            take[i], spent = True, spent + e.c
    return take


def _value(e: AssetEstimate) -> float:
    return (e.b_vid - e.b_enc) / max(e.c, 1e-9)
