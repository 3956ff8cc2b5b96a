"""Running a campaign's chunks on a Dask distributed cluster.

Each chunk of flights is one task, :func:`fuzzysmc.campaign.runner.fly_chunk`, submitted with
the campaign's resolved description (a few kB; every worker process rebuilds the campaign once
and keeps it) and the factor values of its flights. At most twice as many tasks as the cluster
has worker threads are in flight at any time, so the scheduler's memory does not grow with the
campaign either. Results come back to the client, which writes them to the store: the workers
need fuzzysmc installed (the same version), not access to the output folder.

Start a cluster by hand (docs/campaigns.md)::

    dask scheduler                               # prints tcp://HOST:8786
    dask worker tcp://HOST:8786 --nthreads 1     # on every machine, one per core
    fuzzysmc campaign run study.toml --out DIR --scheduler tcp://HOST:8786
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

from ..errors import ConfigError


def client_for(address: str) -> Any:
    """A ``distributed.Client`` connected to the scheduler at ``address`` (``tcp://HOST:PORT``)."""
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask.distributed, which is not installed: "
                          "pip install 'fuzzysmc[campaign]'") from None
    if not isinstance(address, str) or "://" not in address:
        raise ConfigError(f"--scheduler {address!r}: expected an address like "
                          "tcp://HOST:8786")
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"--scheduler {address}: cannot connect ({exc})") from None


def _threads(client: Any) -> int:
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:  # noqa: BLE001 - a client without workers yet
        return 1


def run_on_dask(client: Any, tasks: Iterator[tuple[int, Any, int, list[dict[str, Any]]]],
                on_done: Callable[[int, dict[str, list[Any]]], None]) -> None:
    """Submit the chunk tasks to ``client`` (a bounded window of them at a time) and call
    ``on_done(chunk, columns)`` in this thread as each one finishes."""
    from distributed import as_completed

    from .runner import fly_chunk

    window = 2 * _threads(client)
    futures: dict[Any, int] = {}

    def submit() -> Any:
        try:
            chunk, payload, first, values = next(tasks)
        except StopIteration:
            return None
        fut = client.submit(fly_chunk, payload, first, values, pure=False,
                            key=f"fuzzysmc-chunk-{payload[0][:12]}-{chunk}")
        futures[fut] = chunk
        return fut

    initial = [f for f in (submit() for _ in range(window)) if f is not None]
    if not initial:
        return
    queue = as_completed(initial)
    try:
        for fut in queue:
            chunk = futures.pop(fut)
            cols = fut.result()
            fut.release()
            on_done(chunk, cols)
            nxt = submit()
            if nxt is not None:
                queue.add(nxt)
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
