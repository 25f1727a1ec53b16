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
    """What the page shows: the stage's canvas (three.js), or the video's without it."""
    script = """const stage = document.getElementById('stage');
        const shown = stage.style.display === 'block' ? stage : document.getElementById('view');
        return shown.toDataURL();"""
    return _picture(driver.execute_script(script))


def _session(scene: Path, tmp_path: Path, query: str, *serve_args: str, during=None) -> dict:
    """The page's #result after a session with a real `revi serve` on `scene`;
    `during(driver)`: what a person does while it plays."""
    return _sessions(scene, tmp_path, [query], *serve_args, during=during)[0]


def _sessions(scene: Path, tmp_path: Path, queries, *serve_args: str, during=None) -> list:
    """One page session per query, one after another on one `revi serve` and one browser
    (what a second session costs the server is its own, the scene's set-up done once)."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    token_file = tmp_path / "token"
    token_file.write_text(TOKEN)
    serve = ("--token-file", str(token_file), *(serve_args or ("--crf", "20")))
    results = []
    with realtime.serving(scene, *serve, stderr=subprocess.PIPE) as url:
        page = url.replace("ws://", "http://").removesuffix("/session") + "/"
        driver = _browser()
        try:
            for query in queries:
                driver.get(f"{page}?{query}#token={TOKEN}")
                if during is not None:
                    during(driver)
                WebDriverWait(driver, 180).until(lambda d: d.title in ("done", "error"))
                found = driver.find_element(By.ID, "result").get_attribute("textContent")
                result = json.loads(found)
                result["picture"] = _canvas(driver)
                result["hud"] = driver.find_element(By.ID, "hud").text
                results.append(result)
        finally:
            driver.quit()
    return results


def _server_renders(host, frames) -> list[np.ndarray]:
    from revi import render

    renderer = render.open(host.scene)
    try:
        return [renderer.render(f).rgb for f in frames]
    finally:
        renderer.close()


SERIES = ("decode_ms", "shown")  # a page result's per-frame lists: not printed


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a.astype(float) - b.astype(float)) ** 2))
    return 99.0 if mse == 0 else 10 * np.log10(255**2 / mse)


@pytest.fixture(scope="module")
def sky_scene(tmp_path_factory) -> Path:
    """The streaming test scene lit by the generated sky (image-based lighting, as an
    imported scene is by default) in place of the ambient term."""
    from tests.conftest import write_stream_scene

    folder = write_stream_scene(tmp_path_factory.mktemp("sky") / "scene")
    spec = json.loads((folder / "scene.json").read_text())
    spec["environment"] = {**spec.get("environment", {}), "ibl": "sky"}
    (folder / "scene.json").write_text(json.dumps(spec, indent=2))
    return folder


def test_the_page_streams_the_full_cloud_and_draws_each_frame_as_the_server_does(
    sky_scene, tmp_path
):
    """The full cloud over H.264 into the page, every asset loaded by three.js; and the
    page's three.js render of the whole scene, from each frame's state stream and the
    assets' animations, against the server's pygfx render of the same frame: two
    renderers, so not equal, but the same picture (the camera, the poses and the light
    follow the frames: a frame's render is nearer its own frame than the next ones),
    lit by the same environment map. One session for both (a browser session is 10 s of
    the serial tests): its check draws cost stalls, so "no stall" is the split's tests'
    to assert."""
    from revi.codec.quality import vmaf
    from revi.compaction.codebook import default_cache, load_host

    stream_scene, stream_host = sky_scene, load_host(sky_scene, default_cache())

    result = _session(stream_scene, tmp_path, f"pace={PACE}&full=1&check=full")
    shown, hud = result.pop("picture"), result["hud"]
    print(f"\npage: {json.dumps({k: v for k, v in result.items() if k not in SERIES})}")
    print(f"decode ms median {np.median(result['decode_ms']):.2f}; HUD: {hud!r}")
    count = stream_host.scene.frames
    assert result["errors"] == [] and result["bye"]["frames"] == count, result
    assert result["frames"] == count and result["drawn"] == count, result
    assert set(result["bytes"]) == {"state", "video", "end"} and "libx264" in hud
    # three.js loaded every asset from the server's scene files, with the token: each
    # skinned one with its skin's joints, as the control layout counts them.
    assets = stream_host.scene.assets
    assert set(result["assets"]) == set(assets), result.get("assets_error")
    for name, asset in assets.items():
        joints = asset.layout.skin_joint_count
        assert result["assets"][name]["joints"][:1] == ([joints] if joints else []), name
    (full,) = _server_renders(stream_host, [count - 1])
    assert shown.shape == full.shape and _psnr(shown, full) >= 30.0
    checked = result["shown"]
    frames = [c["frame"] for c in checked]
    assert frames == list(range(stream_host.scene.frames)), frames
    page = [_picture(c["full"]) for c in checked]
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
        f" {result['full_ms']:.1f} ms; pictures in {tmp_path}"
    )
    # Measured: 37.3 dB median (min 35.3), 4 frames on 20.9; VMAF 96.9 (min 90.3). With
    # three.js's own prefiltered map (PMREM) in place of pygfx's lookups: 34.6 dB and VMAF
    # 85.3, the walls about 5 levels bluer; lit by the ambient term: 36.7 dB, VMAF 96.9.
    assert min(own) >= 28.0 and score.mean >= 90.0, (own, score.mean)
    assert np.median(own) > np.median(later) + 6.0, (own, later)


SPLIT_SERVE = ("--crf", "20", "--live-pricing")  # a fixed CRF: the same video each run


def _split_scene(folder: Path, seconds: float) -> Path:
    """The streaming test scene for `seconds` at 160x90 (intervals of 15 frames): at 96x54
    the page's draws are its fixed costs alone (2-3 ms, the shadow map's most of it), so
    its sets' times would not tell them apart."""
    from revi.scene.scenarios import write_scene
    from tests.conftest import STREAM_CLIP

    update = {"seconds": seconds, "interval": 15, "width": 160, "height": 90}
    write_scene(STREAM_CLIP.model_copy(update=update), folder / "scene", glb=False)
    return folder / "scene"


