import json
import subprocess
import sys

import numpy as np
import pytest

from revi.experiments.simulate import (
    POLICIES,
    TARGET_SHAPES,
    simulate,
    sweep,
    synthetic_trace,
    target_series,
)
from revi.profile.trace import Trace


@pytest.fixture(scope="module")
def trace():
    return synthetic_trace(seed=1, clips=2, intervals=16, characters=6)


def test_trace_round_trips_through_csv(trace, tmp_path):
    trace.save(tmp_path)
    again = Trace.load(tmp_path)
    assert again.assets == trace.assets and again.splits == trace.splits
    (tmp_path / "splits.csv").write_text("clip,interval\nx,notanumber\n")
    with pytest.raises(ValueError, match="line 2"):
        Trace.load(tmp_path)


def test_synthetic_trace_is_shaped_like_the_kit(trace):
    first = [r for r in trace.assets if r.clip == trace.clips()[0] and r.interval == 0]
    bg = next(r for r in first if r.kind == "background")
    chars = [r for r in first if r.kind == "character"]
    assert bg.c_alone > max(r.c_alone for r in chars)  # the background costs most
    assert bg.kbps_alone > max(r.kbps_alone for r in chars)
    assert len({round(r.c_alone, 4) for r in chars}) == len(chars)  # costs differ per asset
    later = [r for r in trace.assets if r.clip == bg.clip and r.interval == 1]
    assert any(a.c_alone != b.c_alone for a, b in zip(first, later, strict=True))  # drift


def test_adaptive_policies_save_more_as_the_target_rises(trace):
    rows = sweep(trace, [0.2, 0.5, 0.8])
    for policy in ("revi-rf", "revi-norf", "oracle"):
        savings = [r[policy]["saving"] for r in rows]
        assert savings == sorted(savings), policy
    assert len({r["fixed-k"]["saving"] for r in rows}) == 1  # fixed-k does not adapt
    for r in rows:
        assert abs(r["revi-norf"]["client_c"] - r["target"]) < 0.12  # AIMD meets it on average


def test_oracle_never_exceeds_the_target_and_time_varying_targets(trace):
    s = simulate(trace, "oracle", 0.5)
    assert all(step.client_c <= 0.5 or step.k == 0 for step in s.steps)
    for shape in ("step", "triangle", "sine", "sawtooth"):
        series = target_series(shape, 16)
        assert series.min() >= 0.2 and series.max() <= 0.8 and np.ptp(series) > 0.3
        tracked = simulate(trace, "revi-norf", shape, tracker="kalman")
        assert tracked.tracking_error < 0.25
    with pytest.raises(ValueError, match="policy"):
        simulate(trace, "random", 0.5)


def test_every_policy_plays_every_interval_and_fixed_k_keeps_its_k(trace):
    """Each policy decides each of the trace's 32 intervals; fixed-k never moves, the
    others follow the costs."""
    for policy in POLICIES:
        s = simulate(trace, policy, 0.5, k=3)
        assert s.policy == policy and len(s.steps) == 2 * 16
        ks = {step.k for step in s.steps}
        assert (ks == {3}) if policy == "fixed-k" else (len(ks) > 1), (policy, ks)


def test_cli_simulate_sweep_json():
    out = subprocess.run(
        [sys.executable, "-m", "revi.cli", "simulate", "synthetic", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    assert [r["target"] for r in rows] == [0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85]
    assert set(rows[0]) == {"target", *POLICIES}


@pytest.mark.parametrize("target", [0.5, *TARGET_SHAPES])
def test_the_deadline_mode_holds_nearly_every_interval_under_the_target(target):
    """On Fig. 6's target shapes: at most 5% of intervals over, where AIMD on the mean
    runs over in about half of them; the price is saving."""
    trace = synthetic_trace(seed=3, clips=8, intervals=60)
    held = simulate(trace, "revi-norf", target, adapt=True, budget="deadline")
    mean = simulate(trace, "revi-norf", target, adapt=True)
    assert held.over_target <= 0.05 < mean.over_target
    assert held.bitrate_saving < mean.bitrate_saving
