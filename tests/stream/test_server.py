"""The server in this process, on 127.0.0.1: a session's setup does not block others."""

import asyncio
import contextlib
import time

import aiohttp
from aiohttp import web

from revi.stream.manifest import ErrorMessage, Hello, Welcome, parse_control
from revi.stream.server import Server, ServerConfig
from revi.stream.session import StreamOptions


@contextlib.asynccontextmanager
async def _serving(scene_dir, options: StreamOptions):
    """A server in this process on a free loopback port: (the server, its session URL)."""
    server = Server(ServerConfig(scene_dir, options=options))
    runner = web.AppRunner(server.app(), access_log=None)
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
        sent = time.perf_counter()
        welcome = asyncio.create_task(_first_message(first))
        await asyncio.sleep(0.3)  # the first session is being set up now
        second = await http.ws_connect(url)
        await second.send_str('{"type": "ack", "frame": 0}')  # not a hello
        error, answered = await _first_message(second)
        await second.close()
        hello_back, welcomed = await welcome
        await first.close()
    return {
        "error": error,
        "welcome": hello_back,
        "setup_s": welcomed - sent,
        "lead_s": welcomed - answered,
    }


def test_a_client_is_answered_while_another_session_is_set_up(stream_scene):
    r = asyncio.run(_two_clients(stream_scene))
    assert isinstance(r["welcome"], Welcome)
    assert isinstance(r["error"], ErrorMessage) and r["error"].code == "protocol"
    assert r["setup_s"] > 1.0, r  # the setup took long enough to block a loop visibly
    # The second client's answer came during the first one's setup, not after it.
    assert r["lead_s"] > 0.5, r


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
    async def reset(self, ws, session, hello):
        raise ConnectionResetError("Cannot write to closing transport")

    monkeypatch.setattr(Server, "_run", reset)  # the fault: the peer resets under a send
    async with (
        _serving(scene_dir, StreamOptions(crf=30)) as (server, url),
        aiohttp.ClientSession() as http,
    ):
        ws = await http.ws_connect(url)
        await ws.send_str(Hello(mode="client-background").model_dump_json())
        await ws.receive(timeout=120)
        await ws.close()
    assert not server.sessions


def test_a_reset_connection_is_logged_as_a_disconnect(stream_scene, monkeypatch, caplog):
    """A peer that resets the connection ends its session as a disconnect, one line, no
    traceback (it was an unhandled ConnectionResetError, logged as the end of the clip)."""
    with caplog.at_level("INFO", logger="revi.stream.server"):
        asyncio.run(_reset_mid_session(stream_scene, monkeypatch))
    ended = [r for r in caplog.records if "ended" in r.getMessage()]
    assert len(ended) == 1 and ended[0].getMessage().endswith("client disconnected")
    assert not any(r.exc_info for r in caplog.records)
