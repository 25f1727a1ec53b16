"""The realtime client's link meter: a budget that falls to the rate a full link
delivers and grows back while frames keep their schedule."""

import math

import pytest

from revi.stream.link import GROWTH, SHARE, LinkMeter

FPS = 30


def _interval(first: int, n: int, size: int, lag_per_frame: float = 0.0, lag0: float = 0.0):
    frames = list(range(first, first + n))
    arrivals = [f / FPS + lag0 + lag_per_frame * (f - first) for f in frames]
    return frames, [size] * n, arrivals


def test_frames_on_schedule_leave_an_unbounded_budget_unbounded():
    link = LinkMeter()
    assert link.observe(*_interval(0, 15, 3000), FPS) == math.inf


def test_a_full_link_sets_the_budget_to_a_share_of_what_it_delivered():
    # 3000-byte frames at 30 fps want 720 kbps; a link of 360 kbps makes each frame
    # arrive 1/30 s later than the one before it would have.
    link = LinkMeter()
    frames, sizes, arrivals = _interval(0, 15, 3000, lag_per_frame=1 / FPS)
    budget = link.observe(frames, sizes, arrivals, FPS)
    assert budget == pytest.approx(SHARE * 360, rel=0.05)
    # back on schedule (the split moved work to the client): it grows again
    assert link.observe(*_interval(15, 15, 500), FPS) == pytest.approx(budget * GROWTH)


def test_the_users_target_caps_the_budget():
    link = LinkMeter(ceiling=200.0, budget=200.0)
    assert link.observe(*_interval(0, 15, 500), FPS) == 200.0
    frames, sizes, arrivals = _interval(15, 15, 3000, lag_per_frame=1 / FPS)
    assert link.observe(frames, sizes, arrivals, FPS) == 200.0  # 288 > 200
