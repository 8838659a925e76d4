"""Sweeps: many episodes in chunks, here or on a cluster (``sweep``), and the
grid of laws x Scenario fields x seeds that ``pfpendulum sweep`` runs through
it (``grid``, not imported here: it draws with matplotlib).

- ``chunks``: a chunk is one ``run_episodes`` call on a worker; cutting the
  scenarios into chunks by the cost model and running them on an executor;
- ``summary``: a summary row of an episode (its Outcome) and their table;
- ``sweep``: ``pf.sweep``, the public call, and its ``SweepError``;
- ``cluster``: a Dask client for ``--scheduler``;
- ``grid``: ``pfpendulum sweep``'s grid, table and figures.
"""

from .chunks import run_chunks
from .cluster import dask_client
from .summary import SUMMARY_COLUMNS
from .sweep import SweepError, sweep

__all__ = ["SUMMARY_COLUMNS", "SweepError", "dask_client", "run_chunks", "sweep"]
