"""report.md: each claim of the paper, our measurement, and a verdict.

A claim is evaluated on the world plant, over the endless debris field, under
the literal defaults of ``Scenario`` first. Only if it fails there is it evaluated under the named
interpretation of docs/interpretation.md that its setting lists, and the
verdict then says so: "reproduced", "not reproduced", or "reproduced only
under <interpretation>". The same verdict on the patch, under the PhysX
presets and on the 5 m track stands beside it. The rules (thresholds) are
stated in the report.

``render`` writes the report section by section, one function each: the
claims' table, the rules, the interpretations and grounds, every setting on
every ground, the size sweeps, the density sweep and the figures.
"""

from __future__ import annotations

import math

import pfpendulum.paper.experiments as ex

from .._core import Scenario
from .._laws import INTERPRETATIONS, LITERAL
from .._outcome import CART_FOOTPRINT
from .._stats import Survival
from .cells import Cell
from .claims import (
    ESTIMATE_TOLERANCE,
    PROPORTIONAL,
    Claim,
    claims,
    fmt_time,
    ground_of,
    mostly_survives,
    paper,
)
from .grounds import ENDLESS, GROUND, GROUNDS, PATCH, PATCH_WIDTH
from .results import Results


def verdict(claim: Claim, res: Results, ground: str = ENDLESS) -> tuple[str, bool, bool]:
    """The verdict on ``ground``, and whether the claim held under the literal law and
    the variant there. ("-", False, False) where the claim's run does not exist."""
    g = ground_of(claim, ground)
    if g is None:
        return "-", False, False
    literal = claim.rule(res, LITERAL, g)
    variant = claim.rule(res, claim.variant, g)
    if literal:
        return "reproduced", literal, variant
    if variant:
        return f"reproduced only under {claim.variant}", literal, variant
    return "not reproduced", literal, variant


def _ablation(res: Results, key: str, fix: str, ground: str) -> Cell:
    return Cell.ablation(key, res.setting(key).variant, fix, ground)


def needs(claim: Claim, res: Results, ground: str = ENDLESS) -> list[str]:
    """For a claim that the pf variant holds the pole: the fixes it cannot lose."""
    if not claim.ablate or claim.setting is None:
        return []
    if _ablation(res, claim.setting, "sign flip", ground) not in res.survival:
        return []
    return [
        fix
        for fix in ex.PF_VARIANT_FIXES
        if not mostly_survives(res.survival[_ablation(res, claim.setting, fix, ground)])
    ]


def full_verdict(claim: Claim, res: Results, ground: str) -> str:
    """The verdict with the fixes a variant cannot lose, where they were measured."""
    text, _, held_variant = verdict(claim, res, ground)
    deps = needs(claim, res, ground) if held_variant and text != "reproduced" else []
    return text + (" (needs: " + ", ".join(deps) + ")" if deps else "")


def analytic(claim: Claim, res: Results) -> str:
    """Survivors on the analytic plant (no debris there), literal / variant."""
    if claim.setting is None:
        return "-"
    a = paper(res, claim.setting, LITERAL, "analytic")
    b = paper(res, claim.setting, claim.variant, "analytic")
    return f"{a.survived}/{a.n} / {b.survived}/{b.n}"


def spread_text(spread: tuple[float, float]) -> str:
    """The debris field ``(low, high)`` in m, as ``|p| < h`` when it is symmetric."""
    lo, hi = spread
    return f"|p| < {hi:g} m" if lo == -hi else f"{lo:g} m < p < {hi:g} m"


def _fields(fields: dict[str, object]) -> str:
    return ", ".join(f"`{k}={v!r}`" for k, v in fields.items()) or "Scenario's defaults"


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |"


def _cell(s: Survival) -> str:
    """A compact cell of the per-ground tables."""
    lo, hi = s.rate_ci
    err = f"; err {s.mean_estimation_error:.4f}" if math.isfinite(s.mean_estimation_error) else ""
    return (
        f"**{s.survived}/{s.n}** [{lo:.2f}, {hi:.2f}]; {fmt_time(s).replace('median end ', '')}; "
        f"RMS φ {s.rms_angle:.3f}{err}; {s.median_distance_travelled:.3g} m, "
        f"≤ {s.max_speed:.3g} m/s; over debris {s.fraction_near_debris:.0%}; "
        f"{s.contacts_per_second:.3g} contacts/s"
    )


