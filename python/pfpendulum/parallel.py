"""``pf.sweep``: many episodes in chunks, on this machine's cores or on a cluster.

A sweep cuts its scenarios into chunks; each chunk is one ``run_episodes``
call in Rust on one worker. The executor is ``None`` (this machine's cores), a
``dask.distributed.Client`` or any ``concurrent.futures.Executor``; only its
``submit`` and the futures' ``result`` (and ``cancel``, on an interrupt) are
used, since Dask's futures do not support ``concurrent.futures.wait`` or
``as_completed`` (dask/distributed#3695).

Why the results do not depend on where they ran: an episode is a pure function
of its Scenario (its seed included, rust/rng.rs), whichever thread, process or
machine runs it, so a chunk can run twice (a dead worker's chunk is rerun by
Dask) and the sweep still returns the same episodes, bit for bit, in the
order given.

docs/cluster.md says how to run one on many machines and what the chunk size
trades.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np

from . import Scenario, run_episodes

if TYPE_CHECKING:
    import pandas as pd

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

SUMMARY_COLUMNS: tuple[str, ...] = (
    "survived",
    "end_reason",
    "fall_time",
    "end_time",
    "rms_angle",
    "mean_estimation_error",
    "distance_travelled",
    "max_speed",
    "contacts",
    "contacts_per_second",
)
"""The columns of a summary after the scenario's fields (``Scenario.fields()``):

- ``survived``: the episode ran its whole duration (end reason "duration");
- ``end_reason``: one of ``END_REASONS``;
- ``fall_time``: s, the time the pole passed pi/2 (NA unless it fell);
- ``end_time``: s, the last recorded time;
- ``rms_angle``: rad, the root mean square of phi over the episode;
- ``mean_estimation_error``: rad, the mean of |phi_hat - phi| (of
  |phi_hat - |phi|| when the filter observes |phi|) over the control steps
  with an estimate; NA for a law without one (lqr, eom);
- ``distance_travelled``: m, the cart's path length;
- ``max_speed``: m/s, the largest |p_dot|;
- ``contacts``: the new cart-debris contact pairs (rises of
  ``Episode.debris_contacts``);
- ``contacts_per_second``: ``contacts`` over the episode's length.

A value that is not finite (the rows after a ``non_finite`` end) is NA, not NaN;
so is an optional field's None (``force_limit``, ``solver_iterations``, ...):
the numeric columns have pandas' nullable dtypes (Float64, Int64). The tuple
fields (``pf_angle_range``, ``lqr_q``, ...) are tuples.
"""


class SweepError(ValueError):
    """Some scenarios of a sweep failed; every other one ran.

    ``failures`` maps each failed scenario's position in ``scenarios`` to its
    error's message. ``results`` holds what did run: a list of Episodes with
    None at the failures, or (``summary=True``) the DataFrame of the other rows,
    its index the positions.
    """

    def __init__(self, failures: dict[int, str], results: Any, total: int) -> None:
        self.failures = dict(sorted(failures.items()))
        self.results = results
        shown = list(self.failures.items())[:5]
        more = len(self.failures) - len(shown)
        text = "; ".join(f"scenarios[{i}]: {msg}" for i, msg in shown)
        if more:
            text += f"; and {more} more (SweepError.failures)"
        self.total = total
        super().__init__(
            f"{len(self.failures)} of {total} scenarios failed; the others ran "
            f"(SweepError.results): {text}"
        )

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.failures, self.results, self.total))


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


def summary_row(episode) -> dict[str, Any]:
    """One row of a summary (``SUMMARY_COLUMNS``) for ``episode``, after its
    scenario's fields."""
    from .experiments import estimation_error

    s = episode.scenario
    angle = np.asarray(episode.angle)
    err = estimation_error(episode)
    err = err[np.isfinite(err)]
    c = np.asarray(episode.debris_contacts, dtype=np.int64)
    contacts = int(np.sum(np.maximum(np.diff(c), 0)) + max(int(c[0]), 0)) if c.size else 0

    def finite(x: float) -> float | None:
        return float(x) if math.isfinite(x) else None

    end_time = float(episode.time[-1])
    row = s.to_dict()
    row.update(
        survived=episode.end_reason == "duration",
        end_reason=episode.end_reason,
        fall_time=episode.fall_time,
        end_time=end_time,
        rms_angle=finite(float(np.sqrt(np.mean(np.square(angle))))),
        mean_estimation_error=finite(float(err.mean())) if err.size else None,
        distance_travelled=finite(episode.distance_travelled),
        max_speed=finite(episode.max_speed),
        contacts=contacts,
        contacts_per_second=contacts / end_time if end_time > 0 else None,
    )
    return row


def _reduce(episode, what: str, keep: bool) -> Any:
    if what == "summary":
        return summary_row(episode)
    if what == "outcome":
        from .experiments import outcome

        return outcome(episode), (episode if keep else None)
    return episode


