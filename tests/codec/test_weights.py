import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from revi.codec.errors import CodecError
from revi.codec.weights import (
    WeightDecoder,
    WeightEncoder,
    _decode_values,
    _encode_values,
    choose_step,
    packets_kbps,
)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-(2**20), 2**20), min_size=1, max_size=60))
def test_entropy_coder_round_trips_exactly(values):
    v = np.array(values, dtype=np.int64)
    np.testing.assert_array_equal(_decode_values(_encode_values(v), len(v)), v)


def _latents(frames=90, d=24, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None] / 30
    return np.sin(t * rng.uniform(0.5, 3, d) + rng.uniform(0, 6, d)) * rng.uniform(0.1, 2, d)


def test_stream_gives_the_encoders_quantised_values_and_uses_deltas():
    Y = _latents()
    step = choose_step(Y)
    enc, dec = WeightEncoder(step), WeightDecoder()
    packets = [enc.encode(y, i) for i, y in enumerate(Y)]
    out = np.stack([dec.decode(p.data)[0] for p in packets])
    step = enc.step  # the step as sent (float32)
    np.testing.assert_array_equal(out, np.round(Y / step) * step)
    assert np.abs(out - Y).max() <= step / 2 + 1e-12
    intra = WeightEncoder(step).encode(Y[1], 1).size  # no previous frame: intra
    assert packets[1].size < intra  # the smooth stream codes differences
    assert 0 < packets_kbps(packets, 60) < 24 * 16 * 60 / 1000  # well under raw float16


def test_d_can_change_between_frames():
    Y = _latents(frames=6, d=16)
    enc, dec = WeightEncoder(0.01), WeightDecoder()
    sizes = [16, 16, 8, 8, 12, 16]
    for i, d in enumerate(sizes):
        y, frame = dec.decode(enc.encode(Y[i, :d], i).data)
        assert y.shape == (d,) and frame == i


def test_bad_packets_are_clear_errors():
    enc = WeightEncoder(0.01)
    first = enc.encode(_latents(frames=1)[0], 0).data
    second = enc.encode(_latents(frames=2)[1], 1).data
    with pytest.raises(CodecError, match="truncated"):
        WeightDecoder().decode(first[:10])
    with pytest.raises(CodecError, match="truncated"):
        WeightDecoder().decode(first[:-6] + first[-4:])
    broken = bytearray(first)
    broken[20] ^= 0xFF
    with pytest.raises(CodecError, match="corrupt"):
        WeightDecoder().decode(bytes(broken))
    with pytest.raises(CodecError, match="magic"):
        WeightDecoder().decode(b"XX" + first[2:])
    with pytest.raises(CodecError, match="previous frame is missing"):
        WeightDecoder().decode(second)  # a delta frame without its predecessor
    with pytest.raises(CodecError, match="positive"):
        WeightEncoder(0.0)


def test_frame_packets_round_trip_several_assets_and_predict_across_frames():
    """Three assets' smooth latent tracks in one packet a frame: the decoder gets the
    quantised values exactly; smooth motion costs a fraction of intra coding; an asset
    that leaves and comes back restarts intra."""
    from revi.codec.weights import FrameDecoder, FrameEncoder, quantise, wire_step

    t = np.arange(40)[:, None] / 30
    tracks = {i: np.sin(2 * np.pi * (0.2 + 0.02 * i) * t + np.arange(12 + i)) for i in (3, 7, 9)}
    steps = {3: 1e-3, 7: 2e-3, 9: 5e-4}
    enc, dec = FrameEncoder(steps), FrameDecoder(steps)
    sizes = []
    for f in range(40):
        present = {i: Y[f] for i, Y in tracks.items() if not (i == 7 and 10 <= f < 12)}
        packet = enc.encode(present)
        out = dec.decode(packet, f)
        assert set(out) == set(present)
        for i, y in present.items():
            step = wire_step(steps[i])
            np.testing.assert_array_equal(out[i], quantise(y, step) * step)
        sizes.append(len(packet))
    intra = FrameEncoder(steps)
    first = len(intra.encode({i: Y[20] for i, Y in tracks.items()}))
    assert np.mean(sizes[20:30]) < 0.6 * first


