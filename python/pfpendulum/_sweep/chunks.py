"""Chunks of scenarios, each one ``run_episodes`` call on a worker of an executor.

The executor is ``None`` (this machine's cores), a ``dask.distributed.Client``
or any ``concurrent.futures.Executor``; only its ``submit`` and the futures'
``result`` (and ``cancel``, on an interrupt) are used, since Dask's futures do
not support ``concurrent.futures.wait`` or ``as_completed``
(dask/distributed#3695).

A chunk's episodes are reduced where they ran by a ``Reduction``: ``whole``
sends them back as they are, ``summary.summary_row`` as a table's row, and an
application may pass its own (a module-level function, so that it pickles).
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from .._core import Episode, Scenario, run_episodes

TASKS_PER_WORKER = 4
"""The default chunk size makes about this many chunks for each worker thread:
the last chunk to finish then leaves the other workers idle for at most about
a quarter of a worker's share of the sweep (docs/cluster.md)."""

MIN_CHUNK_SECONDS = 0.5
"""The default chunk holds at least this much work by the cost model
(``Scenario.estimated_seconds``): a chunk's overhead, measured at 2-10 ms on a
local Dask cluster (benches/sweep.py), stays below 2 % of it."""

MAX_CHUNK_SIZE = 1_000_000
"""The largest chunk_size accepted."""


def cores() -> int:
    """The cores this process may run on (its CPU affinity, which a container's
    or a batch job's limit sets; else ``os.cpu_count()``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _is_dask_client(executor: object) -> bool:
    try:
        from distributed import Client
    except ImportError:
        return False
    return isinstance(executor, Client)


# --- what runs on a worker ---


def _worker_threads(client_pid: int) -> int | None:
    """The rayon threads a chunk may use where it runs: a Dask worker's own
    thread count (several worker processes may share a machine); every core
    in the calling process (a thread pool: its calls share one pool); one in a
    process pool's child."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        worker = None
    if worker is not None:
        state = getattr(worker, "state", worker)
        return max(1, int(getattr(state, "nthreads", 1)))
    return None if os.getpid() == client_pid else 1


Reduction = Callable[[Episode, bool], Any]
"""What a worker sends back of an episode: ``reduce(episode, keep)``, ``keep``
being the caller's flag for that scenario (``run_chunks(keep=...)``)."""


def whole(episode: Episode, keep: bool = False) -> Episode:
    """The reduction that sends every episode back as it is."""
    return episode


def run_chunk(
    scenarios: Sequence[Scenario],
    reduce: Reduction = whole,
    keep: Sequence[bool] | None = None,
    threads: int | None = None,
    client_pid: int = -1,
    cancel: threading.Event | None = None,
) -> list[tuple[bool, Any]]:
    """Runs one chunk (one ``run_episodes`` call) where it is called: the
    task of a sweep. Returns ``(True, value)`` or ``(False, message)`` for
    each scenario, the value being ``reduce(episode, keep[i])``.

    A scenario that fails at run time (a ValueError from the core) fails alone:
    the chunk is then run again one episode at a time to find it, so a failure
    costs up to one chunk's work again. Anything else (Ctrl-C, a cancel)
    propagates.
    """
    if threads is None:
        threads = _worker_threads(client_pid)
    flags = list(keep) if keep is not None else [False] * len(scenarios)
    try:
        episodes: list[Any] = run_episodes(scenarios, threads=threads, cancel=cancel)
    except ValueError:
        episodes = []
        for s in scenarios:
            try:
                episodes.extend(run_episodes([s], threads=threads, cancel=cancel))
            except ValueError as e:
                episodes.append(e)
    out: list[tuple[bool, Any]] = []
    for e, k in zip(episodes, flags, strict=True):
        if isinstance(e, ValueError):
            out.append((False, str(e).removeprefix("scenarios[0]: ")))
        else:
            out.append((True, reduce(e, k)))
    return out


def worker_threads_of(executor: object) -> int:
    """How many chunks the executor runs at once, as far as it says: a Dask
    client's worker threads, a concurrent.futures pool's max_workers, or
    this machine's cores."""
    nthreads = getattr(executor, "nthreads", None)
    if callable(nthreads):
        try:
            total = sum(int(n) for n in nthreads().values())
        except Exception:  # a client that cannot say (not connected): guess
            total = 0
        if total > 0:
            return total
        import warnings

        warnings.warn(
            "executor: the Dask client has no workers yet, so the default chunk size "
            "assumes this machine's cores; wait for them (client.wait_for_workers(n)) "
            "or give chunk_size",
            stacklevel=4,
        )
    n = getattr(executor, "_max_workers", None)
    if isinstance(n, int) and n > 0:
        return n
    return cores()


