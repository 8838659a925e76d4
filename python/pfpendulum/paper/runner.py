"""The reproduction's runner: every batch of the run, run at once, reduced to Results.

One pass builds every batch of Scenarios (experiments.py), keyed by Cell, and
runs them all in one Rust call (a Scenario that two cells share, such as the
LQR baseline of two paper settings over the same debris, runs once: an
episode is a function of its Scenario) (``run_episodes``, GIL released, one rayon pool
over every episode) or, given an executor, in chunks on it (the sweep's
``run_chunks``). Each episode is reduced to its Outcome where it ran; only the
episodes a figure draws come back whole.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

import pfpendulum.paper.experiments as ex

from .._core import Episode, Scenario, run_episodes
from .._laws import LAWS
from .._outcome import Outcome, estimation_error, outcome
from .._stats import survival
from .._sweep import run_chunks
from .cells import Cell, Study
from .config import Config
from .grounds import ENDLESS, PATCH
from .results import Results

FIG5_LAWS = (LAWS["pf"], LAWS["pf-variant"])
"""Fig. 5's study runs the pf law literally and as its variant."""

PARTICLE_GROUNDS = (PATCH, ENDLESS)
"""Fig. 5's study runs on the paper's patch and on the endless field."""

FIGURE_GROUNDS = (ENDLESS, PATCH)
"""The grounds whose figure-seed episodes are kept: the paper's figures are
drawn on the endless field (what the verdicts stand on), the path figure on both."""

SWEEP_GROUNDS = (ENDLESS, PATCH)
"""The grounds of the size sweep and of the ablation."""

Batches = dict[Cell, list[Scenario]]
Keep = Callable[[Cell, Scenario], bool]


def batches(config: Config) -> Batches:
    """Every batch of the run. The filters in the loop come first: the runner
    starts the episodes the cost model rates dearest first, and among equals
    in this order, so that the loop's episodes, whose cost varies most (an LQG
    cart shoving a pile of pieces ahead of it costs 10 s where its neighbour
    costs 0.5 s), are not left to run alone at the end."""
    out: Batches = dict(ex.loop_scenarios(config))
    out.update(ex.estimator_particle_scenarios(config))
    out.update(ex.paper_scenarios(config))
    for law in FIG5_LAWS:
        for ground in PARTICLE_GROUNDS:
            out.update(ex.particle_scenarios(config, law, ground))
    for ground in SWEEP_GROUNDS:
        out.update(ex.sweep_scenarios(config, ground))
        out.update(ex.ablation_scenarios(config, ground))
    out.update(ex.density_scenarios(config))
    return out


def keeps(config: Config) -> Keep:
    """Which episodes come back whole: Fig. 5's paper trials (its curves), and
    the paper's world runs on ``FIGURE_GROUNDS`` at the figure seed."""

    def keep(cell: Cell, scenario: Scenario) -> bool:
        if cell.study is Study.PARTICLES:
            return scenario.seed < config.particle_trials
        return (
            cell.study is Study.PAPER
            and cell.plant == "world"
            and cell.ground in FIGURE_GROUNDS
            and scenario.seed == config.figure_seed
        )

    return keep


def outcome_and_kept(episode: Episode, keep: bool) -> tuple[Outcome, Episode | None]:
    """The reduction of a chunk's episode (``run_chunks``): its Outcome, and the
    episode itself when it is kept."""
    return outcome(episode), (episode if keep else None)


def _run_on(
    flat: list[tuple[Cell, Scenario]],
    executor: object,
    progress: Callable[[int], None] | None,
    keep: Keep | None,
) -> list[tuple[Outcome, Episode | None]]:
    flags = [keep is not None and keep(cell, s) for cell, s in flat]
    entries = run_chunks(
        [s for _, s in flat],
        executor=executor,
        reduce=outcome_and_kept,
        keep=flags,
        on_chunk=progress,
    )
    out = []
    for i, ((cell, _), (ok, value)) in enumerate(zip(flat, entries, strict=True)):
        if not ok:
            raise ValueError(f"episode {i} of batch {cell!r}: {value}")
        out.append(value)
    return out


