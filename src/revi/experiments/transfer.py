"""Estimators that transfer: trained on some of the suite's clips, judged on clips of a
background they never saw (the held-out street: its TPV and FPV clips), never on a random
split of frames.

A sample is an asset in an interval of a profiled clip: the paper's features over the
frames before the interval (`revi.estimate.features`), and what the profile measured of
it: its alone kbps and render ms (`c_alone` x the full scene's ms). Against the paper's
REVI w/o RF, which predicts an interval by the one before it, each model is scored on the
held-out samples that have an interval before them.

Ours, "delta": the change from the previous interval's measurement, learned by gradient
boosting from the features and the log of that measurement: the previous interval is the
best single predictor on new scenes (its R2 is high because an asset's cost changes
slowly), so the model only has to learn how cost moves with the camera and the pose.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from revi.compaction.codebook import load_host
from revi.estimate.evaluate import scores
from revi.estimate.features import features_at, scene_features
from revi.estimate.models import ESTIMATORS, Estimator
from revi.profile.trace import Trace

HELD_OUT_BACKGROUND = "street"
DELTA = "delta"


@dataclass(frozen=True)
class Samples:
    X: np.ndarray  # (S, D) features before the interval
    X_prev: np.ndarray  # (S, D) features before the interval before it (X where none)
    y: np.ndarray  # (S, 2): kbps, render ms
    prev: np.ndarray  # (S, 2): the same asset's y one interval earlier (NaN: none)
    history: np.ndarray  # (S, 2): the mean of its y over every earlier interval (NaN: none)
    clip: np.ndarray  # (S,)
    asset: np.ndarray  # (S,)
    interval: np.ndarray  # (S,)
    background: np.ndarray  # (S,) the clip's background

    def save(self, path: Path) -> Path:
        with path.open("wb") as fh:
            np.savez(fh, **{k: getattr(self, k) for k in self.__dataclass_fields__})
        return path

    @classmethod
    def load(cls, path: Path) -> Samples:
        with np.load(path, allow_pickle=False) as z:
            return cls(**{k: z[k] for k in cls.__dataclass_fields__})

    def take(self, keep: np.ndarray) -> Samples:
        return Samples(**{k: getattr(self, k)[keep] for k in self.__dataclass_fields__})


def trace_samples(
    suite: Path, trace: Trace, backgrounds: dict[str, str], codebooks: Path | None = None
) -> Samples:
    """The samples of every asset row of `trace`; `backgrounds`: clip -> background;
    `codebooks`: where the profile keeps the clips' codebooks."""
    full_ms = {(r.clip, r.interval): r.full_scene_ms for r in trace.splits}
    by_clip: dict = {}
    for r in trace.assets:
        by_clip.setdefault(r.clip, []).append(r)
    X, X_prev, y, keys = [], [], [], []
    for clip, rows in sorted(by_clip.items()):
        host = load_host(suite / clip, codebooks)
        features = {a: scene_features(host, a) for a in {r.asset for r in rows}}
        starts = [start for start, _ in host.intervals()]
        for r in rows:
            X.append(features_at(features[r.asset], starts[r.interval]))
            X_prev.append(features_at(features[r.asset], starts[max(r.interval - 1, 0)]))
            y.append((r.kbps_alone, r.c_alone * full_ms[(r.clip, r.interval)]))
            keys.append((clip, r.asset, r.interval))
    y = np.asarray(y, float)
    index = {k: i for i, k in enumerate(keys)}
    prev, history = np.full(y.shape, np.nan), np.full(y.shape, np.nan)
    for i, (clip, asset, interval) in enumerate(keys):
        j = index.get((clip, asset, interval - 1))
        if j is not None:
            prev[i] = y[j]
        earlier = [index[(clip, asset, t)] for t in range(interval) if (clip, asset, t) in index]
        if earlier:
            history[i] = y[earlier].mean(axis=0)
    clips, assets, intervals = (np.asarray(v) for v in zip(*keys, strict=True))
    return Samples(
        np.asarray(X, float),
        np.asarray(X_prev, float),
        y,
        prev,
        history,
        clips,
        assets,
        intervals.astype(np.int64),
        np.asarray([backgrounds[c] for c in clips]),
    )


