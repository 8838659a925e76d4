"""Each claim of the paper as a record: what it reads, its measure, its verdict rule.

Saito & Kobayashi (WCECS 2013) make eleven claims in sections V-D to VII
(Figs 5-20). A ``Claim`` names the run it reads (a paper setting of
experiments.py, the particle-count study or the debris-size sweep: a
``Study``), how the
report shows its measurement under one interpretation (``measure``) and when
it holds (``rule``). report.py renders whatever ``claims(config)`` returns, in
order: adding a claim is one entry there.

Both ``measure`` and ``rule`` take the run's Results, an interpretation
(``LITERAL`` for Scenario's defaults, or the claim's ``variant``) and a ground
(``grounds.GROUNDS``: the verdicts stand on the endless field, ``ENDLESS``; the
patch's and the presets' are shown beside). For a claim on a paper setting,
any interpretation other than the literal one reads the setting's own variant
(``Setting.law_under``); the sweep's claims read the pf and eom laws of that
interpretation (``LAWS``). Fig. 5's particle study and the sweep run on the
patch and the endless field (``ground_of`` says which a claim reads).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

from .._laws import EOM_VARIANT, LAWS, LITERAL, PF_VARIANT, Law
from .._outcome import NEAR_ZERO
from .._stats import (
    Survival,
    bootstrap_difference_interval,
    bootstrap_mean_interval,
    finite_mean,
)
from .cells import Cell, Study
from .config import Config
from .grounds import ENDLESS, PATCH
from .results import Results

ESTIMATE_TOLERANCE = 0.01
"""rad: "almost correct" (Fig. 10) when the mean |phi_hat - phi| is below this."""

PROPORTIONAL = 0.9
"""V-D's "f_hat proportional to f" when corr(f_hat, f1(|phi|)) is at least this."""

EXPERIMENTS = (Study.PAPER, Study.PARTICLES, Study.SWEEP)
"""The runs a claim can read: a paper setting (on both plants), Fig. 5's study, the sweep."""

Measure = Callable[[Results, str, str], str]
Rule = Callable[[Results, str, str], bool]


@dataclass(frozen=True)
class Claim:
    """A claim of the paper, measured under the literal law and one named interpretation."""

    ref: str
    """Where the paper makes it: "Fig. 5", "VI-A", ..."""
    text: str
    variant: str
    """The named interpretation shown beside the literal law."""
    experiment: Study
    """The run it reads, one of ``EXPERIMENTS`` (or its value: "paper", ...)."""
    setting: str | None
    """For ``Study.PAPER``: the setting's key (experiments.paper_settings)."""
    measure: Measure
    """The table cell: the claim's measurement under an interpretation."""
    rule: Rule
    """The verdict rule: whether the claim holds under an interpretation."""
    ablate: bool = False
    """For "the pf variant holds the pole": list the variant's fixes it cannot lose."""

    def __post_init__(self) -> None:
        if self.experiment not in EXPERIMENTS:
            names = tuple(e.value for e in EXPERIMENTS)
            raise ValueError(f"experiment must be one of {names}, got {self.experiment!r}")
        object.__setattr__(self, "experiment", Study(self.experiment))
        if (self.setting is not None) != (self.experiment is Study.PAPER):
            raise ValueError(f"setting: a paper claim names one, others none; got {self.setting!r}")


# --- reading the results ---


def paper(
    res: Results, key: str, interp: str, plant: str = "world", ground: str = ENDLESS
) -> Survival:
    """A paper setting's Survival under the literal law, the LQR baseline or
    (otherwise) its own variant, on ``ground`` (the analytic plant: the patch's
    run, which has no debris)."""
    law = res.setting(key).law_under(interp)
    return res.survival[Cell.paper(key, law, plant, ground)]


def ground_of(claim: Claim, ground: str) -> str | None:
    """The ground a claim's measurement reads when asked for ``ground``: the
    ground itself, or None where the run does not exist (Fig. 5's study and
    the sweep run on the patch and the endless field only)."""
    if claim.experiment in (Study.PARTICLES, Study.SWEEP):
        return ground if ground in (PATCH, ENDLESS) else None
    return ground


