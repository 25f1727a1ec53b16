"""Replaying control policies on measured (or synthetic) traces.

Each clip is an episode. Every interval the policy picks a split k; the trace says what
that split really cost (client time, kbps); the controller (tracker, AIMD, resource
adapter: revi.control.Controller, the live client's own) takes the measured client time,
as the client would. Policies:
- `revi-norf`: water-filling on the previous interval's measurements (the paper's REVI
  w/o RF); the first interval uses the assets' alone measurements;
- `revi-rf`: water-filling on an estimator's predictions (`c_pred`, `kbps_pred`);
- `fixed-k`: always the k first assets;
- `oracle`: in every interval, the least-kbps split whose true client time meets the
  target: the limit for prefixes under a hard per-interval constraint. (AIMD meets the
  target on average, constraint (3), so it can save more by overshooting some intervals.)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from revi.control.controller import Controller
from revi.control.extras import occlusion_aware_split
from revi.control.split import ORDERS, AssetEstimate, order_ids
from revi.profile.trace import AssetRow, SplitRow, Trace

POLICIES = ("revi-rf", "revi-norf", "fixed-k", "oracle")
TARGET_SHAPES = ("step", "triangle", "sine", "sawtooth")


def target_series(target: float | str, n: int, low: float = 0.2, high: float = 0.8) -> np.ndarray:
    """A constant target, or a time-varying one between low and high over n intervals."""
    if not isinstance(target, str):
        return np.full(n, float(target))
    u = np.arange(n) / max(n - 1, 1)
    shapes = {
        "step": np.where(u < 0.5, low, high),
        "triangle": low + (high - low) * (1 - np.abs(2 * u - 1)),
        "sine": low + (high - low) * (0.5 + 0.5 * np.sin(2 * np.pi * u)),
        "sawtooth": low + (high - low) * ((2 * u) % 1),
    }
    if target not in shapes:
        raise ValueError(f"target must be a number or one of {TARGET_SHAPES}, got {target!r}")
    return shapes[target]


@dataclass(frozen=True)
class Step:
    clip: str
    interval: int
    target: float
    theta: float
    k: int
    client_c: float
    kbps: float
    full_kbps: float

    def measured(self, budget: str) -> float:
        """What the budget holds: the client time, or the kbps over the full cloud's."""
        return self.kbps / self.full_kbps if budget == "kbps" else self.client_c


@dataclass(frozen=True)
class Summary:
    policy: str
    bitrate_saving: float  # 1 - sum(kbps) / sum(full-cloud kbps)
    mean_client_c: float
    tracking_error: float  # mean |client_c - target|
    over_target: float  # share of intervals whose client time was over the target
    steps: tuple[Step, ...]


def _estimates(rows: list[AssetRow], source: str) -> list[AssetEstimate]:
    out = []
    for r in rows:
        c, kbps = (r.c_pred, r.kbps_pred) if source == "pred" else (r.c_alone, r.kbps_alone)
        if c is None or kbps is None:
            raise ValueError(
                f"{r.clip}/{r.interval}/{r.asset}: the trace has no predictions "
                "(revi-rf needs an estimator's c_pred and kbps_pred)"
            )
        out.append(AssetEstimate(r.asset, r.distance, c, kbps, r.kbps_weights))
    return out


def simulate(
    trace: Trace,
    policy: str,
    target: float | str = 0.5,
    order: str = "nearest-first",
    k: int = 2,
    tracker: str = "moving-average",
    dither: bool = False,
    adapt: bool = False,
    ceiling: bool = False,
    budget: str = "time",
) -> Summary:
    """adapt: the resource adapter corrects the estimates' client times, as the live
    client does; ceiling: theta never above the target, as the live client's is (both
    off by default: the paper's policies have neither); budget: "time" (AIMD on theta,
    the paper's), "kbps" (its dual: the target is a share of the full cloud's kbps) or
    "deadline" (`revi.control.aimd.Deadline`). The summary's tracking error and share
    over target are in the budget's unit."""
    if policy not in POLICIES:
        raise ValueError(f"policy must be one of {POLICIES}, got {policy!r}")
    if order not in ORDERS:
        raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
    assets, splits = trace.index()
    steps: list[Step] = []
    for clip in trace.clips():
        intervals = trace.intervals(clip)
        targets = target_series(target, len(intervals))
        control = Controller(
            order,
            float(targets[0]),
            budget=budget,
            tracker=tracker,
            adapt=adapt,
            dither=dither,
            ceiling=ceiling,
        )
        previous: list[AssetRow] | None = None
        for t, interval in enumerate(intervals):
            rows = assets[(clip, interval)]
            options = [splits[(clip, interval, order, j)] for j in range(len(rows) + 1)]
            chosen, predicted_c = _choose(policy, rows, previous, options, control, targets[t], k)
            measured = chosen.kbps / chosen.full_cloud_kbps if budget == "kbps" else chosen.client_c
            control.observe(measured, float(targets[t]), predicted_c, chosen.client_c)
            steps.append(
                Step(
                    clip,
                    interval,
                    float(targets[t]),
                    control.theta,
                    chosen.k,
                    chosen.client_c,
                    chosen.kbps,
                    chosen.full_cloud_kbps,
                )
            )
            previous = rows
    total = sum(s.full_kbps for s in steps)
    return Summary(
        policy=policy,
        bitrate_saving=1 - sum(s.kbps for s in steps) / total if total else 0.0,
        mean_client_c=float(np.mean([s.client_c for s in steps])),
        tracking_error=float(np.mean([abs(s.measured(budget) - s.target) for s in steps])),
        over_target=float(np.mean([s.measured(budget) > s.target for s in steps])),
        steps=tuple(steps),
    )


