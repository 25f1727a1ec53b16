"""`revi simulate`'s reports: control policies replayed on a trace, over the paper's sweep
of client time targets (Figs. 5 and 7), at one target, and the occlusion-aware splits."""

from __future__ import annotations

from revi.control.simulate import POLICIES, occlusion_report, simulate, sweep, synthetic_trace
from revi.control.trace import Trace

# The paper's constant client time targets, 0.05 to 0.85 (Figs. 5 and 7).
SWEEP_TARGETS = tuple(round(0.05 + 0.1 * i, 2) for i in range(9))
OCCLUSION_TARGETS = tuple(round(0.1 * i, 1) for i in range(1, 10))


def load_trace(trace: str, seed: int = 0) -> Trace:
    """The trace folder `trace`, or the synthetic trace of `seed` for 'synthetic'."""
    return synthetic_trace(seed) if trace == "synthetic" else Trace.load(trace)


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
        }
        for r in results
    ]