def _sweep_table(keys: list[tuple[str, list[Survival | None]]], columns: list[str]) -> list[str]:
    """A sweep's table; a cell the sweep leaves out (None) reads "-"."""
    lines = [
        "| law | " + " | ".join(columns) + " |",
        "|---|" + "---|" * len(columns),
    ]
    for name, cells in keys:
        row = []
        for s in cells:
            if s is None:
                row.append("-")
                continue
            reasons = ", ".join(f"{k} {v}" for k, v in s.reasons.items())
            row.append(
                f"{s.survived} [{s.rate_ci[0]:.2f}, {s.rate_ci[1]:.2f}]; "
                + fmt_time(s).replace("median end ", "")
                + (f" ({reasons})" if reasons else "")
                + f"; {s.median_distance_travelled:.3g} m"
            )
        lines.append(f"| {name} | " + " | ".join(row) + " |")
    return lines


def _claims_table(res: Results) -> list[str]:
    """The heading, how to read the report, and one row per claim."""
    c = res.config
    others = [g for g in GROUNDS if g.key != ENDLESS]
    lines = [
        "# Reproduction report: Saito & Kobayashi (WCECS 2013)",
        "",
        f"Generated by `pfpendulum reproduce`: {c.seeds} seeds per setting on the endless "
        f"field and the patch, {c.side_seeds} on the other grounds and in the sweeps; "
        f"{c.duration:g} s episodes, world plant unless said; run took {res.seconds:.0f} s.",
        "",
        "Each claim is measured under the **literal** law first (Scenario's defaults, "
        "docs/interpretation.md). Where that fails, it is measured again under the named "
        "interpretation shown, and the verdict says which one it depends on.",
        "",
        "The verdicts stand on the **endless field**: debris along the whole track at the "
        "paper setting's density (22 pieces over the patch's 2 m: 11 a metre), so that the "
        "cart cannot drive out of it. Beside them: the verdict on the paper's **patch** "
        f"({spread_text(Scenario().debris_spread)}, which a fleeing cart leaves in seconds), "
        "on the endless field under the **PhysX 2 and 3 presets**, and on the endless field "
        "with the **5 m track** (a finite track covered with debris).",
        "",
        _row(
            [
                "paper",
                "claim",
                "literal (endless)",
                "named interpretation (endless)",
                "analytic plant, up: literal / variant",
                "verdict (endless field)",
                *(f"verdict ({g.title})" for g in others),
            ]
        ),
        "|---|---|---|---|---|---|" + "---|" * len(others),
    ]
    for claim in claims(c):
        g = ground_of(claim, ENDLESS) or ENDLESS
        lines.append(
            _row(
                [
                    claim.ref,
                    claim.text,
                    claim.measure(res, LITERAL, g),
                    f"*{claim.variant}*: {claim.measure(res, claim.variant, g)}",
                    analytic(claim, res),
                    f"**{full_verdict(claim, res, ENDLESS)}**",
                    *(full_verdict(claim, res, o.key) for o in others),
                ]
            )
        )
    return lines


def _rules(res: Results) -> list[str]:
    """How a verdict and each measure are read."""
    return [
        "",
        "Fig. 5's study runs on the patch on every ground; the sweep (VII) runs on the patch "
        "and the endless field only.",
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
        "- Exposure: *over debris* is the fraction of steps with a piece's starting centre "
        f"within the cart's footprint ({CART_FOOTPRINT:g} m plus half a side) of the cart; "
        "distances are path lengths (medians over seeds); the top speed is the largest over "
        "seeds; contacts/s counts new cart-debris contact pairs a second (means over seeds).",
        f"- Figures show seed {res.config.figure_seed}; the tables show every seed.",
        "",
    ]


def _interpretations(res: Results) -> list[str]:
    """Each interpretation's and ground's fields, and the pf variant's ablation."""
    c = res.config
    lines = ["## Interpretations and grounds", ""]
    for name, fields in INTERPRETATIONS.items():
        lines.append(f"- **{name}**: {_fields(dict(fields))}.")
    for g in GROUNDS:
        lines.append(
            f"- ground **{g.title}**: {_fields(g.fields)}, after the interpretation's fields; "
            + (
                f"`debris_per_metre` = pieces / {PATCH_WIDTH:g} m."
                if g.endless
                else "`debris_count` pieces."
            )
        )
    for ground in (ENDLESS, PATCH):
        lines += [
            "",
            f"The pf variant without one of its fixes ({GROUND[ground].title}; up of "
            f"{c.seeds if ground == ENDLESS else c.side_seeds}): "
            + "; ".join(
                f"{s.title}: "
                + ", ".join(
                    f"without {fix} {res.survival[_ablation(res, s.key, fix, ground)].survived}"
                    for fix in ex.PF_VARIANT_FIXES
                )
                for s in res.settings
                if s.controller == "pf"
            )
            + ".",
        ]
    return lines


