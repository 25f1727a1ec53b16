"""Render-time measurement: per asset, whole scene, and how far times add up.

REVI's estimators assume that the time to render a set of assets is the sum of their own
times. `additivity_error` = |c(S) - sum_a c(a)| / c(S) over random subsets S says how far
that holds on this machine (a fixed per-frame cost, such as clearing and reading back the
frame, makes sums overshoot).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from revi.render.layer import RenderSession


@dataclass
class Timing:
    median_ms: float
    p90_ms: float


def _time(session: RenderSession, frames: Sequence[int], visible: Sequence[str]) -> Timing:
    # Each set is timed alone (its own shadows only), as the paper times assets alone.
    ms = [1000 * session.render(f, visible=visible, shadow_casters=visible).seconds for f in frames]
    return Timing(round(float(np.median(ms)), 3), round(float(np.percentile(ms, 90)), 3))


def time_scene(
    session: RenderSession,
    assets: Sequence[str],
    frames: Sequence[int],
    subsets: int = 6,
    seed: int = 0,
) -> dict:
    """Per-asset and whole-scene ms per frame, and the additivity error of random subsets."""
    per_asset = {a: _time(session, frames, [a]) for a in assets}
    whole = _time(session, frames, list(assets))
    rng = np.random.default_rng(seed)
    errors = []
    for _ in range(subsets):
        size = int(rng.integers(2, len(assets) + 1)) if len(assets) > 1 else 1
        subset = sorted(rng.choice(list(assets), size=size, replace=False).tolist())
        measured = _time(session, frames, subset).median_ms
        summed = sum(per_asset[a].median_ms for a in subset)
        errors.append(
            {
                "assets": subset,
                "measured_ms": measured,
                "sum_ms": round(summed, 3),
                "error": round(abs(measured - summed) / measured, 4),
            }
        )
    return {
        "frames": len(frames),
        "per_asset": {a: asdict(t) for a, t in per_asset.items()},
        "scene": asdict(whole),
        "sum_of_assets_ms": round(sum(t.median_ms for t in per_asset.values()), 3),
        "additivity": {
            "mean_error": round(float(np.mean([e["error"] for e in errors])), 4),
            "max_error": round(float(np.max([e["error"] for e in errors])), 4),
            "subsets": errors,
        },
    }
