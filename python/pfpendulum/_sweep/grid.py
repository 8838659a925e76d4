"""``pfpendulum sweep``: a grid of laws x Scenario fields x seeds, its table and figures.

The grid is the Cartesian product of the laws, each swept field's values and
the seeds; each point is a Scenario (built on the client, so that a point that
cannot be built is named before any work starts). The sweep runs through
``pf.sweep(summary=True)``, so only the summary rows come back from the
workers. The table is Parquet when pyarrow is installed, CSV otherwise; the
figures are survival rates (Wilson 95 % intervals) against each swept field.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from .._core import Scenario
from .._laws import law
from .._stats import wilson_interval
from .sweep import SweepError, sweep

if TYPE_CHECKING:
    import pandas as pd

DEFAULT_LAWS = ("pf", "pf-variant", "lqr")
"""The laws of a grid when the command line names none (names of ``LAWS``)."""

DEFAULT_AXES: dict[str, list[object]] = {
    "plant": ["world"],
    "debris_layout": ["endless"],
    "debris_size": [0.005, 0.01, 0.02],
    "debris_per_metre": [11.0],
    "world_preset": ["rapier"],
}
"""The grid's fields when the command line gives none of them: the paper's
pieces of 5, 10 and 20 mm at its density (22 over 2 m), on the endless field."""

MAX_POINTS = 1_000_000
"""The largest grid accepted (scenarios)."""


def grid(
    laws: Sequence[str], seeds: Sequence[int], axes: Mapping[str, Sequence[object]]
) -> tuple[list[dict[str, object]], list[str]]:
    """The grid's points as Scenario fields, laws outermost and seeds
    innermost, and the law of each point. ``laws`` are names of ``LAWS``
    (docs/interpretation.md); a swept field overrides the law's value of it."""
    chosen = [law(name) for name in laws]
    _check_unique("law", laws)
    if not isinstance(seeds, range):  # a range never repeats
        _check_unique("seeds", seeds)
    if "controller" in axes:
        raise ValueError(
            "controller: each law sets it (its rows are labelled by law); choose the laws instead"
        )
    for name, values in axes.items():
        _check_unique(name, values)
    names = list(axes)
    count = len(laws) * len(seeds) * math.prod(len(v) for v in axes.values())
    if count > MAX_POINTS:
        raise ValueError(f"the grid has {count} points, more than {MAX_POINTS}")
    points: list[dict[str, object]] = []
    of_law: list[str] = []
    for each in chosen:
        for values in itertools.product(*(axes[n] for n in names)):
            for seed in seeds:
                points.append(
                    {**each.fields, **dict(zip(names, values, strict=True)), "seed": seed}
                )
                of_law.append(each.name)
    return points, of_law


def _check_unique(name: str, values: Sequence[object]) -> None:
    seen: set[tuple[type, object]] = set()
    for v in values:
        try:
            key = (type(v), v)
            repeated = key in seen
            seen.add(key)
        except TypeError:  # unhashable: a list, say, compared by its text
            key = (type(v), repr(v))
            repeated = key in seen
            seen.add(key)
        if repeated:
            raise ValueError(f"{name}: {v!r} is given twice (it would count its episodes twice)")


def write_table(frame: pd.DataFrame, out: Path, name: str = "sweep") -> Path:
    """``out/NAME.parquet`` when pyarrow is installed, else ``out/NAME.csv``.
    The tuple fields are written as their text (``"(0.0, 1.0)"``, which
    ``ast.literal_eval`` reads back), so that both formats read back the same
    hashable values."""
    frame = frame.copy()
    for column in frame.columns:
        if frame[column].map(lambda v: isinstance(v, tuple)).any():
            frame[column] = frame[column].map(repr)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        path = out / f"{name}.csv"
        frame.to_csv(path, index_label="index")
        return path
    path = out / f"{name}.parquet"
    frame.to_parquet(path)
    return path


def _rate(group: pd.DataFrame) -> tuple[float, float, float, int]:
    n = len(group)
    k = int(group["survived"].sum())
    low, high = wilson_interval(k, n)
    return k / n, low, high, n


def survival_table(frame: pd.DataFrame, by: Sequence[str]) -> pd.DataFrame:
    """Survival rate, its Wilson 95 % interval and the episode count, by ``by``."""
    import pandas as pd

    rows = []
    for key, group in frame.groupby(list(by), sort=False, dropna=False):
        rate, low, high, n = _rate(group)
        rows.append(
            {
                **dict(zip(by, key, strict=True)),
                "survival": rate,
                "low": low,
                "high": high,
                "episodes": n,
            }
        )
    return pd.DataFrame(rows)


MAX_LINES = 8
"""A figure draws one line per law and value of the other swept fields, up to
this many; beyond it the other fields are pooled (and the title says so)."""


def _label(v: object) -> object:
    """A swept value as a figure shows it: a number stays a number; a missing
    one (None, NA) is "None"; anything else is its text."""
    import pandas as pd

    if isinstance(v, bool | np.bool_):
        return str(bool(v))
    if isinstance(v, int | float | np.integer | np.floating) and not pd.isna(v):
        return float(v)
    if v is None or (not isinstance(v, tuple | list | np.ndarray) and pd.isna(v)):
        return "None"
    return str(tuple(v)) if isinstance(v, list | np.ndarray) else str(v)


