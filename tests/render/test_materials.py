"""The material features real glTF files use, each in a file pygltflib writes, rendered
by pygfx: environment lighting on metals, alpha MASK and BLEND, emissive (with its
strength), KHR_texture_transform, texture filtering (mipmaps, the glTF sampler), vertex
colours, double-sided lighting, and a clear error or a named note for extensions REVI
does not read."""

import numpy as np
import pytest
from tests.fixtures import gltf_builders as gb

from revi import render
from revi.scene import load_asset
from revi.scene.errors import GltfError
from revi.scene.importer import import_scene

SIZE = (64, 64)
METAL = {
    "pbrMetallicRoughness": {
        "baseColorFactor": [1, 1, 1, 1],
        "metallicFactor": 1.0,
        "roughnessFactor": 0.0,
    }
}
MATTE = {
    "pbrMetallicRoughness": {
        "baseColorFactor": [0.8, 0.8, 0.8, 1],
        "metallicFactor": 0.0,
        "roughnessFactor": 1.0,
    }
}


def _render(path, environment="sky", frame=0):
    scene = import_scene(
        [path], background=None, seconds=0.25, fps=4, size=SIZE, environment=environment
    ).scene
    with render.open(scene) as session:
        return session.render(frame, visible=[scene.spec.assets[0].id], background=None)


def _checker(n: int = 8) -> np.ndarray:
    """An RGBA checkerboard: opaque red squares and fully transparent ones."""
    on = (np.add.outer(np.arange(64) // (64 // n), np.arange(64) // (64 // n)) % 2) == 0
    rgba = np.zeros((64, 64, 4), np.uint8)
    rgba[on] = (220, 30, 30, 255)
    return rgba


def test_a_mirror_metal_reflects_the_environment(tmp_path):
    path = gb.build_material_sample(tmp_path / "metal.glb", METAL)
    lit = _render(path)
    dark = _render(path, environment=None)
    rgb = lit.rgb[lit.mask].astype(float)
    # Measured by default (and under GALLIUM_NOSSE=1): 1384 pixels (the same), dark median
    # 0 (0), lit median 185.7 (185.3), top blue 218.2 against red 171.4 (217.3, 169.8),
    # bottom red 119.2 against blue 106.3 (118.9, 106.0).
    assert lit.mask.sum() > 300
    # Without an environment a mirror shows only the sun's highlight: nearly black.
    assert np.median(dark.rgb[dark.mask].mean(axis=1)) < 40
    assert np.median(rgb.mean(axis=1)) > 80, "the metal is black"
    # It shows the sky above (blue) and the ground below (brown).
    ys = np.nonzero(lit.mask)[0]
    top, bottom = rgb[ys < np.median(ys)], rgb[ys >= np.median(ys)]
    assert top[:, 2].mean() > top[:, 0].mean() + 20
    assert bottom[:, 0].mean() > bottom[:, 2].mean()


def test_alpha_mask_cuts_out_and_blend_dithers_with_binary_coverage(tmp_path):
    mask = gb.build_material_sample(
        tmp_path / "mask.glb",
        {
            **MATTE,
            "alphaMode": "MASK",
            "alphaCutoff": 0.5,
            "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0},
        },
        shape="quad",
        texture=_checker(),
    )
    opaque = gb.build_material_sample(
        tmp_path / "opaque.glb",
        {
            **MATTE,
            "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0},
        },
        shape="quad",
        texture=_checker(),
    )
    blend = gb.build_material_sample(
        tmp_path / "blend.glb",
        {
            "alphaMode": "BLEND",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.2, 0.3, 0.9, 0.5],
                "metallicFactor": 0.0,
            },
        },
        shape="quad",
    )
    full, cut, dithered = (_render(p) for p in (opaque, mask, blend))
    # Measured by default (and under GALLIUM_NOSSE=1): cut 1613 of 3224 pixels (1611),
    # their red 168.3 (166.5), dithered 1612 (1612).
    assert 0.35 < cut.mask.sum() / full.mask.sum() < 0.65  # half the checker's squares
    assert cut.rgb[cut.mask][:, 0].mean() > 120  # what stays is the red squares
    assert 0.3 < dithered.mask.sum() / full.mask.sum() < 0.7  # alpha 0.5, screen-door
    for layer in (cut, dithered):
        assert set(np.unique(layer.rgba[..., 3])) <= {0, 255}


