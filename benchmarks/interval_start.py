"""Where a server session's time goes at each interval's start, in process: the probe of
the interval before (the manifest's prices), the manifest around it, the start of the
interval on the client's split (its server layer's CRF, fresh encoders) and its first
frame, against the other frames. On the realtime tests' scene (tests/stream/test_netns.py:
three characters on the stage, 96x54, 15 fps, 8-frame intervals), client-background with
the stage on the client, `--rate scene` as realtime runs use it. Prints JSON: the median
ms of each step over the intervals, and over `--repeats` sessions.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))

from _timing import print_figures  # noqa: E402
from tests.conftest import STREAM_CLIP  # noqa: E402

from revi.compaction.codebook import default_cache, load_host  # noqa: E402
from revi.scene.host import SceneHost  # noqa: E402
from revi.scene.scenarios import write_scene  # noqa: E402
from revi.stream.manifest import Request  # noqa: E402
from revi.stream.probe import probe_frames  # noqa: E402
from revi.stream.session import ServerSession, StreamOptions  # noqa: E402


def _ms(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return 1000 * (time.perf_counter() - t0), out


def one_session(host: SceneHost, prices: str) -> dict[str, list[float]]:
    """Each step's ms at each interval after the first. The probe is timed on its own,
    then again inside the manifest that runs it."""
    steps: dict[str, list[float]] = {
        "probe": [],
        "manifest_with_its_probe": [],
        "begin": [],
        "first": [],
        "other": [],
    }
    session = ServerSession(
        host, "b", "client-background", StreamOptions(rate="scene", prices=prices)
    )
    try:
        intervals = host.intervals()
        for i in range(1, len(intervals)):
            before = probe_frames(*intervals[i - 1])
            probe_ms, _ = _ms(lambda before=before: session.measure(before))
            manifest_ms, manifest = _ms(lambda i=i: session.make_manifest(i))
            ids = [a.id for a in manifest.assets]
            client = [a.id for a in manifest.assets if a.kind == "background"]
            server = [a for a in ids if a not in client]
            order = "farthest-first"  # client-background's
            request = Request(interval=i, client=client, server=server, order=order)
            session.apply(request)
            begin_ms, _ = _ms(lambda i=i: session.begin_interval(i))
            frames = host.interval_frames(i)
            times = [_ms(lambda f=f: session.frame_chunks(int(f)))[0] for f in frames]
            steps["probe"].append(probe_ms)
            steps["manifest_with_its_probe"].append(manifest_ms)
            steps["begin"].append(begin_ms)
            steps["first"].append(times[0])
            steps["other"].extend(times[1:])
    finally:
        session.close()
    return steps


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()
    clip = STREAM_CLIP.model_copy(
        update={"name": "net", "seconds": args.seconds, "fps": 15, "interval": 8}
    )
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        write_scene(clip, Path(tmp) / "scene", glb=False)
        host = load_host(Path(tmp) / "scene", default_cache())
        for prices in ("marginal", "alone"):
            runs = [one_session(host, prices) for _ in range(args.repeats)]
            figures[prices] = {
                step: round(statistics.median(statistics.median(r[step]) for r in runs), 1)
                for step in runs[0]
            }
    figures["unit"] = "ms, median over intervals, then over sessions"
    print_figures(figures)


if __name__ == "__main__":
    main()
