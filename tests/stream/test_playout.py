"""The live client's clocks (revi.stream.playout): lateness, latency and stalls from the
times a frame carries, without a clock."""

from __future__ import annotations

import pytest

from revi.stream.playout import Playout, latency_percentiles, longest_stall_ms
from revi.stream.wire import ProtocolError, ServerTimes


def test_the_due_clock_starts_at_the_first_frames_server_lag():
    """The first frame was sent 30 ms after it was due: the due clock's frame 0 is 30 ms
    before its arrival, so a later frame's latency counts the server's part too."""
    playout = Playout(fps=10)
    times = ServerTimes(0.0, 20.0, 25.0, 30.0)
    assert playout.arrive(0, now=5.0, times=times) == pytest.approx(0.030)
    assert playout.arrive(3, now=5.35, times=times) == pytest.approx(0.380)
    assert playout.due(3) == pytest.approx(0.3)
    assert playout.seconds(5.4) - playout.due(3) == pytest.approx(0.13)


def test_a_frame_over_a_period_behind_its_slot_is_late_and_moves_the_clock():
    """Slots start with the first frame's arrival; a frame drawn more than a period after
    its slot is late, and the clock moves by its lag, so the next frame on time is not."""
    playout = Playout(fps=10)
    playout.arrive(0, now=1.0, times=None)
    assert not playout.late(0, now=1.0)
    assert not playout.late(1, now=1.19)  # 90 ms behind its slot: within a period
    assert playout.late(2, now=1.5)  # 300 ms behind: late, the clock moves 300 ms
    assert not playout.late(3, now=1.6)  # on the moved clock it is on time
    assert playout.late(4, now=1.81)


def test_latency_percentiles_and_the_longest_stall():
    assert latency_percentiles([]) is None and longest_stall_ms([0.0]) is None
    figures = latency_percentiles([float(x) for x in range(1, 101)])
    assert figures["p50"] == pytest.approx(50.5) and figures["p99"] == pytest.approx(99.01)
    assert longest_stall_ms([0.0, 0.1, 0.2, 0.65, 0.7]) == pytest.approx(450.0)


def test_server_times_round_trip_and_a_wrong_payload_is_a_protocol_error():
    times = ServerTimes(1.5, 12.25, 14.0, 14.5)
    assert ServerTimes.unpack(times.pack()) == times
    assert ServerTimes.unpack(b"") is None
    with pytest.raises(ProtocolError, match="END chunk of 3 bytes"):
        ServerTimes.unpack(b"abc")