def test_emissive_glows_by_its_strength(tmp_path):
    def sample(name, strength):
        material = {**MATTE, "emissiveFactor": [1.0, 0.4, 0.0]}
        used = ()
        if strength is not None:
            material["extensions"] = {
                "KHR_materials_emissive_strength": {"emissiveStrength": strength}
            }
            used = ("KHR_materials_emissive_strength",)
        material["pbrMetallicRoughness"] = {
            "baseColorFactor": [0.05, 0.05, 0.05, 1],
            "metallicFactor": 0.0,
        }
        return _render(
            gb.build_material_sample(tmp_path / name, material, extensions_used=used),
            environment=None,
        )

    plain, strong = sample("glow.glb", None), sample("strong.glb", 3.0)
    # Red 255 against blue 48.2, green 255 against 175.3: the same under GALLIUM_NOSSE=1.
    r = plain.rgb[plain.mask].astype(float)
    assert r[:, 0].mean() > 150 and r[:, 0].mean() > r[:, 2].mean() + 100  # orange glow
    assert strong.rgb[strong.mask][:, 1].mean() > r[:, 1].mean() + 30


def test_texture_transform_moves_the_texture(tmp_path):
    halves = np.zeros((64, 64, 4), np.uint8)
    halves[:, :32] = (230, 20, 20, 255)  # left half red
    halves[:, 32:] = (20, 200, 20, 255)  # right half green
    base = {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}
    plain = gb.build_material_sample(
        tmp_path / "plain.glb", {"pbrMetallicRoughness": base}, shape="quad", texture=halves
    )
    moved = {
        **base,
        "baseColorTexture": {
            "index": 0,
            "extensions": {"KHR_texture_transform": {"offset": [0.5, 0.0]}},
        },
    }
    shifted = gb.build_material_sample(
        tmp_path / "shifted.glb",
        {"pbrMetallicRoughness": moved},
        shape="quad",
        texture=halves,
        extensions_used=("KHR_texture_transform",),
    )
    a, b = _render(plain), _render(shifted)
    row = int(np.median(np.nonzero(a.mask.any(axis=1))[0]))
    cols = np.nonzero(a.mask[row])[0]  # the quad's pixels on its middle row
    left, right = cols[: len(cols) // 4], cols[-len(cols) // 4 :]
    # The winning channel 183.3, 161.5, 183.4 against 32.0 or less (181.3, 160.4, 181.4
    # under GALLIUM_NOSSE=1).
    assert a.rgb[row, left, 0].mean() > a.rgb[row, left, 1].mean()  # red on the left
    assert b.rgb[row, left, 1].mean() > b.rgb[row, left, 0].mean()  # green, moved over
    assert b.rgb[row, right, 0].mean() > b.rgb[row, right, 1].mean()
    assert load_asset(shifted).document.materials[0].base_color_texture.transform is not None


def _tilted_plane(tmp_path, name, texture, filters):
    """A matte quad leaning back 60 degrees, its texture `texture` minified about 4.5x."""
    material = {
        "pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0},
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
        }
    }
    path = gb.build_material_sample(
        tmp_path / f"{name}.glb",
        material,
        shape="quad",
        texture=texture,
        filters=filters,
        tilt_degrees=60,
    )
    layer = _render(path, environment=None)
    grey = layer.rgb[layer.mask].astype(float).mean(axis=1)
    return grey.mean(), grey.std()


def test_textures_are_mipmapped_and_filtered_in_linear_light(tmp_path):
    """A one-texel checker on a far, tilted plane averages to its mean colour, as an
    engine's trilinear filter draws it, unless the file's sampler asks for no mipmaps;
    the mean is the linear-light one (a flat sRGB 188), not sRGB 128's."""
    size = 256
    on = np.add.outer(np.arange(size), np.arange(size)) % 2 == 0
    checker = np.full((size, size, 4), 255, np.uint8)
    checker[~on, :3] = 0
    flat = np.full((size, size, 4), 255, np.uint8)
    flat[..., :3] = 188  # sRGB of linear 0.5, the checker's mean light

    engine_mean, engine_std = _tilted_plane(tmp_path, "engine", checker, filters=None)
    point_mean, point_std = _tilted_plane(tmp_path, "point", checker, (gb.gl.NEAREST,) * 2)
    flat_mean, _ = _tilted_plane(tmp_path, "flat", flat, filters=None)
    # Measured: mipmapped mean 168.0, std 0.0; the flat plane 169.0; point-sampled (as
    # every texture was drawn before mipmaps) mean 124.9, std 104.1; bilinear without
    # mipmaps (LINEAR, LINEAR) std 28.4. The same under GALLIUM_NOSSE=1.
    assert engine_std < 3, f"aliased: std {engine_std:.1f} over the plane"
    assert abs(engine_mean - flat_mean) < 4, (engine_mean, flat_mean)
    assert point_std > 50, "a NEAREST sampler is honoured"


