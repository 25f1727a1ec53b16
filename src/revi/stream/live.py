"""A realtime session's streaming, on the server: frames paced at fps, and the next
interval priced beside them, so that nothing but the frame is on its critical path.

Each frame goes out at its due time (the stream's start + frame / fps); one that cannot
start within a frame period of it is dropped and counted, never queued. While interval i
plays, its first frames (at most its first half) are probed, once they have played, in
the pricer process (`revi.stream.pricer`; with "live" prices a few renders, see
`revi.stream.rolling`), the manifest of i+1 goes out, the client's request comes back
(read as it comes, beside the frames) and the server layer's CRF for that split is
searched, again in the pricer, on the probe's frames and against its renders of the
whole scene; a request for the split streaming now keeps its CRF, unsearched, and the
next manifest then offers the same prices again, unprobed (one manifest in two at most:
a client that keeps its split costs the pricer half). At
i+1's first frame the split and CRF it brought are taken if they are ready; if not, the
interval goes on with the last ones, the miss is counted, and they are taken at the first
interval start after they are ready. With a manifest every r
intervals (`revi serve --refresh r`) the pricing of interval i+r starts at i's frames and
has r intervals to finish. The client therefore decides an interval before it has seen
all of the one before: its feedback is an interval older than in virtual time.

The send queue is bounded (`revi.stream.backlog`): a frame is not made while the link
still holds one sent long before. Within an interval the client may ask for a move (a
request for the rest of it), taken at the next frame made: a narrowed link moves work to
the client within a few frames, not at the next interval.
"""

from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass

import numpy as np

from revi.measure.rate import RateChoice
from revi.scene.transforms import trs_matrices
from revi.stream.backlog import SendBacklog
from revi.stream.manifest import Accepted, CameraMessage, Request
from revi.stream.negotiation import RequestedSplit, RequestError
from revi.stream.probe import Probe
from revi.stream.session import ServerSession
from revi.stream.wire import ProtocolError

log = logging.getLogger("revi.stream.server")
SETTLE = 60.0  # seconds the bye waits for the session's last pricing job, to count its CPU


@dataclass(frozen=True)
class _Prepared:
    """What the next interval will follow: the client's checked split and its CRF."""

    split: RequestedSplit
    rate: RateChoice
    asked: float  # when its request came (loop time): a move after it supersedes it


class Cpu:
    """The server process's CPU seconds for a session: from its hello, and its setup
    (to the first frame). The process's, so concurrent sessions count in each other's."""

    def __init__(self) -> None:
        self.started = time.process_time()
        self.setup = 0.0
        self._setting_up = True

    def setup_done(self) -> None:
        if self._setting_up:
            self.setup, self._setting_up = self.total(), False

    def total(self) -> float:
        return time.process_time() - self.started


