"""pygfx (wgpu) backend: renders a scene posed from control weights, headless.

Objects are built once from the scene model (one glTF parse, in the scene layer); each
frame only the posed vertex buffers, the camera and the lights change. Skinning and morphs
are applied by the scene layer, so the renderer poses exactly the `w` it is given (a
decoded, lossy `w` included). Every asset has two meshes over one geometry: its textured
PBR mesh, a shadow-only twin (no material: only the shadow pass draws it) that lets an
asset the other side renders still cast its shadow here, and a holdout (depth only) that
hides what the other side's asset covers.

CPU settings (lavapipe): pixel_scale=1, pixel_filter='nearest', ppaa='none' skip the
supersampling and post-processing passes that dominate pygfx's defaults on a CPU, and
keep every pixel's coverage binary, which makes layers compose exactly.
"""

from __future__ import annotations

import io
import os
import time
from dataclasses import dataclass

import numpy as np
from PIL import Image as PILImage

from revi.render.ctypes_parse import lean_wgpu
from revi.render.environment import cube_faces
from revi.render.layer import DrawRequest, Layer, RenderSession, over_background
from revi.scene import model
from revi.scene.asset import Asset
from revi.scene.model import Material, Primitive, TextureRef, TextureSampler
from revi.scene.proxy import ShadowProxy, shadow_extent, shadow_proxy
from revi.scene.scene import Scene, placement_matrix

# wgpu's Vulkan loader complains on stderr when this is unset on a headless machine.
os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
SHADOW_BIAS = 0.002


def pygfx_fov(vertical_fov_degrees: float, aspect: float) -> float:
    """pygfx's `fov` spans the mean of the view's width and height; REVI's (like glTF's
    yfov) spans its height. This converts the latter to the former."""
    half = np.tan(np.radians(vertical_fov_degrees) / 2) * (1 + aspect) / 2
    return float(np.degrees(2 * np.arctan(half)))


# glTF's minFilter -> pygfx's (min filter, mipmap filter or None: no mip chain).
MIN_FILTERS = {
    model.NEAREST: ("nearest", None),
    model.LINEAR: ("linear", None),
    model.NEAREST_MIPMAP_NEAREST: ("nearest", "nearest"),
    model.LINEAR_MIPMAP_NEAREST: ("linear", "nearest"),
    model.NEAREST_MIPMAP_LINEAR: ("nearest", "linear"),
    model.LINEAR_MIPMAP_LINEAR: ("linear", "linear"),
}
WRAPS = {model.REPEAT: "repeat", model.CLAMP_TO_EDGE: "clamp", model.MIRRORED_REPEAT: "mirror"}


def sampler_filters(sampler: TextureSampler) -> tuple[str, str, str | None]:
    """(mag, min, mipmap) filters of a glTF sampler, as an engine draws it.

    glTF leaves an undefined filter to the renderer; like three.js, Babylon and the
    engines, REVI then filters trilinearly (linear texels, linear between mip levels), so a
    texture seen smaller than its size averages its texels instead of point-sampling them
    (grain that flickers as the camera moves, the costliest content for a video coder).
    pygfx 0.17 sets no anisotropy on its samplers (wgpu's `max_anisotropy` is left at 1),
    so textures seen at grazing angles are filtered isotropically, a little blurrier than
    an engine's 4-16x anisotropic filter."""
    mag = "nearest" if sampler.mag_filter == model.NEAREST else "linear"
    minify, mipmap = MIN_FILTERS.get(sampler.min_filter, ("linear", "linear"))
    return mag, minify, mipmap