def _choose(
    policy: str,
    rows: list[AssetRow],
    previous: list[AssetRow] | None,
    options: list[SplitRow],
    control: Controller,
    target: float,
    k: int,
) -> tuple[SplitRow, float]:
    """The policy's split and its predicted client time (what the adapter learns from)."""
    if policy == "fixed-k":
        return options[min(k, len(options) - 1)], 0.0
    if policy == "oracle":
        if control.budget == "kbps":  # the least client time within the kbps budget
            fitting = [o for o in options if o.kbps <= target * o.full_cloud_kbps]
            return min(fitting or options[-1:], key=lambda o: o.client_c), 0.0
        fitting = [o for o in options if o.client_c <= target] or options[:1]
        return min(fitting, key=lambda o: o.kbps), 0.0
    if policy == "revi-rf":
        estimates = _estimates(rows, "pred")
    else:  # revi-norf: last interval's measurements of the same assets
        measured = {r.asset: r for r in (previous or rows)}
        estimates = [
            AssetEstimate(
                r.asset,
                r.distance,
                measured.get(r.asset, r).c_alone,
                measured.get(r.asset, r).kbps_alone,
                r.kbps_weights,
            )
            for r in rows
        ]
    control.aim(target)
    split = control.decide(estimates, options[0].full_cloud_kbps)
    c = {e.id: e.c for e in estimates}
    return options[split.k], sum(c[a] for a in split.client_ids)


# ---- a synthetic trace, realistic in shape, so the simulator runs before real traces ----


def synthetic_trace(
    seed: int = 0, clips: int = 4, intervals: int = 24, characters: int = 9
) -> Trace:
    """Costs shaped like the kit's: the background costliest (about 40% of the render time
    and 45% of the video bits), characters differing in size and distance, estimators
    biased and noisy, and the whole drifting from interval to interval."""
    rng = np.random.default_rng(seed)
    asset_rows, split_rows = [], []
    for c in range(clips):
        clip = f"synthetic-{c}"
        size = rng.lognormal(0.0, 0.5, characters)  # per-character cost scale
        dist = rng.uniform(2.0, 10.0, characters)
        for t in range(intervals):
            dist = np.clip(dist + rng.normal(0, 0.3, characters), 1.0, 14.0)
            weight = size / dist  # nearer, bigger characters cost more
            char_c = 0.6 * weight / weight.sum() * rng.uniform(0.9, 1.1)
            char_kbps = 5500 * weight / weight.sum() * rng.uniform(0.85, 1.15)
            rows = [
                AssetRow(
                    clip,
                    t,
                    "background",
                    "background",
                    50.0,
                    0.4 * rng.uniform(0.95, 1.05),
                    4500 * rng.uniform(0.9, 1.1),
                    0.0,
                )
            ]
            rows += [
                AssetRow(
                    clip,
                    t,
                    f"char{j}",
                    "character",
                    float(dist[j]),
                    float(char_c[j]),
                    float(char_kbps[j]),
                    float(rng.uniform(20, 60)),
                )
                for j in range(characters)
            ]
            bias = rng.uniform(0.85, 1.2)  # an estimator's error for this interval
            rows = [
                replace(
                    r,
                    c_pred=r.c_alone * bias * rng.uniform(0.9, 1.1),
                    kbps_pred=r.kbps_alone * rng.uniform(0.8, 1.2),
                )
                for r in rows
            ]
            asset_rows += rows
            split_rows += _synthetic_outcomes(clip, t, rows, rng)
    return Trace(asset_rows, split_rows)