def _run_here(
    flat: list[tuple[Cell, Scenario]],
    threads: int | None,
    progress: Callable[[int], None] | None,
    keep: Keep | None,
) -> list[tuple[Outcome, Episode | None]]:
    reported = 0

    def report(done: int) -> None:
        nonlocal reported
        if progress is not None:
            progress(done - reported)
        reported = done

    # The dearest episodes first (by the cost model), so that no long one is
    # left to run alone at the end; the results go back to their order.
    order = sorted(range(len(flat)), key=lambda i: -flat[i][1].estimated_seconds())
    ran = run_episodes([flat[i][1] for i in order], threads=threads, progress=report)
    episodes: list[Episode] = [None] * len(flat)  # type: ignore[list-item]
    for i, e in zip(order, ran, strict=True):
        episodes[i] = e
    return [
        outcome_and_kept(e, keep is not None and keep(cell, s))
        for (cell, s), e in zip(flat, episodes, strict=True)
    ]


def run_batches(
    batches: Batches,
    threads: int | None = None,
    progress: Callable[[int], None] | None = None,
    keep: Keep | None = None,
    executor: object = None,
) -> tuple[dict[Cell, list[Outcome]], dict[Cell, list[Episode]]]:
    """Runs every batch in one Rust call, or, given an ``executor`` (a
    ``dask.distributed.Client``, say), in chunks on it: each episode is then
    reduced to its Outcome where it ran, and only the kept ones come back whole.

    Returns the outcomes per cell, and the full Episodes for which
    ``keep(cell, scenario)`` is true (the ones a figure draws). ``progress`` is
    called with the number of episodes finished since its last call.
    """
    flat = [(cell, s) for cell, scenarios in batches.items() for s in scenarios]
    # A Scenario in several cells runs once, under the first of them; it is
    # kept whole if any of its cells keeps it.
    first: dict[Scenario, int] = {}
    unique: list[tuple[Cell, Scenario]] = []
    wanted: list[bool] = []
    for cell, s in flat:
        i = first.setdefault(s, len(unique))
        if i == len(unique):
            unique.append((cell, s))
            wanted.append(False)
        wanted[i] = wanted[i] or (keep is not None and keep(cell, s))
    flags: Keep = lambda _cell, s: wanted[first[s]]  # noqa: E731
    if executor is not None:
        reduced = _run_on(unique, executor, progress, flags)
    else:
        reduced = _run_here(unique, threads, progress, flags)
    outcomes: dict[Cell, list[Outcome]] = {cell: [] for cell in batches}
    kept: dict[Cell, list[Episode]] = {}
    for cell, s in flat:
        o, episode = reduced[first[s]]
        outcomes[cell].append(o)
        if episode is not None and keep is not None and keep(cell, s):
            kept.setdefault(cell, []).append(episode)
    return outcomes, kept


def mean_error_curve(episodes: Sequence, steps: int) -> np.ndarray:
    """Fig. 5: mean over trials of |phi_hat - phi| at each step (nan once all have ended)."""
    out = np.full(steps, np.nan)
    stack = np.full((len(episodes), steps), np.nan)
    for i, e in enumerate(episodes):
        err = estimation_error(e)[:steps]
        stack[i, : err.size] = err
    has = np.isfinite(stack).any(axis=0)
    out[has] = np.nanmean(stack[:, has], axis=0)
    return out


def seed_errors(outcomes: Sequence[Outcome]) -> np.ndarray:
    """Each seed's estimation error, for the particle-count studies: the pf law's
    mean |phi_hat - phi| (Fig. 5), or an estimator's RMS error in phi."""
    return np.array(
        [o.mean_estimation_error if o.estimate_rows == 0 else o.estimate_rmse[2] for o in outcomes]
    )


def run(
    config: Config, threads: int | None = None, progress: bool = True, executor: object = None
) -> Results:
    """Runs every batch and aggregates it; on ``executor`` (a
    ``dask.distributed.Client``, say) if given, else on this machine's
    ``threads``. The results do not depend on which."""
    start = time.perf_counter()
    todo = batches(config)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=ex.count(todo.values(), unique=True), unit="episode", desc="reproduce")
    outcomes, kept = run_batches(
        todo,
        threads=threads,
        progress=bar.update if bar else None,
        keep=keeps(config),
        executor=executor,
    )
    if bar is not None:
        bar.close()
    steps = round(config.duration / Scenario().dt) + 1
    res = Results(
        config=config,
        settings=ex.paper_settings(config),
        survival={cell: survival(v) for cell, v in outcomes.items()},
        curves={
            cell: mean_error_curve(v, steps)
            for cell, v in kept.items()
            if cell.study is Study.PARTICLES
        },
        errors={
            cell: seed_errors(v)
            for cell, v in outcomes.items()
            if cell.study in (Study.PARTICLES, Study.ESTIMATOR_PARTICLES)
        },
        episodes={cell: v[0] for cell, v in kept.items() if cell.study is Study.PAPER},
    )
    res.seconds = time.perf_counter() - start
    return res
