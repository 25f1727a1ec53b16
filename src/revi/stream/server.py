"""`revi serve`: the REVI server over WebSocket (aiohttp).

GET /session is the session (a WebSocket); the browser page and the scene's files are
served beside it (`revi.stream.page`). The handshake must carry `Authorization: Bearer
TOKEN` when the server has a token (a browser: the subprotocol `revi.token.TOKEN`);
otherwise it answers HTTP 401 and never upgrades. Each connection is a session with its
own renderer, encoders and split. The sessions' blocking work (setup: renderer, CRF
search, probe; manifests and frames) runs on one render thread, so the event loop stays
free: a client that connects while another session is being set up is answered at once.
One thread, not one per session: pygfx shares one wgpu device, and two sessions
rendering on two threads at once corrupted each other's frames (a composite's VMAF fell
from 99 to 86). A live session's pricing runs beside its frames in the pricer process
(`revi.stream.live`, `revi.stream.pricer`), started with the server's first live
session.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import itertools
import json
import logging
import secrets
import ssl
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from aiohttp import WSMsgType, web

from revi.compaction.codebook import default_cache, load_host
from revi.render.pool import RendererPool
from revi.scene.errors import printable
from revi.stream.live import Cpu, LiveStream
from revi.stream.manifest import Ack, Bye, ErrorMessage, Hello, IntervalEnd, Request, parse_control
from revi.stream.page import Page
from revi.stream.pricer import Pricer
from revi.stream.session import RequestError, ServerSession, SetupMemo, StreamOptions
from revi.stream.wire import HEARTBEAT, Chunk, ProtocolError

REQUEST_TIMEOUT = 30.0
SILENCE_TIMEOUT = 120.0  # a client silent this long after a frame is gone
HELLO_TIMEOUT = 10.0  # from the upgrade to the hello: no session, no renderer before it
# From the TCP connection to a complete upgrade request: a silent socket or one that
# trickles its headers is closed after this (aiohttp's keep-alive timer, which runs from
# the connection's start; its default is an hour).
HEADER_TIMEOUT = 10.0
SEND_TIMEOUT = 30.0  # a send that cannot go out this long: the client stopped reading
MAX_SESSIONS = 8  # sessions at once (about 12 MB each at 96x54); more are told `busy`
# A client sends hellos, requests, acks and pings: a request naming 10,000 assets of 40
# characters is 0.5 MB. Larger messages close the connection (1009, message too big)
# before they are parsed; it was 64 MiB, and a 16 MiB name came back in the error.
MAX_CLIENT_MESSAGE = 1 << 20
# A session whose connection drops is kept this long for its client to resume it (at
# the next interval), with its renderer and its place among max_sessions.
GRACE = 10.0
# Sessions waiting for the render thread to set them up, at most; a client that leaves
# frees its place at once, so dropped hellos cannot fill the queue.
MAX_SETUPS = 4
REFUSAL_DELAY, REFUSAL_MAX, REFUSAL_WINDOW = 0.05, 2.0, 60.0  # seconds
REFUSAL_PEERS = 10_000  # addresses remembered, at most
PRICER_START = 120.0  # seconds a live session waits for the pricer to load, at most
TOKEN_PROTOCOL = "revi.token."  # a browser's token, as a WebSocket subprotocol
log = logging.getLogger("revi.stream.server")


@dataclass
class ServerConfig:
    scene_dir: Path
    host: str = "127.0.0.1"
    port: int = 8765
    token: str | None = None
    request_timeout: float = REQUEST_TIMEOUT
    options: StreamOptions = field(default_factory=StreamOptions)
    max_sessions: int = MAX_SESSIONS
    hello_timeout: float = HELLO_TIMEOUT
    header_timeout: float = HEADER_TIMEOUT
    silence_timeout: float = SILENCE_TIMEOUT
    send_timeout: float = SEND_TIMEOUT
    grace: float = GRACE
    heartbeat: float = HEARTBEAT
    cert: Path | None = None  # TLS: the certificate chain (PEM) and its key; wss://
    key: Path | None = None

    def tls(self) -> ssl.SSLContext | None:
        """The server's TLS context, or None without a certificate."""
        if self.cert is None:
            return None
        context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
        context.load_cert_chain(self.cert, self.key)
        return context


