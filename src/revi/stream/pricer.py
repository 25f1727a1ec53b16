"""The pricer: a process beside a live server that runs its sessions' pricing jobs
(`revi.stream.pricing`: the next manifest's probe, the next split's CRF search) on its
own renderer, at the lowest CPU priority, so that it takes only the time the frames
leave and never delays a due frame.

A process, not a thread: pygfx shares one wgpu device per process, and two threads
rendering on it at once corrupted each other's frames. The process loads the server's
scene folder and the server's codebooks (sent as bytes, so it poses exactly as the
server does), then answers jobs in order; a job whose session gave up on it (its
interval began without it) is skipped if it has not started.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import multiprocessing
import os
import threading
import time
from concurrent.futures import Future
from pathlib import Path

from revi.scene.host import SceneHost

log = logging.getLogger("revi.stream.pricer")
NICENESS = 19  # Linux's lowest priority: under contention it gets ~1.5% of a core
READY = -1  # the message number that says the process is ready for jobs


class PricerError(Exception):
    """A job failed in the pricer, or the pricer is gone."""


class Pricer:
    def __init__(self, host: SceneHost):
        context = multiprocessing.get_context("spawn")
        self._conn, child = context.Pipe()
        codebooks = {a: cb.to_bytes() for a, cb in host.codebooks.items()}
        self.process = context.Process(
            target=_serve, args=(child, str(host.folder), codebooks), daemon=True
        )
        self.process.start()
        child.close()
        self._ids = itertools.count()
        self._futures: dict[int, Future] = {}
        self._owners: dict[int, str] = {}  # every job sent and not yet answered
        self.cpu_s: dict[str, float] = {}  # CPU seconds of the jobs run, by owner
        self._lock = threading.Condition()
        self.ready = threading.Event()  # set once the process has its scene and renderer
        self._reader = threading.Thread(target=self._read, name="revi-pricer", daemon=True)
        self._reader.start()

    def submit(self, job, owner: str) -> Future:
        """The job's result to come (a `Probe` or a `RateChoice`); cancel the future to
        have the pricer skip it if it has not begun. The CPU it takes is counted to
        `owner` (a session's id) in `cpu_s`, whether or not its result was still wanted."""
        future: Future = Future()
        with self._lock:
            number = next(self._ids)
            self._futures[number] = future
            self._owners[number] = owner
            self._conn.send(("job", number, job))
        future.add_done_callback(lambda f: f.cancelled() and self._cancel(number))
        return future

    def _cancel(self, number: int) -> None:
        with self._lock, contextlib.suppress(OSError):
            self._conn.send(("cancel", number, None))

    def _read(self) -> None:
        """Results as they come, to their futures; every open one fails if the pricer dies."""
        try:
            while True:
                number, ok, value, cpu = self._conn.recv()
                if number < 0:  # the process is ready
                    self.ready.set()
                    continue
                with self._lock:
                    future = self._futures.pop(number, None)
                    owner = self._owners.pop(number, "")
                    self.cpu_s[owner] = self.cpu_s.get(owner, 0.0) + cpu
                    self._lock.notify_all()
                if future is None or not future.set_running_or_notify_cancel():
                    continue
                if ok:
                    future.set_result(value)
                else:
                    future.set_exception(PricerError(value))
        except (EOFError, OSError):
            with self._lock:
                pending, self._futures, self._owners = self._futures, {}, {}
                self._lock.notify_all()
            for future in pending.values():
                if future.set_running_or_notify_cancel():
                    future.set_exception(PricerError("the pricer process ended"))

    def settle(self, owner: str, timeout: float) -> float:
        """Wait (up to `timeout` s) until every job of `owner` has been answered, run or
        skipped, so that its CPU is all counted; the owner's CPU seconds."""
        with self._lock:
            self._lock.wait_for(lambda: owner not in self._owners.values(), timeout)
            return self.cpu_s.get(owner, 0.0)

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self._conn.send(("stop", -1, None))
        self.process.join(timeout=10)
        if self.process.is_alive():
            self.process.kill()
        self._conn.close()


def _serve(conn, folder: str, codebooks: dict[str, bytes]) -> None:
    """The pricer process: the scene and a renderer, then jobs until told to stop."""
    from revi import render
    from revi.compaction.codebook import Codebook
    from revi.stream.pricing import run_job

    with contextlib.suppress(OSError):
        os.nice(NICENESS)
    host = SceneHost.load(Path(folder))
    host.codebooks = {a: Codebook.from_bytes(b) for a, b in codebooks.items()}
    queue: list[tuple[int, object]] = []
    with render.open(host.scene) as renderer:
        renderer.render(0)  # its pipelines compiled before the first job
        conn.send((READY, True, None, 0.0))
        while True:
            # Everything sent so far, so that a cancel overtakes the job it names.
            while not queue or conn.poll():
                try:
                    kind, number, job = conn.recv()
                except EOFError:
                    return
                if kind == "stop":
                    return
                if kind == "cancel":
                    skipped = [n for n, _ in queue if n == number]
                    queue = [(n, j) for n, j in queue if n != number]
                    for n in skipped:  # answered, so its owner knows it never ran
                        conn.send((n, False, "cancelled before it ran", 0.0))
                else:
                    queue.append((number, job))
            number, job = queue.pop(0)
            cpu = time.process_time()
            try:
                ok, value = True, run_job(renderer, host, job)
            except Exception as err:  # reported to the session, which keeps its last split
                ok, value = False, f"{type(err).__name__}: {err}"
            result = (number, ok, value, time.process_time() - cpu)
            try:
                conn.send(result)
            except OSError:
                return
