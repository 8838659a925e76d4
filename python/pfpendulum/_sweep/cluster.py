"""A Dask client for ``--scheduler``: a LocalCluster on this machine, or a running scheduler."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from .chunks import cores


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
