"""report.md: each claim of the paper, our measurement, and a verdict.

A claim is evaluated on the world plant under the literal defaults of
``Scenario`` first. Only if it fails there is it evaluated under the named
interpretation of docs/interpretation.md that its setting lists, and the
verdict then says so: "reproduced", "not reproduced", or "reproduced only
under <interpretation>". The rules (thresholds) are stated in the report.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

from . import experiments as ex

ESTIMATE_TOLERANCE = 0.01
"""rad: "almost correct" (Fig. 10) when the mean |phi_hat - phi| is below this."""

PROPORTIONAL = 0.9
"""V-D's "f_hat proportional to f" when corr(f_hat, f1(|phi|)) is at least this."""


@dataclass(frozen=True)
class Claim:
    """A claim of the paper, tested under one interpretation on the world plant."""

    ref: str
    text: str
    setting: str | None
    """The setting whose measurement the table shows (None: a claim over the sweep or K)."""
    variant: str
    test: Callable[[object, str], bool]


def _p(res, key: str, interp: str, plant: str = "world") -> ex.Survival:
    setting = next(s for s in res.settings if s.key == key)
    if interp != ex.LITERAL:
        interp = setting.variant
    return res.paper[(key, interp, plant)]


def _errors_fall_with_k(res, interp: str) -> bool:
    interp = ex.LITERAL if interp == ex.LITERAL else ex.PF_VARIANT
    errs = [res.particles[(interp, k)].mean_estimation_error for k in res.config.particle_counts]
    return all(a > b for a, b in itertools.pairwise(errs))


def _more_robust(res, interp: str) -> bool:
    pf, eom = (
        ("pf (literal)", "eom (literal)") if interp == ex.LITERAL else ("pf variant", "eom variant")
    )
    cells = [(res.sweep[(pf, s)], res.sweep[(eom, s)]) for s in res.config.sweep_sizes]
    never_worse = all(a.rate >= b.rate for a, b in cells)
    somewhere_better = any(a.rate_ci[0] > b.rate_ci[1] for a, b in cells)
    return never_worse and somewhere_better


def claims(config: ex.Config) -> list[Claim]:
    """The paper's claims, in its order."""
    more, large = config.more_count, config.large_size * 1e3
    ks = ", ".join(str(k) for k in config.particle_counts)
    return [
        Claim(
            "Fig. 5",
            f"the angle estimate's error falls as K grows ({ks})",
            None,
            ex.PF_VARIANT,
            _errors_fall_with_k,
        ),
        Claim(
            "Figs 6-7",
            "the eom law (eqs 5-6) holds the pole without debris",
            "eom_no_debris",
            ex.EOM_VARIANT,
            lambda r, i: ex.mostly_survives(_p(r, "eom_no_debris", i)),
        ),
        Claim(
            "Figs 8-9",
            "over 22 x 5 mm the eom law loses the pole it held without debris",
            "eom_22x5mm",
            ex.EOM_VARIANT,
            lambda r, i: (
                ex.mostly_fails(_p(r, "eom_22x5mm", i))
                and ex.mostly_survives(_p(r, "eom_no_debris", i))
            ),
        ),
        Claim(
            "Figs 10-11",
            "the pf law (eqs 7-9) holds the pole over 22 x 5 mm",
            "pf_22x5mm",
            ex.PF_VARIANT,
            lambda r, i: ex.mostly_survives(_p(r, "pf_22x5mm", i)),
        ),
        Claim(
            "Fig. 10",
            f"φ̂ tracks φ almost correctly (mean |φ̂ − φ| < {ESTIMATE_TOLERANCE} rad)",
            "pf_22x5mm",
            ex.PF_VARIANT,
            lambda r, i: _p(r, "pf_22x5mm", i).mean_estimation_error < ESTIMATE_TOLERANCE,
        ),
        Claim(
            "Fig. 10",
            f"the estimate is worse where φ is almost 0 (|φ| < {ex.NEAR_ZERO} rad)",
            "pf_22x5mm",
            ex.PF_VARIANT,
            lambda r, i: (
                _p(r, "pf_22x5mm", i).error_near_zero > _p(r, "pf_22x5mm", i).error_away_from_zero
            ),
        ),
        Claim(
            "Fig. 12, V-D",
            f"the hidden force is estimated, f̂ ∝ f (corr(f̂, f1(|φ|)) ≥ {PROPORTIONAL})",
            "pf_22x5mm",
            ex.PF_VARIANT,
            lambda r, i: _p(r, "pf_22x5mm", i).force_estimate_correlation >= PROPORTIONAL,
        ),
        Claim(
            "Figs 15-17",
            f"the pf law holds the pole over more pieces of 5 mm ({more})",
            "pf_more5mm",
            ex.PF_VARIANT,
            lambda r, i: ex.mostly_survives(_p(r, "pf_more5mm", i)),
        ),
        Claim(
            "Figs 18-20",
            f"the pf law holds the pole over more pieces of 10 mm ({more})",
            "pf_more10mm",
            ex.PF_VARIANT,
            lambda r, i: ex.mostly_survives(_p(r, "pf_more10mm", i)),
        ),
        Claim(
            "VI-A",
            f"over pieces larger than 10 mm ({more} x {large:g} mm) the pf law loses the pole "
            "it held over 10 mm",
            "pf_large",
            ex.PF_VARIANT,
            lambda r, i: (
                ex.mostly_fails(_p(r, "pf_large", i))
                and ex.mostly_survives(_p(r, "pf_more10mm", i))
            ),
        ),
        Claim(
            "VII",
            "the pf law is more robust to debris than the eom law (sweep 0-20 mm: never "
            "worse, somewhere significantly better)",
            None,
            f"{ex.PF_VARIANT} against {ex.EOM_VARIANT}",
            _more_robust,
        ),
    ]


