"""Blender backend (optional): Cycles or EEVEE behind the render protocol.

`bpy` pins numpy<2, so it lives in its own virtual environment (`make blender` makes
`.venv-blender`; or point REVI_BLENDER_PYTHON at a Python that has `bpy`), and Blender
runs in its own process (`blender_worker.py`). The scene layer poses every asset, as for
pygfx; the worker builds its meshes once from the same scene model (base-colour texture,
roughness, metallic) and, per frame, takes posed vertices, camera and lights. Shadow-only
casters are objects the camera does not see but shadows do.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image as PILImage

from revi.render.environment import equirect
from revi.render.layer import DrawRequest, Layer, RenderSession, over_background
from revi.scene.model import CLAMP_TO_EDGE, MIRRORED_REPEAT, NEAREST, TextureSampler
from revi.scene.scene import Scene, placement_matrix

WORKER = Path(__file__).with_name("blender_worker.py")
REPLY = "REVI> "


def blender_python() -> Path | None:
    """The Python that has `bpy`: REVI_BLENDER_PYTHON, else ./.venv-blender."""
    env = os.environ.get("REVI_BLENDER_PYTHON")
    candidates = [Path(env)] if env else [Path(".venv-blender/bin/python").absolute()]
    return next((p for p in candidates if p.exists()), None)


def blender_sampling(sampler: TextureSampler) -> tuple[str, str]:
    """(interpolation, extension) of Blender's Image Texture node for a glTF sampler.

    Blender filters by itself what pygfx's mip chain filters: EEVEE samples its GPU
    textures through mipmaps (with the anisotropy of the user's preferences), and Cycles,
    which has no mipmaps, averages the texels a pixel covers through its samples and its
    pixel filter. The node's own setting is only the texel interpolation: Closest where
    the file asks for NEAREST magnification, else Linear (Blender's default). Blender has
    one extension for both axes; it follows wrapS."""
    interpolation = "Closest" if sampler.mag_filter == NEAREST else "Linear"
    extension = {CLAMP_TO_EDGE: "EXTEND", MIRRORED_REPEAT: "MIRROR"}.get(sampler.wrap_s, "REPEAT")
    return interpolation, extension


class BlenderSession(RenderSession):
    def __init__(
        self,
        scene: Scene,
        size: tuple[int, int] | None = None,
        engine: str = "CYCLES",
        samples: int = 8,
    ):
        python = blender_python()
        if python is None:
            raise RuntimeError(
                "the Blender backend needs bpy in its own environment: run `make blender` "
                "(or set REVI_BLENDER_PYTHON to a Python with bpy installed)"
            )
        super().__init__(scene, size)
        self._dir = tempfile.TemporaryDirectory(prefix="revi-blender-")
        self.folder = Path(self._dir.name)
        self._proc = subprocess.Popen(
            [str(python), str(WORKER)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        self._call(self._setup_command(engine, samples))

    def _npy(self, name: str, array: np.ndarray) -> str:
        path = self.folder / f"{name}.npy"
        np.save(path, array)
        return str(path)

    def _setup_command(self, engine: str, samples: int) -> dict:
        spec = self.scene.spec
        assets = {}
        for entry in spec.assets:
            asset = self.scene.assets[entry.id]
            place = placement_matrix(entry.placement)
            prims = []
            for k, (prim, pos, _nrm) in enumerate(asset.deform(asset.rest_weights)):
                prims.append(
                    {
                        "positions": self._npy(f"{entry.id}_{k}_rest", _placed(place, pos)),
                        "indices": self._npy(f"{entry.id}_{k}_idx", prim.indices.astype(np.int64)),
                        "uvs": self._npy(f"{entry.id}_{k}_uv", prim.uvs)
                        if prim.uvs is not None
                        else None,
                        "material": self._material(asset, prim, f"{entry.id}_{k}"),
                    }
                )
            assets[entry.id] = prims
        env = spec.environment
        sky = equirect(env, self.scene.folder)
        environment = None
        if sky is not None:  # the same map pygfx lights with, as Blender's world
            path = self.folder / "environment.png"
            PILImage.fromarray(sky).save(path)
            environment = {"image": str(path), "strength": env.ibl_intensity}
        return {
            "op": "setup",
            "environment": environment,
            "engine": engine,
            "samples": samples,
            "size": list(self.size),
            "ambient_color": list(env.ambient_color),
            "ambient_intensity": env.ambient_intensity,
            "fov_degrees": spec.camera.fov_degrees,
            "near": spec.camera.near,
            "far": spec.camera.far,
            "assets": assets,
            "lights": [
                {"id": lt.id, "kind": lt.kind, "color": list(lt.color)} for lt in spec.lights
            ],
        }

    def _material(self, asset, prim, name: str) -> dict:
        doc = asset.document
        m = doc.materials[prim.material] if prim.material is not None else None
        out = {"base_color": [0.8, 0.8, 0.8, 1.0], "roughness": 0.8, "metallic": 0.0}
        if m is None:
            return out
        out.update(
            base_color=[float(v) for v in m.base_color_factor],
            roughness=m.roughness_factor,
            metallic=m.metallic_factor,
        )
        if m.base_color_texture is not None:
            texture = doc.textures[m.base_color_texture.texture]
            path = self.folder / f"{name}_base.png"
            PILImage.open(io.BytesIO(doc.images[texture.image].data)).convert("RGBA").save(path)
            out["texture"] = str(path)
            out["interpolation"], out["extension"] = blender_sampling(texture.sampler)
        return out

    def _call(self, command: dict) -> dict:
        if self._proc.poll() is not None:
            raise RuntimeError("the Blender worker has exited")
        self._proc.stdin.write(json.dumps(command) + "\n")
        self._proc.stdin.flush()
        for line in self._proc.stdout:
            if line.startswith(REPLY):
                reply = json.loads(line[len(REPLY) :])
                if not reply.get("ok"):
                    raise RuntimeError(f"Blender worker: {reply.get('error')}")
                return reply
        raise RuntimeError("the Blender worker closed its output")

    def _draw(self, r: DrawRequest) -> Layer:
        if r.holdouts or r.depth:
            raise NotImplementedError(
                "the Blender backend draws no holdouts and reads no depth yet (use pygfx)"
            )
        frame, visible, casters, weights = r.frame, r.visible, r.casters, r.weights
        poses = {}
        for entry in self.scene.spec.assets:
            asset = self.scene.assets[entry.id]
            if entry.id not in visible | casters or asset.layout.dims == 0:
                continue
            w = weights.get(entry.id)
            w = self.scene.weights(entry.id, np.array([frame]))[0] if w is None else w
            place = placement_matrix(entry.placement)
            poses[entry.id] = [
                self._npy(f"{entry.id}_{k}_pose", _placed(place, pos))
                for k, (_p, pos, _n) in enumerate(asset.deform(w))
            ]
        out = self.folder / "frame.png"
        reply = self._call(
            {
                "op": "render",
                "visible": sorted(visible),
                "casters": sorted(casters),
                "poses": poses,
                "camera": r.view.camera.tolist(),
                "lights": {k: v.tolist() for k, v in r.view.lights.items()},
                "transparent": True,
                "out": str(out),
            }
        )
        rgba = np.asarray(PILImage.open(out).convert("RGBA")).copy()
        mask = rgba[..., 3] > 0
        rgba = over_background(rgba, r.background, (*self.scene.spec.environment.sky_color, 1.0))
        return Layer(rgba, mask, float(reply["seconds"]), np.zeros_like(mask))

    def close(self) -> None:
        if self._proc.poll() is None:
            self._proc.stdin.close()
            self._proc.wait(timeout=30)
        self._dir.cleanup()


def _placed(place: np.ndarray, positions: np.ndarray) -> np.ndarray:
    return (positions @ place[:3, :3].T + place[:3, 3]).astype(np.float32)
