"""The hard-deadline mode against AIMD on the moving average (the paper's), on Fig. 6's
target shapes and a constant 0.5: the share of intervals whose client time ran over
the target, the mean client time and the saving, replayed on synthetic traces by the
simulator (REVI w/o RF, the resource adapter on). Prints JSON.

The deadline mode (`Controller(budget="deadline")`, `revi.control.aimd.Deadline`) plans
at a learned margin under each interval's target. Goal: at most 5% of intervals over the
target on every shape, and what that costs in saving against AIMD."""

from __future__ import annotations

import json

from revi.experiments.simulate import TARGET_SHAPES, simulate, synthetic_trace

BUDGETS = ("time", "deadline")


def main() -> None:
    trace = synthetic_trace(seed=3, clips=8, intervals=60)
    rows = []
    for target in (0.5, *TARGET_SHAPES):
        for budget in BUDGETS:
            s = simulate(trace, "revi-norf", target, "nearest-first", adapt=True, budget=budget)
            rows.append(
                {
                    "target": target,
                    "budget": budget,
                    "over_target": round(s.over_target, 4),
                    "mean_client_c": round(s.mean_client_c, 4),
                    "bitrate_saving": round(s.bitrate_saving, 4),
                }
            )
    print(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