def figures(frame: pd.DataFrame, swept: Sequence[str], out: Path) -> list[Path]:
    """One figure per swept field with more than one value: the survival rate
    against it, a line per law (and per value of the other swept fields). A
    numeric field is drawn on its scale, in increasing order; any other (or
    one with a None among its values) as categories in the order given."""
    shown = frame.copy()
    for name in swept:
        shown[name] = [_label(v) for v in frame[name]]
    paths = []
    for axis in swept:
        others = [f for f in swept if f != axis]
        lines_by = ["law", *others]
        pooled = shown.groupby(lines_by).ngroups > MAX_LINES
        if pooled:
            lines_by = ["law"]
        fig = Figure(figsize=(7.5, 4.0))
        ax = fig.subplots()
        values = list(dict.fromkeys(shown[axis].tolist()))
        numeric = all(isinstance(v, float) for v in values)
        xs = {v: (float(v) if numeric else float(i)) for i, v in enumerate(values)}
        table = survival_table(shown, [*lines_by, axis])
        groups = list(table.groupby(lines_by, sort=False))
        span = (max(xs.values()) - min(xs.values())) or 1.0
        offsets = np.linspace(-0.01, 0.01, len(groups)) * span if len(groups) > 1 else [0.0]
        for off, (key, rows) in zip(offsets, groups, strict=True):
            key = key if isinstance(key, tuple) else (key,)
            label = ", ".join(
                f"{k}={v}" if k != "law" else str(v) for k, v in zip(lines_by, key, strict=True)
            )
            rows = rows.assign(_x=[xs[v] for v in rows[axis]]).sort_values("_x")
            x = rows["_x"].to_numpy() + off
            v = rows["survival"].to_numpy()
            err = np.array([v - rows["low"].to_numpy(), rows["high"].to_numpy() - v])
            ax.errorbar(x, v, yerr=err, marker="o", ms=4, capsize=2, label=label)
        if not numeric:
            ax.set_xticks([xs[v] for v in values], [str(v) for v in values])
        ax.set_xlabel(axis)
        ax.set_ylabel("survival rate (Wilson 95 % CI)")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
        title = f"Survival against {axis}"
        if pooled and others:
            title += f" (pooled over {', '.join(others)})"
        ax.set_title(title, fontsize=10)
        fig.tight_layout()
        path = out / f"survival_by_{axis}.png"
        fig.savefig(path, dpi=100)
        paths.append(path)
    return paths


def run_grid(
    laws: Sequence[str],
    seeds: Sequence[int],
    axes: Mapping[str, Sequence[object]],
    out: Path,
    *,
    executor: object = None,
    chunk_size: int | None = None,
    progress: bool = True,
) -> tuple[pd.DataFrame, list[Path]]:
    """Runs the grid (``pf.sweep(summary=True)``) and writes its table and
    figures into ``out``; returns the table (a ``law`` column first) and the
    files written.

    If scenarios fail in the run (``SweepError``), the table and figures of
    every other one are still written, with ``NAME_failures.csv`` (position,
    law, error), and a ``GridError`` holding the files is raised.
    """
    points, of_law = grid(laws, seeds, axes)
    scenarios = []
    for i, fields in enumerate(points):
        try:
            scenarios.append(Scenario(**fields))
        except (TypeError, ValueError) as e:
            shown = {k: v for k, v in fields.items() if k in axes or k == "seed"}
            raise ValueError(f"grid point {i} (law={of_law[i]}, {shown}): {e}") from None
    failed: SweepError | None = None
    try:
        frame = sweep(
            scenarios, executor=executor, chunk_size=chunk_size, summary=True, progress=progress
        )
    except SweepError as e:
        failed, frame = e, e.results
    frame.insert(0, "law", [of_law[i] for i in frame.index])
    out.mkdir(parents=True, exist_ok=True)
    swept = [name for name, values in axes.items() if len(values) > 1]
    paths = [write_table(frame, out), *figures(frame, swept, out)]
    if failed is not None:
        import pandas as pd

        failures = pd.DataFrame(
            {
                "law": [of_law[i] for i in failed.failures],
                "error": list(failed.failures.values()),
            },
            index=pd.Index(list(failed.failures), name="index"),
        )
        path = out / "sweep_failures.csv"
        failures.to_csv(path)
        raise GridError(str(failed), frame, [*paths, path])
    return frame, paths


class GridError(ValueError):
    """Scenarios of a grid failed: ``frame`` holds the other rows and ``paths``
    the files written (the table, the figures and the failures)."""

    def __init__(self, message: str, frame: pd.DataFrame, paths: list[Path]) -> None:
        super().__init__(message)
        self.frame = frame
        self.paths = paths


def describe(frame: pd.DataFrame, axes: Mapping[str, Sequence[object]]) -> str:
    """The survival table by law and swept field, as text."""
    by = ["law", *[n for n, v in axes.items() if len(v) > 1]]
    table = survival_table(frame, by)
    return table.to_string(index=False, float_format=lambda x: f"{x:.3g}")