def _texture(asset: Asset, texture_index: int, cache: dict, colorspace: str, mipmaps: bool):
    """A pygfx texture of the asset's texture `texture_index`. Colour maps are sRGB,
    stored in an sRGB texture format ("tex-srgb") so that the sampler filters, and the
    device builds the mip chain, in linear light as glTF asks (pygfx's plain "srgb"
    converts after filtering: a black-and-white checker then averages to sRGB 128 rather
    than 188). Data maps (normals, metallic-roughness) are linear ("physical").
    `mipmaps`: with its mip chain."""
    import pygfx as gfx

    key = (asset.id, texture_index, colorspace, mipmaps)
    if key not in cache:
        doc = asset.document
        image = doc.images[doc.textures[texture_index].image]
        rgba = np.asarray(PILImage.open(io.BytesIO(image.data)).convert("RGBA"))
        cache[key] = gfx.Texture(
            np.ascontiguousarray(rgba), dim=2, colorspace=colorspace, generate_mipmaps=mipmaps
        )
    return cache[key]


def _texture_map(asset: Asset, ref: TextureRef, cache: dict, colorspace: str = "tex-srgb"):
    """A pygfx texture map of `ref`, filtered and wrapped as its glTF sampler says, with
    its KHR_texture_transform: the matrix the extension defines (translation x rotation x
    scale), set directly, since pygfx's own scales the matrix's rows where the extension
    scales its columns."""
    import pygfx as gfx

    sampler = asset.document.textures[ref.texture].sampler
    mag, minify, mipmap = sampler_filters(sampler)
    tmap = gfx.TextureMap(
        _texture(asset, ref.texture, cache, colorspace, mipmaps=mipmap is not None),
        mag_filter=mag,
        min_filter=minify,
        mipmap_filter=mipmap or "nearest",  # without a mip chain there is one level
        wrap_s=WRAPS.get(sampler.wrap_s, "repeat"),
        wrap_t=WRAPS.get(sampler.wrap_t, "repeat"),
    )
    t = ref.transform
    if t is not None:
        c, s = np.cos(t.rotation), np.sin(t.rotation)
        matrix = np.array(
            [
                [c * t.scale[0], s * t.scale[1], t.offset[0]],
                [-s * t.scale[0], c * t.scale[1], t.offset[1]],
                [0.0, 0.0, 1.0],
            ]
        )
        tmap.uniform_buffer.data["transform"][:, :3] = matrix.T
        tmap.uniform_buffer.update_full()
    return tmap


def _material(asset: Asset, material: Material | None, cache: dict, env=None):
    """A glTF material as pygfx draws it; `env`: (cube texture, intensity) to reflect.

    MASK keeps or drops each fragment at the cutoff (binary, as everything here); BLEND
    is drawn as ordered-dither (screen-door) transparency: every pixel is drawn or not,
    so layers still compose exactly by depth."""
    import pygfx as gfx

    if material is None:
        m = gfx.MeshStandardMaterial(color=(0.8, 0.8, 0.8, 1.0))
    else:
        m = gfx.MeshStandardMaterial(
            color=gfx.Color.from_physical(*material.base_color_factor),
            roughness=material.roughness_factor,
            metalness=material.metallic_factor,
            emissive=gfx.Color.from_physical(*material.emissive_factor),
            emissive_intensity=material.emissive_strength,
        )
        if material.base_color_texture is not None:
            m.map = _texture_map(asset, material.base_color_texture, cache)
        if material.emissive_texture is not None:
            m.emissive_map = _texture_map(asset, material.emissive_texture, cache)
        if material.normal_texture is not None:
            m.normal_map = _texture_map(asset, material.normal_texture, cache, "physical")
            m.normal_scale = (material.normal_texture.scale, material.normal_texture.scale)
        if material.metallic_roughness_texture is not None:
            ref = material.metallic_roughness_texture
            m.roughness_map = _texture_map(asset, ref, cache, "physical")
            m.metalness_map = _texture_map(asset, ref, cache, "physical")
        if material.alpha_mode == "MASK":
            m.alpha_mode, m.alpha_test = "solid", material.alpha_cutoff
        elif material.alpha_mode == "BLEND":
            m.alpha_mode = "bayer"
        else:
            m.alpha_mode = "solid"  # glTF's OPAQUE ignores alpha
        # glTF: a material that is not double-sided culls back faces; on a CPU that also
        # halves the raster work of closed meshes. Back faces are lit with flipped normals.
        m.side = "both" if material.double_sided else "front"
    if env is not None:
        m.env_map, m.env_map_intensity = env
    return m


