"""The local executor: a pool of worker processes (spawned, so each has its own renderer
and GPU state), or the calling process itself when workers is 1."""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed


def run_local(fn: Callable, jobs: Iterable, workers: int = 1) -> Iterator[tuple[object, object]]:
    """(job, fn(job)) for every job, in the order they finish. `fn` must be a module-level
    function (it is pickled to the workers)."""
    jobs = list(jobs)
    if workers <= 1:
        for job in jobs:
            yield job, fn(job)
        return
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = {pool.submit(fn, job): job for job in jobs}
        for future in as_completed(futures):
            yield futures[future], future.result()
