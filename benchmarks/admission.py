"""Admission under attack: a real `revi serve` of the 96x54 streaming scene
(`--max-sessions 8`) and a legitimate client's time from its hello to its welcome:
quiet (the server's first session: its whole setup), after a burst of 8 dropped hellos
(connect, hello, reset, all in under 100 ms), and during a sustained attack (attackers
doing the same back to back for `--seconds`, default 90) with the legitimate client
connecting every `--every` seconds. Prints JSON: the times, their median and maximum,
and the attack's rate."""

from __future__ import annotations

import argparse
import asyncio
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))

from _timing import print_figures  # noqa: E402
from tests.conftest import write_stream_scene  # noqa: E402
from tests.fixtures.attack import hello_and_reset, welcome_seconds  # noqa: E402
from tests.stream.conftest import start_server  # noqa: E402


def _attack(url: str, stop: threading.Event, counts: list[int]) -> None:
    while not stop.is_set():
        try:
            hello_and_reset(url)
            counts[0] += 1
        except OSError:  # refused under load: try again
            time.sleep(0.01)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=90.0)
    parser.add_argument("--every", type=float, default=10.0)
    parser.add_argument("--attackers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scene = write_stream_scene(Path(tmp) / "scene")
        server, url = start_server(scene, "--max-sessions", "8")
        lines: list[str] = []  # its log, read as it comes (a full pipe would stop it)
        reader = threading.Thread(target=lambda: lines.extend(server.stderr), daemon=True)
        reader.start()
        try:
            figures = _run(url, args)
        finally:
            server.terminate()
            server.wait(timeout=60)
            reader.join(30)
    log = "".join(lines)
    figures["server_log_kept"] = log.count("dropped (")
    figures["server_log_skipped"] = log.count("client left before its welcome")
    print_figures(figures)


def _run(url: str, args) -> dict:
    quiet = asyncio.run(welcome_seconds(url))
    started = time.perf_counter()
    for _ in range(8):
        hello_and_reset(url)
    burst_ms = 1000 * (time.perf_counter() - started)
    after_burst = asyncio.run(welcome_seconds(url))
    stop, counts = threading.Event(), [0]
    attackers = [
        threading.Thread(target=_attack, args=(url, stop, counts), daemon=True)
        for _ in range(args.attackers)
    ]
    for thread in attackers:
        thread.start()
    during, began = [], time.perf_counter()
    while time.perf_counter() - began < args.seconds:
        asked = time.perf_counter()
        during.append(asyncio.run(welcome_seconds(url)))
        time.sleep(max(0.0, args.every - (time.perf_counter() - asked)))
    stop.set()
    for thread in attackers:
        thread.join(30)
    attack_s = time.perf_counter() - began
    return {
        "quiet_welcome_s": round(quiet, 3),
        "burst_ms": round(burst_ms, 1),
        "after_burst_welcome_s": round(after_burst, 3),
        "sustained_s": round(attack_s, 1),
        "attack_hellos": counts[0],
        "attack_hellos_per_s": round(counts[0] / attack_s, 1),
        "during_welcome_s": [round(x, 3) for x in during],
        "during_median_s": round(statistics.median(during), 3),
        "during_max_s": round(max(during), 3),
    }


if __name__ == "__main__":
    main()
