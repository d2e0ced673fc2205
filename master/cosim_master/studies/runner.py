"""Run independent jobs in parallel: local processes, or an existing Dask cluster.

Python FMUs do not step in parallel inside one process (the GIL), so every job gets a process
of its own. ``dask`` is a scheduler address ("tcp://host:8786"); the optional extra
``gantry-cosim[dask]`` provides the client. Jobs are (key, function, args): results come back
as {key: result}, or {key: exception} for a job that raised, so one bad job loses nothing.
"""
import multiprocessing
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Callable

# one BLAS thread per worker: the jobs are the parallelism, extra threads only contend
_SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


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
    saved = {k: os.environ.get(k) for k in _SINGLE_THREADED}
    os.environ.update(_SINGLE_THREADED)                  # inherited by the spawned workers
    try:
        pool = ProcessPoolExecutor(max_workers=max(1, processes), mp_context=multiprocessing.get_context("spawn"))
        futures = {pool.submit(fn, *args): key for key, fn, args in jobs}
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    started, done, pending = time.perf_counter(), 0, set(futures)
    with pool:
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
    return results
