"""The live client's clocks, as pure arithmetic on the times it is given (`now`, the
server's `ServerTimes`), so that lateness and latency are measured per frame and the
rules can be tested without a clock.

Two clocks:
- **due**: when the server was to make each frame, on the client's clock: the first
  frame's arrival minus its server-side lag (its send time after its due time), so a
  frame's latency (due to display) counts the server's render and encode, the network
  and the client's own work. The first frame's network time is taken as nought: exact on
  one machine up to that, an underestimate by it across a network.
- **playout**: when each frame is to be shown, starting with the first frame's arrival.
  A frame that comes to be shown more than a frame period after its slot is late: it is
  decoded (the streams predict from it) but not drawn, the last frame stays on screen,
  and the clock moves on by the lag, so one stall does not make every later frame late.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from revi.stream.wire import ServerTimes


class Playout:
    def __init__(self, fps: float):
        self.period = 1.0 / fps
        self.origin: float | None = None  # the due clock's frame 0
        self.start: float | None = None  # the playout clock's frame 0

    def arrive(self, frame: int, now: float, times: ServerTimes | None) -> float:
        """A frame's END arrived at `now`: seconds since the due clock's frame 0."""
        if self.origin is None:
            sent = times.send_ms / 1000 if times is not None else 0.0
            self.origin = now - sent - frame * self.period
            self.start = now - frame * self.period
        return now - self.origin

    def late(self, frame: int, now: float) -> bool:
        """Whether `frame`, about to be drawn at `now`, missed its slot by over a period
        (the clock then moves on by the lag)."""
        lag = now - (self.start + frame * self.period)
        if lag > self.period:
            self.start += lag
            return True
        return False

    def due(self, frame: int) -> float:
        """When `frame` was due, in seconds on the due clock."""
        return frame * self.period

    def seconds(self, now: float) -> float:
        return now - self.origin


def latency_percentiles(latencies_ms: Sequence[float]) -> dict[str, float] | None:
    """p50, p95 and p99 of the displayed frames' latencies (None: none measured)."""
    if not len(latencies_ms):
        return None
    values = np.percentile(np.asarray(latencies_ms, float), [50, 95, 99])
    return {name: float(v) for name, v in zip(("p50", "p95", "p99"), values, strict=True)}


def longest_stall_ms(display_s: Sequence[float]) -> float | None:
    """The longest gap between two frames displayed one after the other, in ms."""
    if len(display_s) < 2:
        return None
    return 1000 * float(np.max(np.diff(np.asarray(display_s, float))))
