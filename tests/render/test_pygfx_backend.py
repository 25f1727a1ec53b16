import numpy as np

from revi.render.pygfx_backend import PygfxSession, pygfx_fov
from revi.scene.state import compute_state


def test_renders_the_scene_and_characters_land_in_their_screen_boxes(tiny_scene):
    state = compute_state(tiny_scene)
    session = PygfxSession(tiny_scene, (64, 36))
    full = session.render(3, state)
    chars = [a.id for a in tiny_scene.spec.assets if a.kind == "character"]
    assert full.shape == (36, 64, 4) and full.dtype == np.uint8
    # Hide the characters: the pixels that change are theirs, and they lie in their boxes.
    for _group, meshes in (session.objects[a] for a in chars):
        for mesh in meshes:
            mesh.visible = False
    empty = session.render(3, state)
    changed = np.abs(full.astype(int) - empty.astype(int)).sum(axis=2) > 0
    assert changed.sum() > 20
    boxes = [state.assets[a].screen_box[3] for a in chars]
    ys, xs = np.nonzero(changed)
    inside = np.zeros(xs.size, bool)
    for x0, y0, x1, y1 in boxes:
        inside |= (
            (xs >= np.floor(x0) - 1)
            & (xs <= np.ceil(x1))
            & (ys >= np.floor(y0) - 1)
            & (ys <= np.ceil(y1))
        )
    assert inside.mean() > 0.97


def test_same_frame_renders_identically(tiny_scene):
    session = PygfxSession(tiny_scene, (64, 36))
    a = session.render(5)
    session.render(0)
    b = session.render(5)
    np.testing.assert_array_equal(a, b)


def test_fov_conversion_matches_square_views():
    assert abs(pygfx_fov(50.0, 1.0) - 50.0) < 1e-9
    assert pygfx_fov(50.0, 16 / 9) > 50.0
