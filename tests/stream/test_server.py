"""The server in this process, on 127.0.0.1: a session's setup does not block others."""

import asyncio
import contextlib
import time
from dataclasses import replace

import aiohttp
from aiohttp import web

from revi.stream.manifest import ErrorMessage, Hello, Welcome, parse_control
from revi.stream.server import Server, ServerConfig
from revi.stream.session import StreamOptions
from revi.stream.wire import ChunkType
from tests.fixtures.attack import ws_frame


@contextlib.asynccontextmanager
async def _serving(scene_dir, options: StreamOptions, **limits):
    """A server in this process on a free loopback port: (the server, its session URL);
    `limits`: ServerConfig's timeouts and session cap."""
    server = Server(ServerConfig(scene_dir, options=options, **limits))
    runner = server.runner()
    await runner.setup()
    site = web.TCPSite(runner, "127.0.0.1", 0)
    await site.start()
    try:
        yield server, f"ws://127.0.0.1:{runner.addresses[0][1]}/session"
    finally:
        await runner.cleanup()
        server.worker.close()


async def _first_message(ws) -> tuple[object, float]:
    msg = await ws.receive(timeout=120)
    return parse_control(msg.data), time.perf_counter()


async def _two_clients(scene_dir) -> dict:
    # No fixed CRF: the setup runs the visually-lossless search (seconds).
    async with (
        _serving(scene_dir, StreamOptions()) as (server, url),
        aiohttp.ClientSession() as http,
    ):
        first = await http.ws_connect(url)
        await first.send_str(Hello(mode="client-background").model_dump_json())
        welcome = asyncio.create_task(_first_message(first))
        while not server.admitted:  # until the first session's setup has begun
            await asyncio.sleep(0.01)
        second = await http.ws_connect(url)
        await second.send_str('{"type": "ack", "frame": 0}')  # not a hello
        error, answered = await _first_message(second)
        setting_up = not server.sessions  # the first one's setup not done yet
        await second.close()
        hello_back, welcomed = await welcome
        await first.close()
    return {
        "error": error,
        "welcome": hello_back,
        "setting_up": setting_up,
        "lead_s": welcomed - answered,
    }


def test_a_client_is_answered_while_another_session_is_set_up(stream_scene):
    r = asyncio.run(_two_clients(stream_scene))
    assert isinstance(r["welcome"], Welcome)
    assert isinstance(r["error"], ErrorMessage) and r["error"].code == "protocol"
    # The second client's answer came during the first one's setup, not after it
    # (however long the setup takes on this machine).
    assert r["setting_up"] and r["lead_s"] > 0, r


async def _oversized(scene_dir) -> tuple[object, object]:
    async with (
        _serving(scene_dir, StreamOptions(crf=30)) as (server, url),
        aiohttp.ClientSession() as http,
    ):
        ws = await http.ws_connect(url)
        await ws.send_str('{"type": "hello", "mode": "' + "x" * (2 << 20) + '"}')
        msg = await ws.receive(timeout=30)
        await ws.close()
    return msg.type, ws.close_code


def test_a_message_larger_than_the_protocol_needs_closes_the_connection(stream_scene):
    """2 MiB of hello: closed as too big (1009) before it is parsed or echoed."""
    kind, code = asyncio.run(_oversized(stream_scene))
    assert kind in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED)
    assert code == aiohttp.WSCloseCode.MESSAGE_TOO_BIG


async def _reset_mid_session(scene_dir, monkeypatch) -> None:
    async def reset(self, ws, session, hello, progress, cpu, transport=None):
        progress.token = "its-token"  # its welcome went out: it can be resumed
        raise ConnectionResetError("Cannot write to closing transport")

    monkeypatch.setattr(Server, "_run", reset)  # the fault: the peer resets under a send
    async with (
        _serving(scene_dir, StreamOptions(crf=30), grace=0.2) as (server, url),
        aiohttp.ClientSession() as http,
    ):
        ws = await http.ws_connect(url)
        await ws.send_str(Hello(mode="client-background").model_dump_json())
        await ws.receive(timeout=120)
        await ws.close()
        await asyncio.sleep(0.5)  # past the grace it was kept for
    assert not server.sessions and not server.kept


def test_a_reset_connection_is_logged_as_a_disconnect(stream_scene, monkeypatch, caplog):
    """A peer that resets the connection drops its session as a disconnect (kept for a
    resume, then ended), no traceback (it was an unhandled ConnectionResetError, logged
    as the end of the clip)."""
    with caplog.at_level("INFO", logger="revi.stream.server"):
        asyncio.run(_reset_mid_session(stream_scene, monkeypatch))
    dropped = [r.getMessage() for r in caplog.records if "dropped" in r.getMessage()]
    assert len(dropped) == 1 and "(client disconnected)" in dropped[0]
    ended = [r.getMessage() for r in caplog.records if " ended: " in r.getMessage()]
    assert ended == ["session s1 ended: not resumed within its grace"]
    assert not any(r.exc_info for r in caplog.records)