@pytest.fixture(scope="module")
def split_scene(tmp_path_factory):
    """3 s (90 frames): the issue's stream, and half of it before the drag."""
    return _split_scene(tmp_path_factory.mktemp("split"), 3.0)


def _full_cloud_bytes(scene: Path, crf: int, frames: int) -> int:
    """The plain full cloud of the scene's first `frames` in H.264 at the session's CRF:
    the server's render of each through the session's encoder."""
    from revi.codec.video import LowLatencyEncoder, Recipe
    from revi.compaction.codebook import default_cache, load_host

    host = load_host(scene, default_cache())
    spec = host.scene.spec
    encoder = LowLatencyEncoder(
        spec.width, spec.height, spec.fps, Recipe("libx264", gop=spec.interval, crf=crf)
    )
    return sum(encoder.encode(f).size for f in _server_renders(host, range(frames)))


def _assets_taken(result: dict) -> float:
    """The page's client set's size, on average over its intervals."""
    return float(np.mean([len(i["client"]) for i in result["intervals"]]))


# The frame the drag starts at: a third of the way. The page falls behind the stream
# when the host is busy (the browser, the server and its pricer on two cores): at 4 fps
# the gaps between the frames it takes grew to 2-6 s (`stall_gaps`), the HUD, which the
# wait reads, showed frame 90 of 90 when the wait for frame 45 ended (then for 30, and
# 10) in 7 of 15 runs of one session, old code too, and the drag came after the stream's
# end. At SPLIT_PACE it keeps up.
DRAG_AT = 30
# The split run's rate: its page draws each frame twice (the composite and the full
# render it is checked against) and reads both back. At PACE, on a busy host, its main
# thread fell behind for the whole stream (6-21 stalls of over two periods), and
# WebDriver, which needs that thread, could neither read the HUD nor drag until the end.
SPLIT_PACE = 2