def verdict(claim: Claim, res) -> tuple[str, bool, bool]:
    """The verdict, and whether the claim held under the literal law and the variant."""
    literal = claim.test(res, ex.LITERAL)
    variant = claim.test(res, claim.variant)
    if literal:
        return "reproduced", literal, variant
    if variant:
        return f"reproduced only under {claim.variant}", literal, variant
    return "not reproduced", literal, variant


def needs(claim: Claim, res) -> list[str]:
    """For a claim that the pf variant holds the pole: the fixes it cannot lose."""
    if claim.setting is None or (claim.setting, "sign flip") not in res.ablation:
        return []
    if "holds the pole" not in claim.text:
        return []
    return [
        fix
        for fix in ex.PF_VARIANT_FIXES
        if not ex.mostly_survives(res.ablation[(claim.setting, fix)])
    ]


def fmt_time(s: ex.Survival) -> str:
    """Median end time with its bootstrap CI, or "> duration" when half survive."""
    if s.median_censored:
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


def fmt_survival(s: ex.Survival, estimates: bool = True) -> str:
    """One cell: survivors, Wilson CI, time to failure, RMS angle, estimation error."""
    lo, hi = s.rate_ci
    reasons = ", ".join(f"{k} {v}" for k, v in s.reasons.items())
    parts = [f"**{s.survived}/{s.n} up** [{lo:.2f}, {hi:.2f}]", fmt_time(s)]
    if reasons:
        parts.append(f"({reasons})")
    parts.append(f"RMS φ {s.rms_angle:.3f} rad")
    parts.append(
        f"cart in the debris field {s.fraction_in_debris_field:.0%} of the time, "
        f"ends {s.median_final_distance:.3g} m out (median)"
    )
    if estimates and math.isfinite(s.mean_estimation_error):
        parts.append(f"mean |φ̂ − φ| {s.mean_estimation_error:.4f} rad")
    return "; ".join(parts)


def measurement(claim: Claim, res, interp: str) -> str:
    """What the table shows for a claim under one interpretation."""
    if claim.ref == "Fig. 5":
        key = ex.LITERAL if interp == ex.LITERAL else ex.PF_VARIANT
        cells = []
        for k in res.config.particle_counts:
            s = res.particles[(key, k)]
            cells.append(f"K={k}: {s.mean_estimation_error:.4f} rad ({s.survived}/{s.n} up)")
        return "mean |φ̂ − φ|: " + "; ".join(cells)
    if claim.ref == "VII":
        pf, eom = (
            ("pf (literal)", "eom (literal)")
            if interp == ex.LITERAL
            else ("pf variant", "eom variant")
        )
        cells = [
            f"{s * 1e3:g} mm: {res.sweep[(pf, s)].survived} vs {res.sweep[(eom, s)].survived}"
            for s in res.config.sweep_sizes
        ]
        return f"up of {res.config.seeds}, pf vs eom: " + "; ".join(cells)
    s = _p(res, claim.setting, interp)
    if claim.ref == "Fig. 10" and "worse" in claim.text:
        a = _p(res, claim.setting, interp, "analytic")
        return (
            f"mean |φ̂ − φ| {_rad(s.error_near_zero)} where |φ| < {ex.NEAR_ZERO}, "
            f"{_rad(s.error_away_from_zero)} elsewhere (analytic plant, no debris: "
            f"{_rad(a.error_near_zero)} and {_rad(a.error_away_from_zero)})"
        )
    if claim.ref.startswith("Fig. 12"):
        return f"corr(f̂, f1(|φ|)) {s.force_estimate_correlation:.3f}; " + fmt_survival(s)
    return fmt_survival(s)


def analytic(claim: Claim, res) -> str:
    """Survivors on the analytic plant (no debris there), literal / variant."""
    if claim.setting is None:
        return "-"
    a = _p(res, claim.setting, ex.LITERAL, "analytic")
    b = _p(res, claim.setting, claim.variant, "analytic")
    return f"{a.survived}/{a.n} / {b.survived}/{b.n}"


