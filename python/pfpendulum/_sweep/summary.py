"""``sweep(summary=True)``'s table: one row per episode, its scenario's fields
and its ``Outcome``'s measures, computed where the episode ran."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from .._core import Episode, Scenario
from .._outcome import outcome

if TYPE_CHECKING:
    import pandas as pd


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


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def summary_row(episode: Episode, keep: bool = False) -> dict[str, Any]:
    """One row of a summary for ``episode``: its scenario's fields, then its
    ``Outcome``'s measures (``SUMMARY_COLUMNS``), a value that is not finite
    as None (NA in the table). A reduction of ``chunks.run_chunk``; ``keep``
    is unused."""
    o = outcome(episode)
    row = episode.scenario.to_dict()
    row.update(
        survived=o.survived,
        end_reason=o.end_reason,
        fall_time=o.fall_time,
        end_time=o.end_time,
        rms_angle=_finite(o.rms_angle),
        mean_estimation_error=_finite(o.mean_estimation_error),
        distance_travelled=_finite(o.distance_travelled),
        max_speed=_finite(o.max_speed),
        contacts=o.contacts,
        # An episode of no length has no rate (NA), where Outcome says 0.
        contacts_per_second=o.contacts_per_second if o.end_time > 0 else None,
    )
    return row


def summary_frame(rows: dict[int, dict[str, Any]]) -> pd.DataFrame:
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
