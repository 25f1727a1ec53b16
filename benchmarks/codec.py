"""Codec speed on this machine: encode fps of the low-latency recipe at 640x360 and
1280x720, decode fps, VMAF fps, and the cost of one visually-lossless search per
interval (120 frames). Frames are real kit renders (the room with characters). Target:
recipe encode >= 60 fps at 640x360. Prints JSON.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from _timing import print_figures  # noqa: E402

from revi import render  # noqa: E402
from revi.codec import quality  # noqa: E402
from revi.codec.bitrate import kbps  # noqa: E402
from revi.codec.video import LowLatencyDecoder, LowLatencyEncoder, Recipe  # noqa: E402
from revi.measure.rate import visually_lossless  # noqa: E402
from revi.scene.scenarios import ClipSpec, make_scene  # noqa: E402

FRAMES = 120


def _timed(fn):
    """(result, seconds) of one call."""
    start = time.perf_counter()
    result = fn()
    return result, time.perf_counter() - start


def _row(w: int, h: int) -> dict:
    clip = ClipSpec(
        name="bench",
        scenario="tpv",
        background="room",
        characters=5,
        seconds=FRAMES / 60,
        fps=60,
        width=w,
        height=h,
        seed=2,
    )
    scene = make_scene(clip)
    with render.open(scene) as session:
        frames = [session.render(f).rgb for f in range(FRAMES)]
    recipe = Recipe(crf=28, gop=120)
    units, enc_s = _timed(lambda: LowLatencyEncoder(w, h, 60, recipe).encode_all(frames))
    decoded, dec_s = _timed(lambda: LowLatencyDecoder().decode_all(units))
    _, vmaf_s = _timed(lambda: quality.vmaf(decoded, frames, 60))
    row = {
        "encode_fps": round(FRAMES / enc_s, 1),
        "decode_fps": round(FRAMES / dec_s, 1),
        "vmaf_fps": round(FRAMES / vmaf_s, 1),
        "kbps_at_crf28": round(kbps(sum(u.size for u in units), FRAMES, 60), 1),
    }
    if w == 640:
        quality.clear_search_cache()
        result, search_s = _timed(lambda: visually_lossless(frames, 60, recipe=recipe))
        row["visually_lossless_search_s"] = round(search_s, 2)
        row["visually_lossless"] = {
            "crf": result.crf,
            "kbps": round(result.kbps, 1),
            "vmaf": round(result.vmaf, 2),
            "encodes": len(result.tried),
        }
    return row


def main() -> None:
    print_figures({f"{w}x{h}": _row(w, h) for w, h in ((640, 360), (1280, 720))})


if __name__ == "__main__":
    main()
