"""Where independent tasks run: in this process, over a local process pool (the default), or on
a Ray cluster (`--backend ray`, the `langrrt[ray]` extra). `langrrt maps`, `demos` and `eval` hand
their per-episode tasks here; every task is seeded by its episode alone, so the backend and the
number of workers change where a task runs, never what it returns.

Results come back to the driver, which writes them (atomically) as each task finishes: a cluster
needs no shared filesystem, and a run killed part way keeps every finished task's file."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed

BACKENDS = ("local", "ray")
RAY_EXTRA = "pip install 'langrrt[ray]'"


def check_backend(backend: str) -> None:
    """Raises InputError naming what is wrong: an unknown backend, or Ray asked for and missing."""
    from . import _core

    if backend not in BACKENDS:
        raise _core.InputError(f"backend: unknown backend {backend!r} (expected {', '.join(BACKENDS)})")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise _core.InputError(f"backend: Ray is not installed (the ray extra: {RAY_EXTRA})") from None


def _ray(workers: int, address: str | None):
    """Ray, initialised once per process: joins `address` (a running cluster, e.g. one started by
    `ray start --head`), or starts a local instance of its own with `workers` CPUs."""
    import ray

    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        else:
            ray.init(address="local", num_cpus=workers, include_dashboard=False, log_to_driver=False, configure_logging=False,
                     # The tasks are small; a store of a few hundred MB is plenty and fits any /dev/shm.
                     object_store_memory=256 * 1024 * 1024)
    return ray


def run_tasks(task: Callable, jobs: Iterable, done: Callable[[int, object], None], workers: int = 1,
              backend: str = "local", ray_address: str | None = None) -> None:
    """Runs task(job) for every job and calls done(k, result) in this process as each finishes (in
    any order; k is the job's position). workers <= 1 with the local backend: in this process, in
    order. A task's exception is raised here as itself (an InputError stays an InputError)."""
    jobs = list(jobs)
    check_backend(backend)
    if not jobs:
        return
    if backend == "ray":
        ray = _ray(workers, ray_address)
        remote = ray.remote(num_cpus=1, max_retries=0)(task)
        pending = {remote.remote(j): k for k, j in enumerate(jobs)}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                k = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayTaskError as e:
                    for other in pending:
                        ray.cancel(other)
                    raise e.cause if e.cause is not None else e
                done(k, result)
    elif workers <= 1:
        for k, j in enumerate(jobs):
            done(k, task(j))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(task, j): k for k, j in enumerate(jobs)}
            try:
                for f in as_completed(futures):
                    done(futures[f], f.result())
            except BaseException:
                pool.shutdown(wait=True, cancel_futures=True)
                raise


__all__ = ["BACKENDS", "RAY_EXTRA", "check_backend", "run_tasks"]
