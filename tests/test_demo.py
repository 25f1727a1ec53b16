import json

import numpy as np
from PIL import Image

from revi.experiments.demo import LIVE_FULL_CLOUD, LIVE_REVI, PAPER_RUNS, DemoPlan, run_demo

from .conftest import STREAM_CLIP

# Ours and the paper's on one setting (the report's comparison of the pair), and Fig. 1;
# `make demo PAPER=1` runs all four, the other mode's sessions are tests/stream's.
TWO_RUNS = PAPER_RUNS[:2]


def test_demo_runs_the_whole_pipeline_and_writes_its_report(tmp_path):
    plan = DemoPlan(STREAM_CLIP, runs=TWO_RUNS)
    result = run_demo(tmp_path, plan=plan)
    strip = np.asarray(Image.open(tmp_path / "preview.png"))
    assert strip.shape == (54, 3 * 96, 3) and strip.std() > 5  # a picture, not a blank
    assert (tmp_path / "scene.glb").stat().st_size > 1000
    report = json.loads((tmp_path / "report.json").read_text())
    assert {a["kind"] for a in report["assets"]} == {"background", "character"}
    page = (tmp_path / "report.html").read_text()
    for run in TWO_RUNS:
        name = run.name
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        assert summary == result["runs"][name].to_json()
        assert (summary["mode"], summary["target_time"], summary["frames"]) == (
            run.mode,
            run.theta,
            16,
        )
        plot = np.asarray(Image.open(tmp_path / name / "report.png"))
        assert plot.std() > 5
        assert f"{name}/composite.mp4" in page and f"{name}/report.png" in page
    assert "the paper's configuration" in page
    fig = np.asarray(Image.open(tmp_path / "tradeoff-orbit" / "fig1.png"))
    assert fig.std() > 5 and "tradeoff-orbit/fig1.png" in page
    assert (tmp_path / "tradeoff-orbit" / "tradeoff.csv").stat().st_size > 100
    # The live pair: REVI and the plain full cloud in real time, at one calibrated rate.
    live = result["live"]
    assert live["fps"] >= 1 and set(live["runs"]) == {LIVE_REVI, LIVE_FULL_CLOUD}
    for name, run in ((LIVE_REVI, "revi"), (LIVE_FULL_CLOUD, "full-cloud")):
        summary = json.loads((tmp_path / "live" / run / "summary.json").read_text())
        assert summary["realtime"] and summary["full_cloud"] == (name == LIVE_FULL_CLOUD)
        assert summary["frames"] == 16 and summary["latency_ms"]["p95"] > 0
        timing = np.asarray(Image.open(tmp_path / "live" / run / "timing.png"))
        assert timing.std() > 5 and f"live/{run}/timing.png" in page
    assert live["revi_over_full_cloud"]["server_cpu_ratio"] > 0
    assert "Live, against the plain full cloud" in page
