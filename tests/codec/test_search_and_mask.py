import numpy as np
import pytest

from revi.codec.errors import CodecError
from revi.codec.mask import (
    MAP_HEADER,
    MASK_CRF,
    MapState,
    decode_shown,
    encode_shown,
    mask_stream,
)
from revi.codec.quality import encoded_quality
from revi.codec.video import LowLatencyEncoder, Recipe
from revi.measure.rate import visually_lossless


def test_visually_lossless_is_the_least_bits_crf_at_the_target(renders):
    frames, _ = renders
    recipe = Recipe(gop=16)
    result = visually_lossless(frames, fps=30, recipe=recipe)
    # The bisection's crossing: 95.11 at the CRF, 94.04 one above (95.02, 94.02 under
    # GALLIUM_NOSSE=1).
    assert result.vmaf >= 95
    if not result.hit_limit:
        above, kbps_above = encoded_quality(frames, 30, recipe.with_crf(result.crf + 1))
        assert above < 95  # one CRF more falls below the target
        assert kbps_above < result.kbps
    assert 4 <= len(result.tried) <= 7  # bisection, not a sweep


def test_search_results_are_cached_by_content(renders, monkeypatch):
    """A second search over the same content (other arrays, equal pixels) encodes nothing
    and finds what the first did; other content is encoded afresh."""
    frames, _ = renders
    encoded = []
    encode = LowLatencyEncoder.encode

    def counted(self, frame):
        encoded.append(frame.shape)
        return encode(self, frame)

    monkeypatch.setattr(LowLatencyEncoder, "encode", counted)
    clip = [np.ascontiguousarray(f[:, ::-1]) for f in frames[:8]]  # content no test has seen
    first = visually_lossless(clip, fps=30, recipe=Recipe(gop=8))
    assert len(encoded) == 8 * len(first.tried)  # every CRF tried: one encode of 8 frames
    again = visually_lossless([f.copy() for f in clip], fps=30, recipe=Recipe(gop=8))
    assert again == first and len(encoded) == 8 * len(first.tried)
    visually_lossless(clip[:4], fps=30, recipe=Recipe(gop=8))
    assert len(encoded) > 8 * len(first.tried)


def test_unreachable_target_reports_the_range_limit(renders):
    frames, _ = renders
    result = visually_lossless(
        frames, fps=30, target_vmaf=101, recipe=Recipe(gop=16), crf_range=(20, 30)
    )
    assert result.hit_limit and result.crf == 20


def test_mask_stream_within_one_percent_at_its_setting(renders):
    _, masks = renders
    report = mask_stream(masks, fps=30, crf=MASK_CRF)
    assert report.pixel_error < 0.01
    assert report.kbps > 0 and len(report.decoded) == len(masks)
    assert report.decoded[0].dtype == np.uint8 and report.decoded[0].shape == masks[0].shape


def test_exact_map_packets_round_trip_and_refuse_damage():
    """The exact map is lossless; a map with nothing set is its header alone; a packet
    cut short, padded or flipped is a clear error, never a silent map."""
    rng = np.random.default_rng(0)
    shown = rng.random((36, 64)) < 0.3
    packet = encode_shown(shown, 7)
    frame, got = decode_shown(packet, (36, 64))
    assert frame == 7
    np.testing.assert_array_equal(got, shown)
    empty = encode_shown(np.zeros((36, 64), bool), 8)
    assert len(empty) == MAP_HEADER.size
    assert not decode_shown(empty, (36, 64))[1].any()
    flags = MAP_HEADER.size - 9  # the flag byte, before the reference frame and the CRC
    for bad, match in (
        (packet[:-3], "corrupt"),
        (packet[: MAP_HEADER.size], "corrupt"),
        (packet[:30] + bytes([packet[30] ^ 0x10]) + packet[31:], "checksum"),
        (empty + b"\x00", "bad flag or length"),
        (empty[:flags] + b"\x05" + empty[flags + 1 :], "bad flag or length"),
        (packet[:5], "truncated"),
        (b"XX" + packet[2:], "not a REVI mask"),
    ):
        with pytest.raises(CodecError, match=match):
            decode_shown(bad, (36, 64))
    with pytest.raises(CodecError, match="the stream is"):
        decode_shown(packet, (18, 32))


def _moving_disc(frame: int, shape=(36, 64)) -> np.ndarray:
    y, x = np.mgrid[: shape[0], : shape[1]]
    return (y - 18) ** 2 + (x - 20 - frame) ** 2 < 100


def test_exact_map_stream_predicts_each_frame_from_the_last():
    """Later packets code what the frame before does not say (smaller than the first:
    42 bytes, then 39 down to 25 as the model learns);
    a decoder that missed the frame a packet predicts from refuses it, and one that
    refused a damaged packet still decodes the intact one."""
    sender, receiver = MapState(), MapState()
    packets = [encode_shown(_moving_disc(f), f, sender) for f in range(6)]
    assert max(len(p) for p in packets[1:]) < len(packets[0])
    for f, p in enumerate(packets[:3]):
        np.testing.assert_array_equal(decode_shown(p, (36, 64), receiver)[1], _moving_disc(f))
    with pytest.raises(CodecError, match="predicts from frame 3; the last map decoded is 2"):
        decode_shown(packets[4], (36, 64), receiver)
    at = MAP_HEADER.size + 2  # in the body (its last bytes may be the coder's flush)
    damaged = packets[3][:at] + bytes([packets[3][at] ^ 0xFF]) + packets[3][at + 1 :]
    with pytest.raises(CodecError, match="checksum"):
        decode_shown(damaged, (36, 64), receiver)
    for f, p in enumerate(packets[3:], 3):
        np.testing.assert_array_equal(decode_shown(p, (36, 64), receiver)[1], _moving_disc(f))


def test_the_map_coder_refuses_arguments_that_do_not_fit():
    """The compiled coder checks what it is given (the packet layer never passes such)."""
    from revi.codec import _bilevel

    model = np.zeros(_bilevel.CONTEXTS, np.uint32)
    for args, match in (
        ((b"", np.zeros(5, np.uint32), None, 2, 2), "model must hold"),
        ((bytes(4), model, b"x", 2, 2), "previous map must be 2 x 2"),
        ((bytes(4), model, None, 0, 2), "map size out of range"),
    ):
        for code in (_bilevel.encode, _bilevel.decode):
            with pytest.raises(ValueError, match=match):
                code(*args)
    with pytest.raises(ValueError, match="image must be 2 x 2"):
        _bilevel.encode(bytes(3), model, None, 2, 2)
