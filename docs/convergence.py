"""The world's time step, converged? Runs the settings that carry the
reproduction's verdicts at each rapier step (substeps a control step),
solver-iteration count and CCD switch, against a fine reference, chooses the
cheapest converged step, and writes docs/convergence.md (issue 20).

    python docs/convergence.py                 # the whole study, writes docs/convergence.md
    python docs/convergence.py --seeds 8 --only 0 5 --no-presets --out /tmp/c.md  # a quick look

The grid: under the "rapier" preset, the substeps 1, 2, 4, 8 at its 8 solver
iterations against 16 substeps, the solver iterations 2, 4, 8, 16 at the
4 substeps the world ran before this study, and 1 and 2 substeps with rapier's
CCD on the cart; under the PhysX presets, the substeps 1-8 at the SDKs' own
iterations. Each flagged cell runs again at 120 seeds, and so does the chosen
step in every setting.

Per cell: survival with its Wilson 95 % interval, the median end with its
bootstrap 95 % interval (both from pfpendulum._stats, as the reproduction
states them), new cart-debris contacts a metre travelled with a bootstrap
interval (fewer than the reference's would be pieces tunnelling through the
skids), the cart's deepest overlap with a piece (Episode.debris_penetration:
the median over episodes of each one's deepest, with a bootstrap interval, and
the deepest of all), and the real-time factor on one core (simulated seconds
over the batch's wall time times its threads).

The rule: a cell is converged when each of its intervals (survival, median
end, contacts a metre, deepest overlap) overlaps the reference's, and its
survival differs from the reference's by at most ``tolerance(seeds)``.
"""

from __future__ import annotations

import argparse
import math
import pickle
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import pfpendulum as pf
from pfpendulum._laws import LAWS
from pfpendulum._outcome import contacts, outcome
from pfpendulum._stats import (
    Survival,
    bootstrap_median_interval,
    bootstrap_ratio_interval,
    overlap,
    rate_tolerance,
    survival,
    wilson_interval,
)
from pfpendulum.paper.grounds import ENDLESS, GROUND, PATCH, debris_fields

OUT = Path(__file__).resolve().parent / "convergence.md"

REFERENCE_SUBSTEPS = 16
SUBSTEPS = (1, 2, 4, 8)
ITERATIONS = (2, 4, 8, 16)
CCD_SUBSTEPS = (1, 2)
CCDS = ("soft", "full")
DEFAULT_SUBSTEPS = 4  # the "rapier" preset's (PresetSettings::substeps)
PRESET_DEFAULT_SUBSTEPS = 8  # the PhysX presets' since this study
BEFORE_SUBSTEPS = 4  # every preset's before this study
DEFAULT_ITERATIONS = 8  # the "rapier" preset's


def tolerance(seeds: int) -> float:
    """The largest survival difference called converged: what two independent
    rates of ``seeds`` seeds differ by at the 95 % level in the worst case, a
    rate of one half (1.96 sqrt(2 · 0.25 / n): 0.219 at 40 seeds, 0.127 at 120).
    The cells share seeds but not trajectories (the contacts make every run
    chaotic), so they are independent samples; a smaller difference is within
    what the seeds resolve."""
    return rate_tolerance(seeds)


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
    ccd: str = "off"
    """Scenario.cart_ccd."""

    def label(self) -> str:
        its = "preset's" if self.iterations is None else str(self.iterations)
        ccd = "" if self.ccd == "off" else f", {self.ccd} CCD"
        at = self.iterations in (DEFAULT_ITERATIONS, None) and self.ccd == "off"
        default = DEFAULT_SUBSTEPS if self.iterations is not None else PRESET_DEFAULT_SUBSTEPS
        mark = ""
        if at and self.substeps == default:
            mark = " (default)"
        elif at and self.substeps == BEFORE_SUBSTEPS:
            mark = " (before)"
        return f"{self.substeps}, {its}{ccd}{mark}"


def scenarios(setting: Setting, cell: Cell, seeds: int) -> list[pf.Scenario]:
    fields = {
        **LAWS[setting.law].fields,
        **debris_fields(PIECES, setting.size, GROUND[setting.ground]),
        "duration": DURATION,
        "substeps": cell.substeps,
        "solver_iterations": cell.iterations,
        "cart_ccd": cell.ccd,
    }
    return [pf.Scenario(seed=s, **fields) for s in range(seeds)]


