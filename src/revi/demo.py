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
    (out / "report.json").write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    print(f"scene: {out / 'scene'} ({len(scene.assets)} assets, {scene.frames} frames)")
    print(f"state of all frames computed in {state_seconds * 1000:.1f} ms")
    print(
        f"wrote {out / 'preview.png'}, {out / 'state.png'}, {out / 'report.json'}, "
        f"{out / 'scene.glb'}"
    )
    return report
