import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from revi.control import Aimd, AssetEstimate, Kalman, MovingAverage, ResourceAdapter


def test_aimd_is_equation_4():
    a = Aimd(theta0=0.5)
    assert a.update(tracked=0.3, target=0.5) == pytest.approx(0.6)
    assert a.update(tracked=0.7, target=0.5) == pytest.approx(0.54)
    assert a.update(tracked=0.5, target=0.5) == pytest.approx(0.486)  # >= target: decrease


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 5), st.floats(0, 2)), max_size=200), st.floats(0.01, 1.5))
def test_aimd_stays_positive_and_bounded(steps, theta0):
    a = Aimd(theta0=theta0)
    for tracked, target in steps:
        theta = a.update(tracked, target)
        assert a.theta_min <= theta <= a.theta_max


def test_aimd_rejects_bad_parameters():
    with pytest.raises(ValueError):
        Aimd(theta0=0.5, beta=1.2)


def test_trackers_follow_the_signal():
    ma = MovingAverage(window=3)
    assert [ma.update(v) for v in (1, 2, 3, 4)] == [1, 1.5, 2, 3]
    k = Kalman(process_var=1e-3, measurement_var=1e-2)
    values = [k.update(0.5 + (0.05 if i % 2 else -0.05)) for i in range(200)]
    assert abs(values[-1] - 0.5) < 0.02  # noise averaged away
    for _ in range(100):
        k.update(0.8)
    assert abs(k.value - 0.8) < 0.01  # and a step is followed


def test_resource_adapter_learns_a_slower_client():
    adapter = ResourceAdapter(rate=0.3)
    for _ in range(30):
        adapter.update(predicted_c=0.2, measured_c=0.4)
    assert adapter.factor == pytest.approx(2.0, rel=1e-3)
    (corrected,) = adapter.correct([AssetEstimate("a", 1.0, 0.1, 10.0, 1.0)])
    assert corrected.c == pytest.approx(0.2, rel=1e-3)
    adapter.update(0.0, 1.0)  # a zero prediction carries no information
    assert math.isfinite(adapter.factor)


def test_the_deadline_margin_shrinks_over_the_target_and_creeps_back():
    from revi.control.aimd import Deadline

    d = Deadline()
    d.target = 0.5
    assert d.theta == pytest.approx(0.4)  # starts at 0.8 of the target
    d.update(0.6, 0.5)  # over: margin x 0.7
    assert d.margin == pytest.approx(0.56)
    d.update(0.3, 0.5)  # under: + 0.01
    assert d.margin == pytest.approx(0.57)
    d.target = 0.2  # a new target takes effect at once
    assert d.theta == pytest.approx(0.114)
    for _ in range(100):
        d.update(0.0, 0.5)
    assert d.margin == 1.0  # never above the target itself
    with pytest.raises(ValueError, match="Deadline needs"):
        Deadline(decrease=1.0)