def _particle_law(interp: str) -> Law:
    """Fig. 5's law under an interpretation: the pf law, literal or its variant."""
    return LAWS["pf"] if interp == LITERAL else LAWS["pf-variant"]


def _sweep_pair(interp: str) -> tuple[Law, Law]:
    """The sweep's (pf, eom) laws under an interpretation."""
    if interp == LITERAL:
        return LAWS["pf"], LAWS["eom"]
    return LAWS["pf-variant"], LAWS["eom-variant"]


# --- how a measurement reads ---


def fmt_time(s: Survival) -> str:
    """Median end time with its bootstrap CI; "> duration" when more than half
    survive, and "≥ the last failure" when exactly half do (_stats.Survival)."""
    if s.median_censored:
        if 2 * s.survived == s.n:
            return f"median end ≥ {s.last_failure:.2f} s (half survive)"
        return f"median end > {s.duration:g} s"
    lo, hi = s.median_end_ci
    hi_text = f"> {s.duration:g}" if hi >= s.duration else f"{hi:.2f}"
    return f"median end {s.median_end:.2f} s [{lo:.2f}, {hi_text}]"


def _rad(value: float) -> str:
    """An error in rad; a mean over no samples (the pole never came near 0)
    reads as such rather than as NaN."""
    if value != value:
        return "not measured (no such samples)"
    return f"{value:.4f} rad"


def fmt_exposure(s: Survival) -> str:
    """How much debris the runs met: time over a piece, distance, top speed, contacts."""
    return (
        f"over debris {s.fraction_near_debris:.0%} of the time, "
        f"travels {s.median_distance_travelled:.3g} m (median), "
        f"top speed {s.max_speed:.3g} m/s, {s.contacts_per_second:.3g} contacts/s"
    )


def fmt_survival(s: Survival, estimates: bool = True) -> str:
    """One cell: survivors, Wilson CI, time to failure, RMS angle, estimation
    error, exposure to the debris."""
    lo, hi = s.rate_ci
    reasons = ", ".join(f"{k} {v}" for k, v in s.reasons.items())
    parts = [f"**{s.survived}/{s.n} up** [{lo:.2f}, {hi:.2f}]", fmt_time(s)]
    if reasons:
        parts.append(f"({reasons})")
    parts.append(f"RMS φ {s.rms_angle:.3f} rad")
    if estimates and math.isfinite(s.mean_estimation_error):
        parts.append(f"mean |φ̂ − φ| {s.mean_estimation_error:.4f} rad")
    parts.append(fmt_exposure(s))
    return "; ".join(parts)


# --- measures ---


def survival_of(key: str) -> Measure:
    """The setting's survival cell."""
    return lambda res, interp, ground: fmt_survival(paper(res, key, interp, ground=ground))


def particle_errors(res: Results, interp: str, ground: str = ENDLESS) -> str:
    """Fig. 5: the mean estimation error at each K, over the paper's trials and
    over all the seeds with its bootstrap interval."""
    law = _particle_law(interp)
    c = res.config
    cells = []
    for k in c.particle_counts:
        cell = Cell.particle_count(law, k, ground)
        errors, s = res.errors[cell], res.survival[cell]
        lo, hi = bootstrap_mean_interval(errors)
        cells.append(
            f"K={k}: {finite_mean(errors[: c.particle_trials]):.4f} ({c.particle_trials} trials), "
            f"{finite_mean(errors):.4f} [{lo:.4f}, {hi:.4f}] ({c.particle_seeds} seeds, "
            f"{s.survived} up)"
        )
    return "mean |φ̂ − φ| (rad): " + "; ".join(cells)


