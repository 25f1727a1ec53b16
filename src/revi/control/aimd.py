"""AIMD control of the client's render-time threshold (the paper's equation 4), and its
bitrate twin for the dual scenario."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Aimd:
    """theta_t = theta_{t-1} + alpha if the tracked E[c] < target, else theta_{t-1} * beta.

    Time is normalised by the server's full-scene render time; alpha=0.1 and beta=0.9 are
    the paper's values. theta stays within [theta_min, theta_max], so it is always
    positive and bounded."""

    theta0: float
    alpha: float = 0.1
    beta: float = 0.9
    theta_min: float = 1e-3
    theta_max: float = 2.0
    theta: float = field(init=False)

    def __post_init__(self) -> None:
        if not (self.alpha > 0 and 0 < self.beta < 1 and 0 < self.theta_min <= self.theta_max):
            raise ValueError("AIMD needs alpha > 0, 0 < beta < 1, 0 < theta_min <= theta_max")
        self.theta = min(max(self.theta0, self.theta_min), self.theta_max)

    def update(self, tracked: float, target: float) -> float:
        if tracked < target:
            self.theta += self.alpha
        else:
            self.theta *= self.beta
        self.theta = min(max(self.theta, self.theta_min), self.theta_max)
        return self.theta


@dataclass
class AimdBitrate(Aimd):
    """The dual scenario: a kbps budget (normalised by the full-cloud kbps) that grows
    additively while the tracked bitrate is under its target and shrinks multiplicatively
    when it is over."""


@dataclass
class Deadline:
    """The hard-deadline mode (the paper's future work): theta = margin x the target, and
    AIMD moves the margin, not theta. An interval over the target shrinks the margin
    multiplicatively, one under it grows the margin additively, so the share of intervals
    over the target settles near `increase / (increase + margin * -ln(decrease))`: about
    3.4% with these defaults, under the 5% it is held to (at 0.8 it settled at 5.3%,
    and the suite's TPV session at the small scale measured 6.2-8.3% over). A target
    that changes takes effect at once, where AIMD on theta needs many intervals to come
    down a step (0.9 a time)."""

    margin0: float = 0.8
    increase: float = 0.01
    decrease: float = 0.7
    floor: float = 0.05
    margin: float = field(init=False)
    target: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        if not (self.increase > 0 and 0 < self.decrease < 1 and 0 < self.floor <= 1):
            raise ValueError("Deadline needs increase > 0, 0 < decrease < 1, 0 < floor <= 1")
        self.margin = min(max(self.margin0, self.floor), 1.0)

    @property
    def theta(self) -> float:
        return self.margin * self.target

    def update(self, measured: float, target: float) -> float:
        if measured > target:
            self.margin *= self.decrease
        else:
            self.margin += self.increase
        self.margin = min(max(self.margin, self.floor), 1.0)
        return self.margin