async def _over_the_cap(scene_dir) -> dict:
    async with (
        _serving(scene_dir, StreamOptions(crf=30), max_sessions=1) as (server, url),
        aiohttp.ClientSession() as http,
    ):
        first = await http.ws_connect(url)
        await first.send_str(Hello(mode="client-background").model_dump_json())
        hello_sent = time.perf_counter()
        welcome, set_up = await _first_message(first)  # admitted; it waits for acks now
        second = await http.ws_connect(url)
        asked = time.perf_counter()
        await second.send_str(Hello(mode="client-background").model_dump_json())
        busy, answered = await _first_message(second)
        await second.close()
        await first.close()
        for _ in range(100):  # the first session's end runs on the render thread
            if not server.admitted:
                break
            await asyncio.sleep(0.05)
        third = await http.ws_connect(url)
        await third.send_str(Hello(mode="client-background").model_dump_json())
        again, _ = await _first_message(third)
        await third.close()
    return {
        "welcome": welcome,
        "setup_s": set_up - hello_sent,
        "busy": busy,
        "answer_s": answered - asked,
        "again": again,
    }


def test_a_client_over_the_session_cap_is_told_busy_at_once(stream_scene):
    r = asyncio.run(_over_the_cap(stream_scene))
    assert isinstance(r["welcome"], Welcome)
    assert isinstance(r["busy"], ErrorMessage) and r["busy"].code == "busy" and r["busy"].fatal
    assert r["answer_s"] < r["setup_s"], r  # no setup ran for it: sooner than the first's
    assert isinstance(r["again"], Welcome)  # the ended session's place is free again


async def _pinging_without_hello(scene_dir) -> float:
    async with (
        _serving(scene_dir, StreamOptions(crf=30), hello_timeout=1.0) as (server, url),
        aiohttp.ClientSession() as http,
    ):
        ws = await http.ws_connect(url, autoping=False)
        start = time.perf_counter()
        while not ws.closed and time.perf_counter() - start < 10:
            await ws.ping()
            with contextlib.suppress(TimeoutError):
                msg = await ws.receive(timeout=0.2)
                if msg.type in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED):
                    break
        return time.perf_counter() - start


def test_pings_do_not_push_back_the_hello_deadline(stream_scene):
    """A client that pings every 0.2 s and never says hello is closed at the hello
    deadline (aiohttp's receive timeout restarted at each ping: it stayed forever)."""
    assert _run(_pinging_without_hello(stream_scene)) < 3.0


async def _silent_sockets(scene_dir) -> dict:
    async with _serving(scene_dir, StreamOptions(crf=30), header_timeout=1.0) as (_, url):
        port = int(url.rsplit(":", 1)[1].split("/")[0])
        out = {}
        for name, first, trickle in (
            ("silent", b"", b""),
            ("trickling", b"GET /session HTTP/1.1\r\nHost: x\r\n", b"X-A: b\r\n"),
        ):
            reader, writer = await asyncio.open_connection("127.0.0.1", port)
            start = time.perf_counter()
            writer.write(first)
            while time.perf_counter() - start < 10:
                try:
                    data = await asyncio.wait_for(reader.read(1024), 0.3)
                except TimeoutError:
                    if trickle:
                        writer.write(trickle)
                    continue
                if not data:
                    break
            out[name] = time.perf_counter() - start
            writer.close()
        return out


def test_a_connection_that_never_completes_its_upgrade_is_closed(stream_scene):
    """Silent TCP sockets and trickled headers stayed open 160 s and more."""
    closed = _run(_silent_sockets(stream_scene))
    assert closed["silent"] < 3.0 and closed["trickling"] < 3.0, closed


def _run(coroutine):
    return asyncio.run(coroutine)


async def _one_after_another(scene_dir, sessions: int) -> int:
    async with (
        _serving(scene_dir, StreamOptions(crf=30)) as (server, url),
        aiohttp.ClientSession() as http,
    ):
        for _ in range(sessions):
            ws = await http.ws_connect(url)
            await ws.send_str(Hello(mode="client-background").model_dump_json())
            welcome, _ = await _first_message(ws)
            assert isinstance(welcome, Welcome)
            await ws.close()
            for _ in range(200):  # its end runs on the render thread
                if not server.admitted:
                    break
                await asyncio.sleep(0.05)
        return server.renderers.opened


def test_sessions_one_after_another_share_one_renderer(stream_scene):
    """A closed renderer kept 8-9 MB of native memory: the server's memory only grew
    (168 -> 830 MB over 91 sessions). Sessions now borrow renderers from a pool."""
    assert _run(_one_after_another(stream_scene, 3)) == 1


