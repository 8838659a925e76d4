"""The world's time step, converged? Runs the settings that carry the
reproduction's verdicts at each rapier step (substeps a control step) and
solver-iteration count, against a fine reference, and writes
docs/convergence.md (issue 20).

    python docs/convergence.py                 # the whole study, writes docs/convergence.md
    python docs/convergence.py --seeds 8 --out /tmp/c.md   # a quick look

The study so far (this script's first part): the "rapier" preset, the
substeps 1, 2, 4, 8 at its 8 solver iterations against 16 substeps, and the
solver iterations 2, 4, 8, 16 at 4 substeps; the PhysX presets' substeps at
their own iterations; each flagged cell again at 120 seeds. Not yet the
cart's penetration into a piece, nor CCD.

Per cell: survival with its Wilson 95 % interval, the median end with its
bootstrap 95 % interval (both from pfpendulum._stats, as the reproduction
states them), new contacts a second (Outcome's contacts_per_second) and the
real-time factor on one core (simulated seconds over the batch's wall time
times its threads).

The rule: a cell is converged when its survival interval and its median-end
interval each overlap the reference's, and its survival differs from the
reference's by at most ``tolerance(seeds)``.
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


def tolerance(seeds: int) -> float:
    """The largest survival difference called converged: what two independent
    rates of ``seeds`` seeds differ by at the 95 % level in the worst case, a
    rate of one half (1.96 sqrt(2 · 0.25 / n): 0.219 at 40 seeds, 0.127 at 120).
    The cells share seeds but not trajectories (the contacts make every run
    chaotic), so they are independent samples; a smaller difference is within
    what the seeds resolve."""
    return 1.96 * math.sqrt(0.5 / seeds)


RECHECK_SEEDS = 120
"""Seeds for a second look at each cell the rule flags, and at its reference."""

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

PRESETS = ("physx2", "physx3")
PRESET_SETTINGS = tuple(
    Setting(s.name.replace("endless", f"endless, {preset}"), s.law, f"endless_{preset}", s.size)
    for preset in PRESETS
    for s in SETTINGS
    if s.ground == ENDLESS
)
"""The endless settings again under each PhysX preset, at the preset's own
solver iterations (4): the SDKs' counts stay, only the step is studied."""


@dataclass(frozen=True)
class Cell:
    substeps: int
    iterations: int | None
    """None: the preset's."""

    def label(self) -> str:
        its = "preset's" if self.iterations is None else str(self.iterations)
        default = self.substeps == DEFAULT_SUBSTEPS and self.iterations in (
            DEFAULT_ITERATIONS,
            None,
        )
        mark = " (default)" if default else ""
        return f"{self.substeps}, {its}{mark}"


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


def converged(m: Measured, ref: Measured, seeds: int) -> bool:
    s, r = m.stats, ref.stats
    return (
        overlap(s.rate_ci, r.rate_ci)
        and abs(s.rate - r.rate) <= tolerance(seeds)
        and overlap(s.median_end_ci, r.median_end_ci)
    )


def _time(s: Survival) -> str:
    lo, hi = s.median_end_ci
    median = f"> {s.duration:g}" if s.median_censored else f"{s.median_end:.2f}"
    return f"{median} [{lo:.2f}, {hi:.2f}]"


def row(label: str, m: Measured, ref: Measured | None, seeds: int) -> str:
    s = m.stats
    lo, hi = s.rate_ci
    verdict = "reference" if ref is None else ("yes" if converged(m, ref, seeds) else "**no**")
    return (
        f"| {label} | {round(s.rate * seeds)}/{seeds} [{lo:.2f}, {hi:.2f}] | {_time(s)} | "
        f"{s.contacts_per_second:.1f} | {m.real_time:.0f}× | {verdict} |"
    )


@dataclass(frozen=True)
class Flag:
    setting: Setting
    cell: Cell
    reference: Cell


def table(
    setting: Setting, cells: list[Cell], reference: Cell, seeds: int, threads: int
) -> tuple[list[str], list[Flag]]:
    """One setting's table against its reference, and the cells it flags."""
    ref = measure(setting, reference, seeds, threads)
    lines = [
        f"### {setting.name}",
        "",
        "| substeps, iterations | survived [95 %] | median end, s [95 %] "
        "| contacts/s | real time | converged |",
        "|---|---|---|---:|---:|---|",
        row(reference.label(), ref, None, seeds),
    ]
    flags = []
    for cell in cells:
        m = measure(setting, cell, seeds, threads)
        lines.append(row(cell.label(), m, ref, seeds))
        if not converged(m, ref, seeds):
            flags.append(Flag(setting, cell, reference))
    lines.append("")
    print("\n".join(lines), flush=True)
    return lines, flags


