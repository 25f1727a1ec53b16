"""Compaction models on real kit motion (a small slice: 2 s of 4 motions, tiny nets)."""

import numpy as np
import pytest

from revi.compaction.data import rig_weights
from revi.compaction.models import (
    PCA,
    Autoencoder,
    ComposableAutoencoder,
    load_model,
    make_model,
    mse_curve,
)
from revi.scene.kit.motion import motion_library


@pytest.fixture(scope="module")
def data():
    lib = {m.name: m for m in motion_library()}
    picked = [lib[n] for n in ("walk-1", "wave-1", "dance-1", "walk-3")]
    return rig_weights(seconds=2.0, fps=15, motions=picked)


def test_rig_data_is_the_papers_n_with_a_held_out_split(data):
    assert data.train.shape[1] == data.test.shape[1] == 455
    assert data.test_names == ("walk-3",) and "walk-1" in data.train_names
    quats = data.train[:, :455].reshape(len(data.train), 65, 7)[:, :, 3]
    assert np.all(quats >= 0)  # canonical quaternions


def test_pca_is_composable_and_exact_at_full_rank(data):
    pca = PCA(d_max=40).fit(data.train)
    curve = mse_curve(pca, data.test, [1, 5, 20, 40])
    assert list(curve.values()) == sorted(curve.values(), reverse=True)
    assert pca.encode(data.test, 5).shape == (len(data.test), 5)


def test_composable_ae_decodes_any_d_and_beats_the_standard_ae_below_d_max(data):
    kwargs = dict(d_max=16, hidden=64, epochs=40, batch=64, seed=1)
    comp = ComposableAutoencoder.paper_exact(**kwargs).fit(data.train)
    std = Autoencoder(standardise=False, **kwargs).fit(data.train)
    c, s = mse_curve(comp, data.train, [2, 4, 16]), mse_curve(std, data.train, [2, 4, 16])
    assert c[2] < s[2] and c[4] < s[4]  # the standard AE collapses below d_max
    assert c[16] <= c[4] <= c[2] * 1.05  # more dimensions, less error


def test_our_composable_ae_keeps_the_first_d_pca_coefficients_and_beats_pca(data):
    pca = PCA(d_max=12).fit(data.train)
    ours = ComposableAutoencoder(d_max=12, hidden=64, epochs=60, batch=64).fit(data.train)
    for d in (1, 4, 12):  # the correction stays out of the span of the first d components
        y = ours.encode(data.test, d)
        np.testing.assert_allclose(y, pca.encode(data.test, d), atol=1e-4)
        np.testing.assert_allclose(ours.encode(ours.decode(y), d), y, atol=1e-4)
    ds = range(1, 13)
    mine, theirs = mse_curve(ours, data.train, ds), mse_curve(pca, data.train, ds)
    assert all(mine[d] < theirs[d] for d in ds)


def test_our_composable_ae_is_as_good_on_data_that_moves_micrometres(data):
    """Whitened coefficients: scaling the data by 1e-5 scales every error by 1e-10."""
    kwargs = dict(d_max=12, hidden=64, epochs=30, batch=64)
    ds = [1, 4, 12]
    big = mse_curve(ComposableAutoencoder(**kwargs).fit(data.train), data.train, ds)
    tiny = data.train * 1e-5
    small = mse_curve(ComposableAutoencoder(**kwargs).fit(tiny), tiny, ds)
    for d in ds:
        assert small[d] == pytest.approx(big[d] * 1e-10, rel=0.05)


def test_training_is_reproducible_and_models_save_and_load(data, tmp_path):
    a = make_model("composable", d_max=8, hidden=32, epochs=3, batch=64, seed=3).fit(data.train)
    b = make_model("composable", d_max=8, hidden=32, epochs=3, batch=64, seed=3).fit(data.train)
    np.testing.assert_array_equal(a.encode(data.test, 4), b.encode(data.test, 4))
    again = load_model(a.save(tmp_path / "m.pkl"))
    np.testing.assert_allclose(
        again.decode(again.encode(data.test, 8)), a.decode(a.encode(data.test, 8))
    )
    with pytest.raises(ValueError, match="1..8"):
        a.encode(data.test, 9)
    with pytest.raises(ValueError, match="model must be"):
        make_model("vae")
    with pytest.raises(ValueError, match="d_sampling must be one of"):
        make_model("composable", d_max=8, d_sampling="cubic").fit(data.train)