@dataclass(frozen=True)
class Measured:
    stats: Survival
    contacts_per_metre: float
    contacts_ci: tuple[float, float]
    deepest: float
    """m: the median over episodes of each one's deepest overlap with a piece."""
    deepest_ci: tuple[float, float]
    worst: float
    """m: the deepest overlap of any episode."""
    crossings: int
    """The skids' crossings of pieces within their reach (Episode.debris_crossings)."""
    tunnelled: int
    """Of those, the ones without a contact (Episode.debris_tunnelled)."""
    real_time: float
    wall: float
    """s: the batch's wall time."""

    @property
    def tunnelled_ci(self) -> tuple[float, float]:
        """The Wilson 95 % interval of the fraction of crossings that tunnelled
        ((0, 1) when there was no crossing)."""
        if self.crossings == 0:
            return (0.0, 1.0)
        return wilson_interval(self.tunnelled, self.crossings)


_CACHE: dict[tuple[Setting, Cell, int], Measured] = {}
"""Every cell measured in this run (and, with --cache, in the runs before)."""


def measure(setting: Setting, cell: Cell, seeds: int, threads: int) -> Measured:
    """The cell's statistics over seeds 0..seeds-1 (measured once a run)."""
    key = (setting, cell, seeds)
    if key in _CACHE:
        return _CACHE[key]
    batch = scenarios(setting, cell, seeds)
    start = time.perf_counter()
    episodes = pf.run_episodes(batch, threads=threads)
    wall = time.perf_counter() - start
    outcomes = [outcome(e) for e in episodes]
    simulated = sum(float(e.time[-1]) for e in episodes)
    new = np.array([contacts(e) for e in episodes], dtype=float)
    metres = np.array([e.distance_travelled for e in episodes])
    deepest = np.array([float(np.max(e.debris_penetration)) for e in episodes])
    m = Measured(
        stats=survival(outcomes),
        contacts_per_metre=float(new.sum() / metres.sum()) if metres.sum() > 0 else 0.0,
        contacts_ci=bootstrap_ratio_interval(new, metres),
        deepest=float(np.median(deepest)),
        deepest_ci=bootstrap_median_interval(deepest),
        worst=float(deepest.max()),
        crossings=int(sum(int(e.debris_crossings.sum()) for e in episodes)),
        tunnelled=int(sum(int(e.debris_tunnelled.sum()) for e in episodes)),
        real_time=simulated / (wall * threads),
        wall=wall,
    )
    _CACHE[key] = m
    return m


def reasons(m: Measured, ref: Measured, seeds: int) -> list[str]:
    """The statistics by which ``m`` is not converged to ``ref`` (none: converged)."""
    s, r = m.stats, ref.stats
    out = []
    if not overlap(s.rate_ci, r.rate_ci) or abs(s.rate - r.rate) > tolerance(seeds):
        out.append(f"survival {s.survived}/{s.n} against {r.survived}/{r.n}")
    if not overlap(s.median_end_ci, r.median_end_ci):
        out.append(f"median end {_time(s)} against {_time(r)}")
    if not overlap(m.contacts_ci, ref.contacts_ci):
        out.append(f"contacts/m {_contacts(m)} against {_contacts(ref)}")
    if not overlap(m.tunnelled_ci, ref.tunnelled_ci):
        out.append(f"tunnelled {_tunnelled(m)} against {_tunnelled(ref)}")
    return out


def converged(m: Measured, ref: Measured, seeds: int) -> bool:
    return not reasons(m, ref, seeds)


def _time(s: Survival) -> str:
    lo, hi = s.median_end_ci
    if not s.median_censored:
        median = f"{s.median_end:.2f}"
    elif 2 * s.survived == s.n:
        median = f"≥ {s.last_failure:.2f}"
    else:
        median = f"> {s.duration:g}"
    return f"{median} [{lo:.2f}, {hi:.2f}]"


def _rate(s: Survival) -> str:
    lo, hi = s.rate_ci
    return f"{s.survived}/{s.n} [{lo:.2f}, {hi:.2f}]"


def _contacts(m: Measured) -> str:
    lo, hi = m.contacts_ci
    return f"{m.contacts_per_metre:.2f} [{lo:.2f}, {hi:.2f}]"


def _tunnelled(m: Measured) -> str:
    lo, hi = m.tunnelled_ci
    return f"{m.tunnelled}/{m.crossings} [{lo:.3f}, {hi:.3f}]"


def _deepest(m: Measured) -> str:
    lo, hi = m.deepest_ci
    return f"{1e3 * m.deepest:.2f} [{1e3 * lo:.2f}, {1e3 * hi:.2f}]; {1e3 * m.worst:.1f}"


