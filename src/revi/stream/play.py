"""`revi play`: a REVI client over WebSocket, from handshake to the files of --out."""

from __future__ import annotations

import asyncio
import ssl
import time
from pathlib import Path

import aiohttp

from revi.scene.host import scene_hash
from revi.scene.scene import Scene
from revi.stream.client import ClientPipeline, PlayOptions, clock
from revi.stream.evaluate import MetricsLog, RunSummary, evaluate, write_outputs
from revi.stream.manifest import (
    Accepted,
    Ack,
    Bye,
    ErrorMessage,
    Hello,
    IntervalEnd,
    Manifest,
    Welcome,
    parse_control,
)
from revi.stream.wire import ChunkType, ProtocolError, StreamError, unpack

RECEIVE_TIMEOUT = 120.0  # the server renders a whole probe between messages


def play(
    url: str,
    scene_dir: str | Path,
    out: str | Path,
    options: PlayOptions,
    token: str | None = None,
    reference_cache: Path | None = None,
    cafile: Path | None = None,
) -> RunSummary:
    """Run one session to its end; write DIR/composite.mp4, metrics.jsonl, summary.json
    and return the summary (`reference_cache`: see `evaluate`; `cafile`: a certificate
    to trust for wss://, besides the system's)."""
    return asyncio.run(play_async(url, scene_dir, out, options, token, reference_cache, cafile))


async def play_async(
    url: str,
    scene_dir: str | Path,
    out: str | Path,
    options: PlayOptions,
    token: str | None = None,
    reference_cache: Path | None = None,
    cafile: Path | None = None,
) -> RunSummary:
    scene_dir = Path(scene_dir)
    from revi import render

    scene = Scene.load(scene_dir)
    # Opened before connecting (pipelines compile here, not live), closed however the
    # session ends, a refused connection included.
    with render.open(scene) as renderer:
        local_hash = scene_hash(scene_dir)
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        started = time.perf_counter()
        async with aiohttp.ClientSession() as http:

            def connect():
                return _connect(http, url, headers, cafile)

            ws = await connect()
            try:
                await ws.send_str(
                    Hello(mode=options.mode, realtime=options.realtime).model_dump_json()
                )
                welcome = await _expect_welcome(ws)
                if welcome.scene_hash != local_hash:
                    raise StreamError(
                        f"{scene_dir} is not the server's scene {welcome.scene!r} "
                        "(content hash differs)"
                    )
                pipe = ClientPipeline(welcome, scene, options, renderer)
                log = MetricsLog(Path(out) / "metrics.jsonl")
                try:
                    while True:
                        try:
                            await _session(ws, pipe, log)
                            break
                        except (_Dropped, ConnectionError, aiohttp.ClientConnectionError):
                            await ws.close()
                            ws = await _resume(connect, pipe)
                finally:
                    log.close()
            finally:
                await ws.close()
        try:
            summary, reference = evaluate(pipe, time.perf_counter() - started, reference_cache)
            write_outputs(pipe, summary, reference, Path(out))
        finally:
            pipe.close()
        return summary


class _Dropped(Exception):
    """The connection closed before the session's end, with no error from the server."""


class _Unreachable(StreamError):
    """The server could not be connected to."""


class _NotYetKept(StreamError):
    """A resume the server does not know (yet: it notices a drop at its next send)."""


async def _connect(http, url: str, headers: dict, cafile: Path | None):
    try:
        return await http.ws_connect(
            _session_url(url),
            headers=headers,
            max_msg_size=64 << 20,
            ssl=ssl.create_default_context(cafile=cafile) if cafile else True,
        )
    except aiohttp.WSServerHandshakeError as err:
        if err.status == 401:
            raise StreamError(
                "the server refused the session: missing or wrong token (HTTP 401)"
            ) from None
        raise StreamError(f"the server refused the session: HTTP {err.status}") from None
    except aiohttp.ClientConnectorCertificateError as err:
        why = getattr(err.certificate_error, "verify_message", err.certificate_error)
        raise StreamError(
            f"the server's certificate is not trusted ({why}); give --cafile"
        ) from None
    except aiohttp.ClientError as err:
        raise _Unreachable(f"cannot reach {url}: {err}") from None