@dataclass
class _Part:
    """One primitive of an asset: its geometry, drawn mesh, shadow-only twin (None when
    the asset casts through its shadow proxy) and holdout."""

    geometry: object
    mesh: object
    shadow: object | None
    holdout: object


@dataclass
class _Proxy:
    """An asset's shadow proxy: boxes posed by its joints, a shadow-only mesh."""

    proxy: ShadowProxy
    geometry: object
    mesh: object


# A holdout writes depth, zero colour and alpha HOLDOUT_OPACITY over whatever was there:
# it hides what is behind it, and its pixels are told apart from drawn (alpha 1) and empty
# (alpha 0) ones. Blending replaces the pixel, so draw order does not matter.
HOLDOUT_OPACITY = 0.5
HOLDOUT_BLEND = {
    "method": "blended",
    "color_op": "add",
    "alpha_op": "add",
    "color_constant": (0, 0, 0),
    "alpha_constant": 0,
    "color_src": "zero",
    "color_dst": "zero",
    "alpha_src": "one",
    "alpha_dst": "zero",
}


def _geometry(prim: Primitive, positions: np.ndarray, normals: np.ndarray | None):
    """The primitive's geometry; its vertex colours (COLOR_0, linear, as pygfx takes
    them) multiply the base colour, as glTF says."""
    import pygfx as gfx

    uvs = prim.uvs if prim.uvs is not None else np.zeros((len(positions), 2))
    extra = {} if prim.colors is None else {"colors": prim.colors.astype(np.float32)}
    return gfx.Geometry(
        positions=positions.astype(np.float32),
        normals=(normals if normals is not None else np.zeros_like(positions)).astype(np.float32),
        indices=prim.indices.reshape(-1, 3).astype(np.int32),
        texcoords=uvs.astype(np.float32),
        **extra,
    )


