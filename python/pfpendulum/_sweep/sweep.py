"""``pf.sweep``: many episodes in chunks, on this machine's cores or on a cluster.

A sweep cuts its scenarios into chunks (``chunks.run_chunks``); each chunk is
one ``run_episodes`` call in Rust on one worker.

Why the results do not depend on where they ran: an episode is a pure function
of its Scenario (its seed included, rust/rng.rs), whichever thread, process or
machine runs it, so a chunk can run twice (a dead worker's chunk is rerun by
Dask) and the sweep still returns the same episodes, bit for bit, in the
order given.

docs/cluster.md says how to run one on many machines and what the chunk size
trades.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .._core import Scenario
from .chunks import MAX_CHUNK_SIZE, run_chunks, whole
from .summary import summary_frame, summary_row

if TYPE_CHECKING:
    import pandas as pd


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
    _check_executor(executor)
    size = _check_chunk_size(chunk_size)
    threads = _check_threads(threads)
    if not isinstance(summary, bool | np.bool_):
        raise TypeError(f"summary: must be a bool, got {type(summary).__name__}")
    if not isinstance(progress, bool | np.bool_):
        raise TypeError(f"progress: must be a bool, got {type(progress).__name__}")
    items = _items(scenarios)
    if summary:
        try:
            import pandas  # noqa: F401
        except ImportError:
            raise ImportError(
                "sweep(summary=True) needs pandas: pip install 'pfpendulum[dask]'"
            ) from None
    built, where, failures = _build(items)
    entries = _run(
        built,
        executor=executor,
        chunk_size=size,
        reduce=summary_row if summary else whole,
        threads=threads,
        progress=progress,
    )
    values: dict[int, Any] = {}
    for i, (ok, value) in zip(where, entries, strict=True):
        if ok:
            values[i] = value
        else:
            failures[i] = f"({_describe(items[i])}): {value}"
    results = summary_frame(values) if summary else [values.get(i) for i in range(len(items))]
    if failures:
        raise SweepError(failures, results, len(items))
    return results


def _items(scenarios: object) -> list[Any]:
    """``scenarios`` as a list, or a TypeError naming the argument."""
    if isinstance(scenarios, str | bytes | Mapping | Scenario):
        raise TypeError(
            "scenarios: must be an iterable of Scenarios or mappings, "
            f"got {type(scenarios).__name__}"
        )
    try:
        return list(scenarios)
    except TypeError:
        raise TypeError(
            "scenarios: must be an iterable of Scenarios or mappings, "
            f"got {type(scenarios).__name__}"
        ) from None


def _build(items: list[Any]) -> tuple[list[Scenario], list[int], dict[int, str]]:
    """The Scenarios of ``items``, the position of each, and the message of each
    item that makes none (warned of at once: the others still run)."""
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
            stacklevel=3,
        )
    return built, where, failures


def _run(built: list[Scenario], *, progress: bool, **run: Any) -> list[tuple[bool, Any]]:
    """``run_chunks`` behind a progress bar over the chunks (tqdm) if asked."""
    bar: Any = None

    def start(chunks: int) -> None:
        nonlocal bar
        from tqdm import tqdm

        bar = tqdm(total=chunks, unit="chunk", desc="sweep")

    try:
        return run_chunks(
            built,
            on_start=start if progress else None,
            on_chunk=(lambda _n: bar.update(1)) if progress else None,
            **run,
        )
    finally:
        if bar is not None:
            bar.close()
