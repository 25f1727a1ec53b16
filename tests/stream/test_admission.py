"""Admission under attack (issue "Reliability 2", finding 1), against a real `revi serve`
process: clients that connect, say hello and reset cannot lock a legitimate one out.

Before, 8 such hellos in 43 ms had every later hello answered `busy` for 23.5 s and the
legitimate client's welcome came 80 s after its hello: each dropped hello was set up on
the one render thread and then kept for its grace, though nobody held its token.
"""

from __future__ import annotations

import asyncio
import socket
import time
from urllib.parse import urlparse

import aiohttp

from revi.stream.manifest import Hello, Welcome, parse_control
from tests.fixtures.attack import hello_and_reset, welcome_seconds
from tests.fixtures.relay import Relay

from .conftest import start_server


def test_a_burst_of_dropped_hellos_leaves_a_legitimate_client_welcomed(stream_scene):
    server, url = start_server(stream_scene, "--max-sessions", "8", "--crf", "30")
    try:
        quiet = asyncio.run(welcome_seconds(url))  # the setup alone, in this same run
        started = time.perf_counter()
        for _ in range(8):
            hello_and_reset(url)
        burst = time.perf_counter() - started
        attacked = asyncio.run(welcome_seconds(url))
    finally:
        server.terminate()
        _, log = server.communicate(timeout=30)
    print(f"quiet welcome {quiet:.2f} s, after the burst ({burst * 1000:.0f} ms) {attacked:.2f} s")
    assert burst < 0.25, burst  # 69-95 ms on this project's machine, loaded
    # Every dropped hello was skipped or undone: at most one setup (the first, begun
    # before its reset arrived) runs ahead of the legitimate one's.
    assert attacked < max(2.0, 2 * quiet + 0.5), (quiet, attacked, log[-3000:])
    # Kept only where a welcome (and its token) went out before the reset came.
    skipped, kept = log.count("client left before its welcome"), log.count("dropped (")
    assert skipped + kept == 8 and kept <= 1, log[-3000:]


async def welcomed_then_cut(relay: Relay, resume: str | None = None):
    """A hello through `relay` (resuming `resume`, if given), its first answer, then
    the connection cut: the session lost after its welcome."""
    async with aiohttp.ClientSession() as http:
        ws = await http.ws_connect(f"ws://127.0.0.1:{relay.port}/session")
        hello = Hello(mode="client-background", resume=resume)
        await ws.send_str(hello.model_dump_json())
        answer = parse_control((await ws.receive(timeout=120)).data)
        relay.cut()
        await ws.close()
    return answer


async def _until_logged(proc, lines: list[str], text: str, seconds: float = 60) -> None:
    """Until a line of the server's stderr says `text` (read into `lines`)."""
    loop = asyncio.get_running_loop()
    start = time.perf_counter()
    while not any(text in line for line in lines):
        assert time.perf_counter() - start < seconds, lines
        lines.append(await loop.run_in_executor(None, proc.stderr.readline))


async def _relayed(url: str) -> Relay:
    relay = Relay(urlparse(url).port)
    relay.port = await relay.start()
    return relay


async def _token_twice(url: str, proc) -> dict:
    relay, lines = await _relayed(url), []
    first = await welcomed_then_cut(relay)
    await _until_logged(proc, lines, "dropped (")
    again = await welcomed_then_cut(relay, first.resume_token)
    lines.clear()
    await _until_logged(proc, lines, "dropped (")
    reused = await welcomed_then_cut(relay, first.resume_token)
    third = await welcomed_then_cut(relay, again.resume_token)
    return {"first": first, "again": again, "reused": reused, "third": third}


def test_a_resume_token_is_good_once(stream_scene):
    """Each welcome carries a new token: the one a resume used no longer works (it was
    handed back and worked again after a second drop)."""
    server, url = start_server(stream_scene, "--crf", "30", "--grace", "60")
    try:
        r = asyncio.run(_token_twice(url, server))
    finally:
        server.terminate()
        server.wait(timeout=30)
    assert isinstance(r["again"], Welcome) and r["again"].resumed_at is not None
    assert r["again"].resume_token != r["first"].resume_token
    assert getattr(r["reused"], "code", None) == "unknown-session"
    assert isinstance(r["third"], Welcome) and r["third"].resumed_at is not None


async def _full_then_new(url: str, proc) -> tuple[object, list[str]]:
    relay, lines = await _relayed(url), []
    await welcomed_then_cut(relay)
    await _until_logged(proc, lines, "dropped (")
    second = await welcomed_then_cut(relay)
    await _until_logged(proc, lines, "its place went to a new client")
    return second, lines


def test_a_full_server_frees_a_dropped_sessions_place_for_a_new_client(stream_scene):
    server, url = start_server(stream_scene, "--crf", "30", "--max-sessions", "1")
    try:
        second, _ = asyncio.run(_full_then_new(url, server))
    finally:
        server.terminate()
        server.wait(timeout=30)
    assert isinstance(second, Welcome)  # not `busy`


def test_wrong_tokens_are_answered_slower_and_logged(stream_scene):
    """Six wrong session tokens: each answer waits twice as long as the last (0.05 s
    at first), and one log line says so; before, 1,546 answers a second, no line."""
    server, url = start_server(stream_scene, "--crf", "30", "--token", "right")
    where = urlparse(url)
    started = time.perf_counter()
    try:
        for _ in range(6):
            with socket.create_connection((where.hostname, where.port), timeout=30) as s:
                s.sendall(
                    b"GET /session HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer wrong\r\n\r\n"
                )
                assert s.recv(64).startswith(b"HTTP/1.1 401")
        took = time.perf_counter() - started
    finally:
        server.terminate()
        _, log = server.communicate(timeout=30)
    assert took >= 0.05 * (2**6 - 1), took
    assert log.count("missing or wrong session token from 127.0.0.1") == 1, log[-2000:]
