"""`make demo`: the main job on the embedded default scene.

Until the streaming pipeline lands, it generates a small third-person scene, renders a
preview strip with the real renderer, draws the computed screen boxes over one frame (so the
state computation can be checked by eye), and writes a scene report.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from revi.scene.inspect import scene_report
from revi.scene.scenarios import ClipSpec, make_scene
from revi.scene.state import SceneState, compute_state

# The embedded default: a small third-person clip in the kit's room.
DEMO_CLIP = ClipSpec(
    name="demo",
    scenario="tpv",
    background="room",
    camera="orbit",
    characters=4,
    seconds=2.0,
    fps=60,
    seed=7,
)


def _boxes_overlay(rgba: np.ndarray, state: SceneState, row: int) -> Image.Image:
    img = Image.fromarray(rgba).convert("RGB")
    draw = ImageDraw.Draw(img)
    for track in state.assets.values():
        if track.kind == "background" or not track.in_view[row]:
            continue
        x0, y0, x1, y1 = (float(v) for v in track.screen_box[row])
        draw.rectangle([x0, y0, x1, y1], outline=(255, 220, 0), width=2)
        draw.text((x0 + 3, y0 + 2), f"{track.id} {track.distance[row]:.1f} m", fill=(255, 255, 0))
    return img


def _checkerboard(layer_rgba: np.ndarray) -> np.ndarray:
    """A transparent layer shown over a grey checkerboard, as image editors do."""
    h, w = layer_rgba.shape[:2]
    y, x = np.mgrid[0:h, 0:w]
    board = np.where(((x // 8 + y // 8) % 2)[..., None] == 0, 200, 140).astype(np.uint8)
    alpha = layer_rgba[..., 3:4] > 0
    return np.where(alpha, layer_rgba[..., :3], np.repeat(board, 3, axis=2))


def _composites(session, scene, state, frame: int, path: Path) -> dict:
    """Both compositing modes at `frame`, two nearest characters split off; one row each:
    server layer | client layer | composite | reference. Returns their PSNR (dB)."""
    from revi.codec.quality import psnr
    from revi.render.compose import MODES, compose, split_by_distance

    row = int(np.flatnonzero(state.frames == frame)[0])
    order = state.by_distance(row)
    background = [a.id for a in scene.spec.assets if a.kind == "background"]
    reference = session.render(frame).rgb
    rows, scores = [], {}
    for mode in MODES:
        comp = compose(session, frame, split_by_distance(order, background, 2, mode))
        rows.append(
            np.concatenate(
                [
                    _checkerboard(comp.server.rgba),
                    _checkerboard(comp.client.rgba),
                    comp.frame,
                    reference,
                ],
                axis=1,
            )
        )
        scores[mode] = round(psnr([comp.frame], [reference]).mean, 2)
    Image.fromarray(np.concatenate(rows, axis=0)).save(path)
    return {"frame": frame, "client_or_server_nearest": 2, "psnr_db": scores}


def run_demo(out: Path, size: tuple[int, int] = (640, 360)) -> dict:
    from revi import render

    out.mkdir(parents=True, exist_ok=True)
    scene = make_scene(DEMO_CLIP.model_copy(update={"width": size[0], "height": size[1]}))
    scene.save(out / "scene")
    scene.export_glb(out / "scene.glb")
    t0 = time.perf_counter()
    state = compute_state(scene)
    state_seconds = time.perf_counter() - t0

    session = render.open(scene, size)
    picks = [0, scene.frames // 2, scene.frames - 1]
    frames = [session.render(f).rgba for f in picks]
    strip = np.concatenate([f[..., :3] for f in frames], axis=1)
    Image.fromarray(strip).save(out / "preview.png")
    _boxes_overlay(frames[1], state, picks[1]).save(out / "state.png")

    report = scene_report(scene, out / "scene")
    report["preview_frames"] = picks
    report["composites"] = _composites(session, scene, state, picks[1], out / "composite.png")
    (out / "report.json").write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    print(f"scene: {out / 'scene'} ({len(scene.assets)} assets, {scene.frames} frames)")
    print(f"state of all frames computed in {state_seconds * 1000:.1f} ms")
    print(
        f"wrote {out / 'preview.png'}, {out / 'state.png'}, {out / 'composite.png'}, "
        f"{out / 'report.json'}, {out / 'scene.glb'}"
    )
    return report