def run_chunk(
    scenarios: Sequence[Scenario],
    what: str = "episode",
    keep: Sequence[bool] | None = None,
    threads: int | None = None,
    client_pid: int = -1,
    cancel: threading.Event | None = None,
) -> list[tuple[bool, Any]]:
    """Runs one chunk (one ``run_episodes`` call) where it is called: the
    task of a sweep. Returns ``(True, value)`` or ``(False, message)`` for
    each scenario; ``what`` is "episode", "summary" (a row) or "outcome" (an
    ``experiments.Outcome`` and the episode when ``keep``).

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
            out.append((True, _reduce(e, what, k)))
    return out


# --- the client side ---


class _Unbuildable(Exception):
    """A mapping whose fields make no Scenario (the field's own error inside)."""


def _scenario_of(i: int, item: object) -> Scenario:
    if isinstance(item, Scenario):
        return item
    if isinstance(item, Mapping):
        bad = [k for k in item if not isinstance(k, str)]
        if bad:
            raise TypeError(f"scenarios[{i}]: field names must be str, got {bad[0]!r}")
        try:
            return Scenario(**item)
        except (TypeError, ValueError) as e:
            raise _Unbuildable(str(e)) from e
    raise TypeError(
        f"scenarios[{i}]: must be a Scenario or a mapping of its fields, got {type(item).__name__}"
    )


def _describe(item: object) -> str:
    """A failed scenario's fields that differ from the defaults, for its message."""
    fields = item.to_dict() if isinstance(item, Scenario) else dict(item)  # type: ignore[call-overload]
    default = Scenario().to_dict()

    def same(k: object, v: object) -> bool:
        try:
            return k in default and bool(default[k] == v)  # type: ignore[index]
        except Exception:  # an array, say: not the default
            return False

    def short(v: object) -> str:
        text = repr(v)
        return text if len(text) <= 60 else text[:57] + "..."

    changed = {k: v for k, v in fields.items() if not same(k, v)}
    return ", ".join(f"{k}={short(v)}" for k, v in changed.items()) or "the defaults"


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


def _check_chunk_size(chunk_size: object) -> int | None:
    if chunk_size is None:
        return None
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int | np.integer):
        raise TypeError(f"chunk_size: must be an int or None, got {type(chunk_size).__name__}")
    if not 1 <= int(chunk_size) <= MAX_CHUNK_SIZE:
        raise ValueError(f"chunk_size: must lie in [1, {MAX_CHUNK_SIZE}], got {chunk_size}")
    return int(chunk_size)


def _check_threads(threads: object) -> int | None:
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer):
        raise TypeError(f"threads: must be an int or None, got {type(threads).__name__}")
    if not 1 <= int(threads) <= 1024:
        raise ValueError(f"threads: must lie in [1, 1024], got {threads}")
    return int(threads)


def _check_executor(executor: object) -> None:
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise TypeError(
            "executor: must be None, a dask.distributed.Client or a "
            f"concurrent.futures.Executor (with submit), got {type(executor).__name__}"
        )


