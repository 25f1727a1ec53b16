"""The Blender side of the Blender backend: run by Blender's Python, in its own process.

It imports only the standard library, NumPy and `bpy` (never the `revi` package: bpy pins
numpy<2, so it lives in its own virtual environment). It reads one JSON command per line
on stdin and answers one JSON line on stdout; arrays travel as `.npy` files in a folder
the client owns. Geometry arrives already posed (the scene layer poses it), in glTF's
Y-up frame, and is turned into Blender's Z-up frame here.
"""

from __future__ import annotations

import json
import sys
import time

import bpy
import numpy as np
from mathutils import Matrix, Vector

REPLY = "REVI> "
Y_UP_TO_Z_UP = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)


def _z_up(points: np.ndarray) -> np.ndarray:
    return points @ Y_UP_TO_Z_UP[:3, :3].T


class Worker:
    def __init__(self) -> None:
        self.objects: dict[str, list] = {}
        self.lights: dict[str, object] = {}

    def setup(self, cmd: dict) -> dict:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = bpy.context.scene
        scene.render.engine = cmd["engine"]
        if cmd["engine"] == "CYCLES":
            scene.cycles.samples = cmd["samples"]
            scene.cycles.device = "CPU"
        else:
            scene.eevee.taa_render_samples = cmd["samples"]
        scene.render.resolution_x, scene.render.resolution_y = cmd["size"]
        scene.render.resolution_percentage = 100
        scene.render.image_settings.file_format = "PNG"
        scene.render.image_settings.color_mode = "RGBA"
        scene.view_settings.view_transform = "Standard"  # plain sRGB, like pygfx
        world = bpy.data.worlds.new("world")
        scene.world = world
        world.use_nodes = True
        bg = world.node_tree.nodes["Background"]
        bg.inputs[0].default_value = (*cmd["ambient_color"], 1.0)
        bg.inputs[1].default_value = cmd["ambient_intensity"]
        if cmd.get("environment"):  # image-based lighting: the map replaces the ambient
            tex = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
            tex.image = bpy.data.images.load(cmd["environment"]["image"])
            world.node_tree.links.new(tex.outputs["Color"], bg.inputs[0])
            bg.inputs[1].default_value = cmd["environment"]["strength"]
        cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
        cam.data.sensor_fit = "VERTICAL"  # the fov spans the image height, as in glTF
        half = np.tan(np.radians(cmd["fov_degrees"]) / 2)
        cam.data.lens = cam.data.sensor_height / (2 * half)
        cam.data.clip_start, cam.data.clip_end = cmd["near"], cmd["far"]
        scene.collection.objects.link(cam)
        scene.camera = cam
        for light in cmd["lights"]:
            kind = "SUN" if light["kind"] == "directional" else "POINT"
            data = bpy.data.lights.new(light["id"], kind)
            data.color = light["color"]
            obj = bpy.data.objects.new(light["id"], data)
            scene.collection.objects.link(obj)
            self.lights[light["id"]] = obj
        for asset_id, prims in cmd["assets"].items():
            self.objects[asset_id] = [self._mesh(asset_id, k, p) for k, p in enumerate(prims)]
        return {"ok": True}

    def _mesh(self, asset_id: str, k: int, prim: dict):
        positions = _z_up(np.load(prim["positions"]))
        tris = np.load(prim["indices"]).reshape(-1, 3)
        mesh = bpy.data.meshes.new(f"{asset_id}_{k}")
        mesh.from_pydata(positions.tolist(), [], tris.tolist())
        if prim.get("uvs"):
            uvs = np.load(prim["uvs"])
            layer = mesh.uv_layers.new(name="uv")
            # glTF's v runs down the image, Blender's up.
            corner_uv = uvs[tris.reshape(-1)] * [1, -1] + [0, 1]
            layer.data.foreach_set("uv", corner_uv.astype(np.float32).reshape(-1))
        mesh.materials.append(self._material(f"{asset_id}_{k}", prim["material"]))
        mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
        obj = bpy.data.objects.new(mesh.name, mesh)
        bpy.context.scene.collection.objects.link(obj)
        return obj

    def _material(self, name: str, spec: dict):
        mat = bpy.data.materials.new(name)
        mat.use_nodes = True
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        bsdf.inputs["Base Color"].default_value = spec["base_color"]
        bsdf.inputs["Roughness"].default_value = spec["roughness"]
        bsdf.inputs["Metallic"].default_value = spec["metallic"]
        if spec.get("texture"):
            tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
            tex.image = bpy.data.images.load(spec["texture"])
            tex.interpolation, tex.extension = spec["interpolation"], spec["extension"]
            mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
        return mat

    def render(self, cmd: dict) -> dict:
        scene = bpy.context.scene
        for asset_id, objs in self.objects.items():
            drawn, casts = asset_id in cmd["visible"], asset_id in cmd["casters"]
            posed = cmd["poses"].get(asset_id)
            for k, obj in enumerate(objs):
                obj.hide_render = not (drawn or casts)
                obj.visible_camera = drawn  # a shadow caster the camera does not see
                obj.visible_shadow = casts
                if posed:
                    co = _z_up(np.load(posed[k])).astype(np.float32).reshape(-1)
                    obj.data.vertices.foreach_set("co", co)
                    obj.data.update()
        scene.camera.matrix_world = Matrix((Y_UP_TO_Z_UP @ np.asarray(cmd["camera"])).tolist())
        for light_id, (x, y, z, intensity) in cmd["lights"].items():
            obj = self.lights[light_id]
            pos = Vector(_z_up(np.array([[x, y, z]]))[0].tolist())
            obj.location = pos
            if obj.data.type == "SUN":
                obj.rotation_euler = (-pos).to_track_quat("-Z", "Y").to_euler()
                obj.data.energy = intensity
            else:
                obj.data.energy = 100.0 * intensity  # watts, for a lamp a few metres off
        scene.render.film_transparent = cmd["transparent"]
        scene.render.filepath = cmd["out"]
        start = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        return {"ok": True, "seconds": time.perf_counter() - start}


def main() -> None:
    worker = Worker()
    for line in sys.stdin:
        cmd = json.loads(line)
        try:
            reply = getattr(worker, cmd.pop("op"))(cmd)
        except Exception as exc:  # report, keep serving: the client raises it
            reply = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
        # Blender writes its own progress to the same stdout: mark our lines.
        sys.__stdout__.write(REPLY + json.dumps(reply) + "\n")
        sys.__stdout__.flush()


if __name__ == "__main__":
    main()