def sweep_survivors(res: Results, interp: str, ground: str = ENDLESS) -> str:
    """VII: survivors of the pf and the eom law at each debris size."""
    pf, eom = _sweep_pair(interp)
    cells = [
        f"{s * 1e3:g} mm: {res.survival[Cell.size(pf, ground, s)].survived} vs "
        f"{res.survival[Cell.size(eom, ground, s)].survived}"
        for s in res.config.sweep_sizes
    ]
    return f"up of {res.config.side_seeds}, pf vs eom: " + "; ".join(cells)


def errors_near_zero(key: str) -> Measure:
    """Fig. 10's remark: the error where |phi| is almost 0 and elsewhere, both plants."""

    def measure(res: Results, interp: str, ground: str) -> str:
        s = paper(res, key, interp, ground=ground)
        a = paper(res, key, interp, "analytic")
        return (
            f"mean |φ̂ − φ| {_rad(s.error_near_zero)} where |φ| < {NEAR_ZERO}, "
            f"{_rad(s.error_away_from_zero)} elsewhere (analytic plant, no debris: "
            f"{_rad(a.error_near_zero)} and {_rad(a.error_away_from_zero)})"
        )

    return measure


def force_correlation(key: str) -> Measure:
    """V-D: corr(f_hat, f1(|phi|)), then the survival cell."""

    def measure(res: Results, interp: str, ground: str) -> str:
        s = paper(res, key, interp, ground=ground)
        return f"corr(f̂, f1(|φ|)) {s.force_estimate_correlation:.3f}; " + fmt_survival(s)

    return measure


# --- verdict rules ---


def mostly_survives(s: Survival) -> bool:
    """The verdict rule for "the pole is held": the Wilson interval lies above 1/2."""
    return s.rate_ci[0] > 0.5


def mostly_fails(s: Survival) -> bool:
    """The verdict rule for "the pole falls": the Wilson interval lies below 1/2."""
    return s.rate_ci[1] < 0.5


def holds(key: str) -> Rule:
    """The pole is held on the setting (``mostly_survives``)."""
    return lambda res, interp, ground: mostly_survives(paper(res, key, interp, ground=ground))


def loses_what_it_held(key: str, held: str) -> Rule:
    """The pole is lost on ``key`` (``mostly_fails``) and held on ``held``."""
    return lambda res, interp, ground: (
        mostly_fails(paper(res, key, interp, ground=ground))
        and mostly_survives(paper(res, held, interp, ground=ground))
    )


def errors_fall_with_k(res: Results, interp: str, ground: str = ENDLESS) -> bool:
    """Fig. 5: the mean estimation error falls from each K to the next, resolved
    over all the seeds: each step's percentile-bootstrap 95 % interval of
    mean(K) - mean(next K) lies above 0 (Config.particle_seeds; the paper's
    5 trials are shown beside, not ruled on)."""
    law = _particle_law(interp)
    errs = [res.errors[Cell.particle_count(law, k, ground)] for k in res.config.particle_counts]
    return all(bootstrap_difference_interval(a, b)[0] > 0 for a, b in itertools.pairwise(errs))


def more_robust(res: Results, interp: str, ground: str = ENDLESS) -> bool:
    """VII: pf never survives less often than eom, and somewhere significantly more."""
    pf, eom = _sweep_pair(interp)
    cells = [
        (res.survival[Cell.size(pf, ground, s)], res.survival[Cell.size(eom, ground, s)])
        for s in res.config.sweep_sizes
    ]
    never_worse = all(a.rate >= b.rate for a, b in cells)
    somewhere_better = any(a.rate_ci[0] > b.rate_ci[1] for a, b in cells)
    return never_worse and somewhere_better


def estimate_within(key: str, tolerance: float) -> Rule:
    """The mean |phi_hat - phi| is below ``tolerance`` (rad)."""
    return lambda res, interp, ground: (
        paper(res, key, interp, ground=ground).mean_estimation_error < tolerance
    )


def worse_near_zero(key: str) -> Rule:
    """The estimate's error is larger where |phi| < NEAR_ZERO than elsewhere."""

    def rule(res: Results, interp: str, ground: str) -> bool:
        s = paper(res, key, interp, ground=ground)
        return s.error_near_zero > s.error_away_from_zero

    return rule