def run_chunks(
    scenarios: Sequence[Scenario],
    *,
    executor: object = None,
    chunk_size: int | None = None,
    what: str = "episode",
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
                what,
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


def sweep(
    scenarios: Iterable[Scenario | Mapping[str, Any]],
    *,
    executor: object = None,
    chunk_size: int | None = None,
    summary: bool = False,
    progress: bool = True,
    threads: int | None = None,
) -> list[Any] | pd.DataFrame:
    """Runs every scenario and returns the episodes in order, each equal (bit
    for bit) to ``run_episode``'s, whatever the executor, the chunk size and
    the number of workers.

    - ``scenarios``: Scenarios, or mappings of their fields (a grid point),
      built here.
    - ``executor``: None (this machine's cores), a ``dask.distributed.Client``,
      or any ``concurrent.futures.Executor``. Workers need pfpendulum installed.
    - ``chunk_size``: scenarios per task (one ``run_episodes`` call). The
      default gives about ``TASKS_PER_WORKER`` chunks for each worker thread
      and at least ``MIN_CHUNK_SECONDS`` of work to each chunk.
    - ``summary``: return a pandas DataFrame of one row per scenario (its
      fields, then ``SUMMARY_COLUMNS``), computed on the workers so that no
      trajectory crosses the network; its index is the scenario's position.
      Needs pandas (the ``[dask]`` extra).
    - ``progress``: a progress bar over finished chunks (tqdm, on stderr).
    - ``threads``: rayon threads for each chunk; None: a Dask worker's own
      thread count, every core for the local executor, one in a process pool.

    Raises ``SweepError`` (a ValueError) after the run when scenarios failed:
    it names each, and holds every other result. A scenario that cannot be
    built is reported at once (a warning) and the others still run.
    """
    import warnings

    _check_executor(executor)
    size = _check_chunk_size(chunk_size)
    threads = _check_threads(threads)
    if not isinstance(summary, bool | np.bool_):
        raise TypeError(f"summary: must be a bool, got {type(summary).__name__}")
    if not isinstance(progress, bool | np.bool_):
        raise TypeError(f"progress: must be a bool, got {type(progress).__name__}")
    if isinstance(scenarios, str | bytes | Mapping | Scenario):
        raise TypeError(
            "scenarios: must be an iterable of Scenarios or mappings, "
            f"got {type(scenarios).__name__}"
        )
    try:
        items = list(scenarios)
    except TypeError:
        raise TypeError(
            "scenarios: must be an iterable of Scenarios or mappings, "
            f"got {type(scenarios).__name__}"
        ) from None
    if summary:
        try:
            import pandas  # noqa: F401
        except ImportError:
            raise ImportError(
                "sweep(summary=True) needs pandas: pip install 'pfpendulum[dask]'"
            ) from None
    built: list[Scenario] = []
    where: list[int] = []
    failures: dict[int, str] = {}
    for i, item in enumerate(items):
        try:
            built.append(_scenario_of(i, item))
            where.append(i)
        except _Unbuildable as e:
            failures[i] = f"({_describe(item)}): {e}"
    if failures:
        warnings.warn(
            f"{len(failures)} of {len(items)} scenarios cannot be built and will not run; "
            f"the first, scenarios[{next(iter(failures))}]: {next(iter(failures.values()))}",
            stacklevel=2,
        )
    bar: Any = None

    def start(chunks: int) -> None:
        nonlocal bar
        from tqdm import tqdm

        bar = tqdm(total=chunks, unit="chunk", desc="sweep")

    try:
        entries = run_chunks(
            built,
            executor=executor,
            chunk_size=size,
            what="summary" if summary else "episode",
            threads=threads,
            on_start=start if progress else None,
            on_chunk=(lambda _n: bar.update(1)) if progress else None,
        )
    finally:
        if bar is not None:
            bar.close()
    values: dict[int, Any] = {}
    for i, (ok, value) in zip(where, entries, strict=True):
        if ok:
            values[i] = value
        else:
            failures[i] = f"({_describe(items[i])}): {value}"
    results = _summary_frame(values) if summary else [values.get(i) for i in range(len(items))]
    if failures:
        raise SweepError(failures, results, len(items))
    return results


def _summary_frame(rows: dict[int, dict[str, Any]]) -> pd.DataFrame:
    """The rows as a DataFrame whose missing values are NA: the optional
    fields (``force_limit``, ``solver_iterations``, ...) and the measures
    take pandas' nullable dtypes, so a None is NA, not NaN."""
    import pandas as pd

    columns = [*Scenario.fields(), *SUMMARY_COLUMNS]
    index = sorted(rows)
    frame = pd.DataFrame.from_records([rows[i] for i in index], index=index, columns=columns)
    for info in Scenario.field_info():
        kind = info["type"]
        if kind in ("float | None", "float"):
            frame[info["name"]] = frame[info["name"]].astype("Float64")
        elif info["name"] == "seed":  # any u64
            frame["seed"] = frame["seed"].astype("UInt64")
        elif kind in ("int | None", "int"):
            frame[info["name"]] = frame[info["name"]].astype("Int64")
    for name in SUMMARY_COLUMNS:
        if name not in ("survived", "end_reason", "contacts"):  # the measures in s or m
            frame[name] = frame[name].astype("Float64")
    frame["contacts"] = frame["contacts"].astype("Int64")
    frame["survived"] = frame["survived"].astype(bool)
    return frame


@contextmanager
def dask_client(scheduler: str, timeout: float = 10.0) -> Iterator[Any]:
    """A ``dask.distributed.Client`` for ``scheduler``, closed on exit:
    ``"local"`` starts a LocalCluster of one single-threaded worker process a
    core (closed with the client); anything else is a scheduler's address
    (``tcp://host:8786``), whose cluster is left running."""
    if not isinstance(scheduler, str):
        raise TypeError(f"scheduler: must be 'local' or an address, got {scheduler!r}")
    if not scheduler.strip():
        raise ValueError("scheduler: must be 'local' or an address, got an empty string")
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ImportError(
            "a Dask scheduler needs dask.distributed: pip install 'pfpendulum[dask]'"
        ) from None
    if scheduler == "local":
        with (
            LocalCluster(
                n_workers=cores(),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
            ) as cluster,
            Client(cluster) as client,
        ):
            yield client
    else:
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as e:
            raise ValueError(f"scheduler: cannot connect to {scheduler!r}: {e}") from None
        with client:
            yield client
