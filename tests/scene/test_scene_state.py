import json

import numpy as np
import pytest

from revi.scene import SceneError
from revi.scene.scene import Scene
from revi.scene.state import compute_state


def test_save_load_keeps_spec_and_weights(tiny_scene, tmp_path):
    tiny_scene.save(tmp_path / "s")
    again = Scene.load(tmp_path / "s")
    assert again.spec == tiny_scene.spec
    frames = np.arange(8)
    for asset_id in tiny_scene.assets:
        np.testing.assert_allclose(
            again.weights(asset_id, frames), tiny_scene.weights(asset_id, frames), atol=1e-6
        )


def test_saving_twice_gives_identical_files(tiny_scene, tmp_path):
    tiny_scene.save(tmp_path / "a")
    tiny_scene.save(tmp_path / "b")
    for f in sorted((tmp_path / "a").rglob("*.*")):
        assert f.read_bytes() == (tmp_path / "b" / f.relative_to(tmp_path / "a")).read_bytes()


def test_state_has_every_field_for_every_frame(tiny_scene):
    state = compute_state(tiny_scene)
    assert state.camera.shape == (8, 4, 4)
    for track in state.assets.values():
        assert track.weights.shape[0] == 8
        assert track.bounds.shape == (8, 2, 3)
        assert np.all(track.bounds[:, 0] <= track.bounds[:, 1])
        assert track.in_view.all()  # the demo camera frames everything
        x0, y0, x1, y1 = track.screen_box.T
        assert np.all((x0 >= 0) & (x0 < x1) & (x1 <= 64) & (y0 >= 0) & (y0 < y1) & (y1 <= 36))
    # The background is the farthest layer.
    order = state.by_distance(0)
    assert order[-1] == "stage"


def test_asset_behind_the_camera_is_out_of_view(tiny_scene):
    cam = tiny_scene.spec.camera
    first, second = [a.id for a in tiny_scene.spec.assets if a.kind == "character"]
    # The first character goes 10 m behind the camera (at angle 0 it looks towards -Z).
    spec = tiny_scene.spec.model_copy(
        update={"camera": cam.model_copy(update={"kind": "still", "start_degrees": 0.0})}
    )
    entries = list(spec.assets)
    i = next(k for k, a in enumerate(entries) if a.id == first)
    far = entries[i].placement.model_copy(update={"translation": (0.0, 0.0, cam.radius + 10)})
    entries[i] = entries[i].model_copy(update={"placement": far})
    tiny_scene.spec = spec.model_copy(update={"assets": entries})
    state = compute_state(tiny_scene)
    assert not state.assets[first].in_view.any()
    assert state.assets[second].in_view.all()
    assert np.all(state.assets[first].screen_box == 0)


def test_intervals_cover_the_clip(tiny_scene):
    assert [list(r) for r in tiny_scene.intervals()] == [[0, 1, 2, 3], [4, 5, 6, 7]]


def test_moving_light_weights_change_over_time(tiny_scene):
    light = tiny_scene.spec.lights[0].model_copy(update={"orbit_degrees_per_second": 90.0})
    tiny_scene.spec = tiny_scene.spec.model_copy(update={"lights": [light]})
    state = compute_state(tiny_scene)
    pos = state.lights[light.id][:, :3]
    assert np.abs(pos[0] - pos[-1]).max() > 0.1
    np.testing.assert_allclose(np.linalg.norm(pos, axis=1), np.linalg.norm(pos[0]))


@pytest.mark.parametrize(
    ("patch", "field"),
    [
        ({"fps": 0}, "fps"),
        ({"assets": [{"id": "a", "kind": "dragon", "source": "a.glb"}]}, "kind"),
        ({"assets": [{"id": "a", "kind": "prop", "source": "/etc/a.glb"}]}, "source"),
        ({"camera": {"kind": "head"}}, "follow"),
        ({"unknown_field": 1}, "unknown_field"),
    ],
)
def test_invalid_scene_json_names_the_field(tiny_scene, tmp_path, patch, field):
    tiny_scene.save(tmp_path)
    raw = json.loads((tmp_path / "scene.json").read_text())
    raw.update(patch)
    (tmp_path / "scene.json").write_text(json.dumps(raw))
    with pytest.raises(SceneError, match=field):
        Scene.load(tmp_path)


def test_missing_scene_file_is_a_scene_error(tmp_path):
    with pytest.raises(SceneError, match="cannot read"):
        Scene.load(tmp_path)


def test_a_scene_file_that_is_not_utf8_is_a_scene_error(tmp_path):
    """Found by benchmarks/fuzz.py: it was a UnicodeDecodeError."""
    (tmp_path / "scene.json").write_bytes(b'{"name": "\x92"}')
    with pytest.raises(SceneError, match="not UTF-8"):
        Scene.load(tmp_path)