@dataclass
class Delta:
    """Ours: log(y / previous) learned from the features, their change since the
    previous interval's start (the camera and the asset moved: a box that grew) and
    log(previous); where an asset has no previous interval, the paper's regressor of y
    from the features."""

    seed: int = 0

    def fit(self, s: Samples) -> Delta:
        from sklearn.ensemble import GradientBoostingRegressor

        has = ~np.isnan(s.prev[:, 0])
        inputs = self._inputs(s, has)
        ratio = np.log(np.maximum(s.y[has], 1e-6) / np.maximum(s.prev[has], 1e-6))
        self.models_ = [
            GradientBoostingRegressor(
                n_estimators=100, max_depth=2, learning_rate=0.05, random_state=self.seed
            ).fit(inputs, ratio[:, j])
            for j in range(2)
        ]
        self.cold_ = Estimator("rf", self.seed).fit(s.X, s.y)
        return self

    @staticmethod
    def _inputs(s: Samples, rows: np.ndarray) -> np.ndarray:
        change = s.X[rows] - s.X_prev[rows]
        past = np.log(np.maximum(s.prev[rows], 1e-6))
        mean = np.log(np.maximum(s.history[rows], 1e-6))
        return np.column_stack([s.X[rows], change, past, mean - past])

    def predict(self, s: Samples) -> np.ndarray:
        out = self.cold_.predict(s.X)
        has = ~np.isnan(s.prev[:, 0])
        if has.any():
            inputs = self._inputs(s, has)
            change = np.column_stack([m.predict(inputs) for m in self.models_])
            out[has] = s.prev[has] * np.exp(change)
        return out


def _model(kind: str, seed: int):
    return Delta(seed) if kind == DELTA else Estimator(kind, seed)


def _fit_predict(kind: str, train: Samples, test: Samples, seed: int) -> np.ndarray:
    model = _model(kind, seed)
    if kind == DELTA:
        return model.fit(train).predict(test)
    return model.fit(train.X, train.y).predict(test.X)


def held_out_table(s: Samples, seed: int = 0) -> dict:
    """MAE and R2 of kbps and render ms per model on the held-out background's samples
    that have a previous interval, the previous-interval baseline beside them."""
    train = s.take(s.background != HELD_OUT_BACKGROUND)
    test = s.take(s.background == HELD_OUT_BACKGROUND)
    scored = test.take(~np.isnan(test.prev[:, 0]))
    report = {
        "train_samples": len(train.y),
        "train_clips": len(set(train.clip.tolist())),
        "held_out_clips": sorted(set(test.clip.tolist())),
        "held_out_samples": len(scored.y),
        "models": {},
    }
    if not len(scored.y) or not len(train.y):
        report["why_empty"] = "no held-out sample has an interval before it"
        return report
    report["models"]["previous interval"] = scores(scored.prev, scored.y)
    for kind in (*ESTIMATORS, DELTA):
        report["models"][kind] = scores(_fit_predict(kind, train, scored, seed), scored.y)
    return report


def with_predictions(trace: Trace, s: Samples, kind: str = "rf", seed: int = 0) -> Trace:
    """The trace with every asset row's c_pred and kbps_pred from `kind` trained without
    that row's background (leave one background out), so REVI w/ RF is simulated on
    predictions for scenes its regressor never saw, as the paper's test set."""
    pred = np.full(s.y.shape, np.nan)
    for background in sorted(set(s.background.tolist())):
        held = s.background == background
        if held.all():  # one background only: nothing else to learn from
            pred[held] = _fit_predict(kind, s, s, seed)
            continue
        pred[held] = _fit_predict(kind, s.take(~held), s.take(held), seed)
    full_ms = {(r.clip, r.interval): r.full_scene_ms for r in trace.splits}
    at = {(c, a, int(i)): p for c, a, i, p in zip(s.clip, s.asset, s.interval, pred, strict=True)}
    rows = []
    for r in trace.assets:
        kbps, ms = at[(r.clip, r.asset, r.interval)]
        c = float(ms) / full_ms[(r.clip, r.interval)]
        rows.append(replace(r, c_pred=c, kbps_pred=float(kbps)))
    return Trace(rows, trace.splits)
