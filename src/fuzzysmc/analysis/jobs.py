"""Run independent output jobs (figures, run files) in forked worker processes.

Drawing and saving the reproduction's figures is pure Python (matplotlib) and holds the GIL,
so threads do not help; forked processes do, and they inherit the flight results without
pickling them. Each job is a zero-argument callable returning something small and picklable
(the paths it wrote).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

# The jobs of the pool being run. Set before the workers are forked, so each worker finds the
# callables (closures over the results) in its copy of this module; only keys cross processes.
_JOBS: dict[str, Callable[[], Any]] = {}


def _run_job(key: str) -> Any:
    return _JOBS[key]()


def fork_available() -> bool:
    """True where forked workers are safe: Linux (macOS' system libraries are not fork-safe)."""
    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def run_jobs(jobs: Sequence[tuple[str, Callable[[], Any]]], workers: int | None = None,
             on_done: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run ``jobs`` and return ``{key: result}``.

    Parameters
    ----------
    jobs : sequence of (key, callable)
        Unique keys; each callable takes no argument.
    workers : int, optional
        Processes (default: all cores). With 1, or where forking is not available, the jobs run
        one after the other in this process.
    on_done : callable, optional
        Called with each key as its job finishes (progress bars).

    Returns
    -------
    dict
        Results by key, in the order of ``jobs``.

    Raises
    ------
    Exception
        The first exception a job raised, re-raised here (the other jobs are cancelled).
    """
    workers = (os.cpu_count() or 1) if workers is None else workers
    workers = min(workers, len(jobs))
    results: dict[str, Any] = {}
    if workers <= 1 or not fork_available():
        for key, job in jobs:
            results[key] = job()
            if on_done is not None:
                on_done(key)
        return results
    global _JOBS
    _JOBS = dict(jobs)
    try:
        with ProcessPoolExecutor(max_workers=workers,
                                 mp_context=multiprocessing.get_context("fork")) as pool:
            futures = {pool.submit(_run_job, key): key for key, _ in jobs}
            try:
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    if on_done is not None:
                        on_done(futures[fut])
            except BaseException:
                for fut in futures:
                    fut.cancel()
                raise
    finally:
        _JOBS = {}
    return {key: results[key] for key, _ in jobs}