def cut_by_cost(order: Sequence[int], costs: Sequence[float], count: int) -> list[list[int]]:
    """``order`` (dearest first) cut into at most ``count`` consecutive chunks of
    about equal cost by the cost model: a chunk closes once it holds its share
    of what is left, so the dear scenarios come in small chunks and the cheap
    ones in large."""
    chunks: list[list[int]] = []
    left = float(sum(costs[i] for i in order))
    current: list[int] = []
    acc = 0.0
    for pos, i in enumerate(order):
        current.append(i)
        acc += costs[i]
        remaining_chunks = count - len(chunks)
        if remaining_chunks > 1 and acc >= left / remaining_chunks:
            chunks.append(current)
            left -= acc
            current, acc = [], 0.0
        elif remaining_chunks > 1 and len(order) - pos - 1 < remaining_chunks - 1:
            # Too few scenarios left to fill the other chunks one each: close.
            chunks.append(current)
            left -= acc
            current, acc = [], 0.0
    if current:
        chunks.append(current)
    return chunks


def default_chunk_size(scenarios: Sequence[Scenario], workers: int) -> int:
    """``TASKS_PER_WORKER`` chunks for each worker thread, unless that leaves a
    chunk less than ``MIN_CHUNK_SECONDS`` of work by the cost model."""
    n = len(scenarios)
    if n == 0:
        return 1
    balance = math.ceil(n / (TASKS_PER_WORKER * max(1, workers)))
    mean_cost = sum(s.estimated_seconds() for s in scenarios) / n
    overhead = math.ceil(MIN_CHUNK_SECONDS / mean_cost) if mean_cost > 0 else n
    return max(1, min(n, max(balance, overhead)))


def run_chunks(
    scenarios: Sequence[Scenario],
    *,
    executor: object = None,
    chunk_size: int | None = None,
    reduce: Reduction = whole,
    keep: Sequence[bool] | None = None,
    threads: int | None = None,
    on_chunk: Callable[[int], object] | None = None,
    on_start: Callable[[int], object] | None = None,
) -> list[tuple[bool, Any]]:
    """Runs ``scenarios`` in chunks on ``executor`` and returns ``run_chunk``'s
    entries in the order given. The chunks are cut from the scenarios sorted
    dearest first by the cost model, so that no dear one is left to run alone
    at the end; ``on_start(chunks)`` is called with the number of chunks before
    any is submitted, and ``on_chunk(n)`` as each chunk's ``n`` results arrive
    (in submission order: only ``submit`` and ``result`` are used)."""
    n = len(scenarios)
    if n == 0:
        return []
    flags = list(keep) if keep is not None else [False] * n
    costs = [s.estimated_seconds() for s in scenarios]
    order = sorted(range(n), key=lambda i: -costs[i])
    if chunk_size is not None:
        chunks = [order[a : a + chunk_size] for a in range(0, n, chunk_size)]
    else:
        size = default_chunk_size(scenarios, worker_threads_of(executor))
        chunks = cut_by_cost(order, costs, math.ceil(n / size))
    if on_start is not None:
        on_start(len(chunks))
    own = executor is None
    cancel = threading.Event() if own else None
    pool: Any = ThreadPoolExecutor(max_workers=cores()) if own else executor
    # A Dask client would name each task by hashing its arguments (pure=True),
    # so that two sweeps with one chunk in common shared it, and one's Ctrl-C
    # cancelled the other's: each chunk is its own task.
    extra = {"pure": False} if _is_dask_client(executor) else {}
    pid = os.getpid()
    out: list[tuple[bool, Any] | None] = [None] * n
    futures: list[Any] = []
    try:
        for idx in chunks:
            args: tuple[Any, ...] = (
                [scenarios[i] for i in idx],
                reduce,
                [flags[i] for i in idx],
                threads,
                pid,
            )
            futures.append(
                pool.submit(run_chunk, *args, cancel)
                if own
                else pool.submit(run_chunk, *args, **extra)
            )
        for k, (idx, future) in enumerate(zip(chunks, futures, strict=True)):
            try:
                entries = future.result()
            except (KeyboardInterrupt, InterruptedError):
                raise
            except Exception as e:  # the executor lost the chunk: its scenarios fail
                msg = f"its chunk failed on the executor: {type(e).__name__}: {e}"
                entries = [(False, msg)] * len(idx)
            futures[k] = None  # let the worker free the result
            for i, entry in zip(idx, entries, strict=True):
                out[i] = entry
            if on_chunk is not None:
                on_chunk(len(idx))
    except BaseException:
        if cancel is not None:
            cancel.set()
        for f in futures:
            if f is not None:
                f.cancel()
        raise
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    return [e for e in out if e is not None]