HEADER = (
    "| survived [95 %] | median end, s [95 %] | contacts/m [95 %] | tunnelled [95 %] "
    "| deepest overlap, mm [95 %]; deepest of all | real time |"
)


def row(label: str, m: Measured, ref: Measured | None, seeds: int) -> str:
    verdict = "reference" if ref is None else ("yes" if converged(m, ref, seeds) else "**no**")
    return (
        f"| {label} | {_rate(m.stats)} | {_time(m.stats)} | {_contacts(m)} | {_tunnelled(m)} "
        f"| {_deepest(m)} "
        f"| {m.real_time:.0f}× | {verdict} |"
    )


@dataclass(frozen=True)
class Flag:
    setting: Setting
    cell: Cell
    reference: Cell


Verdicts = dict[tuple[Setting, Cell], bool]


def table(
    setting: Setting,
    cells: list[Cell],
    reference: Cell,
    seeds: int,
    threads: int,
    verdicts: Verdicts,
) -> tuple[list[str], list[Flag]]:
    """One setting's table against its reference, and the cells it flags."""
    ref = measure(setting, reference, seeds, threads)
    lines = [
        f"### {setting.name}",
        "",
        f"| substeps, iterations {HEADER} converged |",
        "|---|---|---|---|---|---|---:|---|",
        row(reference.label(), ref, None, seeds),
    ]
    flags = []
    for cell in cells:
        m = measure(setting, cell, seeds, threads)
        lines.append(row(cell.label(), m, ref, seeds))
        verdicts[(setting, cell)] = converged(m, ref, seeds)
        # CCD changes the contact model: its cells are measured, not candidates.
        if not verdicts[(setting, cell)] and cell.ccd == "off":
            flags.append(Flag(setting, cell, reference))
    lines.append("")
    print("\n".join(lines), flush=True)
    return lines, flags


RAPIER_CELLS = [
    *(Cell(n, DEFAULT_ITERATIONS) for n in SUBSTEPS),
    *(Cell(BEFORE_SUBSTEPS, i) for i in ITERATIONS if i != DEFAULT_ITERATIONS),
    *(Cell(n, DEFAULT_ITERATIONS, ccd) for n in CCD_SUBSTEPS for ccd in CCDS),
]
PRESET_CELLS = [Cell(n, None) for n in SUBSTEPS]


def study(
    seeds: int,
    threads: int,
    settings: tuple[Setting, ...],
    presets: tuple[Setting, ...],
    verdicts: Verdicts,
) -> tuple[list[str], list[Flag], int]:
    """The tables, the cells not converged, and the number of comparisons."""
    lines: list[str] = ['## The "rapier" preset', ""]
    flags: list[Flag] = []
    compared = 0
    for setting in settings:
        more, flagged = table(
            setting,
            RAPIER_CELLS,
            Cell(REFERENCE_SUBSTEPS, DEFAULT_ITERATIONS),
            seeds,
            threads,
            verdicts,
        )
        lines += more
        flags += flagged
        compared += sum(c.ccd == "off" for c in RAPIER_CELLS)
    if presets:
        lines += ["## The PhysX presets, at their own solver iterations", ""]
    for setting in presets:
        more, flagged = table(
            setting, PRESET_CELLS, Cell(REFERENCE_SUBSTEPS, None), seeds, threads, verdicts
        )
        lines += more
        flags += flagged
        compared += len(PRESET_CELLS)
    return lines, flags, compared


RECHECK_HEADER = [
    "| setting | cell | survived [95 %] | median end, s [95 %] | contacts/m [95 %] "
    "| tunnelled [95 %] | deepest overlap, mm | reference: survived | median end "
    "| contacts/m | tunnelled | deepest overlap | converged |",
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
]


def again(flags: list[Flag], threads: int, verdicts: Verdicts) -> list[str]:
    """Each cell of ``flags`` and its reference at RECHECK_SEEDS seeds, as
    table rows; the verdicts at that many seeds replace the first ones."""
    n = RECHECK_SEEDS
    lines = []
    for f in flags:
        m = measure(f.setting, f.cell, n, threads)
        ref = measure(f.setting, f.reference, n, threads)
        verdicts[(f.setting, f.cell)] = converged(m, ref, n)
        verdict = "yes" if verdicts[(f.setting, f.cell)] else "**no**"
        lines.append(
            f"| {f.setting.name} | {f.cell.label()} | {_rate(m.stats)} | {_time(m.stats)} "
            f"| {_contacts(m)} | {_tunnelled(m)} | {_deepest(m)} | {_rate(ref.stats)} "
            f"| {_time(ref.stats)} | {_contacts(ref)} | {_tunnelled(ref)} | {_deepest(ref)} "
            f"| {verdict} |"
        )
        print(lines[-1], flush=True)
    return lines


