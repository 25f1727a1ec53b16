"""`revi play`: a REVI client over WebSocket, from handshake to the files of --out."""

from __future__ import annotations

import asyncio
import ssl
import time
from concurrent.futures import Executor, ThreadPoolExecutor
from pathlib import Path

import aiohttp

from revi.scene.host import scene_hash
from revi.scene.scene import Scene
from revi.stream.client import ClientPipeline, PlayOptions, clock
from revi.stream.evaluate import (
    MetricsLog,
    RunSummary,
    claim_run_folder,
    evaluate,
    write_outputs,
)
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
from revi.stream.playout import Playout
from revi.stream.wire import (
    HEADER,
    HEARTBEAT,
    MAX_CONTROL_TEXT,
    MAX_PAYLOAD,
    ChunkType,
    ProtocolError,
    ServerTimes,
    StreamError,
    unpack,
)

RECEIVE_TIMEOUT = 120.0  # the server renders a whole probe between messages
MAX_GRACE = 60.0  # the longest a client tries to resume, whatever the server's welcome says


def play(
    url: str,
    scene_dir: str | Path,
    out: str | Path,
    options: PlayOptions,
    token: str | None = None,
    reference_cache: Path | None = None,
    cafile: Path | None = None,
    overwrite: bool = False,
) -> RunSummary:
    """Run one session to its end; write DIR/composite.mp4, metrics.jsonl, summary.json
    and return the summary (`reference_cache`: see `evaluate`; `cafile`: a certificate
    to trust for wss://, besides the system's; `overwrite`: replace a run already in
    `out`, which is refused otherwise)."""
    return asyncio.run(
        play_async(url, scene_dir, out, options, token, reference_cache, cafile, overwrite)
    )


async def play_async(
    url: str,
    scene_dir: str | Path,
    out: str | Path,
    options: PlayOptions,
    token: str | None = None,
    reference_cache: Path | None = None,
    cafile: Path | None = None,
    overwrite: bool = False,
) -> RunSummary:
    claim_run_folder(Path(out), overwrite)
    scene_dir = Path(scene_dir)
    from revi import render

    scene = Scene.load(scene_dir)
    loop = asyncio.get_running_loop()
    # The client's renderer lives on the render thread, where every frame is drawn;
    # opened before connecting (pipelines compile here, not live), closed however the
    # session ends, a refused connection included. A full-cloud client draws nothing
    # live: its pipeline opens one for the evaluation only.
    frames = _render_thread()
    renderer = None
    if not options.full_cloud:
        renderer = await loop.run_in_executor(frames, render.open, scene)
    pipe = None
    try:
        started = time.perf_counter()
        pipe = await _stream(url, scene_dir, scene, out, options, token, cafile, renderer, frames)
        seconds = time.perf_counter() - started
        summary, reference = await loop.run_in_executor(
            frames, evaluate, pipe, seconds, reference_cache
        )
        write_outputs(pipe, summary, reference, Path(out))
        return summary
    finally:
        if pipe is not None:
            await loop.run_in_executor(frames, pipe.close)
        if renderer is not None:
            await loop.run_in_executor(frames, renderer.close)


_RENDER_THREAD: list[Executor] = []


def _render_thread() -> Executor:
    """The process's one thread for the clients' drawing: pygfx shares one wgpu device
    per process, and two threads drawing on it at once corrupt each other's frames (two
    clients in one process: a composite's VMAF fell from 99 to 79)."""
    if not _RENDER_THREAD:
        _RENDER_THREAD.append(ThreadPoolExecutor(max_workers=1, thread_name_prefix="revi-draw"))
    return _RENDER_THREAD[0]


async def _stream(url, scene_dir, scene, out, options, token, cafile, renderer, frames):
    """The session from the handshake to the bye (and any resumes): its pipeline."""
    local_hash = scene_hash(scene_dir)
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    async with aiohttp.ClientSession() as http:

        def connect():
            return _connect(http, url, headers, cafile)

        ws = await connect()
        try:
            await ws.send_str(_hello(options).model_dump_json())
            welcome = await _expect_welcome(ws)
            if welcome.scene_hash != local_hash:
                raise StreamError(
                    f"{scene_dir} is not the server's scene {welcome.scene!r} "
                    "(content hash differs)"
                )
            if sorted(a.id for a in welcome.assets) != sorted(scene.assets):
                raise ProtocolError("the welcome's assets are not the local scene's")
            pipe = ClientPipeline(welcome, scene, options, renderer)
            log = MetricsLog(Path(out) / "metrics.jsonl")
            try:
                while True:
                    try:
                        await _session(ws, pipe, log, frames)
                        return pipe
                    except (_Dropped, ConnectionError, aiohttp.ClientConnectionError):
                        await ws.close()
                        ws = await _resume(connect, pipe)
            finally:
                log.close()
        finally:
            await ws.close()