def _drag(driver) -> None:
    """A person's drag on the view, half way into the stream: to the right and a little
    down, in steps, as a mouse moves."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    def playing(d) -> bool:
        text = d.find_element(By.ID, "hud").text
        return "frames " in text and int(text.split("frames ")[1].split(" ")[0]) >= DRAG_AT

    WebDriverWait(driver, 120, poll_frequency=0.1).until(playing)
    view = driver.find_element(By.ID, "stage")
    actions = ActionChains(driver).move_to_element(view).click_and_hold()
    for _ in range(8):
        actions.move_by_offset(15, 3).pause(0.05)
    actions.release().perform()


@pytest.fixture(scope="module")
def split_run(split_scene, tmp_path_factory) -> dict:
    """One split session, client-background at Θ = 0.5 over H.264, every frame beside
    the page's full render of it (?check=full), dragged half way in; the frames'
    pictures, and which frames came from the page's camera."""
    from revi.compaction.codebook import default_cache, load_host

    folder = tmp_path_factory.mktemp("split_run")
    query = f"pace={SPLIT_PACE}&theta=0.5&check=full"
    result = _session(split_scene, folder, query, *SPLIT_SERVE, during=_drag)
    shown = result["shown"]
    clip = load_host(split_scene, default_cache()).state.camera[:, :3, 3]
    off = [float(np.linalg.norm(np.array(s["camera"]) - clip[s["frame"]])) for s in shown]
    composite = [_picture(s["composite"]) for s in shown]
    full = [_picture(s["full"]) for s in shown]
    Image.fromarray(
        np.concatenate([np.concatenate(composite[::15], 1), np.concatenate(full[::15], 1)])
    ).save(folder / "composite_and_full.png")
    return {"result": result, "off": off, "composite": composite, "full": full, "dir": folder}


def test_the_page_streams_a_split_and_composes_it_by_the_map(split_run, split_scene):
    """The page decides each interval's split, draws its set with three.js from the poses
    it decodes, and composes it with the server's video by the map: its composite against
    its own full render of the same frames (three.js drawing everything), and its kbps
    against the full cloud's over the frames before the drag."""
    from revi.codec.quality import vmaf
    from revi.compaction.codebook import default_cache, load_host

    result, off = split_run["result"], split_run["off"]
    assert result["errors"] == [] and "assets_error" not in result, result["errors"]
    shown, frames = result["shown"], result["welcome"]["frames"]
    assert [s["frame"] for s in shown] == list(range(frames)) and result["bye"]["frames"] == frames
    assert max(off) > 0.01, (result.get("pointer"), result["hud"])  # the drag moved it
    before = next(f for f, d in enumerate(off) if d > 0.01)  # the clip's camera until then
    # Scored, as the saving is counted, over the frames before the drag (the dragged
    # ones are the next test's): with the drag early, a third of the frames or more came
    # from the page's camera, at 86-88 each.
    fps = result["welcome"]["fps"]
    score = vmaf(split_run["composite"][:before], split_run["full"][:before], fps)
    streamed = sum(s["bytes"] for s in shown[:before])
    saving = 1 - streamed / _full_cloud_bytes(split_scene, 20, before)
    splits = [i["client"] for i in result["intervals"]]
    # Reported, not asserted: the composite against the server's own (pygfx) full render
    # of the same frames, where two renderers differ.
    host = load_host(split_scene, default_cache())
    server = vmaf(split_run["composite"][:before], _server_renders(host, range(before)), fps)
    print(
        f"\npage split: VMAF {score.mean:.1f} (min {score.min:.1f}) against its full render"
        f" and {server.mean:.1f} (min {server.min:.1f}) against the server's"
        f" over frames 0-{before - 1},"
        f" saving {saving:.1%} over them, client sets {splits}, client ms"
        f" median {np.median(result['client_ms']):.1f} (full {result['full_ms']:.1f}),"
        f" stalls {result['stalls']} (with the check's draws); HUD {result['hud']!r};"
        f" in {split_run['dir']}"
    )
    assert any(splits), splits  # the page drew a set of its own
    # At SPLIT_PACE: VMAF 96.8-97.2 (min 95.2-95.3), saving 62-64%, where the page took
    # the stage and a character; 95.7-96.2 (min 93.1-94.3), saving 52-57%, where it took
    # the stage alone (at 4 fps, behind the stream: 92.6-96.4).
    assert score.mean >= 95.0 and saving > 0.30, (score.mean, saving)


