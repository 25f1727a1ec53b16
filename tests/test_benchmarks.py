"""The benchmarks CI runs in their quick form: they run to the end and print what they
promise (their figures are machine-dependent and asserted nowhere)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]


def test_the_live_benchmark_runs_quick_and_prints_its_headline(tmp_path):
    """`benchmarks/live.py --quick --json`: the full cloud and REVI live on the streaming
    tests' stage, one object of the headline figures."""
    cmd = [sys.executable, ROOT / "benchmarks" / "live.py", "--quick", "--json", "--out", tmp_path]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    headline = json.loads(run.stdout.strip().splitlines()[-1])
    assert set(headline) == {
        "fps", "late_fraction", "stall_max_ms", "latency_ms", "server_cpu_ratio", "saving",
        "client_time", "vmaf", "vmaf_min", "vmaf_min_on_time",
    }  # fmt: skip
    assert headline["vmaf_min_on_time"] >= headline["vmaf_min"]
    assert headline["fps"] >= 1 and 0 <= headline["late_fraction"] <= 1
    assert set(headline["latency_ms"]) == {"p50", "p95", "p99"}
    assert headline["server_cpu_ratio"] > 0 and headline["vmaf"] > 0
    assert headline["client_time"] >= 0
    for run_name in ("full-cloud", "revi"):
        assert (tmp_path / run_name / "summary.json").exists()
