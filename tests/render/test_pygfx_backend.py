"""The pygfx backend through the render protocol, on a tiny kit scene."""

import numpy as np
import pytest

from revi import render
from revi.render.pygfx_backend import pygfx_fov
from revi.scene.state import compute_state


@pytest.fixture(scope="module")
def session(_tiny_scene):
    with render.open(_tiny_scene, (64, 36)) as session:
        yield session


def _characters(scene):
    return [a.id for a in scene.spec.assets if a.kind == "character"]


def test_layer_has_rgba_mask_and_time(session):
    layer = session.render(3)
    assert layer.rgba.shape == (36, 64, 4) and layer.rgba.dtype == np.uint8
    assert layer.mask.shape == (36, 64) and layer.mask.dtype == bool
    assert np.all(layer.rgba[..., 3] == 255)  # opaque over the scene's sky
    assert 0 < layer.seconds < 10  # 0.04 s (0.40 s under GALLIUM_NOSSE=1): a sanity bound


def test_characters_land_in_their_computed_screen_boxes(session, _tiny_scene):
    chars = _characters(_tiny_scene)
    layer = session.render(3, visible=chars, background=None)
    state = compute_state(_tiny_scene, [3])
    assert layer.mask.sum() > 20  # 61 pixels, by default and under GALLIUM_NOSSE=1
    assert np.all(layer.rgba[~layer.mask, 3] == 0)  # transparent where nothing is drawn
    ys, xs = np.nonzero(layer.mask)
    rows_ok = np.zeros(xs.size, bool)
    for x0, y0, x1, y1 in (state.assets[a].screen_box[0] for a in chars):
        rows_ok |= (
            (xs >= np.floor(x0) - 1)
            & (xs <= np.ceil(x1))
            & (ys >= np.floor(y0) - 1)
            & (ys <= np.ceil(y1))
        )
    assert rows_ok.mean() > 0.97  # 1.0, by default and under GALLIUM_NOSSE=1


def test_same_frame_renders_identically(session):
    a = session.render(5).rgba
    session.render(0)
    b = session.render(5).rgba
    np.testing.assert_array_equal(a, b)


def test_shadow_casters_darken_the_floor_without_being_drawn(session, _tiny_scene):
    stage = "stage"
    chars = _characters(_tiny_scene)
    lit = session.render(2, visible=[stage], shadow_casters=[stage])
    shaded = session.render(2, visible=[stage], shadow_casters=[stage, *chars])
    darker = lit.rgb.astype(int).sum(axis=2) - shaded.rgb.astype(int).sum(axis=2)
    # 18 pixels darker, the least change 0: by default and under GALLIUM_NOSSE=1.
    assert (darker > 30).sum() >= 3  # the characters' shadows fall on the floor
    assert np.all(darker >= -3)  # nothing of theirs is drawn, nothing gets brighter
    assert np.array_equal(lit.mask, shaded.mask)


def test_weights_override_poses_the_asset(session, _tiny_scene):
    hero = _characters(_tiny_scene)[0]
    asset = _tiny_scene.assets[hero]
    own = session.render(4, visible=[hero], background=None)
    rest = session.render(4, visible=[hero], background=None, weights={hero: asset.rest_weights})
    assert not np.array_equal(own.mask, rest.mask)
    again = session.render(4, visible=[hero], background=None)
    np.testing.assert_array_equal(own.rgba, again.rgba)


def test_bad_arguments_are_clear(session):
    with pytest.raises(ValueError, match="no such assets"):
        session.render(0, visible=["ghost"])
    with pytest.raises(ValueError, match="outside the clip"):
        session.render(99)
    with pytest.raises(ValueError, match="unknown render backend"):
        render.open(None, backend="povray")


def test_the_view_is_an_argument_and_defaults_to_the_scenes(session, _tiny_scene):
    """A client renders with the camera and lights it received: the scene's own give the
    default pixels, another camera or dimmer lights change them, and lights that are not
    the scene's are an error."""
    state = compute_state(_tiny_scene)
    own = {k: v[3] for k, v in state.lights.items()}
    plain = session.render(3, background=None).rgba
    given = session.render(3, background=None, camera=state.camera[3], lights=own).rgba
    np.testing.assert_array_equal(given, plain)
    moved = session.render(3, background=None, camera=state.camera[6]).rgba
    assert np.abs(moved.astype(int) - plain).sum() > 0
    dim = {k: v * np.array([1, 1, 1, 0.2]) for k, v in own.items()}
    darker = session.render(3, lights=dim).rgb.astype(int)
    assert darker.sum() < session.render(3).rgb.astype(int).sum()
    with pytest.raises(ValueError, match="lights must be given"):
        session.render(3, lights={"moon": np.zeros(4)})


def test_fov_conversion_matches_square_views():
    assert abs(pygfx_fov(50.0, 1.0) - 50.0) < 1e-9
    assert pygfx_fov(50.0, 16 / 9) > 50.0


def test_imported_mixamo_export_renders_in_place_with_shadows(tmp_path):
    """A pygltflib-written Mixamo-style file (0.01 root scale, two skins, morphs, textures)
    renders with every pixel inside its computed screen box: no exploded vertices."""
    from tests.fixtures import gltf_builders as gb

    from revi.scene.importer import import_scene

    path = gb.build_mixamo_character(tmp_path / "hero.glb", vertices=1500, morph_targets=2).path
    scene = import_scene([path], background="stage", seconds=0.5, fps=8, size=(96, 54)).scene
    state = compute_state(scene, [2])
    with render.open(scene) as session:
        layer = session.render(2, visible=["hero"], background=None)
        lit = session.render(2, visible=["background"], shadow_casters=["background"]).rgb
        shaded = session.render(2, visible=["background"]).rgb
    ys, xs = np.nonzero(layer.mask)
    x0, y0, x1, y1 = state.assets["hero"].screen_box[0]
    assert xs.size > 30
    assert np.all((xs >= x0 - 1) & (xs <= x1 + 1) & (ys >= y0 - 1) & (ys <= y1 + 1))
    # 69 pixels (68 under GALLIUM_NOSSE=1).
    assert (np.abs(lit.astype(int) - shaded).sum(axis=2) > 30).sum() >= 3
