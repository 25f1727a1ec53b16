"""Render time per frame (pygfx on this machine's device; lavapipe on a CPU).

For one character, five characters, the background alone and the full TPV scene
(background + 9 characters), at 320x180 and 640x360: median and p90 ms over frames
(posing + draw + read-back, warm-up excluded), and the ratio of the full scene's time to
the sum of its assets' times alone. Target: <= 100 ms for the full TPV scene at 640x360.

Then texture filtering: the full TPV scene at 320x180 drawn as its files say (mipmapped,
trilinear) against the same scene with every sampler set to NEAREST (point-sampled, as
REVI drew every texture before mip chains), in alternating sessions: render median ms
and its ratio, and the kbps of the frames at two fixed CRFs of the project's x265 recipe.
Prints JSON.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
from _timing import print_figures  # noqa: E402

from revi import render  # noqa: E402
from revi.codec.video import LowLatencyEncoder, Recipe  # noqa: E402
from revi.scene.model import NEAREST, TextureSampler  # noqa: E402
from revi.scene.scenarios import ClipSpec, make_scene  # noqa: E402

FRAMES = list(range(0, 60, 4))  # 15 distinct frames: every one re-poses its assets
FILTER_CRFS = (16, 22)
FILTER_PASSES = 3


def _ms(session, visible) -> dict:
    ms = [1000 * session.render(f, visible=visible, shadow_casters=visible).seconds for f in FRAMES]
    return {
        "median_ms": round(float(np.median(ms)), 1),
        "p90_ms": round(float(np.percentile(ms, 90)), 1),
    }


def _point_sampled(scene) -> None:
    """Every texture of `scene` sampled NEAREST, without its mip chain."""
    for asset in scene.assets.values():
        for texture in asset.document.textures:
            texture.sampler = TextureSampler(NEAREST, NEAREST)


def _kbps(frames: list[np.ndarray], fps: int, crf: int) -> float:
    height, width = frames[0].shape[:2]
    units = LowLatencyEncoder(width, height, fps, Recipe().with_crf(crf)).encode_all(frames)
    return round(sum(u.size for u in units) * 8 * fps / len(frames) / 1000, 1)


def filtering(clip: ClipSpec) -> dict:
    """Trilinear against point-sampled textures: render ms and fixed-CRF kbps."""
    scenes = {"trilinear": make_scene(clip), "point": make_scene(clip)}
    _point_sampled(scenes["point"])
    ms: dict[str, list[float]] = {name: [] for name in scenes}
    kbps = {}
    for _ in range(FILTER_PASSES):
        for name, scene in scenes.items():
            with render.open(scene, (320, 180)) as session:
                layers = [session.render(f) for f in range(scene.frames)]
            ms[name].append(float(np.median([1000 * layer.seconds for layer in layers])))
    for name, scene in scenes.items():
        with render.open(scene, (320, 180)) as session:
            frames = [session.render(f).rgb for f in range(scene.frames)]
        kbps[name] = {f"crf {crf}": _kbps(frames, scene.spec.fps, crf) for crf in FILTER_CRFS}
    medians = {name: round(float(np.median(v)), 1) for name, v in ms.items()}
    return {
        "render median_ms": medians,
        "trilinear / point render": round(medians["trilinear"] / medians["point"], 3),
        "kbps": kbps,
        "trilinear / point kbps": {
            c: round(kbps["trilinear"][c] / kbps["point"][c], 3) for c in kbps["point"]
        },
    }


def main() -> None:
    clip = ClipSpec(
        name="bench",
        scenario="tpv",
        background="room",
        characters=9,
        seconds=1.0,
        fps=60,
        camera="orbit",
        seed=1,
    )
    scene = make_scene(clip)
    chars = [a.id for a in scene.spec.assets if a.kind == "character"]
    figures = {"characters": {c: scene.assets[c].vertex_count for c in chars}}
    for size in ((320, 180), (640, 360)):
        with render.open(scene, size) as session:
            sets = {
                "one character": chars[:1],
                "five characters": chars[:5],
                "background": ["room"],
                "full TPV": ["room", *chars],
            }
            row = {name: _ms(session, ids) for name, ids in sets.items()}
            alone = sum(_ms(session, [a])["median_ms"] for a in ["room", *chars])
            row["sum of assets alone_ms"] = round(alone, 1)
            row["full / sum"] = round(row["full TPV"]["median_ms"] / alone, 3)
            figures[f"{size[0]}x{size[1]}"] = row
    figures["texture filtering, full TPV at 320x180"] = filtering(clip)
    print_figures(figures)


if __name__ == "__main__":
    main()
