"""Render time per frame (pygfx on this machine's device; lavapipe on a CPU).

For one character, five characters, the background alone and the full TPV scene
(background + 9 characters), at 320x180 and 640x360: median and p90 ms over frames
(posing + draw + read-back, warm-up excluded), and the ratio of the full scene's time to
the sum of its assets' times alone. Target: <= 100 ms for the full TPV scene at 640x360.
Prints JSON.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np  # noqa: E402
from _timing import print_figures  # noqa: E402

from revi import render  # noqa: E402
from revi.scene.scenarios import ClipSpec, make_scene  # noqa: E402

FRAMES = list(range(0, 60, 4))  # 15 distinct frames: every one re-poses its assets


def _ms(session, visible) -> dict:
    ms = [1000 * session.render(f, visible=visible, shadow_casters=visible).seconds for f in FRAMES]
    return {
        "median_ms": round(float(np.median(ms)), 1),
        "p90_ms": round(float(np.percentile(ms, 90)), 1),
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
    print_figures(figures)


if __name__ == "__main__":
    main()
