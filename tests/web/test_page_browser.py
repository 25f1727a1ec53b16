"""The browser page in headless Chromium (Selenium, Debian's chromium-driver) against a
real `revi serve` process: the page comes from the server, takes its token from the URL's
fragment, streams the plain full cloud over H.264 in real time, decodes it with WebCodecs
and draws it (the last frame on its canvas is the server's render of it), and loads the
scene's assets into three.js from the server's files; and the page's own three.js render
of every frame against the server's (pygfx) render of it. Skipped, with the reason,
where Chromium or its driver is missing."""

from __future__ import annotations

import base64
import io
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from revi.experiments import realtime
from revi.stream.page import three_dir

CHROMIUM = Path("/usr/lib/chromium/chromium")
DRIVER = shutil.which("chromedriver")
REASON = (
    "Chromium is not installed (scripts/system-deps.sh installs it)"
    if not CHROMIUM.exists()
    else "chromedriver is not installed"
    if DRIVER is None
    else "three.js is not installed (make setup installs it with npm)"
    if not three_dir().is_dir()
    else None
)
pytestmark = pytest.mark.skipif(REASON is not None, reason=REASON or "")
TOKEN = "browser-test-token_7"
PACE = 4  # frames a second: the full cloud's server frame at 96x54 is 30-40 ms here


def _browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
    ):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(DRIVER), options=options)


def _picture(url: str) -> np.ndarray:
    png = base64.b64decode(url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def _canvas(driver) -> np.ndarray:
    return _picture(driver.execute_script("return document.getElementById('view').toDataURL()"))


def _session(scene: Path, tmp_path: Path, query: str) -> dict:
    """The page's #result after a session with a real `revi serve` on `scene`."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    token_file = tmp_path / "token"
    token_file.write_text(TOKEN)
    serve = ("--token-file", str(token_file), "--crf", "20")
    with realtime.serving(scene, *serve, stderr=subprocess.PIPE) as url:
        page = url.replace("ws://", "http://").removesuffix("/session") + "/"
        driver = _browser()
        try:
            driver.get(f"{page}?{query}#token={TOKEN}")
            WebDriverWait(driver, 180).until(lambda d: d.title in ("done", "error"))
            result = json.loads(driver.find_element(By.ID, "result").get_attribute("textContent"))
            result["shown"] = _canvas(driver)
            result["hud"] = driver.find_element(By.ID, "hud").text
        finally:
            driver.quit()
    return result


def _server_renders(host, frames) -> list[np.ndarray]:
    from revi import render

    renderer = render.open(host.scene)
    try:
        return [renderer.render(f).rgb for f in frames]
    finally:
        renderer.close()


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a.astype(float) - b.astype(float)) ** 2))
    return 99.0 if mse == 0 else 10 * np.log10(255**2 / mse)


def test_the_page_streams_the_full_cloud_over_h264(stream_scene, stream_host, tmp_path):
    result = _session(stream_scene, tmp_path, f"pace={PACE}")
    shown, hud = result.pop("shown"), result["hud"]
    print(f"\npage: {json.dumps({k: v for k, v in result.items() if k != 'decode_ms'})}")
    print(f"decode ms median {np.median(result['decode_ms']):.2f}; HUD: {hud!r}")
    frames = stream_host.scene.frames
    assert result["errors"] == [] and result["bye"]["frames"] == frames, result
    assert result["frames"] == frames and result["drawn"] == frames, result
    assert set(result["bytes"]) == {"model", "state", "video", "end"} and "libx264" in hud
    assert result["stalls"] == 0 and result["bye"]["dropped_frames"] == 0, result
    # three.js loaded every asset from the server's scene files, with the token: each
    # skinned one with its skin's joints, as the control layout counts them.
    assets = stream_host.scene.assets
    assert set(result["assets"]) == set(assets), result.get("assets_error")
    for name, asset in assets.items():
        joints = asset.layout.skin_joint_count
        assert result["assets"][name]["joints"][:1] == ([joints] if joints else []), name
    (full,) = _server_renders(stream_host, [frames - 1])
    assert shown.shape == full.shape and _psnr(shown, full) >= 30.0


def test_the_page_draws_each_frame_as_the_server_does(stream_scene, stream_host, tmp_path):
    """The page's three.js render of the whole scene, from each frame's state stream and
    the assets' animations, against the server's pygfx render of the same frame: two
    renderers, so not equal, but the same picture (the camera, the poses and the light
    follow the frames: a frame's render is nearer its own frame than the next ones)."""
    from revi.codec.quality import vmaf

    result = _session(stream_scene, tmp_path, f"pace={PACE}&check=full")
    assert result["errors"] == [] and "assets_error" not in result, result
    checked = result["checked"]
    frames = [c["frame"] for c in checked]
    assert frames == list(range(stream_host.scene.frames)), frames
    page = [_picture(c["page"]) for c in checked]
    server = _server_renders(stream_host, frames)
    Image.fromarray(
        np.concatenate([np.concatenate(page[::5], 1), np.concatenate(server[::5], 1)])
    ).save(tmp_path / "page_and_server.png")
    own = [_psnr(p, s) for p, s in zip(page, server, strict=True)]
    later = [_psnr(p, s) for p, s in zip(page[:-4], server[4:], strict=True)]
    score = vmaf(page, server, stream_host.scene.fps)
    print(
        f"\npage against server: PSNR {np.median(own):.1f} dB (min {min(own):.1f}; 4 frames on"
        f" {np.median(later):.1f}),"
        f" VMAF {score.mean:.1f} (min {score.min:.1f}), page render"
        f" {np.median(result['render_ms']):.1f} ms; pictures in {tmp_path}"
    )
    # Measured here: 36.7 dB median, 4 frames on 20.8; VMAF 96.9 (min 90.9).
    assert min(own) >= 28.0 and score.mean >= 90.0, (own, score.mean)
    assert np.median(own) > np.median(later) + 6.0, (own, later)
