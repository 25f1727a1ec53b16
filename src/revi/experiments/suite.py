"""The paper's experiments on a profiled suite: the tables behind Figs. 1, 5 and 6.

- Fig. 1: per TPV clip, every prefix split of both modes' orders, its kbps and client
  time averaged over the clip's intervals.
- Fig. 5 (and the supplement's FPV and VR panels), Exp. 1: per setting, WINDOWS windows
  of WINDOW_INTERVALS intervals sampled from its clips (as the paper samples 100 clips),
  every policy at every constant target, in both modes.
- Fig. 6, Exp. 2: the TPV clips chained into one long session (the paper's
  client-foreground TPV data with REVI w/o RF) under time-varying targets, for the time
  budget and its bitrate dual, per tracker and with dithering on and off; and the
  hard-deadline mode against AIMD.

Everything is replayed by the simulator (`revi.experiments.simulate`) on the measured
trace: no figure is computed from anything but the profile.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from revi.control.split import MODE_ORDER, MODES
from revi.experiments.simulate import SWEEP_TARGETS, TARGET_SHAPES, simulate
from revi.profile.trace import Trace

SETTINGS = ("tpv", "fpv", "vr")
FIXED_CHARACTERS = (2, 4, 6, 8, 9)
EXP1_TARGETS = (0.3, 0.5, 0.7)
TARGETS = tuple(sorted(set(SWEEP_TARGETS) | set(EXP1_TARGETS)))
WINDOWS = 100
WINDOW_INTERVALS = 3
CHAIN_INTERVALS = 48  # Exp. 2's session: the TPV clips back to back, repeated to this
TRACKERS = ("moving-average", "kalman")
SPIKE = 0.25  # an interval more than 25% over its target is an overshoot spike


def setting_of(clip: str) -> str:
    return clip.split("-")[0]


def _by_clip(trace: Trace) -> tuple[dict, dict]:
    assets: dict = {}
    splits: dict = {}
    for r in trace.assets:
        assets.setdefault(r.clip, []).append(r)
    for r in trace.splits:
        splits.setdefault(r.clip, []).append(r)
    return assets, splits


def windows(
    trace: Trace, setting: str, n: int = WINDOWS, length: int = WINDOW_INTERVALS, seed: int = 0
) -> Trace:
    """`n` windows of `length` consecutive intervals (fewer where a clip is shorter),
    each from one of the setting's clips drawn at random, as clips of their own."""
    clips = [c for c in trace.clips() if setting_of(c) == setting]
    if not clips:
        raise ValueError(f"the trace has no {setting} clip")
    assets, splits = _by_clip(trace)
    rng = np.random.default_rng(seed)
    out_assets, out_splits = [], []
    for i in range(n):
        clip = clips[int(rng.integers(len(clips)))]
        intervals = trace.intervals(clip)
        span = min(length, len(intervals))
        start = int(rng.integers(len(intervals) - span + 1))
        chosen = set(intervals[start : start + span])
        name = f"{clip}#{i:03d}"
        out_assets += [replace(r, clip=name) for r in assets[clip] if r.interval in chosen]
        out_splits += [replace(r, clip=name) for r in splits[clip] if r.interval in chosen]
    return Trace(out_assets, out_splits)


def chain(trace: Trace, setting: str = "tpv", intervals: int = CHAIN_INTERVALS) -> Trace:
    """The setting's clips back to back as one session (`setting`-chain), repeated until
    it has at least `intervals` intervals."""
    clips = [c for c in trace.clips() if setting_of(c) == setting]
    assets, splits = _by_clip(trace)
    out_assets, out_splits, t = [], [], 0
    name = f"{setting}-chain"
    while t < intervals:
        for clip in clips:
            for i in trace.intervals(clip):
                out_assets += [
                    replace(r, clip=name, interval=t) for r in assets[clip] if r.interval == i
                ]
                out_splits += [
                    replace(r, clip=name, interval=t) for r in splits[clip] if r.interval == i
                ]
                t += 1
    return Trace(out_assets, out_splits)