def choose(
    settings: tuple[Setting, ...],
    cells: list[Cell],
    threads: int,
    verdicts: Verdicts,
    rechecked: set[tuple[Setting, Cell]],
) -> tuple[Cell | None, list[str]]:
    """The cheapest of ``cells`` (fewest substeps first) converged in every
    setting, confirmed at RECHECK_SEEDS seeds in each setting it was not
    already rechecked in; and the confirmation's rows."""
    rows: list[str] = []
    for cell in sorted(cells, key=lambda c: c.substeps):
        if not all(verdicts.get((s, cell), False) for s in settings):
            continue
        todo = [
            Flag(s, cell, Cell(REFERENCE_SUBSTEPS, cell.iterations))
            for s in settings
            if (s, cell) not in rechecked
        ]
        rows += again(todo, threads, verdicts)
        rechecked.update((f.setting, f.cell) for f in todo)
        if all(verdicts[(s, cell)] for s in settings):
            return cell, rows
    return None, rows


def fast_motion(settings: tuple[Setting, ...], seeds: int, threads: int) -> list[str]:
    """Tunnelling at each step, with and without CCD, and what CCD costs (the
    cells are measured by then)."""
    plain = [Cell(n, DEFAULT_ITERATIONS) for n in (REFERENCE_SUBSTEPS, *reversed(SUBSTEPS))]
    ccd = [Cell(n, DEFAULT_ITERATIONS, c) for n in reversed(CCD_SUBSTEPS) for c in CCDS]
    lines = [
        "## Fast motion: tunnelling and CCD",
        "",
        "The pf variant drives the cart at up to 32 m/s: 0.16 m a rapier step at 4 "
        "substeps, 0.32 m at 2 and 0.64 m at 1, against pieces of 5-15 mm and a contact "
        "prediction of 20 mm. A skid **crosses** a piece when the piece's centre passes "
        "from one side of the skid's centre to the other while the skid's lowest point "
        "lies within the piece's height (`Episode.debris_crossings`); the crossing "
        "**tunnelled** when the skid never touched the piece since it last crossed it "
        "(`Episode.debris_tunnelled`): the piece passed through the skid. A touch is an "
        "overlap or any of rapier's solver contacts, speculative ones (up to 20 mm ahead) "
        "included, so a skid that passes a piece and leaves a predicted contact behind "
        "counts as touching it: the tunnels counted are a lower bound. Rapier's CCD "
        'on the cart (`Scenario(cart_ccd="soft")`: contacts predicted as far as the cart '
        'moves in a step; `"full"`: the cart swept along the step and stopped at the '
        "first impact) is the remedy rapier offers. Its cost is the real-time factor "
        "without CCD over that with it (above 1: CCD is slower; single batches on a "
        "shared machine, so a rough figure).",
        "",
        "Tunnelled crossings, of all crossings:",
        "",
        "| setting | max speed, m/s | "
        + " | ".join(c.label() for c in plain + ccd)
        + " | cost of soft CCD at 2 | of full CCD at 2 |",
        "|---|---:|" + "---|" * len(plain + ccd) + "---:|---:|",
    ]
    for s in settings:
        ms = [measure(s, c, seeds, threads) for c in plain + ccd]
        at2 = measure(s, Cell(2, DEFAULT_ITERATIONS), seeds, threads)
        costs = [
            at2.real_time / measure(s, Cell(2, DEFAULT_ITERATIONS, c), seeds, threads).real_time
            for c in CCDS
        ]
        lines.append(
            f"| {s.name} | {ms[0].stats.max_speed:.1f} | "
            + " | ".join(f"{m.tunnelled}/{m.crossings}" for m in ms)
            + f" | {costs[0]:.2f} | {costs[1]:.2f} |"
        )
    lines.append("")
    for c in ccd:
        ref_cell = Cell(REFERENCE_SUBSTEPS, DEFAULT_ITERATIONS)
        why = []
        for s in settings:
            ref = measure(s, ref_cell, seeds, threads)
            failed = reasons(measure(s, c, seeds, threads), ref, seeds)
            if failed:
                why.append(f"{s.name} ({'; '.join(failed)})")
        lines += [
            f"- {c.label()}: not converged in {len(why)} of {len(settings)} settings"
            + (": " + ", ".join(why) if why else "")
            + ".",
        ]
    lines.append("")
    return lines


