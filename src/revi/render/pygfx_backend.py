"""pygfx (wgpu) backend: renders a scene posed from control weights, headless.

Objects are built once from the scene model (one glTF parse, in the scene layer); each
frame only the posed vertex buffers, the camera and the lights change. Skinning and morphs
are applied on the CPU by the scene layer, so the renderer poses exactly the `w` it is
given (a decoded, lossy `w` included).

CPU settings (lavapipe): pixel_scale=1, pixel_filter='nearest', ppaa='none' avoid the
supersampling and post-processing passes that dominate pygfx's defaults on a CPU.
"""

from __future__ import annotations

import io
import os

import numpy as np
from PIL import Image as PILImage

from revi.scene.asset import Asset
from revi.scene.model import Material
from revi.scene.scene import Scene, placement_matrix
from revi.scene.state import SceneState, compute_state

# wgpu's Vulkan loader complains on stderr when this is unset on a headless machine.
os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")


def pygfx_fov(vertical_fov_degrees: float, aspect: float) -> float:
    """pygfx's `fov` spans the mean of the view's width and height; REVI's (like glTF's
    yfov) spans its height. This converts the latter to the former."""
    half = np.tan(np.radians(vertical_fov_degrees) / 2) * (1 + aspect) / 2
    return float(np.degrees(2 * np.arctan(half)))


def _texture(asset: Asset, texture_index: int, cache: dict, colorspace: str = "srgb"):
    """A pygfx texture of the asset's texture `texture_index`; colour maps are sRGB, data
    maps (normals, metallic-roughness) are linear ("physical")."""
    import pygfx as gfx

    key = (asset.id, texture_index, colorspace)
    if key not in cache:
        doc = asset.document
        image = doc.images[doc.textures[texture_index].image]
        rgba = np.asarray(PILImage.open(io.BytesIO(image.data)).convert("RGBA"))
        cache[key] = gfx.Texture(np.ascontiguousarray(rgba), dim=2, colorspace=colorspace)
    return cache[key]


def _material(asset: Asset, material: Material | None, cache: dict):
    import pygfx as gfx

    if material is None:
        return gfx.MeshStandardMaterial(color=(0.8, 0.8, 0.8, 1.0))
    m = gfx.MeshStandardMaterial(
        color=gfx.Color.from_physical(*material.base_color_factor),
        roughness=material.roughness_factor,
        metalness=material.metallic_factor,
    )
    if material.base_color_texture is not None:
        m.map = gfx.TextureMap(_texture(asset, material.base_color_texture.texture, cache))
    if material.normal_texture is not None:
        tex = _texture(asset, material.normal_texture.texture, cache, colorspace="physical")
        m.normal_map = gfx.TextureMap(tex)
        m.normal_scale = (material.normal_texture.scale, material.normal_texture.scale)
    if material.metallic_roughness_texture is not None:
        tex = _texture(
            asset, material.metallic_roughness_texture.texture, cache, colorspace="physical"
        )
        m.roughness_map = gfx.TextureMap(tex)
        m.metalness_map = gfx.TextureMap(tex)
    if material.double_sided:
        m.side = "both"
    return m


class PygfxSession:
    """An offscreen renderer for one scene at one size."""

    def __init__(self, scene: Scene, size: tuple[int, int] | None = None):
        import pygfx as gfx
        from rendercanvas.offscreen import RenderCanvas

        self.scene = scene
        self.size = size or scene.size
        self.canvas = RenderCanvas(size=self.size, pixel_ratio=1)
        self.renderer = gfx.WgpuRenderer(
            self.canvas, pixel_scale=1, pixel_filter="nearest", ppaa="none"
        )
        self.root = gfx.Scene()
        env = scene.spec.environment
        self.background = gfx.Background.from_color(env.sky_color)
        self.root.add(self.background)
        self.root.add(gfx.AmbientLight(env.ambient_color, env.ambient_intensity))
        self.lights = {}
        for light in scene.spec.lights:
            if light.kind == "directional":
                obj = gfx.DirectionalLight(light.color, light.intensity)
            else:
                obj = gfx.PointLight(light.color, light.intensity)
            self.lights[light.id] = obj
            self.root.add(obj)
        cam = scene.spec.camera
        aspect = self.size[0] / self.size[1]
        self.camera = gfx.PerspectiveCamera(
            pygfx_fov(cam.fov_degrees, aspect), aspect, depth_range=(cam.near, cam.far)
        )
        self.objects: dict[str, list] = {}
        cache: dict = {}
        for entry in scene.spec.assets:
            asset = scene.assets[entry.id]
            group = gfx.Group()
            group.local.matrix = placement_matrix(entry.placement)
            meshes = []
            for prim, pos, nrm in asset.deform(asset.rest_weights):
                geometry = gfx.Geometry(
                    positions=pos.astype(np.float32),
                    normals=(nrm if nrm is not None else np.zeros_like(pos)).astype(np.float32),
                    indices=prim.indices.reshape(-1, 3).astype(np.int32),
                    texcoords=(
                        prim.uvs if prim.uvs is not None else np.zeros((len(pos), 2))
                    ).astype(np.float32),
                )
                mat = None if prim.material is None else asset.document.materials[prim.material]
                mesh = gfx.Mesh(geometry, _material(asset, mat, cache))
                group.add(mesh)
                meshes.append(mesh)
            self.objects[entry.id] = [group, meshes]
            self.root.add(group)

    def render(self, frame: int, state: SceneState | None = None) -> np.ndarray:
        """RGBA uint8 (H, W, 4) of the full scene at `frame`."""
        state = state or compute_state(self.scene, [frame])
        row = int(np.flatnonzero(state.frames == frame)[0])
        for asset_id, (_group, meshes) in self.objects.items():
            asset = self.scene.assets[asset_id]
            posed = asset.deform(state.assets[asset_id].weights[row])
            for mesh, (_prim, pos, nrm) in zip(meshes, posed, strict=True):
                geo = mesh.geometry
                geo.positions.data[:] = pos
                geo.positions.update_full()
                if nrm is not None:
                    geo.normals.data[:] = nrm
                    geo.normals.update_full()
        for light_id, obj in self.lights.items():
            x, y, z, intensity = state.lights[light_id][row]
            obj.local.position = (x, y, z)
            obj.intensity = intensity
            if hasattr(obj, "target"):
                obj.target.local.position = (0, 0, 0)
        self.camera.local.matrix = state.camera[row]
        self.canvas.request_draw(lambda: self.renderer.render(self.root, self.camera))
        return np.asarray(self.canvas.draw()).copy()