def policies(trace: Trace) -> list[tuple[str, str, int]]:
    """(label, simulator policy, k) of Fig. 5: REVI w/ RF (where the trace has
    predictions), REVI w/o RF, fixed characters, the oracle."""
    out = []
    if all(r.c_pred is not None for r in trace.assets):
        out.append(("REVI w/ RF", "revi-rf", 0))
    out.append(("REVI w/o RF", "revi-norf", 0))
    out += [(f"fixed {n}", "fixed-k", n) for n in FIXED_CHARACTERS]
    out.append(("oracle", "oracle", 0))
    return out


def fixed_k(mode: str, characters: int) -> int:
    """The simulator's prefix length for a client of `characters` characters: in
    client-background the background comes first (it is the farthest)."""
    return characters + (mode == "client-background")


def policy_sweep(trace: Trace, seed: int = 0) -> list[dict]:
    """Fig. 5's points: per setting, mode, policy and target, the saving against the
    full cloud and the mean client time over the setting's windows."""
    rows = []
    for setting in SETTINGS:
        if not any(setting_of(c) == setting for c in trace.clips()):
            continue
        sampled = windows(trace, setting, seed=seed)
        for mode in MODES:
            order = MODE_ORDER[mode]
            for label, policy, k in policies(trace):
                for theta in TARGETS:
                    s = simulate(sampled, policy, theta, order, fixed_k(mode, k))
                    rows.append(
                        {
                            "setting": setting,
                            "mode": mode,
                            "policy": label,
                            "target": theta,
                            "saving": round(s.bitrate_saving, 4),
                            "client_c": round(s.mean_client_c, 4),
                            "over_target": round(s.over_target, 4),
                        }
                    )
    return rows


def tradeoff_curves(trace: Trace) -> list[dict]:
    """Fig. 1's points: per TPV clip, mode and k, the mean client time and the kbps as a
    share of the full cloud's, over the clip's intervals."""
    rows = []
    for clip in trace.clips():
        if setting_of(clip) != "tpv":
            continue
        splits = [r for r in trace.splits if r.clip == clip]
        full = float(np.mean([r.full_cloud_kbps for r in splits]))
        for mode in MODES:
            order = MODE_ORDER[mode]
            for k in sorted({r.k for r in splits if r.order == order}):
                at = [r for r in splits if r.order == order and r.k == k]
                kbps = float(np.mean([r.kbps for r in at]))
                rows.append(
                    {
                        "clip": clip,
                        "mode": mode,
                        "k": k,
                        "client_c": round(float(np.mean([r.client_c for r in at])), 4),
                        "kbps": round(kbps, 1),
                        "kbps_share": round(kbps / full, 4),
                        "vmaf": round(float(np.mean([r.composite_vmaf for r in at])), 2),
                    }
                )
    return rows


def tracking(trace: Trace) -> tuple[list[dict], dict]:
    """Exp. 2 on the TPV chain, client-foreground, REVI w/o RF: per budget (time, its
    kbps dual, and the hard deadline), target shape, tracker and dithering, the mean
    |measured - target| / target, the share of intervals over the target and of spikes
    (over by more than SPIKE), and the saving. Also each run's series, for the plot."""
    session = chain(trace)
    rows, series = [], {}
    runs = [("time", t, d) for t in TRACKERS for d in (False, True)]
    runs += [("kbps", t, False) for t in TRACKERS] + [("deadline", "moving-average", False)]
    for shape in TARGET_SHAPES:
        for budget, tracker, dither in runs:
            s = simulate(
                session,
                "revi-norf",
                shape,
                "nearest-first",
                tracker=tracker,
                dither=dither,
                budget=budget,
            )
            measured = np.array([x.measured(budget) for x in s.steps])
            target = np.array([x.target for x in s.steps])
            rows.append(
                {
                    "budget": budget,
                    "shape": shape,
                    "tracker": tracker,
                    "dither": dither,
                    "intervals": len(measured),
                    "relative_error": round(float(np.mean(np.abs(measured - target) / target)), 4),
                    "over_target": round(float(np.mean(measured > target)), 4),
                    "spikes": round(float(np.mean(measured > (1 + SPIKE) * target)), 4),
                    "saving": round(s.bitrate_saving, 4),
                }
            )
            series[(budget, shape, tracker, dither)] = (target, measured)
    return rows, series