def correlated(key: str, at_least: float) -> Rule:
    """corr(f_hat, f1(|phi|)) is at least ``at_least``."""
    return lambda res, interp, ground: (
        paper(res, key, interp, ground=ground).force_estimate_correlation >= at_least
    )


# --- the claims ---


def claims(config: Config) -> list[Claim]:
    """The paper's claims, in its order."""
    more, large = config.more_count, config.large_size * 1e3
    ks = ", ".join(str(k) for k in config.particle_counts)
    pf, eom = PF_VARIANT, EOM_VARIANT
    return [
        Claim(
            "Fig. 5",
            f"the angle estimate's error falls as K grows ({ks})",
            pf,
            Study.PARTICLES,
            None,
            particle_errors,
            errors_fall_with_k,
        ),
        Claim(
            "Figs 6-7",
            "the eom law (eqs 5-6) holds the pole without debris",
            eom,
            Study.PAPER,
            "eom_no_debris",
            survival_of("eom_no_debris"),
            holds("eom_no_debris"),
        ),
        Claim(
            "Figs 8-9",
            "over 22 x 5 mm the eom law loses the pole it held without debris",
            eom,
            Study.PAPER,
            "eom_22x5mm",
            survival_of("eom_22x5mm"),
            loses_what_it_held("eom_22x5mm", "eom_no_debris"),
        ),
        Claim(
            "Figs 10-11",
            "the pf law (eqs 7-9) holds the pole over 22 x 5 mm",
            pf,
            Study.PAPER,
            "pf_22x5mm",
            survival_of("pf_22x5mm"),
            holds("pf_22x5mm"),
            ablate=True,
        ),
        Claim(
            "Fig. 10",
            f"φ̂ tracks φ almost correctly (mean |φ̂ − φ| < {ESTIMATE_TOLERANCE} rad)",
            pf,
            Study.PAPER,
            "pf_22x5mm",
            survival_of("pf_22x5mm"),
            estimate_within("pf_22x5mm", ESTIMATE_TOLERANCE),
        ),
        Claim(
            "Fig. 10",
            f"the estimate is worse where φ is almost 0 (|φ| < {NEAR_ZERO} rad)",
            pf,
            Study.PAPER,
            "pf_22x5mm",
            errors_near_zero("pf_22x5mm"),
            worse_near_zero("pf_22x5mm"),
        ),
        Claim(
            "Fig. 12, V-D",
            f"the hidden force is estimated, f̂ ∝ f (corr(f̂, f1(|φ|)) ≥ {PROPORTIONAL})",
            pf,
            Study.PAPER,
            "pf_22x5mm",
            force_correlation("pf_22x5mm"),
            correlated("pf_22x5mm", PROPORTIONAL),
        ),
        Claim(
            "Figs 15-17",
            f"the pf law holds the pole over more pieces of 5 mm ({more})",
            pf,
            Study.PAPER,
            "pf_more5mm",
            survival_of("pf_more5mm"),
            holds("pf_more5mm"),
            ablate=True,
        ),
        Claim(
            "Figs 18-20",
            f"the pf law holds the pole over more pieces of 10 mm ({more})",
            pf,
            Study.PAPER,
            "pf_more10mm",
            survival_of("pf_more10mm"),
            holds("pf_more10mm"),
            ablate=True,
        ),
        Claim(
            "VI-A",
            f"over pieces larger than 10 mm ({more} x {large:g} mm) the pf law loses the pole "
            "it held over 10 mm",
            pf,
            Study.PAPER,
            "pf_large",
            survival_of("pf_large"),
            loses_what_it_held("pf_large", "pf_more10mm"),
        ),
        Claim(
            "VII",
            "the pf law is more robust to debris than the eom law (sweep 0-20 mm: never "
            "worse, somewhere significantly better)",
            f"{pf} against {eom}",
            Study.SWEEP,
            None,
            sweep_survivors,
            more_robust,
        ),
    ]