def study(
    seeds: int, threads: int, settings: tuple[Setting, ...], presets: tuple[Setting, ...]
) -> tuple[list[str], list[Flag], int]:
    """The tables, the cells not converged, and the number of comparisons."""
    lines: list[str] = ['## The "rapier" preset', ""]
    flags: list[Flag] = []
    cells = [Cell(n, DEFAULT_ITERATIONS) for n in SUBSTEPS]
    cells += [Cell(DEFAULT_SUBSTEPS, i) for i in ITERATIONS if i != DEFAULT_ITERATIONS]
    compared = 0
    for setting in settings:
        more, flagged = table(
            setting, cells, Cell(REFERENCE_SUBSTEPS, DEFAULT_ITERATIONS), seeds, threads
        )
        lines += more
        flags += flagged
        compared += len(cells)
    if presets:
        lines += ["## The PhysX presets, at their own solver iterations", ""]
    preset_cells = [Cell(n, None) for n in SUBSTEPS]
    for setting in presets:
        more, flagged = table(setting, preset_cells, Cell(REFERENCE_SUBSTEPS, None), seeds, threads)
        lines += more
        flags += flagged
        compared += len(preset_cells)
    return lines, flags, compared


def recheck(flags: list[Flag], threads: int) -> list[str]:
    """Each flagged cell and its reference again, at RECHECK_SEEDS seeds."""
    if not flags:
        return []
    n = RECHECK_SEEDS
    lines = [
        f"## The flagged cells again, at {n} seeds",
        "",
        f"The rule at {n} seeds allows a survival difference of {tolerance(n):.3f}.",
        "",
        "| setting | cell | survived [95 %] | median end, s [95 %] | reference survived "
        "| reference median end | converged |",
        "|---|---|---|---|---|---|---|",
    ]
    for f in flags:
        m = measure(f.setting, f.cell, n, threads)
        ref = measure(f.setting, f.reference, n, threads)
        s, r = m.stats, ref.stats
        verdict = "yes" if converged(m, ref, n) else "**no**"
        lines.append(
            f"| {f.setting.name} | {f.cell.label()} | {round(s.rate * n)}/{n} "
            f"[{s.rate_ci[0]:.2f}, {s.rate_ci[1]:.2f}] | {_time(s)} | {round(r.rate * n)}/{n} "
            f"[{r.rate_ci[0]:.2f}, {r.rate_ci[1]:.2f}] | {_time(r)} | {verdict} |"
        )
        print(lines[-1], flush=True)
    lines.append("")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=40, help="seeds a cell (40)")
    parser.add_argument("--threads", type=int, default=2, help="worker threads (2)")
    parser.add_argument("--out", type=Path, default=OUT, help="the page to write")
    parser.add_argument("--only", type=int, nargs="*", help="settings by index (all)")
    parser.add_argument("--no-presets", action="store_true", help="the rapier preset only")
    args = parser.parse_args(argv)
    settings = tuple(SETTINGS[i] for i in args.only) if args.only else SETTINGS
    presets = () if args.no_presets else PRESET_SETTINGS
    start = time.perf_counter()
    body, flags, compared = study(args.seeds, args.threads, settings, presets)
    again = recheck(flags, args.threads)
    minutes = (time.perf_counter() - start) / 60
    head = [
        "# The world's time step: a convergence study (first part)",
        "",
        "Written by `python docs/convergence.py"
        + (f" --seeds {args.seeds}" if args.seeds != 40 else "")
        + f"` in {math.ceil(minutes)} minutes on {args.threads} threads; do not edit by hand.",
        "",
        "Each setting runs at 16 rapier steps a control step (the reference) and at",
        'the cells below: under the "rapier" preset, substeps 1-8 at its 8 solver',
        "iterations and iterations 2-16 at the default 4 substeps; under the PhysX "
        "presets, substeps 1-8 at the SDKs' own iteration counts. "
        f"{args.seeds} seeds a cell, {DURATION:g} s episodes, {PIECES} pieces (11 a metre on the "
        "endless field).",
        "",
        "A cell is **converged** when its survival interval (Wilson 95 %) and its "
        "median-end interval (bootstrap 95 %) each overlap the reference's, and its "
        f"survival differs from the reference's by at most {tolerance(args.seeds):.3f} (what "
        f"two independent {args.seeds}-seed rates differ by at the 95 % level at a rate of "
        "one half). "
        "Real time is simulated seconds a wall-clock second and core, over the batch on "
        f"{args.threads} threads (a lower bound: the batch's last episodes run alone).",
        "",
        "Not yet in this study (issue 20): the cart's penetration into a piece, "
        "tunnelling against the reference's contacts and CCD, the choice of a "
        "default, and its tests.",
        "",
        f"## Not converged by the rule: {len(flags)} of {compared} cells",
        "",
        *(f"- {f.setting.name}: {f.cell.label()}" for f in flags),
        "",
        f"Each cell is one comparison at the 95 % level, so among {compared} about "
        f"{0.05 * compared:.1f} would be flagged by chance alone: each flagged cell is run "
        f"again, with its reference, at {RECHECK_SEEDS} seeds (the section after the tables).",
        "",
    ]
    args.out.write_text("\n".join(head + body + again) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
