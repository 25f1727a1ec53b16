"""The stream codecs behind one interface (`revi.codec.streams`): every pair gives back
what it was given (exactly, or as the codec's loss allows), and every decoder turns a
packet that is not one into a CodecError."""

import numpy as np
import pytest

from revi.codec.errors import CodecError
from revi.codec.state import STATE_STEP, received, state_from_vector, state_vector
from revi.codec.streams import (
    CodedMaskEncoder,
    ExactMapDecoder,
    ExactMapEncoder,
    PoseDecoder,
    PoseEncoder,
    StateDecoder,
    StateEncoder,
    VideoDecoder,
    VideoEncoder,
)
from revi.codec.video import Recipe
from revi.scene.transforms import look_at

W, H, FPS = 64, 36, 30
CAMERA = look_at(np.array([3.0, 1.6, -4.0]), np.array([0.0, 1.0, 0.0]))
LIGHTS = [np.array([1.0, 5.0, 2.0, 3.5])]


def _disc(frame: int) -> np.ndarray:
    y, x = np.mgrid[0:H, 0:W]
    return (x - 20 - 2 * frame) ** 2 + (y - 18) ** 2 < 100


def test_the_state_vector_gives_back_camera_and_lights():
    back, lights_back = state_from_vector(state_vector(CAMERA, LIGHTS), 1)
    np.testing.assert_allclose(back, CAMERA, atol=1e-12)
    np.testing.assert_allclose(lights_back[0], LIGHTS[0])
    with pytest.raises(CodecError, match="expected 11"):
        state_from_vector(np.zeros(7), 1)
    with pytest.raises(CodecError):
        state_from_vector(np.full(11, np.nan), 1)


def test_the_state_stream_decodes_to_exactly_what_received_says():
    """The measurement core renders the client's part from `received`: it must be the
    decoder's output to the bit, over frames that code as deltas too."""
    encoder, decoder = StateEncoder(), StateDecoder()
    for frame in range(3):
        camera = CAMERA.copy()
        camera[0, 3] += 0.0123 * frame
        sent = encoder.encode(state_vector(camera, LIGHTS), frame)
        got = state_from_vector(decoder.decode(sent, frame), 1)
        want = received(camera, LIGHTS)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1][0], want[1][0])
        assert np.abs(got[0] - camera).max() <= STATE_STEP  # and close to the truth
    with pytest.raises(CodecError, match="frame 7"):
        StateDecoder().decode(StateEncoder().encode(state_vector(CAMERA, LIGHTS), 7), 8)


def test_the_exact_map_round_trips_bit_for_bit():
    encoder, decoder = ExactMapEncoder(), ExactMapDecoder((H, W))
    for frame in range(3):
        np.testing.assert_array_equal(
            decoder.decode(encoder.encode(_disc(frame), frame), frame), _disc(frame)
        )
    empty = encoder.encode(np.zeros((H, W), bool), 5)
    assert not decoder.decode(empty, 5).any()


def test_video_and_coded_mask_decode_what_was_encoded():
    recipe = Recipe(gop=8)
    video, back = VideoEncoder(W, H, FPS, recipe.with_crf(10)), VideoDecoder()
    mask, mask_back = CodedMaskEncoder(W, H, FPS, recipe, 26), VideoDecoder(gray=True)
    for frame in range(4):
        rgb = np.zeros((H, W, 3), np.uint8)
        rgb[_disc(frame)] = (200, 80, 30)
        decoded = back.decode(video.encode(rgb, frame), frame)
        assert decoded.shape == rgb.shape
        assert np.abs(decoded.astype(int) - rgb).mean() < 4
        luma = mask_back.decode(mask.encode(_disc(frame), frame), frame)
        assert np.mean((luma >= 128) != _disc(frame)) < 0.01


def test_pose_packets_give_back_the_quantised_latents():
    steps = {0: 0.01, 3: 0.02}
    encoder, decoder = PoseEncoder(steps), PoseDecoder(steps)
    rng = np.random.default_rng(0)
    for frame in range(4):
        latents = {0: rng.normal(size=5), 3: rng.normal(size=2)}
        got = decoder.decode(encoder.encode(latents, frame), frame)
        assert set(got) == {0, 3}
        for i, y in latents.items():
            assert np.abs(got[i] - y).max() <= steps[i] / 2 + 1e-9


@pytest.mark.parametrize(
    "decoder",
    [
        lambda: VideoDecoder(),
        lambda: ExactMapDecoder((H, W)),
        lambda: PoseDecoder({0: 0.01}),
        lambda: StateDecoder(),
    ],
    ids=["video", "exact-map", "poses", "state"],
)
def test_every_decoder_refuses_garbage_with_a_codec_error(decoder):
    for payload in (b"", b"\x00\x01", bytes(range(40))):
        with pytest.raises(CodecError):
            decoder().decode(payload, 0)