def test_vertex_colours_multiply_the_base_colour(tmp_path):
    colours = np.array([[1, 0, 0, 1], [0, 0, 1, 1], [0, 0, 1, 1], [1, 0, 0, 1]], float)
    path = gb.build_material_sample(tmp_path / "vc.glb", MATTE, shape="quad", vertex_colors=colours)
    layer = _render(path)
    row = int(np.median(np.nonzero(layer.mask.any(axis=1))[0]))
    cols = np.nonzero(layer.mask[row])[0]  # the quad's pixels on its middle row
    left, right = layer.rgb[row, cols[1]].astype(int), layer.rgb[row, cols[-2]].astype(int)
    # 184 against 41 and 190 against 39 (182, 40; 189, 39 under GALLIUM_NOSSE=1).
    assert left[0] > left[2] + 40 and right[2] > right[0] + 40


def test_double_sided_draws_and_lights_the_back(tmp_path):
    single = gb.build_material_sample(tmp_path / "one.glb", MATTE, shape="back-quad")
    double = gb.build_material_sample(
        tmp_path / "two.glb", {**MATTE, "doubleSided": True}, shape="back-quad"
    )
    assert _render(single).mask.sum() == 0  # culled: its front faces away
    back = _render(double)
    assert back.mask.sum() > 300
    # 189.0 (187.3 under GALLIUM_NOSSE=1): lit with the flipped normal, not black.
    assert back.rgb[back.mask].mean() > 60


@pytest.mark.parametrize(
    ("extension", "words"),
    [
        ("KHR_draco_mesh_compression", "Draco"),
        ("EXT_meshopt_compression", "meshoptimizer"),
        ("KHR_texture_basisu", "KTX2"),
    ],
)
def test_unsupported_extensions_fail_by_name_when_required(tmp_path, extension, words):
    path = gb.build_material_sample(
        tmp_path / "x.glb", MATTE, extensions_used=(extension,), extensions_required=(extension,)
    )
    with pytest.raises(GltfError, match=f"{extension}.*{words}"):
        load_asset(path)


def test_an_unsupported_optional_extension_is_a_named_note(tmp_path):
    path = gb.build_material_sample(
        tmp_path / "x.glb", MATTE, extensions_used=("EXT_meshopt_compression",)
    )
    notes = load_asset(path).document.notes
    assert any("EXT_meshopt_compression" in n and "ignored" in n for n in notes), notes


def test_a_mirror_metal_composes_as_the_full_render_shows_it(tmp_path):
    """The metal sphere on the client, the stage on the server, both lit by the same
    environment map: the composite against the full render."""
    from revi.codec.video import Recipe
    from revi.measure.layers import render_frames
    from revi.measure.split import measure_split
    from revi.render.view import SplitView

    path = gb.build_material_sample(tmp_path / "metal.glb", METAL)
    scene = import_scene(
        [path], background="stage", camera="orbit", seconds=8 / 30, fps=30, size=(96, 54)
    ).scene
    with render.open(scene) as session:
        frames = np.arange(scene.frames)
        reference = render_frames(session, frames).rgb
        view = SplitView(("metal",), ("background",), (), ("metal", "background"), False, True)
        outcome = measure_split(session, frames, view, reference, 30, Recipe(gop=8))
    # The CRF search's own target: 95.19 at CRF 19 (95.46 at CRF 18 under GALLIUM_NOSSE=1);
    # the uncompressed composite scores 99.68 under both, above the 98 below which the
    # target would come down (`reachable_target`).
    assert outcome.composite_vmaf >= 95, outcome
