"""The browser client's routes on `revi serve`: the page at `/`, its ES modules at
`/web/NAME.js`, three.js at `/three/...` (from npm, in the environment's `node/` folder,
where the Makefile installs it), and the scene's own files at `/scene/NAME`.

The page and its modules are code, the same for everyone: served to anyone. The scene's
files are served only to a holder of the session token (a fetch's `Authorization:
Bearer`), and only the files the scene names: scene.json, each asset's file and, for a
`.gltf`, the buffers and images it names, and `stage.json` (`stage_of`: what the page
needs beside them to draw the scene as the server's renderer does). A name is looked up
in that list as given and never resolved as a path, so no request reaches a file outside
it; each file is read by the scene's one file rule (`revi.scene.files.read_file`: inside
the scene's root, a regular file, bounded).
"""

from __future__ import annotations

import base64
import json
import posixpath
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from aiohttp import web

from revi.render.environment import cube_faces
from revi.scene.errors import FileRuleError
from revi.scene.files import read_file, scene_root
from revi.scene.proxy import BOX_TRIANGLES, shadow_extent, shadow_proxy
from revi.scene.scene import SCENE_FILE, Scene

PAGE_DIR = Path(__file__).parents[1] / "web"
STAGE_FILE = "stage.json"
MAX_SCENE_FILE = 256 << 20  # bytes: an asset's file, its buffers or images
CONTENT_TYPES = {
    ".html": "text/html",
    ".js": "text/javascript",
    ".json": "application/json",
    ".glb": "model/gltf-binary",
    ".gltf": "model/gltf+json",
    ".bin": "application/octet-stream",
    ".png": "image/png",
    ".jpg": "image/jpeg",
    ".jpeg": "image/jpeg",
}


def three_dir() -> Path:
    """Where three.js is installed: the environment's npm folder (`make setup`)."""
    return Path(sys.prefix) / "node" / "node_modules" / "three"


def scene_files(scene: Scene, folder: Path) -> dict[str, Path]:
    """The files a page may fetch, by the name it fetches them under (relative to the
    scene folder, as scene.json and the glTF files name them)."""
    root = scene_root(folder)
    files = {SCENE_FILE: folder / SCENE_FILE}
    for entry in scene.spec.assets:
        files[entry.source] = folder / entry.source
        if entry.source.endswith(".gltf"):
            files |= _gltf_files(folder, entry.source, root)
    return files


def _gltf_files(folder: Path, source: str, root: Path) -> dict[str, Path]:
    """A .gltf's external buffers and images (data: URIs are inside it)."""
    gltf = json.loads(read_file(folder / source, root, MAX_SCENE_FILE))
    uris = [x.get("uri") for key in ("buffers", "images") for x in gltf.get(key, [])]
    base = posixpath.dirname(source)
    return {
        posixpath.normpath(posixpath.join(base, uri)): folder / base / uri
        for uri in uris
        if isinstance(uri, str) and not uri.startswith("data:")
    }


def stage_of(scene: Scene) -> dict:
    """What the page needs beside scene.json and the glTF files to draw the scene as the
    server's renderer does: each asset's control layout by glTF node index (the nodes
    its weights pose, 7 numbers each, then the meshes its morph weights drive), its
    shadow proxy (a box per joint, 8 corners in the joint's bind space: both sides cast a
    character's shadow from it), the sun's shadow extent, and the environment map's cube
    faces as the server lights with them (`revi.render.environment.cube_faces`: one
    implementation of the sky and of a user's map, where a port could drift), or
    null without one."""
    assets = {}
    for entry in scene.spec.assets:
        asset = scene.assets[entry.id]
        proxy = shadow_proxy(asset)
        boxes = None
        if proxy is not None:
            corners = np.round(proxy.corners[..., :3], 6).tolist()
            boxes = {"joints": proxy.joints.tolist(), "corners": corners}
        assets[entry.id] = {
            "nodes": list(asset.layout.node_ids),
            "morph_nodes": list(asset.layout.morph_nodes),
            "proxy": boxes,
        }
    return {
        "shadow_extent": shadow_extent(scene),
        "box_triangles": BOX_TRIANGLES.tolist(),
        "assets": assets,
        "environment": _environment(scene),
    }


def _environment(scene: Scene) -> dict | None:
    """The cube faces (+X, -X, +Y, -Y, +Z, -Z; rows from the top; RGBA sRGB bytes,
    base64) and their size, or None without an environment map."""
    faces = cube_faces(scene.spec.environment, scene.folder)
    if faces is None:
        return None
    return {"size": int(faces.shape[1]), "faces": base64.b64encode(faces.tobytes()).decode()}


class Page:
    def __init__(self, folder: Path, authorised: Callable, refuse: Callable):
        """`authorised(request)`: whether it carries the token; `refuse(request, why)`:
        the server's answer to one that does not (HTTP 401, slower each time)."""
        self.folder, self.root = folder, scene_root(folder)
        scene = Scene.load(folder)
        self.files = scene_files(scene, folder)
        self.stage = json.dumps(stage_of(scene)).encode()
        self.authorised, self.refuse = authorised, refuse
        self.modules = {p.name for p in PAGE_DIR.glob("*.js")}

    def add_routes(self, app: web.Application) -> None:
        app.router.add_get("/", self.index)
        app.router.add_get("/web/{name}", self.module)
        app.router.add_get("/scene/{name:.+}", self.scene_file)
        if three_dir().is_dir():
            app.router.add_static("/three/", three_dir(), follow_symlinks=False)

    async def index(self, request: web.Request) -> web.Response:
        return _file(PAGE_DIR / "index.html")

    async def module(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in self.modules:
            raise web.HTTPNotFound()
        return _file(PAGE_DIR / name)

    async def scene_file(self, request: web.Request) -> web.Response:
        if not self.authorised(request):
            return await self.refuse(request, "missing or wrong session token")
        if request.match_info["name"] == STAGE_FILE:
            return web.Response(body=self.stage, content_type="application/json")
        path = self.files.get(request.match_info["name"])
        if path is None:
            raise web.HTTPNotFound(text="not one of the scene's files\n")
        try:
            body = read_file(path, self.root, MAX_SCENE_FILE)
        except FileRuleError as err:
            raise web.HTTPNotFound(text=f"{err}\n") from None
        return web.Response(body=body, content_type=_content_type(path))


def _file(path: Path) -> web.Response:
    return web.Response(body=path.read_bytes(), content_type=_content_type(path))


def _content_type(path: Path) -> str:
    return CONTENT_TYPES.get(path.suffix.lower(), "application/octet-stream")
