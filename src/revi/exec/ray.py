"""The Ray executor: the same jobs as the local pool, as Ray tasks on a cluster
(`address="auto"` or "HOST:PORT") or on a local Ray started here with `workers` CPUs."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator


def run_ray(
    fn: Callable, jobs: Iterable, workers: int = 1, address: str | None = None
) -> Iterator[tuple[object, object]]:
    """(job, fn(job)) for every job, in the order they finish."""
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1)(fn)
        pending = {task.remote(job): job for job in jobs}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                yield pending.pop(ref), ray.get(ref)
    finally:
        if started_here:
            ray.shutdown()
