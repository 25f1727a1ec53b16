"""The Blender backend behind the same protocol; skipped unless `make blender` was run."""

import pytest

from revi import render
from revi.render.blender_backend import blender_python

pytestmark = pytest.mark.skipif(
    blender_python() is None, reason="bpy is not installed (make blender)"
)


@pytest.fixture(scope="module")
def sessions(_tiny_scene):
    blender = render.open(_tiny_scene, (64, 36), backend="blender")
    yield blender, render.open(_tiny_scene, (64, 36))
    blender.close()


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
