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


def test_a_frame_the_link_held_lowers_the_budget_within_the_interval():
    """Mid-interval: a frame that waited over 2 periods longer than the quickest one, at
    a rate under the stream's, sets the budget to a share of that rate at once; waits
    the link's delay explains (jitter under 2 periods, a resent packet) do not."""
    fps, size = 2, 1900  # the netns bandwidth cut: 30.4 kbps into a 10.6 kbps link
    stream = 8 * size * fps / 1000
    link = LinkMeter()
    assert link.frame(size, 0.0, False, stream, fps) is None  # the quickest so far
    assert link.frame(size, 0.9, False, stream, fps) is None  # jitter: 1.8 periods
    held = link.frame(size, 1.43, False, stream, fps)  # 2.9 periods: the link held it
    assert held == pytest.approx(SHARE * 8 * size / 1000 / 1.43) and link.budget == held
    # After a frame the server dropped (the link held the one before): any wait says so,
    # but only a rate under the stream's is the link's.
    link = LinkMeter()
    link.frame(size, 0.0, False, stream, fps)
    assert link.frame(size, 0.73, True, stream, fps) == pytest.approx(
        SHARE * 8 * size / 1000 / 0.73
    )
    assert LinkMeter().frame(size, 0.05, True, stream, fps) is None  # 304 kbps: not the link
