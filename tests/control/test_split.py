"""Splits: water-filling, the exact optimum, the dual, fixed k (property tests)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from revi.control import (
    ORDERS,
    AssetEstimate,
    best_split,
    dual_split,
    fixed_k,
    set_time,
    subset_split,
    waterfill,
)
from revi.control.split import all_prefixes, ordered


@st.composite
def estimates(draw, good=True, max_size=9):
    n = draw(st.integers(0, max_size))
    out = []
    for i in range(n):
        b_vid = draw(st.floats(1.0, 5000.0))
        b_enc = draw(st.floats(0.0, b_vid * 0.99)) if good else draw(st.floats(0.0, 6000.0))
        out.append(
            AssetEstimate(
                id=f"a{i}",
                distance=draw(st.floats(0.1, 100.0)),
                c=draw(st.floats(0.0, 0.5)),
                b_vid=b_vid,
                b_enc=b_enc,
            )
        )
    return out


@settings(max_examples=300, deadline=None)
@given(estimates(), st.floats(0.0, 3.0), st.sampled_from(ORDERS))
def test_waterfill_equals_the_optimum_when_encoding_is_cheaper(es, theta, order):
    w = waterfill(es, theta, order)
    best = best_split(es, theta, order)
    assert best.waterfill_is_optimal
    assert w.client_ids == best.split.client_ids
    assert w.predicted_c <= theta + 1e-9


@settings(max_examples=200, deadline=None)
@given(estimates(good=False), st.floats(0.0, 3.0), st.sampled_from(ORDERS))
def test_splits_respect_the_order_and_the_optimum_is_never_worse(es, theta, order):
    seq = [e.id for e in ordered(es, order)]
    w = waterfill(es, theta, order)
    best = best_split(es, theta, order)
    for split in (w, best.split):
        assert list(split.client_ids) == seq[: split.k]  # a prefix of the order
        assert list(split.server_ids) == seq[split.k :]
    assert best.split.predicted_kbps <= w.predicted_kbps + 1e-6
    assert best.waterfill_is_optimal == all(e.b_enc < e.b_vid for e in es)


@settings(max_examples=200, deadline=None)
@given(estimates(good=False), st.floats(0.0, 50000.0), st.sampled_from(ORDERS))
def test_dual_never_exceeds_a_feasible_budget(es, budget, order):
    split = dual_split(es, budget, order)
    prefixes = all_prefixes(es, order)
    if any(p.predicted_kbps <= budget for p in prefixes):
        assert split.predicted_kbps <= budget + 1e-6
        assert (
            split.predicted_c
            <= min(p.predicted_c for p in prefixes if p.predicted_kbps <= budget) + 1e-9
        )
    else:
        # cumulative sums and per-prefix sums may differ in the last bit
        cheapest = min(p.predicted_kbps for p in prefixes)
        assert split.predicted_kbps == pytest.approx(cheapest, rel=1e-12, abs=1e-9)


def test_orders_and_fixed_k_on_a_worked_example():
    es = [
        AssetEstimate("bg", 50.0, 0.5, 3000.0, 0.0),
        AssetEstimate("near", 2.0, 0.1, 800.0, 20.0),
        AssetEstimate("mid", 5.0, 0.2, 600.0, 20.0),
    ]
    fg = waterfill(es, 0.35, "nearest-first")
    assert fg.client_ids == ("near", "mid") and fg.server_ids == ("bg",)
    assert fg.predicted_kbps == pytest.approx(3040.0) and fg.predicted_c == pytest.approx(0.3)
    bg = waterfill(es, 0.55, "farthest-first")
    assert bg.client_ids == ("bg",)  # stops at "mid", which does not fit
    assert fixed_k(es, 2, "nearest-first").client_ids == ("near", "mid")
    assert fixed_k(es, 9, "nearest-first").k == 3
    assert waterfill([], 1.0).k == 0
    with pytest.raises(ValueError, match="order"):
        waterfill(es, 1.0, "random")


def test_violated_requirement_is_reported():
    es = [AssetEstimate("a", 1.0, 0.1, 100.0, 500.0), AssetEstimate("b", 2.0, 0.1, 300.0, 1.0)]
    best = best_split(es, 1.0, "nearest-first")
    assert not best.waterfill_is_optimal and best.violations == ("a",)
    assert best.split.client_ids == ()  # taking "a" costs more than it saves
    assert waterfill(es, 1.0).client_ids == ("a", "b")


def test_any_set_skips_a_costly_near_asset_the_prefixes_must_take():
    """The still camera's case: the nearest character costs most to draw and saves least;
    the depth map composes any set, so the client takes the two behind it instead."""
    es = [
        AssetEstimate("room", 9.0, 0.30, 500.0, 0.0, background=True),
        AssetEstimate("edge", 1.0, 0.40, 150.0, 3.0),
        AssetEstimate("big", 2.0, 0.20, 700.0, 3.0),
        AssetEstimate("mid", 3.0, 0.15, 500.0, 3.0),
    ]
    prefix = waterfill(es, 0.4, "nearest-first")
    assert prefix.client_ids == ("edge",)
    fg = subset_split(es, 0.4, "nearest-first")
    assert set(fg.client_ids) == {"big", "mid"} and fg.predicted_c == pytest.approx(0.35)
    assert fg.predicted_kbps == pytest.approx(6 + 650)  # the room and "edge" stay as video
    assert "room" not in subset_split(es, 2.0, "nearest-first").client_ids  # never in fg
    bg = subset_split(es, 0.47, "farthest-first")
    assert bg.client_ids == ("room", "mid")  # the background first, then what fits
    assert subset_split(es, 0.2, "farthest-first").k == 0  # the background does not fit
    # The optimum over every set is never worse than the best prefix.
    for theta in np.linspace(0, 1.2, 13):
        for order in ORDERS:
            best = best_split(es, theta, order).split
            if order == "farthest-first" or "room" not in best.client_ids:
                assert subset_split(es, theta, order).predicted_kbps <= best.predicted_kbps + 1e-9


def test_any_set_falls_back_to_value_order_beyond_enumeration():
    many = [AssetEstimate(f"a{i:02d}", float(i), 0.05, 100.0 + i, 1.0) for i in range(20)]
    split = subset_split(many, 0.26, "nearest-first")
    assert split.k == 5 and set(split.client_ids) == {f"a{i}" for i in range(15, 20)}


def test_every_set_pays_the_fixed_cost_once():
    """The chain puts the cost of drawing anything at all into its first asset's price;
    a set without that asset still pays it, once."""
    es = [
        AssetEstimate("edge", 1.0, 0.40, 150.0, 3.0),  # 0.1 of it is the fixed cost
        AssetEstimate("big", 2.0, 0.20, 700.0, 3.0),
        AssetEstimate("mid", 3.0, 0.15, 500.0, 3.0),
    ]
    assert set_time(es, ["big", "mid"], "nearest-first", 0.1) == pytest.approx(0.45)
    assert set_time(es, ["edge", "big"], "nearest-first", 0.1) == pytest.approx(0.6)
    assert set_time(es, [], "nearest-first", 0.1) == 0.0
    split = subset_split(es, 0.4, "nearest-first", fixed=0.1)
    assert split.client_ids == ("big",) and split.predicted_c == pytest.approx(0.3)
    assert subset_split(es, 0.09, "nearest-first", fixed=0.1).k == 0
