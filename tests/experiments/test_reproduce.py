"""`revi experiments run` on a tiny suite, and the pieces its figures are made of."""

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from revi.experiments import suite
from revi.experiments.reproduce import run_experiments
from revi.experiments.simulate import simulate, synthetic_trace
from revi.profile.trace import Trace
from revi.scene.scenarios import write_scene

from ..conftest import TINY_CLIP

CLIPS = (("tpv-room-orbit", "room", 3), ("tpv-street-still", "street", 4), ("vr-room-3", "room", 5))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """Three tiny clips of two intervals each, as a suite of the small scale."""
    out = tmp_path_factory.mktemp("experiments")
    specs = [
        TINY_CLIP.model_copy(update={"name": n, "background": bg, "seed": seed, "interval": 4})
        for n, bg, seed in CLIPS
    ]
    for spec in specs:
        write_scene(spec, out / "suite" / spec.name, glb=False)
    (out / "suite" / "suite.json").write_text(json.dumps([s.model_dump() for s in specs]))
    return out, run_experiments("small", out, progress=False)


def _rows(path):
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_experiments_run_writes_every_figure_and_the_report(tiny_run):
    out, result = tiny_run
    assert result["complete"] and result["profile"]["shards"] == 6
    for name in ("fig1_prefixes", "fig5_tpv", "fig5_vr", "fig6_tracking", "fig3a_mse"):
        assert (out / f"{name}.png").stat().st_size > 10_000, name
    assert not (out / "fig5_fpv.png").exists()  # no FPV clip in this suite
    fig5 = _rows(out / "fig5_policies.csv")
    policies = {r["policy"] for r in fig5}
    assert {"REVI w/ RF", "REVI w/o RF", "fixed 2", "fixed 9", "oracle"} <= policies
    assert len(fig5) == 2 * 2 * len(policies) * len(suite.TARGETS)  # settings x modes
    for r in fig5:
        assert float(r["client_c"]) >= 0 and float(r["saving"]) <= 1
    exp1 = _rows(out / "exp1_table.csv")
    assert {"saving@0.3", "c@0.5", "saving@0.7", "paper"} <= set(exp1[0])
    assert any(r["paper"] for r in exp1)
    # The oracle meets the target in every interval; everything on the client saves most.
    oracle = [r for r in fig5 if r["policy"] == "oracle"]
    assert all(float(r["client_c"]) <= float(r["target"]) + 1e-9 for r in oracle)
    tracking = _rows(out / "fig6_tracking.csv")
    assert {r["budget"] for r in tracking} == {"time", "kbps", "deadline"}
    assert {r["shape"] for r in tracking} == {"step", "triangle", "sine", "sawtooth"}
    held = json.loads((out / "estimators" / "held_out.json").read_text())
    assert held["held_out_clips"] == ["tpv-street-still"]
    assert set(held["models"]) == {"previous interval", "rf", "svr", "gbm", "delta"}
    assert all(np.isfinite(m["kbps"]["mae"]) for m in held["models"].values())
    page = (out / "report.html").read_text()
    for text in ("Experiment 1", "Fig. 6", "held-out background", "36x", "60% saving"):
        assert text in page, text


def test_experiments_refuse_a_folder_of_another_scale(tiny_run):
    out, _ = tiny_run
    with pytest.raises(ValueError, match="small scale"):
        run_experiments("medium", out, progress=False)


def _named(trace: Trace, names) -> Trace:
    """The synthetic trace's clips renamed as suite clips."""
    rename = dict(zip(trace.clips(), names, strict=False))
    keep = set(rename)
    return Trace(
        [replace(r, clip=rename[r.clip]) for r in trace.assets if r.clip in keep],
        [replace(r, clip=rename[r.clip]) for r in trace.splits if r.clip in keep],
    )


def test_windows_sample_consecutive_intervals_of_the_settings_clips():
    trace = _named(synthetic_trace(clips=3, intervals=6), ["tpv-a", "tpv-b", "fpv-a"])
    sampled = suite.windows(trace, "tpv", n=20, length=3, seed=1)
    assert len(sampled.clips()) == 20
    for clip in sampled.clips():
        assert clip.split("#")[0] in ("tpv-a", "tpv-b")
        intervals = sampled.intervals(clip)
        assert len(intervals) == 3 and np.all(np.diff(intervals) == 1)
    again = suite.windows(trace, "tpv", n=20, length=3, seed=1)
    assert again.splits == sampled.splits  # seeded
    with pytest.raises(ValueError, match="no vr clip"):
        suite.windows(trace, "vr")


def test_the_chain_plays_the_settings_clips_back_to_back():
    trace = _named(synthetic_trace(clips=3, intervals=5), ["tpv-a", "tpv-b", "vr-a"])
    session = suite.chain(trace, "tpv", intervals=12)
    assert session.clips() == ["tpv-chain"]
    assert session.intervals("tpv-chain") == list(range(20))  # 2 clips x 5, twice
    first = [r for r in session.splits if r.interval == 5 and r.k == 0]
    assert first[0].full_cloud_kbps == next(
        r.full_cloud_kbps for r in trace.splits if (r.clip, r.interval, r.k) == ("tpv-b", 0, 0)
    )


def test_the_kbps_budget_holds_the_share_of_the_full_cloud():
    trace = synthetic_trace(clips=2, intervals=40)
    s = simulate(trace, "revi-norf", 0.5, "nearest-first", budget="kbps")
    shares = [x.measured("kbps") for x in s.steps]
    assert abs(float(np.mean(shares)) - 0.5) < 0.1
    assert s.tracking_error == pytest.approx(np.mean(np.abs(np.array(shares) - 0.5)))
    oracle = simulate(trace, "oracle", 0.5, "nearest-first", budget="kbps")
    assert all(x.kbps <= 0.5 * x.full_kbps + 1e-9 for x in oracle.steps)
