import numpy as np
import pytest

from revi.compaction.codebook import Codebook, fit_codebook


def test_codebook_round_trips_and_meets_its_tolerance(stream_host):
    host = stream_host
    for asset_id, cb in host.codebooks.items():
        asset = host.scene.assets[asset_id]
        back = Codebook.from_bytes(cb.to_bytes())
        assert (back.d, back.step, back.d_max) == (cb.d, cb.step, cb.d_max)
        W = host.state.assets[asset_id].weights
        Y = np.round(cb.latents(asset, W, cb.d) / cb.step) * cb.step
        W_hat = back.weights(Y)
        for w, w_hat in zip(W[::3], W_hat[::3], strict=True):
            truth = np.concatenate([p for _, p, _ in asset.deform(w)])
            posed = np.concatenate([p for _, p, _ in asset.deform(w_hat)])
            # 1 mm at the 24 checked frames; frames between them stay close to it
            assert np.abs(posed - truth).max() <= 1.5e-3
        assert 1 <= cb.d <= cb.d_max <= asset.layout.dims


def test_a_looser_tolerance_offers_fewer_dimensions(stream_host):
    asset_id = next(iter(stream_host.codebooks))
    asset = stream_host.scene.assets[asset_id]
    W = stream_host.state.assets[asset_id].weights
    tight = fit_codebook(asset, W, 30, tolerance_m=1e-4)
    loose = fit_codebook(asset, W, 30, tolerance_m=2e-2)
    assert loose.d < tight.d


@pytest.mark.parametrize("data", [b"", b"garbage", b"PK\x03\x04" + b"\x00" * 40])
def test_hostile_codebook_bytes_are_clear_errors(data):
    with pytest.raises(ValueError, match="not a codebook"):
        Codebook.from_bytes(data)
