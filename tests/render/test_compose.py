"""Composites of uncompressed layers against the whole-scene reference render."""

import numpy as np
import pytest

from revi import render
from revi.codec.quality import psnr, vmaf
from revi.control.split import MODES, mode_split
from revi.render.compose import (
    client_background,
    composite,
    mask_alpha,
    server_map,
    video_alpha,
)
from revi.render.view import compose_uncompressed, split_view
from revi.scene.state import compute_state

FRAMES = (0, 3, 6)


@pytest.fixture(scope="module")
def session(_tiny_scene):
    with render.open(_tiny_scene, (64, 36)) as session:
        yield session


def _splits(scene, frame, mode):
    state = compute_state(scene, [frame])
    order = state.by_distance(0)
    background = [a.id for a in scene.spec.assets if a.kind == "background"]
    return [mode_split(order, background, k, mode) for k in range(len(order))]


def compose(session, frame, client, server):
    """The split's view from plain ids, rendered and composed without a codec."""
    scene = session.scene
    ids = [a.id for a in scene.spec.assets]
    background = [a.id for a in scene.spec.assets if a.kind == "background"]
    dynamic = [a for a in ids if scene.assets[a].layout.dims]
    view = split_view(ids, background, dynamic, client, server)
    return compose_uncompressed(session, frame, view)


def test_shadows_cross_the_split(session, _tiny_scene):
    """The client's characters shade the server's floor: the server draws their shadows."""
    _, server = _splits(_tiny_scene, 3, "client-foreground")[2]
    with_shadows = session.render(3, visible=server).rgb.astype(int)
    without = session.render(3, visible=server, shadow_casters=server).rgb
    # 20 pixels by default and under GALLIUM_NOSSE=1 (lavapipe's other code generation).
    assert (np.abs(with_shadows - without).sum(axis=2) > 30).sum() >= 5


@pytest.mark.parametrize("mode", MODES)
def test_composites_match_the_reference(session, _tiny_scene, mode):
    for k in range(3):
        made, refs = [], []
        for f in FRAMES:
            client, server = _splits(_tiny_scene, f, mode)[k]
            made.append(compose(session, f, client, server).frame)
            refs.append(session.render(f).rgb)
        # Exact composites: PSNR 100 and VMAF 99.143 (the first frame scores 97.43 against
        # itself) in every mode and k, by default and under GALLIUM_NOSSE=1.
        assert psnr(made, refs).min >= 40, (mode, k)
        assert vmaf(made, refs).mean >= 98, (mode, k)  # pooled, as VMAF is reported


def test_split_puts_the_nearest_on_the_right_side():
    order = ["a", "b", "stage", "c"]
    client, server = mode_split(order, ["stage"], 2, "client-foreground")
    assert client == ("a", "b") and set(server) == {"c", "stage"}
    client, server = mode_split(order, ["stage"], 1, "client-background")
    assert server == ("a",) and set(client) == {"b", "c", "stage"}
    with pytest.raises(ValueError, match="outside"):
        mode_split(order, ["stage"], 4, "client-foreground")


def test_lossy_mask_snaps_noise_and_softens_edges(session, _tiny_scene):
    ((client, server),) = [
        s for s in _splits(_tiny_scene, 3, "client-background") if len(s[1]) == 1
    ]
    comp = compose(session, 3, client, server)
    clean = comp.frame
    mask = comp.server.mask.astype(np.float64) * 255
    rng = np.random.default_rng(0)
    noisy = np.clip(mask + rng.normal(0, 18, mask.shape), 0, 255).astype(np.uint8)
    out = client_background(comp.client.rgb, comp.server.rgb, noisy)
    np.testing.assert_array_equal(out, clean)  # ringing below the thresholds changes nothing
    blurred = (mask + np.roll(mask, 1, 0) + np.roll(mask, 1, 1) + np.roll(mask, -1, 1)) / 4
    soft = client_background(comp.client.rgb, comp.server.rgb, blurred.astype(np.uint8))
    assert psnr([soft], [clean]).mean > 25  # 36.13 dB (36.15 under GALLIUM_NOSSE=1)
    alpha = mask_alpha(np.array([0, 40, 128, 220, 255]))
    np.testing.assert_allclose(alpha, [0, 0, 0.5, 1, 1])


def test_holdouts_compose_by_depth_exactly(session, _tiny_scene):
    """The server draws the client's assets as holdouts and so knows what its video
    shows: in both modes the composite of uncompressed layers is the full render, pixel
    for pixel, whoever is in front."""
    chars = [a.id for a in _tiny_scene.spec.assets if a.kind == "character"]
    for f in FRAMES:
        full = session.render(f).rgb
        client = session.render(f, visible=chars[:1], background=None)
        server = session.render(f, visible=["stage", *chars[1:]], holdouts=chars[:1])
        assert server.holdout.any() and not (server.holdout & server.mask).any()
        sent = server_map(server, client.mask, False)
        shows = video_alpha(sent, client.mask, False)
        np.testing.assert_array_equal(composite(server.rgb, client, shows), full)
        client = session.render(f, visible=["stage", chars[0]])
        server = session.render(f, visible=chars[1:], background=None, holdouts=["stage", chars[0]])
        shows = video_alpha(server_map(server, client.mask, True), client.mask, True)
        np.testing.assert_array_equal(composite(server.rgb, client, shows), full)


def test_the_map_marks_where_a_server_asset_hides_a_client_one(session, _tiny_scene):
    """Client-foreground: the map is the part of the client's coverage where it is not
    the nearest surface, and nothing outside it; where the client's own coverage is a
    pixel off (decoded poses), the video fills the gap instead of a hole."""
    chars = [a.id for a in _tiny_scene.spec.assets if a.kind == "character"]
    f = FRAMES[1]
    client = session.render(f, visible=chars[:1], background=None)
    server = session.render(f, visible=["stage", *chars[1:]], holdouts=chars[:1])
    hidden = server_map(server, client.mask, False)
    assert not (hidden & ~client.mask).any()  # only inside the client's coverage
    np.testing.assert_array_equal(hidden, client.mask & ~server.holdout)
    # The client's coverage a pixel off (decoded poses): the video fills the gap.
    shifted = np.roll(client.mask, 1, axis=1)
    alpha = video_alpha(hidden, shifted, False)
    assert (alpha[~shifted] == 1).all() and (alpha[shifted & ~hidden] == 0).all()
