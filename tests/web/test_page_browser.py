"""The browser page in headless Chromium (Selenium, Debian's chromium-driver) against a
real `revi serve` process: the page comes from the server, takes its token from the URL's
fragment, streams the plain full cloud over H.264 in real time, decodes it with WebCodecs
and draws it (the last frame on its canvas is the server's render of it), and loads the
scene's assets into three.js from the server's files. Skipped, with the
reason, where Chromium or its driver is missing."""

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


def _canvas(driver) -> np.ndarray:
    url = driver.execute_script("return document.getElementById('view').toDataURL('image/png')")
    png = base64.b64decode(url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a.astype(float) - b.astype(float)) ** 2))
    return 99.0 if mse == 0 else 10 * np.log10(255**2 / mse)


def test_the_page_streams_the_full_cloud_over_h264(stream_scene, stream_host, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    token_file = tmp_path / "token"
    token_file.write_text(TOKEN)
    serve = ("--token-file", str(token_file), "--crf", "20")
    with realtime.serving(stream_scene, *serve, stderr=subprocess.PIPE) as url:
        page = url.replace("ws://", "http://").removesuffix("/session") + "/"
        driver = _browser()
        try:
            driver.get(f"{page}?pace={PACE}#token={TOKEN}")
            WebDriverWait(driver, 180).until(lambda d: d.title in ("done", "error"))
            result = json.loads(driver.find_element(By.ID, "result").get_attribute("textContent"))
            shown = _canvas(driver)
            hud = driver.find_element(By.ID, "hud").text
        finally:
            driver.quit()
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
    from revi import render

    renderer = render.open(stream_host.scene)
    try:
        full = renderer.render(frames - 1).rgb
    finally:
        renderer.close()
    assert shown.shape == full.shape and _psnr(shown, full) >= 30.0
