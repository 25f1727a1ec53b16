import numpy as np
import pytest

from revi.codec.weights import WeightDecoder, WeightEncoder
from revi.compaction.codebook import CHECK_FRAMES, TOLERANCE_PX, Codebook, fit_codebook


def test_codebook_round_trips_and_meets_its_tolerance(stream_host):
    """Through the bitstream's own quantisation (encoder and decoder), the offered d
    poses the asset within the promised pixel (at its nearest distance) at the frames the
    codebook checks, and d - 1 does not (d is the smallest that does)."""
    host = stream_host
    for asset_id, cb in host.codebooks.items():
        pixel = host.state.pixel_size(asset_id, host.scene.spec.height)
        assert cb.tolerance_m == pytest.approx(TOLERANCE_PX * pixel)
        asset = host.scene.assets[asset_id]
        back = Codebook.from_bytes(cb.to_bytes())
        assert (back.d, back.step, back.d_max) == (cb.d, cb.step, cb.d_max)
        W = host.state.assets[asset_id].weights
        picks = np.round(np.linspace(0, len(W) - 1, min(CHECK_FRAMES, len(W)))).astype(int)
        assert back.tolerance_m == cb.tolerance_m
        assert _error(asset, cb, back, W[picks], cb.d) <= cb.tolerance_m
        assert cb.d == 1 or _error(asset, cb, back, W[picks], cb.d - 1) > cb.tolerance_m
        assert 1 <= cb.d <= cb.d_max <= asset.layout.dims


def _error(asset, sender: Codebook, receiver: Codebook, W: np.ndarray, d: int) -> float:
    """The largest vertex error (m) of W sent at d: encoded, packed, unpacked, decoded."""
    encoder, decoder = WeightEncoder(sender.step), WeightDecoder()
    received = [
        decoder.decode(encoder.encode(y, i).data)[0]
        for i, y in enumerate(sender.latents(asset, W, d))
    ]
    posed = receiver.weights(np.stack(received))
    errors = [
        np.abs(_vertices(asset, p) - _vertices(asset, w)).max()
        for p, w in zip(posed, W, strict=True)
    ]
    return max(errors)


def _vertices(asset, w) -> np.ndarray:
    return np.concatenate([p for _, p, _ in asset.deform(w)])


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


def test_a_hosts_codebooks_are_kept_by_the_scenes_content(stream_scene, tmp_path):
    """Fitted once, then read back: the same codebooks. A kept file that is garbage or a
    decompression bomb is fitted again and replaced; a cache that cannot be written is
    passed by."""
    import zipfile

    from revi.compaction.codebook import load_host

    def same(a, b):
        assert list(a.codebooks) == list(b.codebooks) and a.codebooks
        assert all(a.codebooks[k].to_bytes() == b.codebooks[k].to_bytes() for k in a.codebooks)

    first = load_host(stream_scene, tmp_path)
    (kept,) = tmp_path.glob("*.npz")
    assert kept.name.startswith(first.hash[:24])
    fitted = kept.read_bytes()
    same(load_host(stream_scene, tmp_path), first)

    with zipfile.ZipFile(kept, "w", zipfile.ZIP_DEFLATED) as bomb:  # 1 GiB of zeros
        name = next(iter(first.codebooks))
        with bomb.open(f"{name}.npy", "w", force_zip64=True) as member:
            for _ in range(1024):
                member.write(bytes(1 << 20))
    assert kept.stat().st_size < 2 << 20
    same(load_host(stream_scene, tmp_path), first)
    assert kept.read_bytes() == fitted and not list(tmp_path.glob("*.part"))

    blocked = tmp_path / "a file, not a folder"
    blocked.write_text("")
    same(load_host(stream_scene, blocked), first)