def test_dragging_moves_the_camera_the_frames_are_made_from(split_run):
    """The page sends its camera as the drag goes; the server draws from it and stamps
    each frame with it, and the page draws its set from each frame's stamped camera: the
    composite still matches the page's full render from that camera."""
    from revi.codec.quality import vmaf

    result, off = split_run["result"], split_run["off"]
    assert result.get("camera_messages", 0) >= 1, (result.get("pointer"), result["hud"])
    moved = [f for f, d in enumerate(off) if d > 0.3]
    assert moved and off[0] < 0.01, off  # the clip's camera until the drag, then the page's
    composite = [split_run["composite"][f] for f in moved]
    score = vmaf(composite, [split_run["full"][f] for f in moved], result["welcome"]["fps"])
    last = moved[-1]
    Image.fromarray(np.concatenate([composite[-1], split_run["full"][last]], 1)).save(
        split_run["dir"] / "dragged.png"
    )
    print(
        f"\ndragged: {len(moved)} frames from the page's camera (up to {max(off):.2f} m off"
        f" the clip's), {result['camera_messages']} camera messages; VMAF {score.mean:.1f}"
        f" (min {score.min:.1f}) on them against the page's full render"
    )
    # At SPLIT_PACE: 95.9-96.6 (min 92.9-94.1) where the page took the stage and a
    # character (6 runs on two machines, 3 more at CRF 18), 94.9-95.0 (min 92.4-92.6)
    # where it took the stage alone for the rest of the clip (3 runs, 1 more at CRF 18;
    # more often since the live prices hold: 2 of the last 3): its three characters
    # then come from the server's renderer (pygfx), scored against three.js's, and the
    # dragged view at 160x90 is all floor and characters. At 4 fps, the page behind the
    # stream: 87.6-94.0. Layers out of line score about 50.
    assert score.mean >= 94.0, score.mean


def test_the_page_takes_more_assets_for_a_higher_target(tmp_path):
    """The page's client time tracks Θ: at 0.2 it takes fewer assets than at 0.8, and
    the stream plays without a stall over two frame periods (no check draws here). Over
    1.5 s (3 intervals): the targets part at the first decision."""
    scene = _split_scene(tmp_path, 1.5)
    queries = [f"pace={PACE}&theta={theta}" for theta in (0.2, 0.8)]
    low, high = _sessions(scene, tmp_path, queries, *SPLIT_SERVE)
    for result in (low, high):
        assert result["errors"] == [] and result["drawn"] == result["welcome"]["frames"]
    times = {t: [i["measured_c"] for i in r["intervals"]] for t, r in ((0.2, low), (0.8, high))}
    print(
        f"\nassets taken: {_assets_taken(low):.2f} at 0.2, {_assets_taken(high):.2f} at 0.8;"
        f" client time by interval {times}; stalls {low['stalls']}, {high['stalls']}"
    )
    assert _assets_taken(low) < _assets_taken(high)
    assert low["stalls"] == 0 and high["stalls"] == 0, (low["stall_gaps"], high["stall_gaps"])
