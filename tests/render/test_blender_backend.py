"""The Blender backend behind the same protocol; skipped unless `make blender` was run."""

import pytest

from revi import render
from revi.render.blender_backend import blender_python

pytestmark = pytest.mark.skipif(
    blender_python() is None, reason="bpy is not installed (make blender)"
)


@pytest.fixture(scope="module")
def sessions(_tiny_scene):
    with (
        render.open(_tiny_scene, (64, 36), backend="blender") as blender,
        render.open(_tiny_scene, (64, 36)) as pygfx,
    ):
        yield blender, pygfx


def test_blender_draws_what_pygfx_draws_where_pygfx_draws_it(sessions, _tiny_scene):
    blender, pygfx = sessions
    chars = [a.id for a in _tiny_scene.spec.assets if a.kind == "character"]
    b = blender.render(3, visible=chars, background=None)
    p = pygfx.render(3, visible=chars, background=None)
    assert b.rgba.shape == p.rgba.shape and b.seconds > 0
    overlap = (b.mask & p.mask).sum() / max(p.mask.sum(), 1)
    assert overlap > 0.8  # same camera, same poses


def test_blender_shadow_only_casters(sessions, _tiny_scene):
    blender, _ = sessions
    lit = blender.render(3, visible=["stage"], shadow_casters=["stage"]).rgb.astype(int)
    shaded = blender.render(3, visible=["stage"]).rgb
    assert (lit - shaded).sum(axis=2).max() > 30
    with pytest.raises(ValueError, match="no such assets"):
        blender.render(0, visible=["ghost"])


def test_blender_reflects_the_same_environment_on_a_metal(tmp_path):
    """A mirror sphere under the generated sky: the sky above, the ground below, as in
    pygfx (the map is the same environment, as an equirectangular image)."""
    import numpy as np
    from tests.fixtures import gltf_builders as gb
    from tests.render.test_materials import METAL

    from revi.scene.importer import import_scene

    path = gb.build_material_sample(tmp_path / "metal.glb", METAL)
    scene = import_scene([path], background=None, seconds=0.25, fps=4, size=(64, 64)).scene
    layers = []
    for backend in ("blender", "pygfx"):
        with render.open(scene, backend=backend) as session:
            layers.append(session.render(0, visible=["metal"], background=None))
    for layer in layers:
        rgb = layer.rgb[layer.mask].astype(float)
        ys = np.nonzero(layer.mask)[0]
        top, bottom = rgb[ys < np.median(ys)], rgb[ys >= np.median(ys)]
        assert np.median(rgb.mean(axis=1)) > 80  # not black
        assert top[:, 2].mean() > top[:, 0].mean() + 20  # the sky, above
        assert bottom[:, 0].mean() > bottom[:, 2].mean()  # the ground, below
    blender, pygfx = (layer.rgb[layer.mask].mean(axis=0) for layer in layers)
    assert np.abs(blender - pygfx).max() < 30