class _Closed(Exception):
    """The client closed the connection (a close frame): the session ends quietly."""


class _Lost(Exception):
    """The connection was lost without a close: the session is kept for a resume."""


class _Stalled(Exception):
    """A send could not go out in time: the client stopped reading."""


class _Gone(Exception):
    """The client left before its welcome: its setup is skipped or undone, not kept."""


@dataclass
class _Progress:
    """Where a session's stream is: the interval being sent, and the resume token its
    client holds (None until a welcome went out: nothing to resume with)."""

    interval: int = 0
    token: str | None = None


@dataclass
class _Kept:
    """A dropped session in its grace period: where it goes on, and its expiry."""

    session: ServerSession
    next_interval: int
    expiry: asyncio.TimerHandle | None = None


class Refusals:
    """Wrong tokens (a session token or a resume token) by peer address: each refusal
    waits longer before it is answered (REFUSAL_DELAY, doubling to at most REFUSAL_MAX
    within REFUSAL_WINDOW s), its connection is closed, and a peer's refusals are logged
    at most once every REFUSAL_WINDOW s. Before, one connection got 1,546 answers a
    second and the server said nothing."""

    def __init__(self) -> None:
        self.peers: dict[str, list[float]] = {}  # address -> [count, since, last logged]

    async def count(self, request: web.Request, why: str) -> None:
        peer, now = request.remote or "-", time.monotonic()
        count, since, logged = self.peers.pop(peer, [0, now, -REFUSAL_WINDOW])
        if now - since > REFUSAL_WINDOW:
            count, since = 0, now
        count += 1
        if now - logged >= REFUSAL_WINDOW:
            log.warning("%s from %s (%d in %.0f s)", why, peer, count, now - since)
            logged = now
        self.peers[peer] = [count, since, logged]  # the most recent last
        while len(self.peers) > REFUSAL_PEERS:  # bounded: the longest quiet go first
            del self.peers[next(iter(self.peers))]
        await asyncio.sleep(min(REFUSAL_DELAY * 2 ** (count - 1), REFUSAL_MAX))

    async def refuse(self, request: web.Request, why: str) -> web.Response:
        """HTTP 401, after the peer's delay, on a connection then closed."""
        await self.count(request, why)
        return web.Response(status=401, text=f"{why}\n", headers={"Connection": "close"})


class _Worker:
    """The render thread: blocking calls, awaited from the event loop."""

    def __init__(self) -> None:
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="revi-render")

    async def run(self, fn, *args):
        return await asyncio.get_running_loop().run_in_executor(self.pool, fn, *args)

    def close(self) -> None:
        self.pool.shutdown(wait=False)


