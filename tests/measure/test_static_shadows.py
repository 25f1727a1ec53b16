from revi import render
from revi.measure.split import host_view, static_shadows_reach


def test_static_shadows_are_checked_by_rendering_and_dropped_only_where_they_fall_on_nothing(
    stream_host,
):
    """The check renders the dynamic assets with and without the static casters; a view
    of characters only keeps the static casters unless told they shadow nothing; a view
    that draws the background always keeps them (it receives their shadows)."""
    host = stream_host
    with render.open(host.scene) as session:
        assert not static_shadows_reach(host, session)  # the sun is above the stage
    chars = [a for a in host.ids if a in host.codebooks]
    statics = [a for a in host.ids if a not in host.codebooks]
    rest = [a for a in host.ids if a != chars[0]]
    assert set(statics) <= set(host_view(host, [chars[0]], rest).casters)
    lean = host_view(host, [chars[0]], rest, static_shadows=False)
    assert not set(statics) & set(lean.casters) and chars[0] in lean.casters
    with_bg = host_view(host, [*statics, chars[0]], chars[1:], static_shadows=False)
    assert set(statics) <= set(with_bg.casters)


def test_a_light_from_under_the_floor_makes_the_floor_shadow_the_characters(stream_scene, tmp_path):
    """The sun moved below the stage: the floor (static) now stands between it and every
    character, so the check must find static shadows on them."""
    import json
    import shutil

    from revi.scene.host import SceneHost

    folder = shutil.copytree(stream_scene, tmp_path / "scene")
    spec = json.loads((folder / "scene.json").read_text())
    for light in spec["lights"]:
        light["position"] = [0.5, -6.0, 0.3]
    (folder / "scene.json").write_text(json.dumps(spec))
    host = SceneHost.load(folder, lambda asset, weights, fps, pixel_m: object())
    with render.open(host.scene) as session:
        assert static_shadows_reach(host, session)
