import numpy as np
import pytest

from revi.codec.errors import CodecError
from revi.codec.quality import psnr, vmaf


def _frames(seed, n=3, shape=(36, 64, 3)):
    rng = np.random.default_rng(seed)
    base = rng.integers(0, 255, shape).astype(np.float64)
    smooth = (base + np.roll(base, 1, 1) + np.roll(base, 1, 0)) / 3  # some structure
    return [np.clip(smooth + 10 * k, 0, 255).astype(np.uint8) for k in range(n)]


def test_identical_frames_score_top_and_noise_scores_lower():
    ref = _frames(0)
    noisy = [
        np.clip(f.astype(int) + np.random.default_rng(1).integers(-20, 20, f.shape), 0, 255).astype(
            np.uint8
        )
        for f in ref
    ]
    same, worse = vmaf(ref, ref), vmaf(noisy, ref)
    assert len(same.per_frame) == 3
    assert same.mean > 97 and worse.mean < same.mean - 3
    assert worse.min <= worse.harmonic_mean <= worse.mean
    assert psnr(ref, ref).mean == 100.0
    assert 20 < psnr(noisy, ref).mean < 35


def test_mismatched_inputs_are_rejected():
    with pytest.raises(CodecError, match="equal"):
        vmaf(_frames(0, 2), _frames(0, 3))
    with pytest.raises(CodecError, match="uint8 RGB"):
        psnr([np.zeros((4, 4), np.uint8)], [np.zeros((4, 4), np.uint8)])
