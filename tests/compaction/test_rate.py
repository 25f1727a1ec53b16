"""The perceptual rate search on a small kit head avatar (per-vertex layout)."""

import numpy as np
import pytest

from revi.compaction.data import avatar_weights
from revi.compaction.models import PCA
from revi.compaction.rate import rate_search


@pytest.fixture(scope="module")
def head():
    asset, weights = avatar_weights(rings=20, seconds=2.0, fps=10, sequences=3)
    return asset, weights, PCA(d_max=30).fit(weights.train)


def test_per_vertex_vectors_pose_the_asset(head):
    asset, weights, _ = head
    posed = asset.pose(weights.test[0])
    positions = np.concatenate([pos for _, pos, _ in posed]).reshape(-1)
    np.testing.assert_allclose(positions, weights.test[0], atol=1e-6)
    with pytest.raises(ValueError, match="vertices"):
        asset.pose(weights.test[0][:-3])


def test_rate_search_finds_the_smallest_visually_lossless_d(head):
    asset, weights, model = head
    r = rate_search(asset, model, weights.test[:6], q=95, size=(64, 64))
    scores = dict(r.curve)
    assert r.vmaf >= 95 or r.hit_limit
    if not r.hit_limit and r.d > 1:
        assert scores[r.d - 1] < 95  # the local check: one fewer misses
    assert r.n == weights.test.shape[1] and r.compaction == r.n / r.d
    assert r.kbps > 0
    assert len(r.curve) <= 12  # logarithmic, not a sweep
