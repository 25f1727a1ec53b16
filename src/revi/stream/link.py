"""The link's throughput, as a realtime client sees it: a bitrate budget that follows it.

The server paces frames at fps and the kernel's buffers absorb a burst, so arrival times
tell the link's rate only when it is the bottleneck: frames then arrive later and later
than their schedule, within the interval (a stall at an interval's start, the server's
CRF search, delays its frames alike and is not the link). Over an interval whose frames
fell behind, the bits received over the time they took to arrive is the link's rate,
and the budget drops to `SHARE` of it (room for the queue to drain). Over an interval
that kept its schedule the budget grows by `GROWTH` (multiplicative increase: a link
that came back is found in a few intervals), up to the user's own target if any.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

SHARE = 0.8  # of the measured rate: the budget leaves the queue room to drain
GROWTH = 1.05  # per interval on schedule: back up to a link that widened, slowly (at 1.25 the
# budget overshot a narrower link again four intervals after it had found it)
# Frames lost to the schedule over an interval that say the link is full: 2, or 15% of
# the interval's span where that is fewer (8-frame intervals at 2 fps: a stream 28% over
# a tbf link fell 2.2 frames behind in 7, and 2 alone missed it for four intervals).
BEHIND_FRAMES, BEHIND_SHARE = 2.0, 0.15
# Within an interval: a frame that spent this many frame periods more in the link than
# the quickest one did waited behind a queue (100 +- 50 ms of jitter is under 2 periods
# up to 10 fps). Over a narrower link the first frame the link holds says so at once (a
# stream 2.9x its link: 2.9 periods).
HELD_PERIODS = 2.0


@dataclass
class LinkMeter:
    """A bitrate budget (kbps) that follows the link; `ceiling`: the user's target
    (inf: none)."""

    ceiling: float = math.inf
    budget: float = math.inf
    measured: list[float] = field(default_factory=list)  # kbps, the intervals behind
    quickest: float = math.inf  # the least time a frame took from its send to its arrival (s)

    def observe(
        self, frames: Sequence[int], sizes: Sequence[int], arrivals: Sequence[float], fps: int
    ) -> float:
        """An interval's frames: their indices, sizes (bytes) and arrival times (seconds,
        any origin). Returns the budget for the next interval."""
        if not sizes:
            return self.budget
        span = max(arrivals[-1] - arrivals[0] + 1.0 / fps, 1e-3)  # + the first's own
        rate = 8 * sum(sizes) / 1000 / span
        behind = (arrivals[-1] - arrivals[0]) * fps - (frames[-1] - frames[0])  # frames
        if behind > min(BEHIND_FRAMES, BEHIND_SHARE * (frames[-1] - frames[0])):
            self.measured.append(rate)
            self.budget = min(SHARE * rate, self.ceiling)
        elif math.isfinite(self.budget):
            self.budget = min(self.budget * GROWTH, self.ceiling)
        return self.budget

    def frame(
        self, size: int, transit: float, after_drop: bool, stream_kbps: float, fps: float
    ) -> float | None:
        """A frame as it arrived, within its interval: `size` bytes, `transit` seconds
        from its send to its arrival (up to a constant: the clocks' offset), `after_drop`:
        the server dropped the frame before it (the link still held one it had sent),
        `stream_kbps`: the stream's rate on this split. Returns a lower budget when the
        link cannot carry the stream now: the frame waited in it (HELD_PERIODS, or a
        dropped frame before it), and the rate it came at (its bytes over its wait) is
        under the stream's. None otherwise."""
        self.quickest = min(self.quickest, transit)
        waited = transit - self.quickest
        if waited <= HELD_PERIODS / fps and not after_drop:
            return None
        rate = 8 * size / 1000 / max(waited, 1e-3)
        if rate >= stream_kbps:
            return None  # it waited, but not for want of the link's rate
        self.measured.append(rate)
        self.budget = min(self.budget, SHARE * rate, self.ceiling)
        return self.budget