def _synthetic_outcomes(clip: str, t: int, rows: list[AssetRow], rng) -> list[SplitRow]:
    """What each split would measure: video of several assets shares some bits, render
    times carry a fixed per-frame cost, and a client-background mask costs extra bits."""
    full_kbps = 0.9 * sum(r.kbps_alone for r in rows)
    out = []
    by_id = {r.asset: r for r in rows}
    for order in ORDERS:
        seq = [by_id[a] for a in order_ids({r.asset: r.distance for r in rows}, order)]
        for k in range(len(seq) + 1):
            client, server = seq[:k], seq[k:]
            mask = 150.0 if order == "farthest-first" and server and k else 0.0
            server_kbps = 0.9 * sum(r.kbps_alone for r in server) + mask
            noise = rng.uniform(0.95, 1.08)
            client_c = (sum(r.c_alone for r in client) + 0.03 * bool(client)) * noise
            out.append(
                SplitRow(
                    clip,
                    t,
                    order,
                    k,
                    server_kbps,
                    sum(r.kbps_weights for r in client),
                    client_c,
                    full_kbps,
                    16.7,
                    99.0,
                )
            )
    return out


def load_trace(trace: str, seed: int = 0) -> Trace:
    """The trace folder `trace`, or the synthetic trace of `seed` for 'synthetic'."""
    return synthetic_trace(seed) if trace == "synthetic" else Trace.load(trace)


def sweep(
    trace: Trace, targets: list[float], order: str = "nearest-first", k: int = 2
) -> list[dict]:
    """The four policies side by side for each constant target."""
    out = []
    for theta in targets:
        row: dict = {"target": theta}
        for policy in POLICIES:
            s = simulate(trace, policy, theta, order, k)
            row[policy] = {
                "saving": round(s.bitrate_saving, 4),
                "client_c": round(s.mean_client_c, 4),
            }
        out.append(row)
    return out


def occlusion_report(trace: Trace, theta: float, order: str = "nearest-first") -> dict:
    """Predicted kbps of occlusion-aware splits against prefix water-filling, on the
    assets' alone measurements (the trace has outcomes for prefixes only)."""
    assets, _ = trace.index()
    savings = []
    for rows in assets.values():
        estimates = _estimates(rows, "alone")
        boxes = {r.asset: r.box for r in rows if r.box is not None}
        savings.append(occlusion_aware_split(estimates, boxes, theta, order).saving_over_prefixes)
    return {
        "target": theta,
        "order": order,
        "intervals": len(savings),
        "mean_saving_over_prefixes": round(float(np.mean(savings)), 4) + 0.0,  # never -0.0
    }


# ---- `revi simulate`'s reports ----

# The paper's constant client time targets, 0.05 to 0.85 (Figs. 5 and 7).
SWEEP_TARGETS = tuple(round(0.05 + 0.1 * i, 2) for i in range(9))
OCCLUSION_TARGETS = tuple(round(0.1 * i, 1) for i in range(1, 10))


def target_sweep(data: Trace, order: str = "nearest-first", k: int = 2) -> list[dict]:
    """The four policies' saving and client time at each of SWEEP_TARGETS."""
    return sweep(data, list(SWEEP_TARGETS), order, k)


def occlusion_sweep(data: Trace, order: str = "nearest-first") -> list[dict]:
    """Occlusion-aware splits against prefix water-filling at each of OCCLUSION_TARGETS."""
    return [occlusion_report(data, theta, order) for theta in OCCLUSION_TARGETS]


def policy_reports(
    data: Trace,
    policy: str = "all",
    target: float | str = 0.5,
    order: str = "nearest-first",
    k: int = 2,
    tracker: str = "moving-average",
    dither: bool = False,
) -> list[dict]:
    """Saving, mean client time and tracking error of `policy` ('all': each of POLICIES)
    at one target, a number or a time-varying shape."""
    policies = POLICIES if policy == "all" else (policy,)
    results = [simulate(data, p, target, order, k, tracker, dither) for p in policies]
    return [
        {
            "policy": r.policy,
            "bitrate_saving": round(r.bitrate_saving, 4),
            "mean_client_c": round(r.mean_client_c, 4),
            "tracking_error": round(r.tracking_error, 4),
            "over_target": round(r.over_target, 4),
        }
        for r in results
    ]
