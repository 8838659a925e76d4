"""The world's time step, converged? Runs the settings that carry the
reproduction's verdicts at each rapier step (substeps a control step) and
solver-iteration count, against a fine reference, and writes
docs/convergence.md (issue 20).

    python docs/convergence.py                 # the whole study, writes docs/convergence.md
    python docs/convergence.py --seeds 8 --out /tmp/c.md   # a quick look

The study so far (this script's first part): the "rapier" preset, the
substeps 1, 2, 4, 8 at its 8 solver iterations against 16 substeps, and the
solver iterations 2, 4, 8, 16 at 4 substeps; not yet the PhysX presets, the
cart's penetration into a piece, nor CCD.

Per cell: survival with its Wilson 95 % interval, the median end with its
bootstrap 95 % interval (both from pfpendulum._stats, as the reproduction
states them), new contacts a second (Outcome's contacts_per_second) and the
real-time factor on one core (simulated seconds over the batch's wall time
times its threads).

The rule: a cell is converged when its survival interval and its median-end
interval each overlap the reference's, and its survival differs from the
reference's by at most SURVIVAL_TOLERANCE.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass
from pathlib import Path

import pfpendulum as pf
from pfpendulum._laws import LAWS
from pfpendulum._outcome import outcome
from pfpendulum._stats import Survival, survival
from pfpendulum.paper.grounds import ENDLESS, GROUND, PATCH, debris_fields

OUT = Path(__file__).resolve().parent / "convergence.md"

REFERENCE_SUBSTEPS = 16
SUBSTEPS = (1, 2, 4, 8)
ITERATIONS = (2, 4, 8, 16)
DEFAULT_SUBSTEPS = 4
DEFAULT_ITERATIONS = 8  # the "rapier" preset's

SURVIVAL_TOLERANCE = 0.22
"""The largest survival difference called converged: what two independent
rates of 40 seeds differ by at the 95 % level in the worst case, a rate of one
half (1.96 sqrt(2 · 0.25 / 40) = 0.219). The cells share seeds but not
trajectories (the contacts make every run chaotic), so they are independent
samples; a smaller difference is within what 40 seeds resolve."""

DURATION = 20.0
PIECES = 22  # the paper's count: 11 a metre over the endless field


@dataclass(frozen=True)
class Setting:
    name: str
    law: str
    ground: str
    size: float


SETTINGS = (
    Setting("pf variant, endless, 5 mm", "pf-variant", ENDLESS, 0.005),
    Setting("pf variant, endless, 10 mm", "pf-variant", ENDLESS, 0.010),
    Setting("LQR, endless, 5 mm", "lqr", ENDLESS, 0.005),
    Setting("LQR, endless, 10 mm", "lqr", ENDLESS, 0.010),
    Setting("LQR, endless, 15 mm", "lqr", ENDLESS, 0.015),
    Setting("eom variant, endless, 5 mm", "eom-variant", ENDLESS, 0.005),
    Setting("pf variant, patch, 5 mm", "pf-variant", PATCH, 0.005),
)
"""The settings that carry the verdicts (the issue's list)."""


@dataclass(frozen=True)
class Cell:
    substeps: int
    iterations: int


def scenarios(setting: Setting, cell: Cell, seeds: int) -> list[pf.Scenario]:
    fields = {
        **LAWS[setting.law].fields,
        **debris_fields(PIECES, setting.size, GROUND[setting.ground]),
        "duration": DURATION,
        "substeps": cell.substeps,
        "solver_iterations": cell.iterations,
    }
    return [pf.Scenario(seed=s, **fields) for s in range(seeds)]


@dataclass(frozen=True)
class Measured:
    stats: Survival
    real_time: float


def measure(setting: Setting, cell: Cell, seeds: int, threads: int) -> Measured:
    batch = scenarios(setting, cell, seeds)
    start = time.perf_counter()
    episodes = pf.run_episodes(batch, threads=threads)
    wall = time.perf_counter() - start
    outcomes = [outcome(e) for e in episodes]
    simulated = sum(float(e.time[-1]) for e in episodes)
    return Measured(survival(outcomes), simulated / (wall * threads))


def overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


def converged(m: Measured, ref: Measured) -> bool:
    s, r = m.stats, ref.stats
    return (
        overlap(s.rate_ci, r.rate_ci)
        and abs(s.rate - r.rate) <= SURVIVAL_TOLERANCE
        and overlap(s.median_end_ci, r.median_end_ci)
    )


def _time(s: Survival) -> str:
    lo, hi = s.median_end_ci
    median = f"> {s.duration:g}" if s.median_censored else f"{s.median_end:.2f}"
    return f"{median} [{lo:.2f}, {hi:.2f}]"


def row(label: str, m: Measured, ref: Measured | None, seeds: int) -> str:
    s = m.stats
    lo, hi = s.rate_ci
    verdict = "reference" if ref is None else ("yes" if converged(m, ref) else "**no**")
    return (
        f"| {label} | {round(s.rate * seeds)}/{seeds} [{lo:.2f}, {hi:.2f}] | {_time(s)} | "
        f"{s.contacts_per_second:.1f} | {m.real_time:.0f}× | {verdict} |"
    )


def study(
    seeds: int, threads: int, settings: tuple[Setting, ...]
) -> tuple[list[str], list[str], int]:
    """The tables, the cells not converged, and the number of comparisons."""
    lines: list[str] = []
    flagged: list[str] = []
    compared = 0
    cells = [Cell(n, DEFAULT_ITERATIONS) for n in SUBSTEPS]
    cells += [Cell(DEFAULT_SUBSTEPS, i) for i in ITERATIONS if i != DEFAULT_ITERATIONS]
    for setting in settings:
        ref = measure(setting, Cell(REFERENCE_SUBSTEPS, DEFAULT_ITERATIONS), seeds, threads)
        lines += [
            f"### {setting.name}",
            "",
            "| substeps, iterations | survived [95 %] | median end, s [95 %] "
            "| contacts/s | real time | converged |",
            "|---|---|---|---:|---:|---|",
            row(f"{REFERENCE_SUBSTEPS}, {DEFAULT_ITERATIONS}", ref, None, seeds),
        ]
        for cell in cells:
            m = measure(setting, cell, seeds, threads)
            mark = " (default)" if cell == Cell(DEFAULT_SUBSTEPS, DEFAULT_ITERATIONS) else ""
            lines.append(row(f"{cell.substeps}, {cell.iterations}{mark}", m, ref, seeds))
            compared += 1
            if not converged(m, ref):
                flagged.append(
                    f"{setting.name} at {cell.substeps} substeps, {cell.iterations} iterations"
                    f"{mark}: survived {m.stats.rate:.3f} against {ref.stats.rate:.3f}, "
                    f"median end {_time(m.stats)} against {_time(ref.stats)}"
                )
        lines.append("")
        print("\n".join(lines[-len(cells) - 6 :]), flush=True)
    return lines, flagged, compared


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=40, help="seeds a cell (40)")
    parser.add_argument("--threads", type=int, default=2, help="worker threads (2)")
    parser.add_argument("--out", type=Path, default=OUT, help="the page to write")
    parser.add_argument("--only", type=int, nargs="*", help="settings by index (all)")
    args = parser.parse_args(argv)
    settings = tuple(SETTINGS[i] for i in args.only) if args.only else SETTINGS
    start = time.perf_counter()
    body, flagged, compared = study(args.seeds, args.threads, settings)
    minutes = (time.perf_counter() - start) / 60
    head = [
        "# The world's time step: a convergence study (first part)",
        "",
        "Written by `python docs/convergence.py"
        + (f" --seeds {args.seeds}" if args.seeds != 40 else "")
        + f"` in {math.ceil(minutes)} minutes on {args.threads} threads; do not edit by hand.",
        "",
        "Each setting runs at 16 rapier steps a control step (the reference) and at",
        'the cells below: substeps 1-8 at the "rapier" preset\'s 8 solver',
        "iterations, and iterations 2-16 at the default 4 substeps. "
        f"{args.seeds} seeds a cell, {DURATION:g} s episodes, {PIECES} pieces (11 a metre on the "
        "endless field).",
        "",
        "A cell is **converged** when its survival interval (Wilson 95 %) and its "
        "median-end interval (bootstrap 95 %) each overlap the reference's, and its "
        f"survival differs from the reference's by at most {SURVIVAL_TOLERANCE:g} (what two "
        "independent 40-seed rates differ by at the 95 % level at a rate of one half). "
        "Real time is simulated seconds a wall-clock second and core, over the batch on "
        f"{args.threads} threads (a lower bound: the batch's last episodes run alone).",
        "",
        "Not yet in this study (issue 20): the PhysX presets, the cart's penetration "
        "into a piece, tunnelling against the reference's contacts and CCD, the "
        "choice of a default, and its tests.",
        "",
        f"## Not converged by the rule: {len(flagged)} of {compared} cells",
        "",
        *(f"- {f}" for f in flagged),
        "",
        f"Each cell is one comparison at the 95 % level, so among {compared} about "
        f"{0.05 * compared:.1f} would be flagged by chance alone: a cell flagged here is "
        "one to run again at more seeds before it decides anything.",
        "",
    ]
    args.out.write_text("\n".join(head + body) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