async def _resume(connect, pipe: ClientPipeline):
    """A new connection that resumes the dropped session at its next interval, tried for
    as long as the server said it keeps a dropped session (its welcome's grace)."""
    token, within = pipe.welcome.resume_token, pipe.welcome.grace
    if not token or within <= 0:
        raise StreamError("the server closed the session before its end")
    deadline, pause = time.monotonic() + within, 0.2
    while time.monotonic() < deadline:
        try:
            ws = await connect()
        except _Unreachable:
            await asyncio.sleep(pause)
            pause = min(2 * pause, 2.0)
            continue
        options = pipe.options
        hello = Hello(mode=options.mode, realtime=options.realtime, resume=token)
        await ws.send_str(hello.model_dump_json())
        try:
            pipe.resume(await _expect_welcome(ws))
            return ws
        except _NotYetKept:  # the server has not noticed the drop yet: ask again
            await ws.close()
            await asyncio.sleep(pause)
    raise StreamError(
        f"the connection dropped and the server could not be reached again within {within:g} s"
    )


def _session_url(url: str) -> str:
    return url if url.rstrip("/").endswith("/session") else url.rstrip("/") + "/session"


async def _receive(ws):
    msg = await ws.receive(timeout=RECEIVE_TIMEOUT)
    if msg.type in (
        aiohttp.WSMsgType.CLOSE,
        aiohttp.WSMsgType.CLOSED,
        aiohttp.WSMsgType.CLOSING,
        aiohttp.WSMsgType.ERROR,
    ):
        raise _Dropped()
    return msg


async def _expect_welcome(ws) -> Welcome:
    try:
        msg = await _receive(ws)
    except _Dropped:
        raise StreamError("the server closed the session before its end") from None
    if msg.type != aiohttp.WSMsgType.TEXT:
        raise ProtocolError("expected the welcome message first")
    message = parse_control(msg.data)
    if isinstance(message, ErrorMessage):
        error = _NotYetKept if message.code == "unknown-session" else StreamError
        raise error(f"server error ({message.code}): {message.message}")
    if not isinstance(message, Welcome):
        raise ProtocolError(f"expected a welcome, got {message.type}")
    return message


async def _session(ws, pipe: ClientPipeline, log: MetricsLog) -> None:
    t0 = first = None
    fps = pipe.welcome.fps
    while True:
        msg = await _receive(ws)
        if msg.type == aiohttp.WSMsgType.BINARY:
            chunk = unpack(msg.data)
            if chunk.type == ChunkType.MODEL:
                pipe.add_model(chunk)
                continue
            late, arrival = False, None
            if pipe.options.realtime and chunk.type == ChunkType.END:
                now = clock()
                if t0 is None:  # the playout clock starts with the first frame
                    t0 = first = now - chunk.frame / fps
                arrival = now - first  # raw, for the link meter
                lag = now - (t0 + chunk.frame / fps)
                late = lag > 1 / fps  # a frame of slack
                if late:  # a stall: skip this frame, play on from it, later by the lag
                    t0 += lag
            record = pipe.on_chunk(chunk, late, arrival)
            if record is not None and not pipe.options.realtime:
                await ws.send_str(Ack(frame=record.frame).model_dump_json())
            continue
        message = parse_control(msg.data)
        if isinstance(message, Manifest):
            await ws.send_str(pipe.on_manifest(message).model_dump_json())
        elif isinstance(message, Accepted):
            pipe.on_accepted(message)
        elif isinstance(message, IntervalEnd):
            pipe.on_interval_end()
            log.interval(pipe)
        elif isinstance(message, ErrorMessage):
            if message.fatal:
                raise StreamError(f"server error ({message.code}): {message.message}")
            pipe.errors.append(message)
        elif isinstance(message, Bye):
            return
        else:
            raise ProtocolError(f"unexpected {message.type} message")