async def _reader_that_stops(scene_dir) -> tuple[float, list[str]]:
    """A client that says hello on a socket with a 4 KiB receive buffer and then never
    reads, against a server whose sockets send through 4 KiB buffers."""
    import base64
    import os
    import socket

    # No heartbeat: a peer that never reads never answers a ping either, and would be
    # dropped for that; here the send timeout is what is tested.
    config = ServerConfig(scene_dir, options=StreamOptions(crf=30), send_timeout=1.0)
    server = Server(replace(config, heartbeat=600.0))
    runner = server.runner()
    await runner.setup()
    listener = socket.socket()
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)  # accepted ones inherit
    listener.bind(("127.0.0.1", 0))
    await web.SockSite(runner, listener).start()
    client = socket.socket()
    client.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    client.setblocking(False)
    loop = asyncio.get_running_loop()
    try:
        await loop.sock_connect(client, listener.getsockname())
        key = base64.b64encode(os.urandom(16)).decode()
        upgrade = (
            "GET /session HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
            "Sec-WebSocket-Version: 13\r\n\r\n"
        )
        await loop.sock_sendall(client, upgrade.encode())
        await loop.sock_sendall(client, ws_frame(Hello(mode="client-background").model_dump_json()))
        start = time.perf_counter()
        while not server.sessions and time.perf_counter() - start < 60:
            await asyncio.sleep(0.02)
        start = time.perf_counter()  # set up: from here it sends, and nobody reads
        while server.admitted and time.perf_counter() - start < 60:
            await asyncio.sleep(0.05)
        return time.perf_counter() - start
    finally:
        client.close()
        await runner.cleanup()
        server.worker.close()


def test_a_client_that_stops_reading_loses_its_session_at_the_send_timeout(stream_scene, caplog):
    """Sends are bounded: a peer that stops reading (its buffers full) ends its session
    "client stopped reading" about a send timeout later (a send waited forever)."""
    with caplog.at_level("INFO", logger="revi.stream.server"):
        held = _run(_reader_that_stops(stream_scene))
    ended = [r.getMessage() for r in caplog.records if " ended: " in r.getMessage()]
    assert ended and ended[-1].endswith("client stopped reading"), ended
    assert held < 5.0, held


async def _moved(scene_dir) -> tuple[Welcome, list]:
    """A realtime session priced beside its frames, on the full cloud, whose client asks
    after frame 1 to move everything to itself for the rest of interval 0."""
    from revi.control.split import MODE_ORDER
    from revi.stream.manifest import Accepted, Bye, Manifest, Request
    from revi.stream.wire import unpack

    options = StreamOptions(rate="scene", prices="live", live_pricing=True)
    order = MODE_ORDER["client-background"]
    seen: list = []  # ("accepted", start, client) and ("frame", frame, chunk kinds)
    async with _serving(scene_dir, options) as (_, url), aiohttp.ClientSession() as http:
        ws = await http.ws_connect(url, max_msg_size=0)
        await ws.send_str(Hello(mode="client-background", realtime=True, pace=4).model_dump_json())
        welcome, _ = await _first_message(ws)
        ids, kinds = [a.id for a in welcome.assets], set()
        while True:
            msg = await ws.receive(timeout=300)
            if msg.type == aiohttp.WSMsgType.BINARY:
                chunk = unpack(msg.data)
                if chunk.type == ChunkType.END:
                    seen.append(("frame", chunk.frame, kinds))
                    kinds = set()
                    if chunk.frame == 1:
                        everything = Request(
                            interval=0, client=ids, server=[], order=order, move=True
                        )
                        await ws.send_str(everything.model_dump_json())
                elif chunk.type != ChunkType.MODEL:
                    kinds.add(chunk.type)
                continue
            message = parse_control(msg.data)
            if isinstance(message, Manifest):  # the full cloud, every interval
                cloud = Request(interval=message.interval, client=[], server=ids, order=order)
                await ws.send_str(cloud.model_dump_json())
            elif isinstance(message, Accepted):
                seen.append(("accepted", message.start, message.client))
            elif isinstance(message, Bye):
                break
        await ws.close()
    return welcome, seen


def test_a_move_takes_the_rest_of_the_interval_from_the_next_frame(stream_scene):
    """A move (a request for the rest of the interval streaming now) is taken at the
    next frame the server makes: an accepted message names that frame, and from it on
    the server sends no video, everything being on the client."""
    welcome, seen = _run(_moved(stream_scene))
    assert welcome.moves
    starts = [(i, s) for i, (kind, s, client) in enumerate(seen) if kind == "accepted" and s]
    assert len(starts) == 1, seen
    at, start = starts[0]
    assert 2 <= start < welcome.interval and seen[at][2] == [a.id for a in welcome.assets]
    frames = {f: kinds for kind, f, kinds in seen if kind == "frame"}
    video = {f for f, kinds in frames.items() if ChunkType.VIDEO in kinds}
    assert {0, 1} <= video and not video & set(range(start, welcome.interval)), seen
