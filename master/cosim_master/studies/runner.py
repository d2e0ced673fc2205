"""Run independent jobs in parallel: local processes, or an existing Dask cluster.

Python FMUs do not step in parallel inside one process (the GIL), so every job gets a process
of its own. ``dask`` is a scheduler address ("tcp://host:8786"); the optional extra
``gantry-cosim[dask]`` provides the client. Jobs are (key, function, args): results come back
as {key: result}, or {key: exception} for a job that raised, so one bad job loses nothing.
"""
import atexit
import multiprocessing
import os
import signal
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Callable

from cosim_master.environment import environment

# one BLAS thread per worker: the jobs are the parallelism, extra threads only contend
_SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class JobsInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM while jobs ran: the pending ones were cancelled, the workers stopped;
    ``results`` holds the jobs that had finished ({key: result})."""

    def __init__(self, results: dict):
        super().__init__("interrupted")
        self.results = results


def _worker_start():
    """In each worker: SIGTERM runs the exit handlers (the unpacked FMUs removed) and ends the
    process at once (an exception would be taken as the job's and the worker would wait for the
    next); Ctrl-C is the parent's to handle (a worker's run stops at its next step)."""
    signal.signal(signal.SIGTERM, _exit_now)


def _exit_now(signum, frame):
    atexit._run_exitfuncs()
    os._exit(128 + signum)


def _stop(pool, futures):
    """Cancel what has not started, terminate the workers, reap them within seconds."""
    for future in futures:
        future.cancel()
    workers = list(getattr(pool, "_processes", {}).values())
    for worker in workers:
        worker.terminate()
    deadline = time.monotonic() + 5.0
    for worker in workers:
        worker.join(max(0.0, deadline - time.monotonic()))
        if worker.is_alive():
            worker.kill()
            worker.join(1.0)
    pool.shutdown(wait=False, cancel_futures=True)


class JobFailed:
    """A job's exception, kept as a result."""

    def __init__(self, error):
        self.error = error

    def __repr__(self):
        return f"JobFailed({self.error!r})"


def run_jobs(jobs: list, processes: int = 2, dask: str | None = None, progress: Callable | None = None,
             heartbeat: Callable | None = None, every: float = 15.0) -> dict:
    """Run ``jobs`` = [(key, fn, args), ...]; progress(done, total, key) after each, and
    heartbeat(done, total, elapsed [s]) when ``every`` seconds pass without one finishing
    (local processes only)."""
    results = {}
    total = len(jobs)
    if dask:
        from distributed import Client, as_completed as dask_completed
        with Client(dask) as client:
            futures = {client.submit(fn, *args, pure=False): key for key, fn, args in jobs}
            for done, future in enumerate(dask_completed(futures), start=1):
                key = futures[future]
                try:
                    results[key] = future.result()
                except Exception as error:  # the job's own failure, kept
                    results[key] = JobFailed(error)
                if progress:
                    progress(done, total, key)
        return results
    with environment(_SINGLE_THREADED):                  # inherited by the spawned workers
        pool = ProcessPoolExecutor(max_workers=max(1, processes), mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_worker_start)
        futures = {pool.submit(fn, *args): key for key, fn, args in jobs}
    started, done, pending = time.perf_counter(), 0, set(futures)
    try:
        while pending:
            finished, pending = wait(pending, timeout=every, return_when=FIRST_COMPLETED)
            if not finished and heartbeat:
                heartbeat(done, total, time.perf_counter() - started)
            for future in finished:
                done += 1
                key = futures[future]
                try:
                    results[key] = future.result()
                except Exception as error:      # a worker's exception or its crash
                    results[key] = JobFailed(error)
                if progress:
                    progress(done, total, key)
    except KeyboardInterrupt:                    # Ctrl-C, or SIGTERM (the CLI turns it into this)
        _stop(pool, pending)
        raise JobsInterrupted(results) from None
    pool.shutdown()
    return results
