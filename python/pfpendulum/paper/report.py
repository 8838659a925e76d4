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
every ground, Fig. 5's particle-count study, the size sweeps, the density
sweep, the filters in the loop (output feedback, with the estimator's K) and
the figures.
"""

from __future__ import annotations

import itertools
import math

import pfpendulum.paper.experiments as ex

from .._core import Scenario
from .._laws import HIT_JUMPS, INTERPRETATIONS, LAWS, LITERAL
from .._outcome import CART_FOOTPRINT
from .._stats import (
    Survival,
    bootstrap_difference_interval,
    bootstrap_mean_interval,
    finite_mean,
)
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
        "Fig. 5's study and the sweep (VII) run on the patch and the endless field only.",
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
            f"{c.side_seeds}): "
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


def _particle_study(res: Results) -> list[str]:
    """Fig. 5's study: the paper's trials beside all the seeds, on both grounds."""
    c = res.config
    lines = [
        "",
        "## Fig. 5's particle-count study, over more seeds",
        "",
        f"The pf law over 22 x 5 mm at each K: the mean |φ̂ − φ| (rad) over the paper's "
        f"{c.particle_trials} trials (seeds 0-{c.particle_trials - 1}), and over "
        f"{c.particle_seeds} seeds with its percentile-bootstrap 95 % interval; survivors of "
        f"the {c.particle_seeds}. The last column: for each step to the next K, the bootstrap "
        "95 % interval of the fall in the mean error; the claim holds where every one lies "
        "above 0.",
        "",
        "| law | ground | "
        + " | ".join(f"K = {k}" for k in c.particle_counts)
        + " | fall to the next K |",
        "|---|---|" + "---|" * (len(c.particle_counts) + 1),
    ]
    for law in (LAWS["pf"], LAWS["pf-variant"]):
        for ground in (PATCH, ENDLESS):
            cells = [Cell.particle_count(law, k, ground) for k in c.particle_counts]
            row = []
            for cell in cells:
                e = res.errors[cell]
                lo, hi = bootstrap_mean_interval(e)
                row.append(
                    f"{finite_mean(e[: c.particle_trials]):.4f}; {finite_mean(e):.4f} "
                    f"[{lo:.4f}, {hi:.4f}]; {res.survival[cell].survived} up"
                )
            steps = []
            for (ka, a), (kb, b) in itertools.pairwise(zip(c.particle_counts, cells, strict=True)):
                lo, hi = bootstrap_difference_interval(res.errors[a], res.errors[b])
                steps.append(f"{ka}→{kb}: [{lo:.4f}, {hi:.4f}]")
            lines.append(_row([law.label, GROUND[ground].title, *row, "; ".join(steps)]))
    return lines


LOOP_STATES = ("p", "ṗ", "φ", "φ̇")


def _loop_cell(s: Survival) -> str:
    """A cell of the filters in the loop: survivors, median end, estimation RMSE."""
    lo, hi = s.rate_ci
    text = f"**{s.survived}/{s.n}** [{lo:.2f}, {hi:.2f}]; {fmt_time(s).replace('median end ', '')}"
    if all(math.isfinite(v) for v in s.estimate_rmse):
        text += "; RMSE " + ", ".join(
            f"{name} {v:.3g}" for name, v in zip(LOOP_STATES, s.estimate_rmse, strict=True)
        )
    elif math.isfinite(s.mean_estimation_error):
        # The pf law estimates |φ| only (eq 7's range): its own error.
        text += f"; mean |φ̂ − |φ|| {s.mean_estimation_error:.3g}"
    return text


def _disjoint_above(a: Survival, b: Survival) -> bool:
    """``a`` survives significantly more often than ``b``: their Wilson 95 %
    intervals are disjoint, ``a``'s above."""
    return a.rate_ci[0] > b.rate_ci[1]


def _where(a: Survival, b: Survival, size: float, noise: str) -> str:
    return f"{size * 1e3:g} mm, {noise} noise ({a.survived}/{a.n} against {b.survived}/{b.n})"


def loop_verdict(res: Results) -> list[str]:
    """The verdict on the filters in the loop, from the cells: where an LQR on the
    bootstrap filter survives significantly more or less often than LQG (Wilson
    95 % intervals disjoint), what the jumps change, and what output feedback
    costs against the true state."""
    sizes = res.config.loop_sizes
    lqr, lqg = LAWS["lqr"], LAWS["lqg"]
    pfs = (LAWS["lqr-bootstrap"], LAWS["lqr-bootstrap-jumps"])
    at = res.survival
    better: list[str] = []
    worse: list[str] = []
    jumps_help: list[str] = []
    kf_costs: list[str] = []
    for noise in ex.NOISE_LEVELS:
        for size in sizes:
            k = at[Cell.loop(lqg, size, noise)]
            for law in pfs:
                p = at[Cell.loop(law, size, noise)]
                if _disjoint_above(p, k):
                    better.append(f"{law.label} at " + _where(p, k, size, noise))
                elif _disjoint_above(k, p):
                    worse.append(f"{law.label} at " + _where(p, k, size, noise))
            g, j = (at[Cell.loop(law, size, noise)] for law in pfs)
            if _disjoint_above(j, g):
                jumps_help.append(_where(j, g, size, noise))
            bound = at[Cell.loop(lqr, size, None)]
            if _disjoint_above(bound, k):
                kf_costs.append(_where(k, bound, size, noise))
    cells = 2 * len(sizes) * len(ex.NOISE_LEVELS)
    if better:
        head = (
            "**The particle filter makes the LQR more robust to debris than the Kalman "
            f"filter in {len(better)} of {cells} cells**: " + "; ".join(better) + "."
        )
    else:
        head = (
            "**The particle filter does not make the LQR more robust to debris than the "
            f"Kalman filter**: in none of the {cells} cells (two bootstrap rows x "
            f"{len(sizes)} sizes x {len(ex.NOISE_LEVELS)} noise levels) does an LQR on the "
            "bootstrap filter survive significantly more often than LQG (Wilson 95 % "
            "intervals disjoint)."
        )
    out = [head]
    if worse:
        out.append(
            f"LQG survives significantly more often in {len(worse)} of them: "
            + "; ".join(worse)
            + "."
        )
    out.append(
        "The jump component lifts the bootstrap filter significantly at "
        + ("; ".join(jumps_help) if jumps_help else "no size or level")
        + "."
    )
    out.append(
        "Output feedback costs LQG against the true-state LQR (the bound) at "
        + ("; ".join(kf_costs) if kf_costs else "no size or level")
        + "."
    )
    return out


def _loop(res: Results) -> list[str]:
    """The filters in the loop: a table per noise level, the verdict, the
    estimator's K study."""
    c = res.config
    sizes = c.loop_sizes
    q = Scenario().estimator_process_std
    jumps = dict(HIT_JUMPS)
    lines = [
        "",
        "## Beyond the paper: the filters in the loop",
        "",
        "Does a particle filter make a controller that sees only noisy sensors robust to "
        "debris, better than a Kalman filter does? The LQR on the fixed plant (the LQR "
        "baseline's: hinge damping 0.2, an unbounded track) reads the true state (the "
        "bound), the Kalman filter's estimate (LQG) or the bootstrap filter's (K = "
        f"{Scenario().estimator_particles}, RK4 with one step a control period), beside the "
        "paper's pf variant (it reads the sensed angle), over the endless field at "
        f"{c.sweep_count / PATCH_WIDTH:g} pieces a metre; {c.seeds} seeds a cell at the "
        f"{ex.VERDICT_NOISE} noise level, where the verdict stands, and {c.side_seeds} at "
        f"the other, beside it (experiments.VERDICT_NOISE says why); {c.duration:g} s "
        "episodes.",
        "",
        "- The sensors: "
        + "; ".join(
            f"*{name}* {v['sensor_noise']:g} rad on φ and {v['position_noise'] * 1e3:g} mm on p"
            for name, v in ex.NOISE_LEVELS.items()
        )
        + " (experiments.NOISE_LEVELS says why). The true-state LQR reads no sensor: one "
        "row serves both levels.",
        f"- One process noise for both filters, {tuple(q)} on (p, ṗ, φ, φ̇) a control period, "
        "and the sensors' own measurement noise: chosen on the undisturbed world "
        "(`python docs/estimator_noise.py`), never on these results.",
        "- The only difference between the two bootstrap rows is the jump component, a "
        f"hit's jump in ṗ and φ̇ with probability {jumps['estimator_jump_probability']} a "
        f"step and standard deviations {jumps['estimator_jump_std']} (m/s, rad/s), "
        "calibrated on the true-state LQR's hits over 5 mm (experiments.calibrate_hit_jumps).",
        "- Each cell: survivors [Wilson 95 %]; the median end [bootstrap 95 %]; the "
        "estimate's RMSE on p (m), ṗ (m/s), φ (rad) and φ̇ (rad/s) over every row of "
        "every episode, the fall included (for the pf variant, its filter's mean "
        "abs(φ̂ − abs φ), rad: it estimates abs φ alone).",
    ]
    for noise, v in ex.NOISE_LEVELS.items():
        lines += [
            "",
            f"### {noise.capitalize()} sensor noise: {v['sensor_noise']:g} rad, "
            f"{v['position_noise'] * 1e3:g} mm",
            "",
            "| law | " + " | ".join(f"{s * 1e3:g} mm" for s in sizes) + " |",
            "|---|" + "---|" * len(sizes),
        ]
        for law in ex.LOOP_LAWS:
            level = noise if ex.reads_sensors(law) else None
            label = law.label if level else f"{law.label}, true state"
            lines.append(
                _row([label, *(_loop_cell(res.survival[Cell.loop(law, s, level)]) for s in sizes)])
            )
    lines += ["", "### Verdict", "", *(f"- {v}" for v in loop_verdict(res))]
    lines += _estimator_particles(res)
    return lines


def _estimator_particles(res: Results) -> list[str]:
    """The bootstrap estimator's K study."""
    c = res.config
    law = ex.ESTIMATOR_LAW
    v = ex.NOISE_LEVELS[ex.ESTIMATOR_NOISE]
    counts = sorted({k for _, ks in c.estimator_study for k in ks})
    lines = [
        "",
        "### The estimator's K",
        "",
        f"{law.label} (Gaussian) at each K, {ex.ESTIMATOR_NOISE} sensor noise "
        f"({v['sensor_noise']:g} rad, {v['position_noise'] * 1e3:g} mm), {c.seeds} seeds: "
        "survivors [Wilson 95 %]; the median end; each seed's RMS error of φ̂ (rad), their "
        "mean with its bootstrap 95 % interval. Does the filter fail for want of particles? "
        "At 2.5 mm, where most episodes run their whole length, K stops at 1000 for the "
        "cost (Config.estimator_study); a cell left out reads -.",
        "",
        "| debris | " + " | ".join(f"K = {k}" for k in counts) + " |",
        "|---|" + "---|" * len(counts),
    ]
    for size, ks in c.estimator_study:
        row = []
        for k in counts:
            if k not in ks:
                row.append("-")
                continue
            cell = Cell.estimator_particles(law, k, size, ex.ESTIMATOR_NOISE)
            s = res.survival[cell]
            e = res.errors[cell]
            lo, hi = bootstrap_mean_interval(e)
            row.append(
                f"**{s.survived}/{s.n}** [{s.rate_ci[0]:.2f}, {s.rate_ci[1]:.2f}]; "
                f"{fmt_time(s).replace('median end ', '')}; φ {finite_mean(e):.3g} "
                f"[{lo:.3g}, {hi:.3g}]"
            )
        lines.append(_row([f"{size * 1e3:g} mm, 11 a metre", *row]))
    lines += ["", *(f"- {v}" for v in estimator_k_verdict(res))]
    return lines


def estimator_k_verdict(res: Results) -> list[str]:
    """What the estimator's K changes, from the cells: at each size, survival at
    the smallest K against the largest (Wilson 95 % intervals disjoint or not)
    and the range of median ends."""
    c = res.config
    out = []
    for size, ks in c.estimator_study:
        cells = [
            res.survival[Cell.estimator_particles(ex.ESTIMATOR_LAW, k, size, ex.ESTIMATOR_NOISE)]
            for k in ks
        ]
        first, last = cells[0], cells[-1]
        if _disjoint_above(last, first):
            change = "significantly more survive"
        elif _disjoint_above(first, last):
            change = "significantly fewer survive"
        else:
            change = "survival does not change significantly"
        ends = [fmt_time(s).replace("median end ", "").split(" [")[0] for s in cells]
        out.append(
            f"At {size * 1e3:g} mm, from K = {ks[0]} to {ks[-1]} {change}: "
            f"{first.survived}/{first.n} to {last.survived}/{last.n} "
            f"(median ends {', '.join(ends)})."
        )
    return out


def render(res: Results, figures: list[str]) -> str:
    """The whole report.md."""
    lines = [
        *_claims_table(res),
        *_rules(res),
        *_interpretations(res),
        *_every_setting(res),
        *_particle_study(res),
        *_size_sweep(res, ENDLESS),
        *_size_sweep(res, PATCH),
        *_density_sweep(res),
        *_loop(res),
        "",
        "## Figures",
        "",
        *(f"![{name}]({name})" for name in figures),
    ]
    return "\n".join(lines) + "\n"
