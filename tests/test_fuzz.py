"""A bounded fuzzing run of every parser (benchmarks/fuzz.py runs 10,000 cases each)."""

from tests.fixtures.fuzzing import run_all


def test_no_parser_crashes_or_stalls_on_mutated_input():
    reports = run_all(cases=300, seed=0)
    assert len(reports) == 11
    for r in reports:
        assert r["cases"] == 300 and r["crashes"] == 0 and r["over_budget"] == 0, r
        assert r["slowest_ms"] < 1000, r
    # The mutations reach past the first check: some cases still parse.
    assert sum(r["accepted"] for r in reports) > 0
