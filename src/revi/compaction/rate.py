"""The one monotone search over integers, which every rate pick uses: the smallest latent
size d that passes (`smallest_d`: the codebook's geometric check, and the paper's eq. 1,
rendered, in `revi.measure.rate.rate_search`), the largest visually-lossless CRF and the
server layer's CRF (`revi.measure.rate`).

It lives here, not in `revi.measure`, because the codebook (this stage) needs it too; it
only calls what it is given.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class Search(Generic[T]):
    """Where a monotone search ended."""

    value: int  # the passing value at the crossing (none passed: the one tried nearest)
    hit_limit: bool  # no value tried passed
    tried: tuple[tuple[int, T], ...]  # (value, score) in the order tried

    @property
    def score(self) -> T:
        """The score at `value`."""
        return dict(self.tried)[self.value]


def monotone_search(
    score: Callable[[int], T],
    passes: Callable[[T], bool],
    lo: int,
    hi: int,
    passes_high: bool = False,
    start: int | None = None,
    step: int = 1,
    max_tries: int | None = None,
) -> Search[T]:
    """The crossing of a monotone `passes(score(x))` over lo..hi: the largest passing x
    where the low values pass (CRF: quality falls as it rises), the smallest where the
    high ones do (`passes_high`; d: quality rises with it). Each x is scored once.

    From `start`, steps of `step`, doubling, away from what `start` showed until the
    crossing is passed (or the range ends), then bisection; without `start`, bisection
    of the whole range. At most `max_tries` values are scored (None: no cap)."""
    tried: dict[int, T] = {}

    def ok(x: int) -> bool:
        if x not in tried:
            tried[x] = score(x)
        return passes(tried[x])

    def room() -> bool:
        return max_tries is None or len(tried) < max_tries

    to_fail = -1 if passes_high else 1  # the direction in which values stop passing
    pass_end, fail_end = (hi, lo) if passes_high else (lo, hi)
    good: int | None = None
    bad: int | None = None
    if start is not None:
        x = min(max(start, lo), hi)
        good, bad = (x, None) if ok(x) else (None, x)
        while (good is None or bad is None) and room():
            if good is None:  # towards the passing end
                if bad == pass_end:
                    break
                x = min(max(bad - to_fail * step, lo), hi)
                good, bad = (x, bad) if ok(x) else (None, x)
            else:  # towards the failing end, while it still passes
                if good == fail_end:
                    break
                x = min(max(good + to_fail * step, lo), hi)
                good, bad = (x, None) if ok(x) else (good, x)
            step *= 2
    # Beyond either end, a virtual pass and a virtual fail: the crossing is between them.
    real_good = good is not None
    good = pass_end - to_fail if good is None else good
    bad = fail_end + to_fail if bad is None else bad
    while abs(bad - good) > 1 and room():
        mid = (good + bad) // 2
        if ok(mid):
            good, real_good = mid, True
        else:
            bad = mid
    if real_good:
        return Search(good, False, tuple(tried.items()))
    return Search(max(tried) if passes_high else min(tried), True, tuple(tried.items()))


def smallest_d(d_max: int, passes: Callable[[int], bool]) -> tuple[int, bool]:
    """The smallest d in 1..d_max with passes(d), assuming passing is monotone in d:
    d = 1, 2, 4, ... until one passes (logarithmic, as the paper proposes), then
    bisection between the last miss and the first pass, whose end has tried d - 1.
    Returns (d, hit_limit); hit_limit means even d_max missed, and d is d_max."""
    search = monotone_search(passes, bool, 1, d_max, passes_high=True, start=1)
    return search.value, search.hit_limit