def cheaper_text(
    name: str, settings: tuple[Setting, ...], cells: list[Cell], chosen: Cell | None, seeds: int
) -> list[str]:
    """Why each step cheaper than the chosen one is not the default: the
    settings it is not converged in, by which statistics, at the most seeds
    measured."""
    if not settings:
        return []
    lines = []
    for cell in sorted(cells, key=lambda c: c.substeps):
        if chosen is not None and cell.substeps >= chosen.substeps:
            break
        why = []
        for s in settings:
            n = RECHECK_SEEDS if (s, cell, RECHECK_SEEDS) in _CACHE else seeds
            ref = _CACHE[(s, Cell(REFERENCE_SUBSTEPS, cell.iterations), n)]
            failed = reasons(_CACHE[(s, cell, n)], ref, n)
            if failed:
                why.append(f"{s.name} at {n} seeds ({'; '.join(failed)})")
        steps = f"{cell.substeps} substep" + ("s" if cell.substeps > 1 else "")
        lines.append(
            f"- {steps} under {name}: not converged in {len(why)} of {len(settings)} "
            "settings: " + ", ".join(why) + "."
        )
    return [*lines, ""] if lines else []


def _load(path: Path | None) -> None:
    if path is not None and path.exists():
        with path.open("rb") as f:
            _CACHE.update(pickle.load(f))


def _save(path: Path | None) -> None:
    if path is not None:
        with path.open("wb") as f:
            pickle.dump(_CACHE, f)


