"""Estimator inference for 100 assets in view (the server runs it in its interval loop;
target <= 1 ms), for each regressor, trained on synthetic features of the real shape
(5 frames x 26 features). Baseline in the same run: a linear model's prediction. Prints
JSON."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
from _timing import median_seconds, print_figures  # noqa: E402

from revi.estimate.features import PER_FRAME, WINDOW  # noqa: E402
from revi.estimate.models import ESTIMATORS, Estimator  # noqa: E402

FEATURES = WINDOW * PER_FRAME


def main() -> None:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(2000, FEATURES))
    y = np.exp(np.stack([X[:, :5].sum(1) * 0.3 + 6, X[:, 5:9].sum(1) * 0.1 + 2], axis=1))
    batch = X[:100]
    figures = {"assets": 100}
    from sklearn.linear_model import LinearRegression

    linear = LinearRegression().fit(X, np.log(y))
    figures["linear_ms"] = 1000 * median_seconds(lambda: linear.predict(batch), repeats=20)
    for kind in ESTIMATORS:
        est = Estimator(kind).fit(X, y)
        ms = 1000 * median_seconds(lambda est=est: est.predict(batch), repeats=20)
        figures[f"{kind}_ms"] = ms
        figures[f"{kind}_vs_linear"] = ms / figures["linear_ms"]
    print_figures(figures)


if __name__ == "__main__":
    main()
