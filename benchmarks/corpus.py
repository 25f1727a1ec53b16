"""The real-asset corpus streamed over real sockets, and what image-based lighting costs.

Each corpus asset (a quadruped, a four-skin robot with morph targets, a centimetre-unit
Mixamo export; written by pygltflib, as `tests/stream/test_corpus.py` writes them) is
imported alone on the stage with an orbit camera (`revi scene import`'s framing and its
default sky lighting), served by `revi serve` on 127.0.0.1 and played by `revi play` in
both modes at Theta 0.9 (`--theta`; the client takes what its mode offers where that
pays): the composite's VMAF per frame against the full render (mean
and minimum), the saving and the split the controller chose. Then the same scene's full
render with and without the environment map: median ms a frame over `--repeats` passes,
as a ratio in the same run. Prints JSON."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))

from _timing import print_figures  # noqa: E402
from tests.stream.test_corpus import CORPUS  # noqa: E402

from revi import render  # noqa: E402
from revi.scene.importer import import_scene  # noqa: E402
from revi.scene.scene import Scene  # noqa: E402
from revi.stream.client import PlayOptions  # noqa: E402
from revi.stream.play import play  # noqa: E402

MODES = ("client-foreground", "client-background")


def serve(scene_dir: Path) -> tuple[subprocess.Popen, str]:
    cmd = [sys.executable, "-m", "revi.cli", "serve", str(scene_dir), "--port", "0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    return proc, json.loads(proc.stdout.readline())["listening"]


def frame_ms(scene: Scene, repeats: int) -> float:
    """Median ms of a full render, over every frame, `repeats` passes."""
    with render.open(scene) as session:
        times = []
        for _ in range(repeats):
            for f in range(scene.frames):
                start = time.perf_counter()
                session.render(f)
                times.append(time.perf_counter() - start)
    return 1000 * sorted(times)[len(times) // 2]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="320x180")
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--fps", type=int, default=30)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--theta", type=float, default=0.9, help="the client's time target")
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    figures: dict = {"size": list(size), "seconds": args.seconds, "theta": args.theta}
    figures["assets"] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, build in CORPUS.items():
            folder = Path(tmp) / name
            folder.mkdir()
            imported = import_scene(
                [build(folder / f"{name}.glb")],
                camera="orbit",
                seconds=args.seconds,
                fps=args.fps,
                size=size,
            )
            spec = imported.scene.spec.model_copy(update={"interval": args.fps})
            imported.scene = Scene(spec, imported.scene.assets)
            imported.save(folder / "scene")
            proc, url = serve(folder / "scene")
            row = {"notes": imported.notes}
            try:
                for mode in MODES:
                    out = folder / mode
                    options = PlayOptions(mode, args.theta)
                    summary = play(url, folder / "scene", out, options, overwrite=True)
                    intervals = [
                        json.loads(line)
                        for line in (out / "metrics.jsonl").read_text().splitlines()
                        if json.loads(line)["kind"] == "interval"
                    ]
                    row[mode] = {
                        "vmaf_mean": round(summary.vmaf, 2),
                        "vmaf_min": round(summary.vmaf_min, 2),
                        "saving": round(summary.bitrate_saving, 4),
                        "mean_client_time": round(summary.mean_client_time, 3),
                        "client_sets": [i["client"] for i in intervals],
                    }
            finally:
                proc.terminate()
                proc.wait(timeout=30)
            lit = Scene.load(folder / "scene")
            plain = Scene(
                lit.spec.model_copy(
                    update={"environment": lit.spec.environment.model_copy(update={"ibl": None})}
                ),
                lit.assets,
                lit.folder,
            )
            with_ibl, without = frame_ms(lit, args.repeats), frame_ms(plain, args.repeats)
            row["frame_ms"] = {
                "ibl": round(with_ibl, 2),
                "ambient": round(without, 2),
                "ratio": round(with_ibl / without, 3),
            }
            figures["assets"][name] = row
    print_figures(figures)


if __name__ == "__main__":
    main()
