"""The perceptual rate search on a small kit head avatar (per-vertex layout)."""

import math

import numpy as np
import pytest

from revi.compaction.data import avatar_weights
from revi.compaction.models import PCA
from revi.compaction.rate import smallest_d
from revi.measure.rate import rate_search

SIZE = (64, 36)
D_MAX = 4  # d = 1, 2, 4 (and 3 when bisecting): a handful of renders per search


@pytest.fixture(scope="module")
def head():
    asset, weights = avatar_weights(rings=20, seconds=2.0, fps=10, sequences=3)
    return asset, weights, PCA(d_max=D_MAX).fit(weights.train)


def _search(head, q: float):
    asset, weights, model = head
    return rate_search(asset, model, weights.test[:4], q=q, size=SIZE)


@pytest.fixture(scope="module")
def unreachable(head):
    """No VMAF meets an infinite target: the search must try up to d_max and say so."""
    return _search(head, math.inf)


def test_per_vertex_vectors_pose_the_asset(head):
    asset, weights, _ = head
    posed = asset.pose(weights.test[0])
    positions = np.concatenate([pos for _, pos, _ in posed]).reshape(-1)
    np.testing.assert_allclose(positions, weights.test[0], atol=1e-6)
    with pytest.raises(ValueError, match="vertices"):
        asset.pose(weights.test[0][:-3])


def test_unreachable_target_hits_the_limit_at_d_max(head, unreachable):
    asset, _, _ = head
    r = unreachable
    assert r.hit_limit and r.d == D_MAX
    assert [d for d, _ in r.curve] == [1, 2, 4]  # doubling, capped at d_max
    assert r.vmaf == dict(r.curve)[D_MAX]
    assert r.n == 3 * asset.vertex_count and r.kbps > 0


def test_reachable_target_gives_the_smallest_d_that_meets_it(head, unreachable):
    scores = dict(unreachable.curve)  # the same scoring the search uses, per d
    # 97.24 at d_max against 95.27 at d = 1 (97.23, 95.34 under GALLIUM_NOSSE=1).
    assert scores[D_MAX] > scores[1], "the model must gain quality with d on this data"
    q = (scores[1] + scores[D_MAX]) / 2  # missed at d = 1, met at d = d_max
    r = _search(head, q)
    got = dict(r.curve)
    assert not r.hit_limit
    assert 1 < r.d <= D_MAX
    assert r.vmaf == got[r.d] >= q  # reaches q ...
    assert got[r.d - 1] < q  # ... and one fewer does not: r.d is the smallest
    assert all((s >= q) == (d >= r.d) for d, s in got.items())  # one crossing, at r.d
    assert r.kbps > 0


@pytest.mark.parametrize("d_max", [1, 2, 3, 5, 30, 80])
def test_smallest_d_is_the_first_passing_d(d_max):
    for first in range(1, d_max + 2):  # first == d_max + 1: nothing passes
        tried = []

        def passes(d, first=first, tried=tried):
            tried.append(d)
            return d >= first

        d, hit_limit = smallest_d(d_max, passes)
        if first > d_max:
            assert (d, hit_limit) == (d_max, True)
        else:
            assert (d, hit_limit) == (first, False)
            assert first == 1 or first - 1 in tried  # the miss just below was seen
        assert set(tried) <= set(range(1, d_max + 1))
        assert len(set(tried)) <= 2 * math.ceil(math.log2(d_max)) + 2  # logarithmic
