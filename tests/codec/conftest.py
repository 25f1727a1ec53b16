import pytest

from revi import render


@pytest.fixture(scope="session")
def renders(_tiny_scene):
    """16 real kit renders at 64x36 (stage, two characters), and the characters' masks."""
    chars = [a.id for a in _tiny_scene.spec.assets if a.kind == "character"]
    with render.open(_tiny_scene, (64, 36)) as session:
        frames = [session.render(f % _tiny_scene.frames).rgb for f in range(16)]
        masks = [
            session.render(f % _tiny_scene.frames, visible=chars, background=None).mask
            for f in range(16)
        ]
    return frames, masks