class Server:
    def __init__(self, config: ServerConfig):
        self.config = config
        self.host = load_host(config.scene_dir, default_cache())
        self._ids = itertools.count(1)
        self.sessions: dict[str, ServerSession] = {}
        self.admitted = 0  # hellos admitted and not yet ended (set up, streaming, kept)
        self.setting_up = 0  # admitted hellos whose setup has not finished
        self.refusals = Refusals()
        self.kept: dict[str, _Kept] = {}  # dropped sessions in their grace, by token
        self.worker = _Worker()
        self.renderers = RendererPool(self.host.scene)  # at most max_sessions ever open
        self.memo = SetupMemo()  # what every session's setup measures alike, once
        self.pricer: Pricer | None = None  # live sessions' pricing, started with the first

    def app(self) -> web.Application:
        app = web.Application()
        app.router.add_get("/session", self.handle)
        Page(self.config.scene_dir, self._authorised, self.refusals.refuse).add_routes(app)
        return app

    def runner(self) -> web.AppRunner:
        """The app's runner, with the timeout on a connection's upgrade request."""
        return web.AppRunner(
            self.app(), access_log=None, keepalive_timeout=self.config.header_timeout
        )

    def _authorised(self, request: web.Request) -> bool:
        """Whether `request` carries the token: `Authorization: Bearer TOKEN`, or (a
        browser's WebSocket, which cannot set headers) the subprotocol
        `revi.token.TOKEN` beside `revi`."""
        if self.config.token is None:
            return True
        given = request.headers.get("Authorization", "")
        if hmac.compare_digest(given.encode(), f"Bearer {self.config.token}".encode()):
            return True
        expected = f"{TOKEN_PROTOCOL}{self.config.token}".encode()
        offered = request.headers.get("Sec-WebSocket-Protocol", "").split(",")
        return any(hmac.compare_digest(p.strip().encode(), expected) for p in offered)

    async def handle(self, request: web.Request) -> web.StreamResponse:
        if not self._authorised(request):
            return await self.refusals.refuse(request, "missing or wrong session token")
        ws = web.WebSocketResponse(
            max_msg_size=MAX_CLIENT_MESSAGE, heartbeat=self.config.heartbeat, protocols=("revi",)
        )
        await ws.prepare(request)
        cpu = Cpu()
        session, name, admitted, lost = None, "-", False, False
        progress = _Progress()
        reason = "end of clip"
        try:
            hello = await self.receive(ws, Hello, timeout=self.config.hello_timeout)
            if hello.resume is not None:
                held = self.kept.pop(hello.resume, None)
                if held is None:
                    reason = "unknown resume token"
                    await self.refusals.count(request, reason)
                    await self.send_error(
                        ws, "unknown-session", "no session to resume (its grace ran out?)", True
                    )
                    return ws
                held.expiry.cancel()
                session, admitted, progress.interval = held.session, True, held.next_interval
                log.info("session %s resumed at interval %d", session.id, progress.interval)
            else:
                if not self._make_room():
                    reason = "busy"
                    await self.send_error(ws, "busy", self._busy_reason(), fatal=True)
                    return ws
                self.admitted += 1
                admitted, name = True, f"s{next(self._ids)}"
                session = await self._set_up(ws, hello, name)
            await self._run(ws, session, hello, progress, cpu, request.transport)
        except _Gone:
            reason = "client left before its welcome"
        except _Closed:
            reason = "client closed the connection"
        except _Lost:
            reason, lost = "connection lost", True
        except ConnectionError:  # reset or aborted under a send: not a server fault
            reason, lost = "client disconnected", True
        except _Stalled:
            reason = "client stopped reading"
        except TimeoutError:
            reason = "client went silent"
        except ProtocolError as err:
            reason = f"protocol error: {err}"
            await self.send_error(ws, "protocol", str(err), fatal=True)
        finally:
            # Kept only if its client holds a token (its welcome went out) to resume with.
            if lost and session is not None and progress.token and self.config.grace > 0:
                self._keep(session, progress.token, progress.interval + 1, reason)
            else:
                log.info("session %s ended: %s", session.id if session else name, reason)
                self.admitted -= admitted
                if session is not None:
                    await self._close(session)
            await ws.close()
        return ws

    def _make_room(self) -> bool:
        """Whether a new session may begin: a free place among max_sessions (one held by
        a dropped session is freed for it, the oldest first) and few setups waiting."""
        if self.admitted >= self.config.max_sessions and self.kept:
            oldest = next(iter(self.kept))
            self._end_kept(oldest, "its place went to a new client")
        return self.admitted < self.config.max_sessions and self.setting_up < MAX_SETUPS

    def _busy_reason(self) -> str:
        if self.setting_up >= MAX_SETUPS:
            return f"{self.setting_up} sessions are being set up: try again later"
        return f"{self.admitted} sessions already: try again later"

    async def _set_up(self, ws, hello: Hello, session_id: str) -> ServerSession:
        """A new session for `hello`, set up on the render thread while its client stays
        connected: one that leaves before its setup begins is skipped (`_Gone`), one that
        leaves during it is closed when it is done, and neither is kept (no welcome, no
        token). The wait counts against MAX_SETUPS until the client leaves."""
        live_pricing = self.config.options.live_pricing
        if hello.realtime and not hello.full_cloud and live_pricing and not self.pricer:
            # Once per server, for its live sessions: it loads while this sets up.
            self.pricer = Pricer(self.host)
        log.info("session %s began: %s, %s", session_id, hello.mode, hello.codecs[0])
        gone = threading.Event()

        def setup() -> ServerSession:
            if gone.is_set():
                raise _Gone()
            return ServerSession(
                self.host,
                session_id,
                hello.mode,
                self.config.options,
                self.renderers,
                hello.full_cloud,
                self.memo,
                hello.codecs[0],  # this server encodes every codec a hello may name
                hello.realtime,
            )

        self.setting_up += 1
        made = asyncio.ensure_future(self.worker.run(setup))
        watch = asyncio.ensure_future(ws.receive())
        try:
            await asyncio.wait({made, watch}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            self.setting_up -= 1
            watch.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await watch
        if made.done():
            session = made.result()
            self.sessions[session_id] = session
            return session
        gone.set()  # skipped if it has not begun; closed when done if it has
        made.add_done_callback(self._close_orphan)
        message = watch.result()
        if message.type in (WSMsgType.TEXT, WSMsgType.BINARY):
            raise ProtocolError("a message before the welcome")
        if isinstance(ws.exception(), asyncio.TimeoutError):  # no pong: silent, not gone
            raise TimeoutError()
        raise _Gone()

    def _close_orphan(self, made: asyncio.Future) -> None:
        """A setup whose client left while it ran: closed, never streamed."""
        if not made.cancelled() and made.exception() is None:
            asyncio.ensure_future(self._close(made.result()))

    def _keep(self, session: ServerSession, token: str, next_interval: int, why: str) -> None:
        """A dropped session, kept `grace` seconds for its client to resume it."""
        held = _Kept(session, next_interval)
        loop = asyncio.get_running_loop()
        held.expiry = loop.call_later(
            self.config.grace, self._end_kept, token, "not resumed within its grace"
        )
        self.kept[token] = held
        log.info("session %s dropped (%s): kept %.0f s", session.id, why, self.config.grace)

    def _end_kept(self, token: str, why: str) -> None:
        held = self.kept.pop(token, None)
        if held is not None:
            held.expiry.cancel()
            log.info("session %s ended: %s", held.session.id, why)
            self.admitted -= 1
            asyncio.ensure_future(self._close(held.session))

    async def _close(self, session: ServerSession) -> None:
        self.sessions.pop(session.id, None)
        await self.worker.run(session.close)

    async def _run(
        self, ws, session: ServerSession, hello: Hello, progress, cpu: Cpu, transport=None
    ) -> None:
        """Stream the session from interval `progress.interval` (0, or where a resumed one
        goes on: the welcome again, no models, every encoder restarted on a keyframe);
        `progress.interval` follows the interval being sent. Every welcome carries a new
        resume token: a token is good once."""
        first_interval = progress.interval
        token = secrets.token_urlsafe(16)
        welcome = session.welcome().model_copy(
            update={"resume_token": token, "grace": self.config.grace}
        )
        # Live pricing reads the client's messages beside the frames: a move among them.
        beside = hello.realtime and session.options.live_pricing and not session.full_cloud
        welcome = welcome.model_copy(update={"moves": beside})
        if first_interval:
            welcome = welcome.model_copy(update={"resumed_at": first_interval})
            await self.worker.run(session.restart_streams)
        await self.send(ws, welcome)
        progress.token = token
        if not first_interval:
            for chunk in session.model_chunks():
                await self.send_bytes(ws, chunk.pack())
        stream = None
        if hello.realtime:
            stream = LiveStream(self, ws, session, hello.pace, beside, transport)
        if stream is not None and self.pricer is not None:  # part of the setup, not live
            await asyncio.get_running_loop().run_in_executor(
                None, self.pricer.ready.wait, PRICER_START
            )
        try:
            await self._intervals(ws, session, first_interval, progress, cpu, stream)
        finally:
            if stream is not None:
                stream.close()
        counts = ("dropped", "held", "moves", "missed", "unpriced")
        dropped, held, moves, missed, unpriced = (
            (getattr(stream, name) for name in counts) if stream else (0,) * len(counts)
        )
        pricing = await stream.finish() if stream else 0.0
        await self.send(
            ws,
            Bye(
                frames=self.host.scene.frames,
                server_cpu_s=cpu.total() + pricing,
                pricing_cpu_s=pricing,
                server_setup_cpu_s=cpu.setup,
                dropped_frames=dropped,
                held_frames=held,
                moves=moves,
                prices_missed=missed,
                unpriced=unpriced,
            ),
        )

    async def _intervals(self, ws, session, first_interval, progress, cpu, stream) -> None:
        """Every interval from `first_interval`: its split, its frames, its end; live
        (`stream`) or in virtual time (each frame waits for the last one's ack)."""
        for index, (first, end) in enumerate(self.host.intervals()):
            if index < first_interval:
                continue
            progress.interval = index
            if stream is not None and stream.beside and index > first_interval:
                accepted = await stream.begin(index)
            else:  # virtual time, a live session's first interval, or live pricing
                # on the frames' path (the default for now): the frames wait
                if not session.full_cloud and (
                    index % session.options.refresh == 0 or index == first_interval
                ):
                    await self.send(ws, await self.worker.run(session.make_manifest, index))
                    await self._take_request(ws, session)
                accepted = await self.worker.run(session.begin_interval, index)
                cpu.setup_done()
            await self.send(ws, accepted)
            sent = {"video": 0, "mask": 0, "weights": 0, "shadow": 0, "state": 0}
            session.render_seconds.clear()
            if stream is not None:
                await stream.frames(index, first, end, sent)
            else:
                for frame in range(first, end):
                    for chunk in await self.worker.run(session.frame_chunks, frame):
                        await self.send_chunk(ws, chunk, sent)
                    await self._await_ack(ws, frame)
                    await asyncio.sleep(0)  # let other sessions run
            seconds = session.render_seconds
            ms = 1000 * sum(seconds) / len(seconds) if seconds else 0.0
            await self.send(ws, IntervalEnd(interval=index, server_render_ms=ms, bytes=sent))

    async def send_chunk(self, ws, chunk: Chunk, sent: dict[str, int]) -> None:
        name = chunk.type.name.lower()
        if name in sent:
            sent[name] += len(chunk.payload)
        await self.send_bytes(ws, chunk.pack())

    async def _await_ack(self, ws, frame: int) -> None:
        """Virtual time: wait until the client has shown `frame`. A request that comes
        after its interval started is refused (the split was kept) and not fatal."""
        while True:
            message = await self.receive(ws, (Ack, Request), timeout=self.config.silence_timeout)
            if isinstance(message, Request):
                await self.send_error(
                    ws,
                    "late-request",
                    f"the request for interval {message.interval} came after its frames began",
                )
                continue
            if message.frame != frame:
                raise ProtocolError(f"ack for frame {message.frame}, expected {frame}")
            return

    async def _take_request(self, ws, session: ServerSession) -> None:
        """Wait for the interval's request; on a timeout or a bad request, keep the last
        split (and say why, for a bad one)."""
        try:
            request = await self.receive(ws, Request, timeout=self.config.request_timeout)
        except TimeoutError:
            return
        except ProtocolError as err:
            await self.send_error(ws, "bad-request", str(err))
            return
        try:
            session.apply(request)
        except RequestError as err:
            await self.send_error(ws, err.code, str(err))

    async def receive(self, ws, kind, timeout: float | None):
        """The next message, within `timeout` seconds of the call: a deadline, which the
        pings that aiohttp answers inside `receive` do not push back (its own timeout
        restarted at each ping: a client pinging every 10 s held its session forever)."""
        async with asyncio.timeout(timeout):
            msg = await ws.receive()
        if msg.type in (WSMsgType.CLOSE, WSMsgType.CLOSING):
            raise _Closed()
        if msg.type in (WSMsgType.CLOSED, WSMsgType.ERROR):
            raise _Lost()
        kinds = kind if isinstance(kind, tuple) else (kind,)
        names = " or ".join(k.__name__ for k in kinds)
        if msg.type != WSMsgType.TEXT:
            raise ProtocolError(f"expected a {names} text message, got {msg.type.name}")
        message = parse_control(msg.data)
        if not isinstance(message, kinds):
            raise ProtocolError(f"expected a {names}, got {message.type}")
        return message

    async def send(self, ws, message) -> None:
        _check_open(ws)
        await self._bounded(ws.send_str(message.model_dump_json()))

    async def send_bytes(self, ws, data: bytes) -> None:
        _check_open(ws)
        await self._bounded(ws.send_bytes(data))

    async def _bounded(self, sending) -> None:
        """A send that must go out within the send timeout: a client that stops reading
        fills the socket's buffers, and a realtime session never reads during frames."""
        try:
            async with asyncio.timeout(self.config.send_timeout):
                await sending
        except TimeoutError:
            raise _Stalled() from None

    async def send_error(self, ws, code: str, text: str, fatal: bool = False) -> None:
        if not ws.closed:
            error = ErrorMessage(code=code, message=text, fatal=fatal).model_dump_json()
            with contextlib.suppress(_Stalled, ConnectionError):
                await self._bounded(ws.send_str(error))


def _check_open(ws) -> None:
    """A closed connection: closed by the client (a close frame), or lost (1006: none)."""
    if ws.closed:
        raise _Lost() if ws.close_code in (None, 1006) else _Closed()


class _PrintableFormatter(logging.Formatter):
    """Log lines with a peer's text in them (its names, its errors) escaped and capped."""

    def format(self, record: logging.LogRecord) -> str:
        return printable(super().format(record))


LOOPBACK = ("127.0.0.1", "localhost", "::1")


def open_warning(config: ServerConfig) -> str | None:
    """What to say when serving off loopback without a token (anyone who can reach the
    address can stream the scene) or without TLS (the token travels in clear text)."""
    if config.host in LOOPBACK:
        return None
    if not config.token:
        return (
            f"serving {config.host} without a token: anyone who can reach it can open "
            "sessions (give --token-file or $REVI_TOKEN)"
        )
    if config.cert is None:
        return f"serving {config.host} without TLS: the token travels in clear text (--cert)"
    return None


def serve(config: ServerConfig) -> None:
    """Run until interrupted; prints one JSON line with the address once listening."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_PrintableFormatter("revi serve: %(message)s"))
    logging.basicConfig(level=logging.INFO, handlers=[handler])
    if open_warning(config):
        log.warning(open_warning(config))
    server = Server(config)

    async def main() -> None:
        runner = server.runner()
        await runner.setup()
        tls = config.tls()
        # Not aiohttp's TCPSite: it leaves the TLS handshake asyncio's 60 s; a connection
        # that never sends its ClientHello is closed after the header timeout instead.
        listening = await asyncio.get_running_loop().create_server(
            runner.server,
            config.host,
            config.port,
            ssl=tls,
            ssl_handshake_timeout=config.header_timeout if tls else None,
        )
        port = listening.sockets[0].getsockname()[1]
        scheme = "wss" if tls else "ws"
        # The page a person opens in a browser (its fragment carries the token, which
        # the browser never sends to the server: add `#token=...` when there is one).
        page = f"{'https' if tls else 'http'}://{config.host}:{port}/"
        print(
            json.dumps(
                {
                    "listening": f"{scheme}://{config.host}:{port}/session",
                    "page": page + ("#token=TOKEN" if config.token else ""),
                    "scene": server.host.scene.spec.name,
                }
            ),
            flush=True,
        )
        try:
            await asyncio.Event().wait()
        finally:
            listening.close()
            await runner.cleanup()
            server.worker.close()
            if server.pricer is not None:
                server.pricer.close()

    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        sys.exit(0)
