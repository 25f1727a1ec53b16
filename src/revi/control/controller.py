"""The client's decision loop as one pure object: tracker -> AIMD (or its bitrate twin)
-> resource adapter -> split.

Time and measurements are passed in, so the live client (revi.stream.client) and the
simulator (revi.experiments.simulate) run the same decisions: replaying a trace is what a
client would have done on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from revi.control.adapter import ResourceAdapter
from revi.control.aimd import Aimd, AimdBitrate, Deadline
from revi.control.extras import Dither
from revi.control.split import (
    ORDERS,
    AssetEstimate,
    Split,
    dual_split,
    set_split,
    subset_split,
    waterfill,
)
from revi.control.trackers import Kalman, MovingAverage, make_tracker

BUDGETS = ("time", "kbps", "deadline")
SETS = ("prefixes", "any")


@dataclass
class Controller:
    """order: the order the client takes assets in (MODE_ORDER[mode]).

    budget "time": theta bounds the normalised client time, the paper's problem (2);
    budget "kbps": the dual, theta is a kbps budget as a fraction of the full cloud's.
    budget "deadline": a time budget held per interval, not on average (`Deadline`:
    theta = a learned margin x the current target, set by `aim`).
    adapt: correct the manifest's client times by the learned device factor.
    dither: alternate between neighbouring splits to meet theta on average (time only).
    sets: "prefixes" of the order (the paper's occlusion rule; what the profiler's traces
    hold), or "any" set the depth map composes (`subset_split`; time only).
    ceiling: theta never rises above the target. With the adapter, a split predicted
    over the target is one the client already expects to be too slow; the paper's AIMD
    probes there whenever the discrete splits leave it under (modelled on the orbit's
    chain of prices, 5 intervals: 24-34% of runs averaged over 0.55 against 0.5
    without the ceiling, none with it). It still falls below the target when
    measurements come in over it.
    """

    order: str
    theta0: float
    budget: str = "time"
    tracker: str = "moving-average"
    adapt: bool = True
    dither: bool = False
    sets: str = "prefixes"
    ceiling: bool = False
    aimd: Aimd | Deadline = field(init=False)
    track: MovingAverage | Kalman = field(init=False)
    adapter: ResourceAdapter = field(init=False)
    ditherer: Dither | None = field(init=False)

    def __post_init__(self) -> None:
        if self.order not in ORDERS:
            raise ValueError(f"order must be one of {ORDERS}, got {self.order!r}")
        if self.budget not in BUDGETS:
            raise ValueError(f"budget must be one of {BUDGETS}, got {self.budget!r}")
        if self.sets not in SETS:
            raise ValueError(f"sets must be one of {SETS}, got {self.sets!r}")
        if (self.dither or self.ceiling) and self.budget == "deadline":
            raise ValueError("the deadline mode holds its own margin: no dither or ceiling")
        if (self.dither or self.sets == "any") and self.budget == "kbps":
            raise ValueError("dithering and any-set splits are defined for a time budget only")
        if self.budget == "deadline":
            self.aimd = Deadline()
            self.aimd.target = self.theta0
        else:
            self.aimd = (Aimd if self.budget == "time" else AimdBitrate)(theta0=self.theta0)
        if self.ceiling:
            self.aimd.theta_max = self.aimd.theta
        self.track = make_tracker(self.tracker)
        self.adapter = ResourceAdapter()
        self.ditherer = Dither() if self.dither else None

    @property
    def theta(self) -> float:
        return self.aimd.theta

    def decide(
        self, estimates: Sequence[AssetEstimate], full_cloud_kbps: float = 0.0, fixed: float = 0.0
    ) -> Split:
        """The split of the coming interval from the server's estimates (the kbps budget
        needs the full cloud's kbps; `fixed`: the part of the order's first asset's c that
        any client set pays, which only an any-set split needs to know)."""
        corrected = self.adapter.correct(estimates) if self.adapt else list(estimates)
        if self.budget == "kbps":
            return dual_split(corrected, self.aimd.theta * full_cloud_kbps, self.order)
        if self.sets == "any":
            return self._any_set(corrected, fixed * (self.adapter.factor if self.adapt else 1.0))
        if self.ditherer is not None:
            return self.ditherer.choose(corrected, self.aimd.theta, self.order)
        return waterfill(corrected, self.aimd.theta, self.order)

    def clamp(self, limit: float) -> None:
        """theta at most `limit` from now on, at once (a hard budget that fell, as a
        narrower link: AIMD's 0.9 a step would take a dozen intervals to come down)."""
        self.aimd.theta = max(min(self.aimd.theta, limit), self.aimd.theta_min)

    def aim(self, target: float) -> None:
        """The coming interval's target, for a policy that plans against it directly
        (the deadline mode; AIMD on theta learns targets through `observe`)."""
        if isinstance(self.aimd, Deadline):
            self.aimd.target = target

    def _any_set(self, estimates: list[AssetEstimate], fixed: float) -> Split:
        """The any-set split at theta. With the ceiling, a client-background client that
        cannot afford a character at theta still draws the background while that alone
        is predicted within one AIMD step (1 / beta) of the target: theta under the
        target is AIMD bringing the mean back, the background alone is the least this
        mode draws, and falling to the full cloud for an interval cost the orbit's run
        12-14 points of saving each time (the background alone, priced at 0.49-0.55
        with the device factor, measured 0.42-0.48 against 0.5)."""
        split = subset_split(estimates, self.aimd.theta, self.order, fixed)
        background = [e.id for e in estimates if e.background]
        if split.client_ids or not self.ceiling or self.order != "farthest-first":
            return split
        alone = set_split(estimates, background, self.order, fixed)
        within = alone.predicted_c <= self.aimd.theta_max / self.aimd.beta
        return alone if background and within else split

    def observe(
        self,
        measured: float,
        target: float,
        predicted_c: float = 0.0,
        measured_c: float = 0.0,
        decided: bool = True,
    ) -> float:
        """Feed back an interval: `measured` and `target` in the budget's unit (normalised
        client time, or kbps over the full cloud's); `predicted_c` is the manifest's
        client time of the client set, `measured_c` what it took. Returns theta.

        An interval in which the client drew nothing (time 0) raises theta, as any time
        under the target does, but stays out of the tracker: it says nothing of what the
        client's renders cost, and a 0 in the moving average kept raising theta for
        three more intervals while the client was over its target (the orbit's run
        climbed to 0.9 and measured 0.58 against 0.5).

        `decided`: whether the interval's split was decided at theta (a manifest of its
        own). One that streamed on the last decision's split (a live server prices a
        manifest every second or third interval) feeds the tracker and the adapter but
        steps theta no further: the client could not act on the last step yet. Stepped
        every interval, a live run's theta fell 0.5 -> 0.405 -> 0.365 over three
        intervals on one split measured 0.52-0.54, and its next decision took the room
        alone (972 kbps against 303-372)."""
        if self.ceiling:
            self.aimd.theta_max = max(target, self.aimd.theta_min)
        # The deadline mode takes each interval against its own target; a time of 0 stays
        # out of the tracker (above).
        untracked = self.budget == "deadline" or (self.budget == "time" and measured == 0)
        value = measured if untracked else self.track.update(measured)
        if decided:
            self.aimd.update(value, target)
        if self.adapt:
            self.adapter.update(predicted_c, measured_c)
        return self.aimd.theta
