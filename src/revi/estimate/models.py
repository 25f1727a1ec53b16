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
        if self.kind == "rf":  # the server's interval loop: the vectorised forest
            if getattr(self, "_compiled", None) is None:
                self._compiled = [CompiledForest(m) for m in self.models_]
            return np.stack([np.exp(f.predict(X)) for f in self._compiled], axis=1)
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

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_compiled"}


class CompiledForest:
    """A fitted random forest's prediction as array code: every tree walks one level per
    step for all samples at once, so 100 assets take one pass of depth steps instead of a
    Python call per tree. Same result as scikit-learn's `predict` (which also compares
    float32 features with float64 thresholds). Measured in benchmarks/estimate.py."""

    def __init__(self, forest):
        trees = [t.tree_ for t in forest.estimators_]
        nodes = max(t.node_count for t in trees)
        shape = (len(trees), nodes)
        self.left = np.full(shape, -1, np.int64)
        self.right = np.full(shape, -1, np.int64)
        self.feature = np.zeros(shape, np.int64)
        self.threshold = np.zeros(shape)
        self.value = np.zeros(shape)
        for i, t in enumerate(trees):
            n = t.node_count
            self.left[i, :n], self.right[i, :n] = t.children_left, t.children_right
            self.feature[i, :n] = np.maximum(t.feature, 0)  # leaves: any valid column
            self.threshold[i, :n] = t.threshold
            self.value[i, :n] = t.value[:, 0, 0]
        self.depth = max(t.max_depth for t in trees)

    def predict(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, np.float32)
        n_trees, nodes = self.left.shape
        left, right = self.left.ravel(), self.right.ravel()
        feature, threshold = self.feature.ravel(), self.threshold.ravel()
        base = (np.arange(n_trees) * nodes)[:, None]  # flat index of each tree's root
        rows = (np.arange(len(X)) * X.shape[1])[None, :]
        flat_x = X.ravel()
        idx = np.broadcast_to(base, (n_trees, len(X))).copy()
        for _ in range(self.depth):
            lo = left.take(idx)
            go_left = flat_x.take(rows + feature.take(idx)) <= threshold.take(idx)
            step = np.where(go_left, lo, right.take(idx)) + base
            idx = np.where(lo == -1, idx, step)  # leaves stay
        return self.value.ravel().take(idx).mean(axis=0)
