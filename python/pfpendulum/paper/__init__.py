"""The reproduction of Saito & Kobayashi (WCECS 2013): an application of the library.

``reproduce(out, Config.default())`` (the command ``pfpendulum reproduce``)
runs every experiment of the paper and beyond it, and writes the figures, one
GIF and report.md into ``out``. The library never imports this package; this
package builds on the library's floors below it: Scenarios and episodes, the
laws (``_laws``), an episode's Outcome, the statistics (``_stats``), the
sweep's chunks and the plots.

- ``grounds``: where the debris lies (the patch, endless fields);
- ``config``: how big a run is (``Config.default``, ``Config.quick``);
- ``cells``: the key of a batch and of its results (``Cell``, ``Study``);
- ``experiments``: the paper's settings and the sweeps beyond it, as Scenarios;
- ``results``: ``Results``, what a run gives;
- ``runner``: every batch at once, reduced to Results (``runner.run``);
- ``claims``: each claim of the paper, its measure and its verdict rule;
- ``report``: report.md;
- ``figures``: the figures and the GIF.
"""

from __future__ import annotations

from pathlib import Path

from . import figures, report, runner
from .config import Config
from .results import Results

__all__ = ["Config", "Results", "reproduce"]


def reproduce(
    out: Path,
    config: Config,
    threads: int | None = None,
    progress: bool = True,
    executor: object = None,
) -> tuple[Results, list[Path]]:
    """Runs everything (on ``executor`` if given, a ``dask.distributed.Client``
    say, else on this machine's ``threads``) and writes the figures, the GIF and
    report.md into ``out``; returns the Results and the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = runner.run(config, threads=threads, progress=progress, executor=executor)
    paths = [*figures.figures(res, out), figures.animation(res, out / figures.GIF_NAME)]
    written = out / "report.md"
    written.write_text(report.render(res, [p.name for p in paths]), encoding="utf-8")
    return res, [*paths, written]
