"""One client decision per interval (tracker update, AIMD, water-filling) for 100 and
10,000 assets in view. Targets: <= 0.1 ms and <= 10 ms. Baseline in the same run: the
exact enumeration (`best_split`), which the paper's water-filling avoids. Prints JSON."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
from _timing import median_seconds, print_figures  # noqa: E402

from revi.control import Aimd, AssetEstimate, Kalman, best_split, waterfill  # noqa: E402


def _estimates(n: int, rng) -> list[AssetEstimate]:
    return [
        AssetEstimate(f"a{i}", float(d), float(c), float(b), float(e))
        for i, (d, c, b, e) in enumerate(
            zip(
                rng.uniform(1, 50, n),
                rng.uniform(0, 2 / n, n),
                rng.uniform(100, 900, n),
                rng.uniform(5, 50, n),
                strict=True,
            )
        )
    ]


def main() -> None:
    rng = np.random.default_rng(0)
    figures = {}
    for n in (100, 10_000):
        es = _estimates(n, rng)
        tracker, aimd = Kalman(), Aimd(theta0=0.5)

        def decide(es=es, tracker=tracker, aimd=aimd):
            theta = aimd.update(tracker.update(float(rng.uniform(0.3, 0.7))), 0.5)
            return waterfill(es, theta, "nearest-first")

        repeats = 200 if n == 100 else 20
        t = median_seconds(decide, repeats=repeats, warmup=3)
        exact = median_seconds(lambda es=es: best_split(es, 0.5), repeats=5 if n > 100 else 50)
        figures[f"{n} assets"] = {
            "decision_ms": round(1000 * t, 4),
            "exact_enumeration_ms": round(1000 * exact, 3),
        }
    print_figures(figures)


if __name__ == "__main__":
    main()
