"""Per-asset layers composed by depth against direct renders of the same sets."""

import numpy as np
import pytest

from revi import render
from revi.codec.quality import psnr
from revi.measure.layers import render_assets
from revi.measure.split import decoded_poses, received_state


@pytest.fixture(scope="module")
def session(stream_host):
    with render.open(stream_host.scene) as s:
        yield s


def test_any_set_is_the_depth_composite_of_its_assets(session, stream_host):
    """Random sets, with and without the sky and with holdouts, shadows of every asset
    present: the composite of the per-asset renders is the direct render, pixel for
    pixel (or 60 dB where read-back rounds)."""
    rng = np.random.default_rng(0)
    ids = list(stream_host.ids)
    for frame in (0, 5, 11):
        assets = render_assets(session, frame)
        for _ in range(6):
            k = int(rng.integers(1, len(ids) + 1))
            visible = sorted(rng.choice(ids, size=k, replace=False).tolist())
            rest = [a for a in ids if a not in visible]
            held = rest[: int(rng.integers(0, len(rest) + 1))]
            for background in ("scene", None):
                layer = assets.layer(visible, background, held)
                direct = session.render(
                    frame, visible=visible, background=background, holdouts=held
                )
                np.testing.assert_array_equal(layer.mask, direct.mask)
                np.testing.assert_array_equal(layer.holdout, direct.holdout)
                np.testing.assert_array_equal(layer.rgba[..., 3], direct.rgba[..., 3])
                # Equal on every set by default and under GALLIUM_NOSSE=1 (this branch
                # never ran); the 60 dB allows a read-back's rounding.
                if not np.array_equal(layer.rgb, direct.rgb):
                    assert psnr([layer.rgb], [direct.rgb]).mean >= 60, (frame, visible, held)
    full = render_assets(session, 3).layer(ids)
    assert psnr([full.rgb], [session.render(3).rgb]).mean >= 60


def test_decoded_poses_and_state_draw_the_clients_view(session, stream_host):
    """The client's view: its assets posed from decoded weights and seen from the
    decoded camera and lights, composed as the client renders them."""
    dynamic = [a for a in stream_host.ids if a in stream_host.codebooks]
    poses = decoded_poses(stream_host, dynamic, 4)
    camera, lights = received_state(stream_host, 4)
    decoded = render_assets(session, 4, poses, (camera, lights))
    direct = session.render(
        4, visible=dynamic, background=None, weights=poses, camera=camera, lights=lights
    )
    layer = decoded.layer(dynamic, None)
    np.testing.assert_array_equal(layer.mask, direct.mask)
    assert psnr([layer.rgb], [direct.rgb]).mean >= 60


def test_depth_is_read_back_only_when_asked(session):
    layer = session.render(0, depth=True)
    assert layer.depth is not None and layer.depth.shape == layer.mask.shape
    assert (layer.depth[layer.mask] < 1).all()
    assert session.render(0).depth is None  # only when asked: it costs a read-back
