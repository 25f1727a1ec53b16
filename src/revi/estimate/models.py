"""The regressors of (kbps, c_ms) from features: random forest (the paper's), SVR with an
RBF kernel (the paper's comparison) and gradient boosting, all on the scikit-learn
contract (`fit(X, y) -> self`, `predict(X)`), one model per target, saved with pickle."""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ESTIMATORS = ("rf", "svr", "gbm")


def _regressor(kind: str, seed: int):
    from sklearn.ensemble import GradientBoostingRegressor, RandomForestRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVR

    if kind == "rf":
        return RandomForestRegressor(n_estimators=50, max_depth=12, random_state=seed, n_jobs=1)
    if kind == "svr":
        return make_pipeline(StandardScaler(), SVR(kernel="rbf", C=10.0))
    if kind == "gbm":
        return GradientBoostingRegressor(n_estimators=150, max_depth=3, random_state=seed)
    raise ValueError(f"estimator must be one of {ESTIMATORS}, got {kind!r}")


@dataclass
class Estimator:
    kind: str = "rf"
    seed: int = 0
    # Targets are learned in log space: bitrates and times are positive and spread over
    # orders of magnitude between a far, small asset and a near one.
    models_: list = field(default_factory=list, repr=False)

    def fit(self, X: np.ndarray, y: np.ndarray) -> Estimator:
        self.models_ = [
            _regressor(self.kind, self.seed).fit(X, np.log(np.maximum(y[:, j], 1e-6)))
            for j in range(y.shape[1])
        ]
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        if not self.models_:
            raise ValueError("the estimator is not fitted")
        return np.stack([np.exp(m.predict(X)) for m in self.models_], axis=1)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as fh:
            pickle.dump({"kind": self.kind, "seed": self.seed, "models": self.models_}, fh)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Estimator:
        with Path(path).open("rb") as fh:
            data = pickle.load(fh)  # our own files only: estimators are trusted artefacts
        est = cls(data["kind"], data["seed"])
        est.models_ = data["models"]
        return est