def _every_setting(res: Results) -> list[str]:
    """Every paper setting under each of its laws, a column per ground."""
    lines = [
        "",
        "## Every setting on every ground",
        "",
        "Each cell: survivors [Wilson 95 %]; median end [bootstrap 95 %]; mean RMS φ (rad); "
        "mean |φ̂ − φ| (rad, pf law only); median distance travelled and the top speed; the "
        "fraction of the time over debris; contacts a second. The LQR baseline runs on the "
        "endless field only (it holds the pole wherever it runs; a surviving run over debris "
        f"is the dearest kind), and only over at most {ex.LQR_MOST_PIECES} pieces: over "
        "denser debris it shoves the pieces into piles that take minutes an episode "
        "(experiments.LQR_MOST_PIECES).",
        "",
        _row(["setting", "law", *(g.title for g in GROUNDS)]),
        "|---|---|" + "---|" * len(GROUNDS),
    ]
    for setting in res.settings:
        for law in setting.laws:
            grounds = setting.grounds(law)
            if not grounds:
                continue
            cells = [
                _cell(res.survival[Cell.paper(setting.key, law, "world", g.key)])
                if g in grounds
                else "-"
                for g in GROUNDS
            ]
            lines.append(_row([setting.title, law.interpretation, *cells]))
    return lines


def _size_sweep(res: Results, ground: str) -> list[str]:
    """The size sweep on ``ground`` (the endless field or the patch)."""
    c = res.config
    g = GROUND[ground]
    amount = (
        f"{c.sweep_count / PATCH_WIDTH:g} pieces a metre"
        if g.endless
        else f"{c.sweep_count} pieces"
    )
    lines = [
        "",
        f"## Beyond the paper: debris size, {g.title} ({amount})",
        "",
        f"Each cell: survivors of {c.side_seeds} [Wilson 95 %]; the median time to failure "
        "[bootstrap 95 %]; the median distance travelled."
        + (
            f" The PhysX rows start at {ex.PHYSX_MIN_SIZE * 1e3:g} mm: smaller pieces pile "
            "up under the skids at those presets' friction of 0.5, and one such episode "
            "costs 8-18 s (experiments.PHYSX_MIN_SIZE)."
            if g.endless
            else ""
        ),
        "",
    ]
    rows = [
        (row.label, [res.survival.get(row.cell(ground, size)) for size in c.sweep_sizes])
        for row in ex.size_sweep_laws(ground)
    ]
    return lines + _sweep_table(rows, [f"{s * 1e3:g} mm" for s in c.sweep_sizes])


def _density_sweep(res: Results) -> list[str]:
    """The density sweep over the endless field of 5 mm pieces."""
    c = res.config
    lines = [
        "",
        "## Beyond the paper: debris density, endless field of 5 mm pieces",
        "",
        f"Each cell as above, {c.side_seeds} seeds. The LQR is left out here: driving back "
        "and forth over the same metres, it shoves dense debris into piles that stay in "
        "the simulation, and an episode then takes minutes (experiments.DENSITY_SWEEP_LAWS).",
        "",
    ]
    rows: list[tuple[str, list[Survival | None]]] = [
        (row.label, [res.survival[Cell.density(row.law, d)] for d in c.sweep_densities])
        for row in ex.DENSITY_SWEEP_LAWS
    ]
    return lines + _sweep_table(rows, [f"{d:g} / m" for d in c.sweep_densities])


def render(res: Results, figures: list[str]) -> str:
    """The whole report.md."""
    lines = [
        *_claims_table(res),
        *_rules(res),
        *_interpretations(res),
        *_every_setting(res),
        *_size_sweep(res, ENDLESS),
        *_size_sweep(res, PATCH),
        *_density_sweep(res),
        "",
        "## Figures",
        "",
        *(f"![{name}]({name})" for name in figures),
    ]
    return "\n".join(lines) + "\n"
