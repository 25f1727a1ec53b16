import numpy as np
import pytest

from revi.codec.errors import CodecError
from revi.codec.quality import psnr, ssim, vmaf
from revi.codec.video import (
    VIDEO_CODECS,
    AccessUnit,
    LowLatencyDecoder,
    LowLatencyEncoder,
    Recipe,
    decode_file,
    kbps_per_interval,
    write_annexb,
)

# The two codecs a hello may ask for, by their encoders.
ENCODERS = sorted(VIDEO_CODECS.values())


def _round_trip(frames, recipe):
    units = LowLatencyEncoder(64, 36, 30, recipe).encode_all(frames)
    return units, LowLatencyDecoder(codec=recipe.decoder).decode_all(units)


@pytest.mark.parametrize("codec", ENCODERS)
def test_round_trip_one_unit_per_frame_fixed_gop(renders, codec):
    """x265 (native clients) and x264 (browsers) alike: one access unit per frame in, at
    once, a keyframe every GOP and none between."""
    frames, _ = renders
    units, decoded = _round_trip(frames, Recipe(codec, crf=20, gop=8))
    assert len(units) == len(decoded) == len(frames)
    assert [u.is_key for u in units] == [k % 8 == 0 for k in range(16)]
    assert [u.pts for u in units] == list(range(16))
    assert all(d.shape == (36, 64, 3) for d in decoded)
    # x265 30.31 dB (30.33 under GALLIUM_NOSSE=1), x264 33.12 (33.10)
    assert 28 < psnr(decoded, frames).mean < 45


def test_quality_falls_as_crf_rises(renders):
    frames, _ = renders
    scores = []
    for crf in (12, 24, 36, 48):
        units, decoded = _round_trip(frames, Recipe(crf=crf, gop=16))
        scores.append(
            (vmaf(decoded, frames).mean, psnr(decoded, frames).mean, sum(u.size for u in units))
        )
    vmafs, psnrs, sizes = zip(*scores, strict=True)
    assert list(vmafs) == sorted(vmafs, reverse=True)
    assert list(psnrs) == sorted(psnrs, reverse=True)
    assert list(sizes) == sorted(sizes, reverse=True)


def test_vmaf_and_ssim_of_a_sequence_against_itself(renders):
    frames, _ = renders
    assert vmaf(frames, frames).mean >= 99  # 99.84, by default and under GALLIUM_NOSSE=1
    assert ssim(frames, frames).min > 0.999


def test_keyframe_on_request_and_vbv(renders):
    frames, _ = renders
    enc = LowLatencyEncoder(64, 36, 30, Recipe(bitrate_kbps=300, crf=None, gop=120))
    units = []
    for k, f in enumerate(frames):
        if k == 5:
            enc.request_keyframe()
        units.append(enc.encode(f))
    assert [k for k, u in enumerate(units) if u.is_key] == [0, 5]
    # 203 kbps (198 under GALLIUM_NOSSE=1): constrained, not free.
    assert kbps_per_interval(units, 30, 16)[0] < 600


@pytest.mark.parametrize("codec", ENCODERS)
def test_corrupt_unit_recovers_at_the_next_keyframe(renders, codec):
    """Each keyframe carries its parameter sets: a decoder restarts clean there."""
    frames, _ = renders
    recipe = Recipe(codec, crf=20, gop=8)
    units = LowLatencyEncoder(64, 36, 30, recipe).encode_all(frames)
    broken = list(units)
    bad = units[3]
    broken[3] = AccessUnit(bad.data[:6] + bytes(len(bad.data) - 6), bad.pts, bad.is_key)
    broken[4] = AccessUnit(b"\x00\x00\x01garbage", 4, False)
    dec = LowLatencyDecoder(codec=recipe.decoder)
    out = dec.decode_all(broken)
    assert out[8] is not None and all(o is not None for o in out[8:])
    assert 4 in dec.lost and set(dec.lost) <= set(range(3, 8))
    assert psnr([out[8]], [frames[8]]).mean > 28  # 32.52 dB (32.53 under GALLIUM_NOSSE=1)


def test_saved_streams_decode_and_bad_input_is_clear(renders, tmp_path):
    frames, _ = renders
    units = LowLatencyEncoder(64, 36, 30, Recipe(crf=20, gop=8)).encode_all(frames)
    path = write_annexb(units, tmp_path / "clip.hevc")
    assert len(decode_file(path)) == 16
    (tmp_path / "junk.mp4").write_bytes(b"not a video at all")
    with pytest.raises(CodecError, match="junk.mp4"):
        decode_file(tmp_path / "junk.mp4")
    with pytest.raises(CodecError, match="even"):
        LowLatencyEncoder(63, 36)
    with pytest.raises(CodecError, match="uint8"):
        LowLatencyEncoder(64, 36).encode(np.zeros((30, 64, 3), np.uint8))
    with pytest.raises(CodecError, match="unknown video encoder 'libvpx'"):
        LowLatencyEncoder(64, 36, 30, Recipe("libvpx"))
    with pytest.raises(CodecError, match="unknown video codec 'vp9'"):
        LowLatencyDecoder(codec="vp9")


def test_x87_arithmetic_still_works_after_encoding():
    """x265 returns in MMX state; the encoder restores the FPU (revi.codec.fpu), else
    np.mod gives NaN and LAPACK's SVD fails in the rest of the process."""
    frames = [np.full((36, 64, 3), v, np.uint8) for v in range(0, 240, 30)]
    LowLatencyEncoder(64, 36, 30, Recipe()).encode_all(frames)
    x = np.linspace(0.1, 0.9, 7)
    assert np.all(np.isfinite(np.mod(7 * x, 2.0)))
    assert np.isfinite(np.ldexp(np.longdouble(1), 10))
    np.linalg.svd(np.outer(x, x) + np.eye(7))  # raises "did not converge" in MMX state