def main(argv: list[str] | None = None) -> int:
    global RECHECK_SEEDS
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=40, help="seeds a cell (40)")
    parser.add_argument("--threads", type=int, default=2, help="worker threads (2)")
    parser.add_argument("--out", type=Path, default=OUT, help="the page to write")
    parser.add_argument("--only", type=int, nargs="*", help="settings by index (all)")
    parser.add_argument("--no-presets", action="store_true", help="the rapier preset only")
    parser.add_argument(
        "--recheck-seeds",
        type=int,
        default=RECHECK_SEEDS,
        help=f"seeds of the second look at flagged cells and of the confirmation ({RECHECK_SEEDS})",
    )
    parser.add_argument(
        "--cache",
        type=Path,
        help="a pickle of the cells measured: read if it exists, written at the end "
        "(to rewrite the page without running the cells again)",
    )
    args = parser.parse_args(argv)
    RECHECK_SEEDS = args.recheck_seeds
    _load(args.cache)
    settings = tuple(SETTINGS[i] for i in args.only) if args.only else SETTINGS
    presets = () if args.no_presets else PRESET_SETTINGS
    verdicts: Verdicts = {}
    body, flags, compared = study(args.seeds, args.threads, settings, presets, verdicts)
    n = RECHECK_SEEDS
    recheck_rows = again(flags, args.threads, verdicts)
    rechecked = {(f.setting, f.cell) for f in flags}
    steps = [c for c in RAPIER_CELLS if c.iterations == DEFAULT_ITERATIONS and c.ccd == "off"]
    chosen, confirm_rows = choose(settings, steps, args.threads, verdicts, rechecked)
    chosen_presets, preset_rows = (None, [])
    if presets:
        chosen_presets, preset_rows = choose(
            presets, PRESET_CELLS, args.threads, verdicts, rechecked
        )
    minutes = sum(m.wall for m in _CACHE.values()) / 60
    flagged = [f for f in flags if not verdicts[(f.setting, f.cell)]]

    def before_text(cell: Cell | None) -> str:
        if cell is None:
            return ""
        if cell.substeps == BEFORE_SUBSTEPS:
            return f"Unchanged: the world ran {BEFORE_SUBSTEPS} substeps before this study."
        return f"Changed: the world ran {BEFORE_SUBSTEPS} substeps before this study."

    def step_text(cell: Cell | None) -> str:
        if cell is None:
            return "none of the steps studied"
        ms = 1e3 * 0.02 / cell.substeps
        return f"{cell.substeps} substeps ({ms:g} ms at dt = 20 ms)"

    seeds = args.seeds
    head = [
        "# The world's time step: a convergence study",
        "",
        "Written by `python docs/convergence.py"
        + (f" --seeds {seeds}" if seeds != 40 else "")
        + f"`; its cells ran {math.ceil(minutes)} minutes on {args.threads} threads. Do not "
        "edit by hand.",
        "",
        "Each setting runs at 16 rapier steps a control step (the reference) and at",
        'the cells below: under the "rapier" preset, substeps 1-8 at its 8 solver',
        f"iterations, iterations 2-16 at the {BEFORE_SUBSTEPS} substeps the world ran before "
        "this study, and 1 and 2 substeps with rapier's soft and full CCD on the cart; under "
        "the PhysX "
        "presets, substeps 1-8 at the SDKs' own iteration counts. "
        f"{seeds} seeds a cell, {DURATION:g} s episodes, {PIECES} pieces (11 a metre on the "
        "endless field).",
        "",
        "Per cell: survival; the median end; new cart-debris contacts a metre the cart "
        "travelled (the rises of `Episode.debris_contacts`, pooled over the episodes, with "
        "a bootstrap interval over episodes); the crossings of a piece by a skid that "
        "tunnelled, of all crossings (the section on fast motion defines both); and the "
        "cart's deepest overlap with a piece at the end of a rapier step "
        "(`Episode.debris_penetration`: the median over episodes of each episode's "
        "deepest, with its bootstrap interval, then the deepest of any episode).",
        "",
        "A cell is **converged** when each of its intervals (survival and tunnelled "
        "crossings: Wilson 95 %; median end and contacts a metre: bootstrap 95 %) overlaps "
        f"the reference's, and its survival differs from the reference's by at most "
        f"{tolerance(seeds):.3f}: what two independent {seeds}-seed rates differ by at the "
        "95 % level at a rate of one half, the widest case "
        "(1.96 sqrt(0.5 / n)); a smaller difference is within what the seeds resolve. "
        "The deepest overlap is reported, not ruled on: it is the largest excursion of "
        "rapier's compliant contacts over a whole episode, which shrinks with the step "
        "through every step studied, as an integration error does; what it could do to "
        "the benchmark (a piece passing through a skid, a fall at another time) is what "
        "the rule's statistics measure. "
        "Real time is simulated seconds a wall-clock second and core, over the batch on "
        f"{args.threads} threads (a lower bound: the batch's last episodes run alone; the "
        "machine is shared, so compare a column's cells, not single figures).",
        "",
        "## The default",
        "",
        f'- **"rapier" preset: {step_text(chosen)}**, the cheapest step at its 8 solver '
        "iterations that the rule calls converged in every setting, at "
        f"{seeds} seeds and again at {n}. " + before_text(chosen),
        f"- **PhysX presets: {step_text(chosen_presets)}**, the cheapest by the same rule "
        "at the SDKs' own iteration counts. " + before_text(chosen_presets),
        "- The SDKs' own step (1/60 s, PhysX 2.8's default `maxTimestep` and the step of "
        "both SDKs' samples) is coarser than 1 substep here (20 ms is 1.2 of it); the "
        "paper states none.",
        "",
        *cheaper_text('the "rapier" preset', settings, steps, chosen, seeds),
        *cheaper_text("the PhysX presets", presets, PRESET_CELLS, chosen_presets, seeds),
        f"The confirmation at {n} seeds (rule: survival within {tolerance(n):.3f}), of each "
        "candidate step in every setting not rechecked below, cheapest first (a step "
        "flagged at 40 seeds and converged at 120 counts as converged):",
        "",
        *RECHECK_HEADER,
        *confirm_rows,
        *preset_rows,
        "",
        f"## Not converged by the rule: {len(flagged)} of {compared} cells",
        "",
        f"At {seeds} seeds, {len(flags)} of {compared} cells were flagged. Each cell is one "
        f"comparison at the 95 % level, so about {0.05 * compared:.1f} would be flagged by "
        f"chance alone: each flagged cell ran again, with its reference, at {n} seeds "
        "(the table after the setting tables). Those still not converged at "
        f"{n} seeds:",
        "",
        *(f"- {f.setting.name}: {f.cell.label()}" for f in flagged),
        "",
    ]
    tail = [
        *fast_motion(settings, seeds, args.threads),
        f"## The flagged cells again, at {n} seeds",
        "",
        f"The rule at {n} seeds allows a survival difference of {tolerance(n):.3f}.",
        "",
        *RECHECK_HEADER,
        *recheck_rows,
        "",
    ]
    _save(args.cache)
    args.out.write_text("\n".join(head + body + tail) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
