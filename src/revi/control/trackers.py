"""Trackers of the client's measured render time over past intervals (E[c])."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field


@dataclass
class MovingAverage:
    window: int = 4
    _values: deque = field(default_factory=deque, init=False, repr=False)

    def update(self, value: float) -> float:
        self._values.append(float(value))
        while len(self._values) > self.window:
            self._values.popleft()
        return self.value

    @property
    def value(self) -> float:
        return sum(self._values) / len(self._values) if self._values else 0.0


@dataclass
class Kalman:
    """A 1-D Kalman filter for a slowly drifting level (the paper's Experiment 2)."""

    process_var: float = 1e-3
    measurement_var: float = 1e-2
    value: float = 0.0
    variance: float = 1.0
    _started: bool = field(default=False, init=False, repr=False)

    def update(self, measurement: float) -> float:
        if not self._started:  # the first measurement is the best first guess
            self.value, self._started = float(measurement), True
            self.variance = self.measurement_var
            return self.value
        self.variance += self.process_var
        gain = self.variance / (self.variance + self.measurement_var)
        self.value += gain * (measurement - self.value)
        self.variance *= 1 - gain
        return self.value


TRACKERS = ("moving-average", "kalman")


def make_tracker(name: str) -> MovingAverage | Kalman:
    """A tracker by its name; an unknown name is an error, never a silent default."""
    if name == "moving-average":
        return MovingAverage(window=4)
    if name == "kalman":
        return Kalman()
    raise ValueError(f"tracker must be one of {TRACKERS}, got {name!r}")
