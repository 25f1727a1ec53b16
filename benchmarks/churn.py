"""Churn and load on a real `revi serve` process (the tiny streaming scene, 96x54).

1. Warm-up: `--warmup` rounds of `--parallel` whole `revi play` sessions at once (the
   server's renderer pool grows to what the churn will ask of it); the server's RSS and
   open fds are read from /proc.
2. Churn: `--clients` `revi play` processes, `--parallel` at a time, each killed
   (SIGKILL: no close frame, the kernel drops the socket) at a random point of its
   session, uniform over 0 to 1.2 x a warm-up round's length (seeded): during setup, the
   model, the frames or the evaluation. Then: the sessions the server ended against those
   it began, its fds against the warm-up's, its RSS against the warm-up's (also halfway).
3. Load: `--sessions` whole `revi play` sessions at once, each one's composite VMAF;
   once the server has begun them all, one more client says hello and is timed to its
   answer (welcomed, or told busy).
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

from revi.stream.manifest import Hello, parse_control  # noqa: E402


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

    def _sessions(self, event: str) -> set[str]:
        pattern = rf"session (s\d+) {event}"
        return {m.group(1) for x in self.log if (m := re.search(pattern, x))}

    def began(self) -> set[str]:
        return self._sessions("began")

    def live(self) -> set[str]:
        """Sessions the server began and has not ended, by its log."""
        return self.began() - self._sessions("ended")

    def rss_mb(self) -> float:
        status = Path(f"/proc/{self.proc.pid}/status").read_text()
        return int(re.search(r"VmRSS:\s+(\d+)", status).group(1)) / 1024

    def fds(self) -> int:
        return len(list(Path(f"/proc/{self.proc.pid}/fd").iterdir()))

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=30)


def _killed_client(url: str, scene: Path, out: Path, after: float) -> None:
    """`revi play` killed `after` seconds into its run."""
    cmd = [sys.executable, "-m", "revi.cli", "play", url, "--scene", str(scene), "--overwrite"]
    cmd += ["--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        proc.wait(timeout=after)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _churn(url: str, scene: Path, out: Path, clients: int, parallel: int, span: float, seed: int):
    rng = np.random.default_rng(seed)
    delays = rng.uniform(0.0, span, clients).tolist()
    for i in range(0, clients, parallel):
        threads = [
            threading.Thread(target=_killed_client, args=(url, scene, out / f"c{k}", d))
            for k, d in enumerate(delays[i : i + parallel], start=i)
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()


async def _probe(url: str) -> tuple[float, str]:
    """One more client's hello, timed to the server's answer (welcome or error)."""
    async with aiohttp.ClientSession() as http:
        ws = await http.ws_connect(url)
        asked = time.perf_counter()
        await ws.send_str(Hello(mode="client-background").model_dump_json())
        msg = await ws.receive(timeout=120)
        answered = time.perf_counter() - asked
        answer = parse_control(msg.data)
        await ws.close()
    return answered, getattr(answer, "code", None) or answer.type


def _plays(url: str, scene: Path, out: Path, n: int) -> list[subprocess.Popen]:
    cmd = [sys.executable, "-m", "revi.cli", "play", url, "--scene", str(scene), "--overwrite"]
    return [
        subprocess.Popen([*cmd, "--out", str(out / f"play{i}")], stdout=subprocess.DEVNULL)
        for i in range(n)
    ]


def _finished(plays: list[subprocess.Popen], out: Path) -> list[dict]:
    """Each play's summary, once all have exited cleanly."""
    codes = [p.wait(timeout=600) for p in plays]
    if any(codes):
        raise RuntimeError(f"revi play exited with {codes}")
    return [json.loads((out / f"play{i}" / "summary.json").read_text()) for i in range(len(plays))]


def _load(server: ServerProcess, scene: Path, sessions: int, out: Path) -> dict:
    """`sessions` whole `revi play` processes at once; once the server has begun them
    all, one more client's hello is timed from this process."""
    plays = _plays(server.url, scene, out, sessions)
    start = time.perf_counter()
    while len(server.live()) < sessions and time.perf_counter() - start < 120:
        time.sleep(0.1)
    answered, answer = asyncio.run(_probe(server.url))
    summaries = _finished(plays, out)
    return {
        "vmaf": [round(x["vmaf"], 2) for x in summaries],
        "ninth_answer_s": round(answered, 3),
        "ninth_answer": answer,
    }


def _settle(server: ServerProcess, seconds: float = 120) -> float:
    """Seconds until the server has no session left (at most `seconds`)."""
    start = time.perf_counter()
    while server.live() and time.perf_counter() - start < seconds:
        time.sleep(0.2)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--clients", type=int, default=100)
    parser.add_argument("--parallel", type=int, default=8)
    parser.add_argument("--sessions", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scene = write_stream_scene(Path(tmp) / "scene")
        server = ServerProcess(scene, "--max-sessions", str(args.sessions))
        try:
            t0 = time.perf_counter()
            for i in range(args.warmup):
                _finished(
                    _plays(server.url, scene, Path(tmp) / f"warm{i}", args.parallel),
                    Path(tmp) / f"warm{i}",
                )
            session_s = (time.perf_counter() - t0) / args.warmup
            _settle(server)
            began = len(server.began())
            rss0, fds0 = server.rss_mb(), server.fds()
            t0 = time.perf_counter()
            span = 1.2 * session_s
            half = args.clients // 2
            _churn(server.url, scene, Path(tmp), half, args.parallel, span, args.seed)
            _settle(server)
            rss_half = server.rss_mb()
            _churn(
                server.url,
                scene,
                Path(tmp),
                args.clients - half,
                args.parallel,
                span,
                args.seed + 1,
            )
            churn_s = time.perf_counter() - t0
            settle_s = _settle(server)
            churned = len(server.began()) - began
            live = len(server.live())
            rss1, fds1 = server.rss_mb(), server.fds()
            load = _load(server, scene, args.sessions, Path(tmp) / "load")
        finally:
            server.stop()
    print_figures(
        {
            "warmup_round_s": round(session_s, 2),
            "churn_clients": args.clients,
            "churn_s": round(churn_s, 1),
            "sessions_begun_in_churn": churned,
            "sessions_left_after_churn": live,
            "settle_s": round(settle_s, 1),
            "fds_after_warmup": fds0,
            "fds_after_churn": fds1,
            "rss_mb_after_warmup": round(rss0, 1),
            "rss_mb_after_half_churn": round(rss_half, 1),
            "rss_mb_after_churn": round(rss1, 1),
            "rss_growth": round(rss1 / rss0 - 1, 4),
            "load": load,
        }
    )


if __name__ == "__main__":
    main()