def test_frame_packets_refuse_what_they_cannot_decode():
    from revi.codec.weights import FrameDecoder, FrameEncoder

    steps = {1: 1e-3}
    packet = FrameEncoder(steps).encode({1: np.ones(5)})
    with pytest.raises(CodecError, match="truncated"):
        FrameDecoder(steps).decode(packet[:3], 4)
    with pytest.raises(CodecError, match="CRC"):
        FrameDecoder(steps).decode(packet[:-3] + bytes([packet[-3] ^ 1]) + packet[-2:], 4)
    with pytest.raises(CodecError, match="CRC"):
        FrameDecoder(steps).decode(packet[:-3], 4)  # cut short: its last bytes read as CRC
    with pytest.raises(CodecError, match="tag"):
        FrameDecoder(steps).decode(b"X" + packet[1:], 4)
    with pytest.raises(CodecError, match="without a codebook"):
        FrameDecoder({2: 1e-3}).decode(packet, 4)
    second = FrameEncoder(steps)
    second.encode({1: np.ones(5)})
    delta = second.encode({1: np.ones(5) * 1.01})
    with pytest.raises(CodecError, match="packet 1 of the stream where 0 was due"):
        FrameDecoder(steps).decode(delta, 1)  # a packet whose predecessor never came


def test_a_frame_packet_table_out_of_range_is_a_clear_error():
    """Found by benchmarks/fuzz.py: this packet's table (its CRC right) announces a
    negative d, which reached np.zeros as numpy's ValueError."""
    import binascii

    from revi.codec.weights import FRAME_CRC, FrameDecoder, FrameEncoder

    steps = {0: 0.01, 3: 0.02}
    rng = np.random.default_rng(1)
    encoder = FrameEncoder(steps)
    packets = [encoder.encode({0: rng.normal(size=6), 3: rng.normal(size=4)}) for _ in range(2)]
    decoder = FrameDecoder(steps)
    for f, packet in enumerate(packets):
        decoder.decode(packet, f)
    body = bytes.fromhex("a202c74bba8a22eb1989")
    with pytest.raises(CodecError, match="table entry out of range"):
        decoder.decode(body + FRAME_CRC.pack(binascii.crc_hqx(body, 0)), 2)


def test_frame_packets_learn_each_latents_scale_across_frames():
    """Latents of very different motion (large leading, near-still trailing, as PCA
    orders them): the coder's state carried across packets makes the steady state cheaper
    than coding each frame with fresh contexts, and decoding still gives the values."""
    from revi.codec.weights import FRAME_OVERHEAD, FrameDecoder, FrameEncoder, quantise, wire_step

    t = np.arange(120)[:, None] / 30
    amp = 2.0 ** -np.arange(16)
    Y = np.sin(2 * np.pi * 0.7 * t + np.arange(16)) * amp
    steps = {0: 1e-3}
    enc, dec = FrameEncoder(steps), FrameDecoder(steps)
    carried = [len(enc.encode({0: y})) for f, y in enumerate(Y)]
    out = [dec.decode(FrameEncoder(steps).encode({0: y}), f) for f, y in enumerate(Y[:1])]
    np.testing.assert_array_equal(out[0][0], quantise(Y[0], wire_step(1e-3)) * wire_step(1e-3))
    fresh = []
    for f in range(2, len(Y)):  # each frame from a coder that only saw its two predecessors
        alone = FrameEncoder(steps)
        alone.encode({0: Y[f - 2]}), alone.encode({0: Y[f - 1]})
        fresh.append(len(alone.encode({0: Y[f]})))
    payload = np.mean(carried[60:]) - FRAME_OVERHEAD, np.mean(fresh[58:]) - FRAME_OVERHEAD
    assert payload[0] < 0.85 * payload[1]