def _hello(options: PlayOptions, resume: str | None = None) -> Hello:
    return Hello(
        mode=options.mode,
        realtime=options.realtime,
        pace=options.pace,
        full_cloud=options.full_cloud,
        resume=resume,
        codecs=(options.codec,),
    )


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
            max_msg_size=HEADER.size + MAX_PAYLOAD,
            heartbeat=HEARTBEAT,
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
    token, within = pipe.welcome.resume_token, min(pipe.welcome.grace, MAX_GRACE)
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
        await ws.send_str(_hello(pipe.options, token).model_dump_json())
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
    if msg.type == aiohttp.WSMsgType.TEXT and len(msg.data) > MAX_CONTROL_TEXT:
        raise ProtocolError(f"a {len(msg.data)}-character control message: too long")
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


async def _session(ws, pipe: ClientPipeline, log: MetricsLog, frames: Executor) -> None:
    """The session's messages, read as they come (a live client stamps each frame's
    arrival then) and handled in order, each frame's decoding, drawing and composing on
    the `frames` thread (the renderer's), so that receiving overlaps them."""
    inbox: asyncio.Queue = asyncio.Queue()
    reader = asyncio.create_task(_read_all(ws, inbox))
    try:
        await _handle_all(ws, pipe, log, inbox, frames)
    finally:
        reader.cancel()


async def _read_all(ws, inbox: asyncio.Queue) -> None:
    """Every message with its arrival time, then what ended the reading."""
    try:
        while True:
            msg = await _receive(ws)
            await inbox.put((msg, clock()))
    except Exception as err:  # _Dropped, a lost connection: raised where it is taken
        await inbox.put(err)


async def _handle_all(ws, pipe: ClientPipeline, log: MetricsLog, inbox, frames) -> None:
    loop = asyncio.get_running_loop()
    options = pipe.options
    playout = Playout(options.pace or pipe.welcome.fps) if options.realtime else None
    while True:
        item = await inbox.get()
        if isinstance(item, BaseException):
            raise item
        msg, arrived = item
        if msg.type == aiohttp.WSMsgType.BINARY:
            chunk = unpack(msg.data)
            if chunk.type == ChunkType.MODEL:
                pipe.add_model(chunk)
            elif chunk.type != ChunkType.END:
                pipe.on_chunk(chunk)
            else:
                record = await loop.run_in_executor(
                    frames, _show_frame, pipe, chunk, playout, arrived
                )
                if playout is None:
                    await ws.send_str(Ack(frame=record.frame).model_dump_json())
                elif (move := pipe.on_arrival(record)) is not None:
                    await ws.send_str(move.model_dump_json())
            continue
        message = parse_control(msg.data)
        if isinstance(message, Manifest):
            await ws.send_str(pipe.on_manifest(message).model_dump_json())
        elif isinstance(message, Accepted):
            pipe.on_accepted(message)
        elif isinstance(message, IntervalEnd):
            pipe.on_interval_end(message.interval)
            log.interval(pipe, message.interval)
        elif isinstance(message, ErrorMessage):
            if message.fatal:
                raise StreamError(f"server error ({message.code}): {message.message}")
            pipe.errors.append(message)
        elif isinstance(message, Bye):
            pipe.on_bye(message)
            return
        else:
            raise ProtocolError(f"unexpected {message.type} message")


def _show_frame(pipe: ClientPipeline, chunk, playout: Playout | None, arrived: float):
    """A frame's END: the frame decoded and, unless it is late, drawn and composed; live,
    timed on the playout's clocks."""
    if playout is None:
        return pipe.on_chunk(chunk)
    arrival = playout.arrive(chunk.frame, arrived, ServerTimes.unpack(chunk.payload))
    late = playout.late(chunk.frame, clock())  # as it comes to be drawn
    record = pipe.on_chunk(chunk, late, arrival)
    record.due_s = playout.due(chunk.frame)
    if not record.late:
        record.display_s = playout.seconds(clock())
        record.latency_ms = 1000 * (record.display_s - record.due_s)
    return record
