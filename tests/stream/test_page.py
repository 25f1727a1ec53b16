"""`revi serve`'s browser routes (revi.stream.page), on a real server in this process:
the page and its modules to anyone, the scene's own files to a token holder only, never a
file the scene does not name, and the browser's token as a WebSocket subprotocol."""

import asyncio
import contextlib
import json
import shutil

import aiohttp
import numpy as np
from aiohttp import web

from revi.scene.proxy import shadow_extent, shadow_proxy
from revi.scene.scene import Scene
from revi.stream.page import stage_of
from revi.stream.server import Server, ServerConfig
from revi.stream.session import StreamOptions

TOKEN = "page-test-token_1"


@contextlib.asynccontextmanager
async def _serving(scene_dir):
    server = Server(ServerConfig(scene_dir, token=TOKEN, options=StreamOptions(crf=30)))
    runner = server.runner()
    await runner.setup()
    site = web.TCPSite(runner, "127.0.0.1", 0)
    await site.start()
    try:
        yield f"http://127.0.0.1:{runner.addresses[0][1]}"
    finally:
        await runner.cleanup()
        server.worker.close()


async def _get(http, url: str, token: str | None = None) -> tuple[int, bytes, str]:
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    async with http.get(url, headers=headers) as response:
        return response.status, await response.read(), response.content_type


async def _routes(scene_dir, asset: str) -> dict:
    async with _serving(scene_dir) as base, aiohttp.ClientSession() as http:
        got = {
            name: await _get(http, base + path, token)
            for name, path, token in [
                ("page", "/", None),
                ("module", "/web/app.js", None),
                ("no module", "/web/secret.js", None),
                ("json untokened", "/scene/scene.json", None),
                ("json wrong token", "/scene/scene.json", "wrong"),
                ("json", "/scene/scene.json", TOKEN),
                ("stage untokened", "/scene/stage.json", None),
                ("stage", "/scene/stage.json", TOKEN),
                ("asset", f"/scene/{asset}", TOKEN),
                ("unlisted", "/scene/unlisted.glb", TOKEN),
                ("outside", "/scene/%2E%2E/%2E%2E/etc/passwd", TOKEN),
                ("outside plain", "/scene/../../etc/passwd", TOKEN),
            ]
        }
        for name, protocols in [("ws", ["revi", f"revi.token.{TOKEN}"]), ("ws wrong", ["revi"])]:
            try:
                ws = await http.ws_connect(base + "/session", protocols=protocols)
                got[name] = ws.protocol
                await ws.close()
            except aiohttp.WSServerHandshakeError as err:
                got[name] = err.status
    return got


def test_the_page_is_public_and_the_scene_only_to_a_token_holder(stream_scene, tmp_path):
    scene = tmp_path / "scene"
    shutil.copytree(stream_scene, scene)
    (scene / "unlisted.glb").write_bytes(b"not the scene's")  # in the folder, not named
    asset = Scene.load(scene).spec.assets[0].source
    got = asyncio.run(_routes(scene, asset))
    assert got["page"][0] == 200 and b"/web/app.js" in got["page"][1]
    assert got["module"][0] == 200 and got["module"][2] == "text/javascript"
    assert got["no module"][0] == 404
    assert got["json untokened"][0] == 401 and got["json wrong token"][0] == 401
    assert got["json"][0] == 200 and got["json"][1] == (scene / "scene.json").read_bytes()
    assert got["asset"][0] == 200 and got["asset"][1] == (scene / asset).read_bytes()
    for name in ("unlisted", "outside", "outside plain"):
        assert got[name][0] == 404 and b"root:" not in got[name][1], name
    assert got["ws"] == "revi"  # the token as a subprotocol, and `revi` chosen
    assert got["ws wrong"] == 401
    assert got["stage untokened"][0] == 401


def test_the_stage_gives_each_asset_its_layout_and_shadow_proxy(stream_scene):
    """stage.json: what the page draws by beside the glTF files, as the server's renderer
    has it: the nodes the weights pose and the boxes each character casts its shadow by
    (in its joints' bind spaces), and the sun's shadow extent."""
    scene = Scene.load(stream_scene)
    stage = json.loads(json.dumps(stage_of(scene)))
    assert stage["shadow_extent"] == shadow_extent(scene) and len(stage["box_triangles"]) == 12
    for entry in scene.spec.assets:
        asset, got = scene.assets[entry.id], stage["assets"][entry.id]
        assert got["nodes"] == list(asset.layout.node_ids)
        assert got["morph_nodes"] == list(asset.layout.morph_nodes)
        proxy = shadow_proxy(asset)
        if proxy is None:
            assert got["proxy"] is None, entry.id
            continue
        assert got["proxy"]["joints"] == proxy.joints.tolist()
        assert np.allclose(got["proxy"]["corners"], proxy.corners[..., :3], atol=1e-6)
    assert any(stage["assets"][a.id]["proxy"] for a in scene.spec.assets)


def test_the_stage_carries_the_environment_map_the_server_lights_with(stream_scene, tmp_path):
    """With image-based lighting the page gets the server's own cube faces (so the sky,
    or a user's map, is made once); without it, none."""
    import base64

    from revi.render.environment import cube_faces

    assert stage_of(Scene.load(stream_scene))["environment"] is None
    folder = tmp_path / "sky"
    shutil.copytree(stream_scene, folder)
    spec = json.loads((folder / "scene.json").read_text())
    spec["environment"] = {**spec.get("environment", {}), "ibl": "sky"}
    (folder / "scene.json").write_text(json.dumps(spec))
    scene = Scene.load(folder)
    got = json.loads(json.dumps(stage_of(scene)))["environment"]
    faces = cube_faces(scene.spec.environment, scene.folder)
    assert got["size"] == faces.shape[1]
    assert base64.b64decode(got["faces"]) == faces.tobytes()
