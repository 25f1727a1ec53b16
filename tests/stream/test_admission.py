"""Admission under attack (issue "Reliability 2", finding 1), against a real `revi serve`
process: clients that connect, say hello and reset cannot lock a legitimate one out.

Before, 8 such hellos in 43 ms had every later hello answered `busy` for 23.5 s and the
legitimate client's welcome came 80 s after its hello: each dropped hello was set up on
the one render thread and then kept for its grace, though nobody held its token.
"""

from __future__ import annotations

import asyncio
import base64
import os
import socket
import struct
import time
from urllib.parse import urlparse

import aiohttp

from revi.stream.manifest import Hello, Welcome, parse_control

from .conftest import start_server


def _ws_frame(text: str) -> bytes:
    """One masked WebSocket text frame, as a client sends it (RFC 6455)."""
    data, mask = text.encode(), os.urandom(4)
    n = len(data)
    head = bytes([0x81]) + (
        bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack("!H", n)
    )
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data))


def hello_and_reset(url: str) -> None:
    """Upgrade, say hello, and reset the connection (RST: SO_LINGER 0), not waiting for
    any answer: the attacker's whole cost is a few packets."""
    where = urlparse(url)
    key = base64.b64encode(os.urandom(16)).decode()
    upgrade = (
        f"GET /session HTTP/1.1\r\nHost: {where.hostname}\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
    )
    with socket.create_connection((where.hostname, where.port)) as s:
        s.sendall(upgrade.encode())
        s.recv(4096)  # the 101 Switching Protocols
        s.sendall(_ws_frame(Hello(mode="client-background").model_dump_json()))
        time.sleep(0.002)  # the hello reaches the server before the reset
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))


async def welcome_seconds(url: str) -> float:
    """Seconds from a legitimate client's hello to its welcome."""
    async with aiohttp.ClientSession() as http, http.ws_connect(url) as ws:
        await ws.send_str(Hello(mode="client-background").model_dump_json())
        asked = time.perf_counter()
        msg = await ws.receive(timeout=120)
        answered = time.perf_counter() - asked
        message = parse_control(msg.data)
        assert isinstance(message, Welcome), message
        return answered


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