class LiveStream:
    def __init__(
        self,
        server,
        ws,
        session: ServerSession,
        pace: float | None = None,
        beside: bool = True,
        transport=None,
    ):
        """`server`: the `revi.stream.server.Server` whose render thread, pricer and
        sends the stream uses; `pace`: frames per second (default: the scene's fps);
        `beside`: the next interval priced beside the frames (else the server prices it
        at the interval's start, on the frames' path, and reads nothing during frames:
        no moves either); `transport`: the connection's, whose send queue bounds the
        frames' (`SendBacklog`)."""
        self.server, self.ws, self.session = server, ws, session
        self.backlog = SendBacklog(transport)
        self.move: Request | None = None  # the client's latest move, not yet taken
        self.moved_at = -float("inf")  # when the last move was taken (loop time)
        self.moves = 0  # moves taken
        self.beside = beside
        self.loop = asyncio.get_running_loop()
        self.period = 1.0 / (pace or session.fps)
        self.start: float | None = None  # frame f is due at start + f * period
        self.dropped = 0  # frames that could not start within a period of their due time
        self.held = 0  # of those, frames dropped because the link still held an older one
        self.missed = 0  # intervals whose split or CRF was not ready at their first frame
        self.requests: asyncio.Queue = asyncio.Queue()
        self.reader: asyncio.Task | None = None
        self.watcher: asyncio.Task | None = None
        self.prepared: tuple[int, asyncio.Task] | None = None  # (its interval, its pricing)
        self.priced: tuple[tuple[int, ...], Probe] | None = None  # the last probe: frames, prices
        self.kept = False  # the client's last request asked for the split streaming then
        self.rested = False  # the last manifest offered the prices of the one before it
        self.frames_cpu = 0.0  # the server's CPU while it made this session's frames
        self.unpriced = 0  # intervals whose pricing did not start: over the share

    async def begin(self, index: int) -> Accepted:
        """Interval `index` on what was prepared for it, or on the last split and CRF. A
        pricing not ready in time is counted and goes on: what it brings is taken at the
        first interval start after it is ready (the manifests then come as often as the
        pricer can make them, and no interval waits)."""
        ready = None
        if self.prepared is not None and self.prepared[0] <= index:
            _, task = self.prepared
            if not task.done():
                self.missed += 1
                self.prepared = (index + 1, task)
            else:
                self.prepared = None
                if task.cancelled() or task.exception() is not None:
                    log.warning("session %s: pricing failed: %r", self.session.id, task)
                else:
                    ready = task.result()
        if self.move is not None and await self._take_move(index):
            ready = None  # a move that came after the last interval's frames: it stands
        if ready is not None and ready.asked < self.moved_at:
            ready = None  # asked for before the client moved: the move stands
        rate = self.session.kept_rate()
        if ready is not None:
            self.session.adopt(ready.split, index)
            rate = ready.rate
        return await self.server.worker.run(self.session.begin_interval, index, rate)

    async def _take_move(self, index: int) -> bool:
        """The client's pending move, from interval `index` on (the rest of it, or all
        of it at its start): whether the split changed."""
        request, self.move = self.move, None
        try:
            split = self.session.check(request)
        except RequestError as err:
            await self.server.send_error(self.ws, err.code, str(err))
            return False
        if split == self.session.split:
            return False
        self.session.adopt(split, index)
        self.moved_at = self.loop.time()
        self.moves += 1
        return True

    async def frames(self, index: int, first: int, end: int, sent: dict[str, int]) -> None:
        """Interval `index`'s frames at their due times, the next manifest's interval
        priced beside them (from this one's frames; with `refresh` r, a manifest every r
        intervals, the pricing has r intervals to finish in)."""
        if self.beside and self.reader is None:  # the client's messages read as they come
            self.reader = asyncio.create_task(self._read())
        if self.watcher is None:  # the link's deliveries, as they come
            self.watcher = asyncio.create_task(self.backlog.watch())
        late = self.start is not None and self.loop.time() > self._due(first) + self.period
        if self.start is None or (late and not self.beside):
            # The stream's clock starts with its first frame, and an interval start priced
            # on the frames' path moves it on by its pause: the pause is one stall (the
            # client's clock moves by it too), not a whole interval of dropped frames.
            self.start = self.loop.time() - first * self.period
        session = self.session
        refresh = session.options.refresh
        upcoming = (index // refresh + 1) * refresh  # the next interval with a manifest
        offered = upcoming < len(session.host.intervals()) and not session.full_cloud
        if offered and self.beside and self.prepared is None:
            if self._within_share():
                task = asyncio.create_task(self._prepare(index, upcoming))
                self.prepared = (upcoming, task)
            else:
                self.unpriced += 1
        for frame in range(first, end):
            due = self._due(frame)
            await asyncio.sleep(max(0.0, due - self.loop.time()))
            self._check_reader()
            # It cannot be on time: it is late already, or the link still holds a frame
            # sent long ago (it would queue behind it).
            now = self.loop.time()
            held = now <= due + self.period and self.backlog.held(now, self.period)
            if now > due + self.period or held:
                self.dropped += 1
                self.held += held
                continue
            cpu = time.process_time()
            if self.move is not None and await self._take_move(index):
                # The rest of the interval on the client's new split, from this frame on:
                # fresh encoders (the split's first frame is a keyframe), the CRF kept.
                accepted = await self.server.worker.run(
                    session.begin_interval, index, session.kept_rate()
                )
                await self.server.send(self.ws, accepted.model_copy(update={"start": frame}))
            made = await self.server.worker.run(session.produce, frame)
            self.frames_cpu += time.process_time() - cpu
            for chunk in made.chunks(due, self.loop.time()):
                await self.server.send_chunk(self.ws, chunk, sent)
            self.backlog.mark(self.loop.time())

    async def _prepare(self, index: int, upcoming: int) -> _Prepared | None:
        """Price interval `upcoming` from interval `index`'s first frames (once they have
        played: a live game has no later state), offer it, take the client's request
        and search its CRF. None: no valid request (the last split goes on)."""
        session, server = self.session, self.server
        if self.kept and not self.rested and self.priced is not None:
            # The client kept its split: offered the same prices once more, unprobed.
            frames, measured = self.priced
            self.rested = True
        else:
            # At most the interval's first half, so that the other half is left to price in.
            first, end = session.host.intervals()[index]
            job = session.probe_job(index, max(1, (end - first) // 2))
            await asyncio.sleep(max(0.0, self._due(job.frames[-1] + 1) - self.loop.time()))
            measured = await asyncio.wrap_future(server.pricer.submit(job, session.id))
            frames, self.rested = job.frames, False
            self.priced = (frames, measured)
        manifest = await self.loop.run_in_executor(None, session.make_manifest, upcoming, measured)
        await server.send(self.ws, manifest)
        request = await self._request(upcoming)
        if request is None:
            return None
        try:
            split = session.check(request)
        except RequestError as err:
            await server.send_error(self.ws, err.code, str(err))
            return None
        asked = self.loop.time()
        self.kept = split == session.split
        if self.kept:  # the split streaming now: its CRF goes on
            return _Prepared(split, session.kept_rate(), asked)
        view = session.view_of(split)
        job = session.rate_job(view, list(frames), split.d, measured.full_frames, ahead=True)
        rate = job if isinstance(job, RateChoice) else None
        if rate is None:
            rate = await asyncio.wrap_future(server.pricer.submit(job, session.id))
        return _Prepared(split, rate, asked)

    def _within_share(self) -> bool:
        """Whether the pricer's CPU for this session (its jobs answered so far) is within
        `pricing_share` of the frames' CPU: a pricing may start now."""
        pricer = self.server.pricer
        spent = pricer.cpu_s.get(self.session.id, 0.0) if pricer is not None else 0.0
        return spent == 0 or spent <= self.session.options.pricing_share * self.frames_cpu

    def _due(self, frame: int) -> float:
        return self.start + frame * self.period

    async def _request(self, interval: int) -> Request | None:
        """The client's request for `interval`; None for one that does not parse."""
        while True:
            message = await self.requests.get()
            if isinstance(message, ProtocolError):
                await self.server.send_error(self.ws, "bad-request", str(message))
                return None
            if message.interval == interval:
                return message
            await self.server.send_error(
                self.ws,
                "late-request",
                f"the request for interval {message.interval} came after its frames began",
            )

    async def _read(self) -> None:
        """The client's messages as they come: requests (or what failed to parse as one)
        to the queue, a move to be taken at the next frame (the latest one: it has seen
        the most), a viewer's camera for the next frame on; a close or a lost connection
        ends the reader and, at the next frame, the stream."""
        while True:
            try:
                message = await self.server.receive(self.ws, (Request, CameraMessage), None)
            except ProtocolError as err:
                message = err
            if isinstance(message, CameraMessage):
                self.session.producer.camera = camera_matrix(message)
            elif isinstance(message, Request) and message.move:
                self.move = message
            else:
                await self.requests.put(message)

    def _check_reader(self) -> None:
        if self.reader is not None and self.reader.done() and not self.reader.cancelled():
            error = self.reader.exception()
            if error is not None:
                raise error

    async def finish(self) -> float:
        """The stream's end: its pricing stopped, and the CPU the pricer spent on this
        session's jobs, the one still running when it ended included (waited for)."""
        self.close()
        pricer = self.server.pricer
        if pricer is None:
            return 0.0
        return await self.loop.run_in_executor(None, pricer.settle, self.session.id, SETTLE)

    def close(self) -> None:
        for task in (self.reader, self.watcher, self.prepared[1] if self.prepared else None):
            if task is not None:
                task.cancel()


def camera_matrix(message: CameraMessage) -> np.ndarray:
    """A viewer's camera as the renderer takes it: camera-to-world, 4x4."""
    return trs_matrices(np.array(message.position), np.array(message.quaternion), np.ones(3))