class PygfxSession(RenderSession):
    """An offscreen renderer for one scene at one size."""

    def __init__(self, scene: Scene, size: tuple[int, int] | None = None):
        import pygfx as gfx
        from rendercanvas.offscreen import RenderCanvas

        lean_wgpu()  # before the first struct: saves seconds per process
        super().__init__(scene, size)
        self.canvas = RenderCanvas(size=self.size, pixel_ratio=1)
        self.renderer = gfx.WgpuRenderer(
            self.canvas, pixel_scale=1, pixel_filter="nearest", ppaa="none"
        )
        self.root = gfx.Scene()
        env = scene.spec.environment
        self.sky = (*env.sky_color, 1.0)
        faces = cube_faces(env, scene.folder)
        self.env = None
        if faces is None:
            self.root.add(gfx.AmbientLight(env.ambient_color, env.ambient_intensity))
        else:  # the map's irradiance replaces the ambient term, as in glTF viewers
            size = (faces.shape[2], faces.shape[1], 6)
            cube = gfx.Texture(faces, dim=2, size=size, generate_mipmaps=True)
            self.env = (cube, env.ibl_intensity)
        self.lights = {light.id: self._light(light) for light in scene.spec.lights}
        cam = scene.spec.camera
        aspect = self.size[0] / self.size[1]
        self.camera = gfx.PerspectiveCamera(
            pygfx_fov(cam.fov_degrees, aspect), aspect, depth_range=(cam.near, cam.far)
        )
        self.parts: dict[str, list[_Part]] = {}
        self.proxies: dict[str, _Proxy] = {}
        # A holdout covers exactly what its mesh does: it culls the faces its material culls.
        self._holdout_materials = {
            side: gfx.MeshBasicMaterial(
                color=(0, 0, 0),
                opacity=HOLDOUT_OPACITY,
                alpha_config=HOLDOUT_BLEND,
                depth_write=True,
                side=side,
            )
            for side in ("front", "both")
        }
        cache: dict = {}
        for entry in scene.spec.assets:
            self.parts[entry.id] = self._build(scene.assets[entry.id], entry, cache)
        self._posed: dict[str, int] = {}  # asset -> frame its buffers hold
        self._proxy_posed: dict[str, int] = {}  # asset -> frame its proxy holds
        self._clip_weights: dict[str, np.ndarray] = {}
        self.render(0)  # warm-up: compiles every pipeline once, untimed by callers

    def _light(self, light):
        import pygfx as gfx

        if light.kind == "directional":
            obj = gfx.DirectionalLight(
                light.color, light.intensity, cast_shadow=light.casts_shadows
            )
            extent = shadow_extent(self.scene)
            obj.shadow.camera.width = obj.shadow.camera.height = extent
            # The depth range is about the light's own position, which sits some way off.
            obj.shadow.camera.depth_range = (-60.0, 60.0)
        else:
            obj = gfx.PointLight(light.color, light.intensity, cast_shadow=light.casts_shadows)
        obj.shadow.bias = SHADOW_BIAS
        self.root.add(obj)
        return obj

    def _build(self, asset: Asset, entry, cache: dict) -> list[_Part]:
        import pygfx as gfx
        import wgpu

        group = gfx.Group()
        group.local.matrix = placement_matrix(entry.placement)
        proxy = shadow_proxy(asset)
        if proxy is not None:
            nodes = asset.node_matrices(asset.rest_weights[None])[0]
            geometry = gfx.Geometry(
                positions=proxy.positions(nodes), indices=proxy.indices.astype(np.int32)
            )
            # pygfx gives a buffer the usages its materials' shaders bind; a geometry that
            # only the shadow pass draws has no material to say "vertex", so say it here.
            for buffer in (geometry.positions, geometry.indices):
                buffer._wgpu_usage |= wgpu.BufferUsage.VERTEX | wgpu.BufferUsage.INDEX
                buffer._wgpu_usage |= wgpu.BufferUsage.STORAGE
            proxy_mesh = gfx.Mesh(geometry)  # no material: the shadow pass only
            proxy_mesh.cast_shadow = True
            group.add(proxy_mesh)
            self.proxies[entry.id] = _Proxy(proxy, geometry, proxy_mesh)
        parts = []
        for prim, pos, nrm in asset.deform(asset.rest_weights):
            geometry = _geometry(prim, pos, nrm)
            mat = None if prim.material is None else asset.document.materials[prim.material]
            mesh = gfx.Mesh(geometry, _material(asset, mat, cache, self.env))
            mesh.receive_shadow = True
            mesh.cast_shadow = proxy is None
            # The shadow-only twin has no material: pygfx's shadow pass, which ignores
            # materials, draws its geometry, and the colour passes skip it entirely.
            # (A material that discards every fragment gives the same pixels but is drawn
            # in the main pass: measured 108 ms against 47 ms for a room with 9 such twins
            # at 160x90.)
            shadow = None
            if proxy is None:
                shadow = gfx.Mesh(geometry)
                shadow.cast_shadow = True
                group.add(shadow)
            holdout = gfx.Mesh(geometry, self._holdout_materials[mesh.material.side])
            holdout.visible = False
            group.add(mesh, holdout)
            parts.append(_Part(geometry, mesh, shadow, holdout))
        self.root.add(group)
        return parts

    def _pose(self, asset_id: str, frame: int, w: np.ndarray | None, proxy: bool) -> None:
        """Update an asset's vertex buffers (its mesh, or with `proxy` its shadow proxy's);
        the scene's own pose of a frame is kept, so asking for it again costs nothing (a
        static asset is posed once)."""
        asset = self.scene.assets[asset_id]
        done = self._proxy_posed if proxy else self._posed
        posed = done.get(asset_id, -1)
        if w is None and (posed == frame or (asset.layout.dims == 0 and posed != -1)):
            return
        caller_pose = w is not None
        if w is None:
            if asset_id not in self._clip_weights:  # the whole clip at once: one batch
                self._clip_weights[asset_id] = self.scene.weights(
                    asset_id, np.arange(self.scene.frames)
                )
            w = self._clip_weights[asset_id][frame]
        if not np.all(np.isfinite(w)):  # a NaN pose would silently vanish from the frame
            raise ValueError(f"{asset_id}: non-finite control weights at frame {frame}")
        if proxy:
            shadow = self.proxies[asset_id]
            nodes = asset.node_matrices(np.asarray(w, np.float64)[None])[0]
            shadow.geometry.positions.data[:] = shadow.proxy.positions(nodes)
            shadow.geometry.positions.update_full()
        else:
            for part, (_prim, pos, nrm) in zip(self.parts[asset_id], asset.pose(w), strict=True):
                part.geometry.positions.data[:] = pos
                part.geometry.positions.update_full()
                if nrm is not None:
                    part.geometry.normals.data[:] = nrm
                    part.geometry.normals.update_full()
        done[asset_id] = -2 if caller_pose else frame  # -2: a caller's pose

    def _draw(self, r: DrawRequest) -> Layer:
        frame, visible, casters, weights = r.frame, r.visible, r.casters, r.weights
        start = time.perf_counter()
        if not visible:  # nothing to draw (pygfx would leave the last frame in place)
            w, h = self.size
            rgba = over_background(np.zeros((h, w, 4), np.uint8), r.background, self.sky)
            nothing = np.zeros((h, w), bool)
            far = np.ones((h, w), np.float32) if r.depth else None
            return Layer(rgba, nothing, time.perf_counter() - start, nothing, far)
        for asset_id, parts in self.parts.items():
            drawn, casts, held = asset_id in visible, asset_id in casters, asset_id in r.holdouts
            proxied = asset_id in self.proxies
            if drawn or held or (casts and not proxied):
                self._pose(asset_id, frame, weights.get(asset_id), proxy=False)
            if casts and proxied:
                self._pose(asset_id, frame, weights.get(asset_id), proxy=True)
            if proxied:
                self.proxies[asset_id].mesh.visible = casts
            for part in parts:
                part.mesh.visible = drawn
                part.holdout.visible = held
                if not proxied:
                    part.mesh.cast_shadow = casts
                    part.shadow.visible = casts and not drawn
        for light_id, obj in self.lights.items():
            x, y, z, intensity = r.view.lights[light_id]
            obj.local.position = (x, y, z)
            obj.intensity = intensity
        self.camera.local.matrix = r.view.camera
        self.canvas.request_draw(lambda: self.renderer.render(self.root, self.camera))
        rgba = np.asarray(self.canvas.draw()).copy()  # synchronises with the device
        alpha = rgba[..., 3]
        mask = alpha >= 192  # drawn (1); holdouts write HOLDOUT_OPACITY, empty pixels 0
        holdout = (alpha > 0) & ~mask
        rgba[holdout] = 0
        rgba = over_background(rgba, r.background, self.sky)
        seconds = time.perf_counter() - start
        return Layer(rgba, mask, seconds, holdout, self._depth() if r.depth else None)

    def _depth(self) -> np.ndarray:
        """The last draw's depth buffer (depth32float), read back."""
        texture = self.renderer._blender.get_texture("depth")
        w, h = texture.size[:2]
        data = self.renderer._device.queue.read_texture(
            {"texture": texture, "mip_level": 0, "origin": (0, 0, 0), "aspect": "depth-only"},
            {"offset": 0, "bytes_per_row": 4 * w, "rows_per_image": h},
            texture.size,
        )
        return np.frombuffer(data, np.float32).reshape(h, w).copy()

    def close(self) -> None:
        self.canvas.close()