def _fields(interp: str) -> str:
    fields = ex.INTERPRETATIONS[interp]
    return ", ".join(f"`{k}={v!r}`" for k, v in fields.items()) or "Scenario's defaults"


def render(res, figures: list[str]) -> str:
    """The whole report.md."""
    c = res.config
    lines = [
        "# Reproduction report: Saito & Kobayashi (WCECS 2013)",
        "",
        f"Generated by `pfpendulum reproduce`: {c.seeds} seeds per setting, "
        f"{c.duration:g} s episodes, world plant unless said; run took {res.seconds:.0f} s.",
        "",
        "Each claim is measured under the **literal** law first (Scenario's defaults, "
        "docs/interpretation.md). Where that fails, it is measured again under the named "
        "interpretation shown, and the verdict says which one it depends on.",
        "",
        "| paper | claim | literal (world) | named interpretation (world) | analytic plant, "
        "up: literal / variant | verdict |",
        "|---|---|---|---|---|---|",
    ]
    for claim in claims(c):
        text, _, held_variant = verdict(claim, res)
        deps = needs(claim, res) if held_variant and text != "reproduced" else []
        if deps:
            text += " (needs: " + ", ".join(deps) + ")"
        cells = [
            claim.ref,
            claim.text,
            measurement(claim, res, ex.LITERAL),
            f"*{claim.variant}*: {measurement(claim, res, claim.variant)}",
            analytic(claim, res),
            f"**{text}**",
        ]
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    lines += [
        "",
        "## Rules",
        "",
        "- *Holds the pole*: the Wilson 95 % interval of the survival rate lies above 1/2. "
        "*Loses the pole*: it lies below 1/2. An episode survives when it runs its whole "
        "duration; a fall (|φ| > π/2), leaving the track, or a numerical failure ends it.",
        "- Times: the median end time (Kaplan-Meier median; survivors are censored at the "
        "duration) with a percentile-bootstrap 95 % interval.",
        f"- *Almost correct*: mean |φ̂ − φ| below {ESTIMATE_TOLERANCE} rad over the episode; "
        "φ̂ estimates |φ| (the filter observes |φ|, `angle_input='abs'`).",
        f"- *f̂ ∝ f*: the correlation of f̂ with f1(|φ|) of eq (5) is at least {PROPORTIONAL}. "
        "The sets are rank-aligned (section IV, steps 3 and 6), so f̂ is close to a monotone "
        "function of φ̂ by construction: a high correlation shows that f̂ follows |φ|, not "
        "that it estimates a physical force.",
        "- f̂ in Figs 12, 17 and 20 is the filter's estimate before eq (9)'s gain: the force "
        "applied is ±r f̂ with r = 5.",
        f"- Figures show seed {c.figure_seed}; the table shows every seed.",
        "",
        "## Interpretations the verdicts depend on",
        "",
    ]
    for name in ex.INTERPRETATIONS:
        lines.append(f"- **{name}**: {_fields(name)}.")
    lines += [
        "",
        "The pf variant without one of its fixes (world; up of "
        f"{c.seeds}): "
        + "; ".join(
            f"{s.title}: "
            + ", ".join(
                f"without {fix} {res.ablation[(s.key, fix)].survived}"
                for fix in ex.PF_VARIANT_FIXES
            )
            for s in res.settings
            if s.controller == "pf"
        )
        + ".",
        "",
        f"## Beyond the paper: {c.sweep_count} pieces of each size, world plant",
        "",
        f"Each cell: survivors of {c.seeds} [Wilson 95 %]; the median time to failure "
        "[bootstrap 95 %].",
        "",
        "| law | " + " | ".join(f"{s * 1e3:g} mm" for s in c.sweep_sizes) + " |",
        "|---|" + "---|" * len(c.sweep_sizes),
    ]
    for law in ex.SWEEP_LAWS:
        cells = []
        for size in c.sweep_sizes:
            s = res.sweep[(law.name, size)]
            reasons = ", ".join(f"{k} {v}" for k, v in s.reasons.items())
            cells.append(
                f"{s.survived} [{s.rate_ci[0]:.2f}, {s.rate_ci[1]:.2f}]; "
                + fmt_time(s).replace("median end ", "")
                + (f" ({reasons})" if reasons else "")
            )
        lines.append(f"| {law.name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Mean fraction of time the cart spends inside the debris field (the spread, "
        "|p| < 1 m), "
        f"{c.sweep_count} x 5 mm: "
        + "; ".join(
            f"{law.name} {res.sweep[(law.name, 0.005)].fraction_in_debris_field:.0%}"
            for law in ex.SWEEP_LAWS
            if (law.name, 0.005) in res.sweep
        )
        + ".",
        "",
        "## Figures",
        "",
    ]
    lines += [f"![{name}]({name})" for name in figures]
    return "\n".join(lines) + "\n"
