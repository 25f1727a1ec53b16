"""Held-out evaluation of an estimator: MAE, R² and mean signed bias per target, against
the paper's "REVI w/o RF" baseline, which predicts each interval by the one before."""

from __future__ import annotations

import numpy as np

from revi.estimate.dataset import TARGETS, Dataset


def scores(pred: np.ndarray, truth: np.ndarray) -> dict[str, dict[str, float]]:
    out = {}
    for j, name in enumerate(TARGETS):
        p, t = pred[:, j], truth[:, j]
        ss = float(np.sum((t - t.mean()) ** 2))
        out[name] = {
            "mae": float(np.mean(np.abs(p - t))),
            "r2": 1 - float(np.sum((p - t) ** 2)) / ss if ss > 0 else 0.0,
            "bias": float(np.mean(p - t)),
        }
    return out


def previous_interval(data: Dataset) -> np.ndarray:
    """Each sample's targets as measured one interval earlier in the same clip (the
    sample itself where the clip has no earlier interval yet: no information, no error
    claimed, so those samples are dropped by `evaluate`)."""
    interval = data.interval
    index = {(c, int(f)): i for i, (c, f) in enumerate(zip(data.clips, data.frames, strict=True))}
    prev = np.full(data.y.shape, np.nan)
    for i, (c, f) in enumerate(zip(data.clips, data.frames, strict=True)):
        j = index.get((c, int(f) - interval))
        if j is not None:
            prev[i] = data.y[j]
    return prev


def evaluate(estimator, data: Dataset) -> dict:
    """Scores of the estimator and of the previous-interval baseline, on the samples that
    have an earlier interval (both are scored on the same samples)."""
    prev = previous_interval(data)
    keep = ~np.isnan(prev[:, 0])
    if not keep.any():
        raise ValueError("no sample has an interval before it: clips are too short")
    pred = estimator.predict(data.X[keep])
    return {
        "samples": int(keep.sum()),
        "estimator": scores(pred, data.y[keep]),
        "previous_interval": scores(prev[keep], data.y[keep]),
    }
