"""The client's correction of server-side render-time estimates to its own device."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from revi.control.split import AssetEstimate


@dataclass
class ResourceAdapter:
    """Learns measured / predicted client time as a multiplicative factor (an exponential
    average in the log domain, so a 2x slower and a 2x faster device are symmetric)."""

    rate: float = 0.3
    log_factor: float = 0.0

    @property
    def factor(self) -> float:
        return math.exp(self.log_factor)

    def update(self, predicted_c: float, measured_c: float) -> float:
        if predicted_c > 0 and measured_c > 0:
            ratio = math.log(measured_c / predicted_c)
            self.log_factor += self.rate * (ratio - self.log_factor)
        return self.factor

    def correct(self, estimates: Sequence[AssetEstimate]) -> list[AssetEstimate]:
        return [replace(e, c=e.c * self.factor) for e in estimates]
