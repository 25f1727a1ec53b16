"""Churn and load on a real `revi serve` process (the tiny streaming scene, 96x54).

1. Warm-up: `--warmup` whole sessions; the server's RSS and open fds are read from /proc.
2. Churn: `--clients` clients, `--parallel` at a time, each says hello and vanishes
   (its transport aborted) after a random number of the server's messages (seeded).
   Then: the sessions the server ended against those it admitted, its fds against the
   warm-up's, its RSS against the warm-up's.
3. Load: `--sessions` whole sessions at once (`revi play`'s client in this process,
   virtual time), each one's composite VMAF; while they run, one more client says hello
   and is timed to its answer (welcomed, or told busy).
Prints JSON.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1]))

import aiohttp  # noqa: E402
import numpy as np  # noqa: E402
from _timing import print_figures  # noqa: E402
from tests.conftest import write_stream_scene  # noqa: E402

from revi.stream.client import PlayOptions  # noqa: E402
from revi.stream.manifest import Hello, parse_control  # noqa: E402
from revi.stream.play import play_async  # noqa: E402


class ServerProcess:
    """`revi serve` with its stderr read on a thread (its session log)."""

    def __init__(self, scene: Path, *args: str):
        cmd = [sys.executable, "-m", "revi.cli", "serve", str(scene), "--port", "0", *args]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.url = json.loads(self.proc.stdout.readline())["listening"]
        self.log: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.log.append(line.rstrip())

    def ended(self) -> int:
        return sum(" ended: " in x for x in self.log)

    def rss_mb(self) -> float:
        status = Path(f"/proc/{self.proc.pid}/status").read_text()
        return int(re.search(r"VmRSS:\s+(\d+)", status).group(1)) / 1024

    def fds(self) -> int:
        return len(list(Path(f"/proc/{self.proc.pid}/fd").iterdir()))

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=30)


async def _vanishing_client(url: str, messages: int) -> None:
    async with aiohttp.ClientSession() as http:
        ws = await http.ws_connect(url)
        await ws.send_str(Hello(mode="client-background").model_dump_json())
        for _ in range(messages):
            msg = await ws.receive(timeout=120)
            if msg.type != aiohttp.WSMsgType.TEXT and msg.type != aiohttp.WSMsgType.BINARY:
                break
        ws._response.connection.transport.abort()  # noqa: SLF001 (killed, not closed)


async def _churn(url: str, clients: int, parallel: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    stops = rng.integers(0, 40, clients).tolist()
    for i in range(0, clients, parallel):
        batch = stops[i : i + parallel]
        await asyncio.gather(*(_vanishing_client(url, n) for n in batch), return_exceptions=True)


async def _load(url: str, scene: Path, sessions: int, out: Path) -> dict:
    options = PlayOptions("client-background", 0.5)
    plays = [
        asyncio.create_task(play_async(url, scene, out / f"play{i}", options))
        for i in range(sessions)
    ]
    await asyncio.sleep(2.0)  # every session admitted and setting up
    async with aiohttp.ClientSession() as http:
        ws = await http.ws_connect(url)
        asked = time.perf_counter()
        await ws.send_str(Hello(mode="client-background").model_dump_json())
        msg = await ws.receive(timeout=120)
        answered = time.perf_counter() - asked
        answer = parse_control(msg.data)
        await ws.close()
    summaries = await asyncio.gather(*plays)
    return {
        "ninth_answer_s": round(answered, 3),
        "ninth_answer": getattr(answer, "code", answer.type),
        "vmaf": [round(s["vmaf"], 2) for s in summaries],
    }


def _settle(server: ServerProcess, admitted: int, seconds: float = 120) -> float:
    start = time.perf_counter()
    while server.ended() < admitted and time.perf_counter() - start < seconds:
        time.sleep(0.2)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--clients", type=int, default=100)
    parser.add_argument("--parallel", type=int, default=8)
    parser.add_argument("--sessions", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scene = write_stream_scene(Path(tmp) / "scene")
        server = ServerProcess(scene, "--max-sessions", str(args.sessions))
        try:
            options = PlayOptions("client-background", 0.5)
            for i in range(args.warmup):
                asyncio.run(play_async(server.url, scene, Path(tmp) / f"warm{i}", options))
            _settle(server, args.warmup)
            rss0, fds0 = server.rss_mb(), server.fds()
            t0 = time.perf_counter()
            asyncio.run(_churn(server.url, args.clients, args.parallel, args.seed))
            churn_s = time.perf_counter() - t0
            settle_s = _settle(server, args.warmup + args.clients)
            ended = server.ended() - args.warmup
            rss1, fds1 = server.rss_mb(), server.fds()
            load = asyncio.run(_load(server.url, scene, args.sessions, Path(tmp)))
        finally:
            server.stop()
    print_figures(
        {
            "churn_clients": args.clients,
            "churn_s": round(churn_s, 1),
            "sessions_ended_after_churn": ended,
            "settle_s": round(settle_s, 1),
            "fds_after_warmup": fds0,
            "fds_after_churn": fds1,
            "rss_mb_after_warmup": round(rss0, 1),
            "rss_mb_after_churn": round(rss1, 1),
            "rss_growth": round(rss1 / rss0 - 1, 4),
            "load": load,
        }
    )


if __name__ == "__main__":
    main()
