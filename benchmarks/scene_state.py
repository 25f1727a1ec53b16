"""Per-frame scene state for a 600-frame, 10-asset clip (target: under 1 s).

Baseline in the same run: the same state computed one frame at a time, which is what a
non-vectorised implementation would cost. Prints JSON.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from _timing import median_seconds, print_figures  # noqa: E402

from revi.scene.scenarios import ClipSpec, make_scene  # noqa: E402
from revi.scene.state import compute_state  # noqa: E402


def main() -> None:
    clip = ClipSpec(name="bench", scenario="tpv", background="room", characters=9, seconds=10)
    scene = make_scene(clip)
    assert scene.frames == 600 and len(scene.assets) == 10
    batched = median_seconds(lambda: compute_state(scene), repeats=5)
    frames = range(0, scene.frames, 10)  # 60 of 600 frames, scaled up below
    per_frame = median_seconds(lambda: [compute_state(scene, [f]) for f in frames], repeats=3)
    per_frame *= scene.frames / len(frames)
    print_figures(
        {
            "frames": scene.frames,
            "assets": len(scene.assets),
            "state_seconds_median": round(batched, 4),
            "per_frame_baseline_seconds": round(per_frame, 4),
            "speedup_vs_per_frame": round(per_frame / batched, 1),
        }
    )


if __name__ == "__main__":
    main()
