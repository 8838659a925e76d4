"""The paper's experiments as data, and their aggregation.

Saito & Kobayashi (WCECS 2013), sections V-D to VI:

- the particle-count study (Fig. 5): K in {50, 100, 500}, 5 trials, the mean
  error |phi_hat - phi| at each time step;
- experiment 1 (Figs 6-12): the eom law of eqs (5)-(6) without debris and with
  22 pieces of 5 mm, and the pf law of eqs (7)-(9) with 22 pieces of 5 mm;
- experiment 2 (Figs 15-20): the pf law over "more" pieces of 5 mm and of
  10 mm, and over pieces larger than 10 mm (where the paper reports failure).

Beyond the paper, every setting is run over many seeds, under the literal law,
its named variant and an LQR baseline, on five grounds (``GROUNDS``): the
paper's patch of debris, which the cart can drive out of, and an endless field
of the same density (debris wherever the cart goes) under rapier, under the
PhysX 2 and 3 presets, and on the 5 m track. The eom, pf and LQR laws are
swept over debris sizes from 0 to 20 mm and over densities, on the world plant
and (for the paper's settings) on the analytic plant.

Every experiment is a list of ``Scenario``s; a run reduces each ``Episode`` to
an ``Outcome`` at once. Each claim is evaluated under the *literal* defaults of
``Scenario`` first, and then under a named interpretation from
docs/interpretation.md; nothing here changes a law silently.

Statistics (chosen here, see docs/reproduction.md):

- survival: an episode survives when it runs its whole duration (end reason
  "duration"); any other end (fallen, off_track, non_finite, engine_panic) is
  a failure at the episode's last recorded time. Survival rates carry Wilson
  score intervals (95 %).
- time to failure: every survivor is censored at the same time (the episode's
  duration), so the Kaplan-Meier estimate is the empirical survival function;
  its median is the sample median of end times with survivors at the duration
  ("> duration" when half or more survive), with a percentile-bootstrap 95 %
  interval (2000 resamples, seeded).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import Scenario, debris_layout, f1, pole_offset, run_episodes

Z95 = 1.959963984540054
"""The standard normal's 97.5 % quantile: two-sided 95 % intervals."""

# --- the interpretations (docs/interpretation.md) ---

LITERAL = "literal"
PF_VARIANT = "pf variant"
EOM_VARIANT = "eom variant"
FIXED_PLANT = "fixed plant"
LQR_BASELINE = "lqr baseline"

FIXES: dict[str, dict[str, object]] = {
    # interpretation.md, "pf variant, unbounded track": the three named fixes
    # under which the pf law holds the pole (the last two change the plant).
    "sign flip": {"force_sign": "flipped"},
    "hinge damping": {"hinge_damping": 0.2},
    "unbounded track": {"track_half_length": 1e6},
}
"""Each named fix of docs/interpretation.md: the Scenario fields it sets."""

INTERPRETATIONS: dict[str, dict[str, object]] = {
    # Scenario's defaults: p = l sin(phi), |phi| into f1 and the filter, the
    # paper's sign, f1 in newtons, no hinge damping, a 5 m half-track.
    LITERAL: {},
    PF_VARIANT: {k: v for fix in FIXES.values() for k, v in fix.items()},
    # interpretation.md, eom with force_scale 10 (50.7 N/rad > 32.3 N/rad),
    # flipped, with the same two plant fixes as the pf variant.
    EOM_VARIANT: {
        **FIXES["sign flip"],
        "force_scale": 10.0,
        **FIXES["hinge damping"],
        **FIXES["unbounded track"],
    },
    # The pf variant's two plant changes without a law change: for the LQR.
    FIXED_PLANT: {**FIXES["hinge damping"], **FIXES["unbounded track"]},
    # A paper setting's debris under the full-state LQR, on the fixed plant: the
    # baseline each setting is shown beside.
    LQR_BASELINE: {
        "controller": "lqr",
        **FIXES["hinge damping"],
        **FIXES["unbounded track"],
    },
}

PF_VARIANT_FIXES: dict[str, dict[str, object]] = {
    name: {k: getattr(Scenario(), k) for k in fields} for name, fields in FIXES.items()
}
"""Each fix of the pf variant, undone (its fields back at Scenario's defaults): the
pf variant without one of them shows whether a verdict depends on it (the
report's ablation)."""


# --- the grounds the debris lies on ---

PATCH_WIDTH = 2.0
"""m: the patch's spread, (-1, 1): an endless field of a setting's density has
``debris_count / PATCH_WIDTH`` pieces a metre."""


@dataclass(frozen=True)
class Ground:
    """Where a setting's debris lies, and which engine defaults the world takes."""

    key: str
    title: str
    fields: dict[str, object]
    """Scenario fields; they apply after the interpretation's (the 5 m track
    overrides a variant's unbounded one)."""

    @property
    def endless(self) -> bool:
        return self.fields.get("debris_layout") == "endless"


PATCH = "patch"
ENDLESS = "endless"

GROUNDS: tuple[Ground, ...] = (
    Ground(PATCH, "patch, |x| < 1 m", {"debris_layout": "patch"}),
    Ground(ENDLESS, "endless field", {"debris_layout": "endless"}),
    Ground(
        "endless_physx2",
        "endless, physx2 preset",
        {"debris_layout": "endless", "world_preset": "physx2"},
    ),
    Ground(
        "endless_physx3",
        "endless, physx3 preset",
        {"debris_layout": "endless", "world_preset": "physx3"},
    ),
    Ground(
        "endless_5m",
        "endless, 5 m track",
        {"debris_layout": "endless", "track_half_length": 5.0},
    ),
)
"""The grounds every paper setting runs on. The robustness verdicts stand on
``ENDLESS`` (the cart cannot leave the debris); the patch's stand beside them."""

GROUND = {g.key: g for g in GROUNDS}

VERDICT_GROUNDS = (ENDLESS, PATCH)
"""The grounds whose verdicts the report gives at ``Config.seeds`` seeds."""

LQR_GROUNDS = (ENDLESS,)

LQR_MOST_PIECES = 22
"""The LQR baseline runs on the settings of at most 22 pieces (11 a metre on the
endless field). Over experiment 2's 44 (22 a metre) the LQR, which drives back
and forth over the same few metres, shoves the pieces into piles that stay in
the simulation: one such episode took minutes (the default run's whole budget
is 3), so it is left out there, as in the density sweep."""
"""Where a paper setting's LQR baseline runs (Setting.grounds)."""


@dataclass(frozen=True)
class Config:
    """How big a run is. ``default()`` fits 3 minutes on two cores, ``quick()`` 30 s."""

    seeds: int = 20
    """Seeds per paper setting and law on the grounds of ``VERDICT_GROUNDS`` (the
    endless field, whose verdicts the report gives, and the patch beside it)."""
    side_seeds: int = 10
    """Seeds per cell of everything else: the paper settings on the PhysX and
    5 m grounds, the sweeps beyond the paper (size, density) and the patch's
    ablation. A surviving episode over debris costs about 0.5 s, and these
    cells are read beside the verdicts, not as them, so they take fewer seeds
    to fit the 3 minutes."""
    duration: float = 20.0
    particle_trials: int = 5
    particle_counts: tuple[int, ...] = (50, 100, 500)
    more_count: int = 44
    large_size: float = 0.015
    sweep_sizes: tuple[float, ...] = (0.0, 0.0025, 0.005, 0.0075, 0.010, 0.0125, 0.015, 0.020)
    sweep_count: int = 22
    sweep_densities: tuple[float, ...] = (0.0, 2.0, 5.0, 11.0, 22.0, 44.0)
    """Pieces a metre of the endless density sweep (5 mm pieces)."""
    figure_seed: int = 0
    gif_every: int = 2
    """Control steps between the frames of ``reproduce``'s GIF (2: 25 frames a
    second, real time; quick: 5)."""

    @staticmethod
    def default(seeds: int = 20, side_seeds: int | None = None) -> Config:
        """The full run: 20 seeds a claim, 10 a sweep cell, 20 s episodes."""
        return Config(seeds=seeds, side_seeds=side_seeds or min(seeds, 10))

    @staticmethod
    def quick(seeds: int = 3, side_seeds: int | None = None) -> Config:
        """The test run: every setting and figure, fewer seeds, 5 s episodes."""
        return Config(
            seeds=seeds,
            side_seeds=side_seeds or min(seeds, 2),
            duration=5.0,
            particle_trials=2,
            sweep_sizes=(0.0, 0.005, 0.010, 0.020),
            sweep_densities=(0.0, 11.0, 44.0),
            gif_every=5,
        )

    def seeds_on(self, ground: str) -> int:
        """The seeds of a paper setting on ``ground``."""
        return self.seeds if ground in VERDICT_GROUNDS else self.side_seeds

    def __post_init__(self) -> None:
        if self.seeds < 1:
            raise ValueError(f"seeds must be at least 1, got {self.seeds}")
        if self.side_seeds < 1:
            raise ValueError(f"side_seeds must be at least 1, got {self.side_seeds}")
        if not self.duration > 0:
            raise ValueError(f"duration must be positive, got {self.duration}")
        if self.more_count < 1:
            raise ValueError(f"more_count must be at least 1, got {self.more_count}")


# --- the paper's settings ---


@dataclass(frozen=True)
class Setting:
    """One of the paper's runs: a law over one debris layout (section V-E, VI-A)."""

    key: str
    title: str
    controller: str
    debris_count: int
    debris_size: float
    figures: tuple[str, ...]
    variant: str
    """The named interpretation that is shown beside the literal law."""

    def fields(self, ground: Ground = GROUND[PATCH]) -> dict[str, object]:
        """Scenario fields of the setting itself on ``ground`` (not of an
        interpretation): the patch's count, or the endless field of its density."""
        return {
            "controller": self.controller,
            **debris_fields(self.debris_count, self.debris_size, ground),
        }

    @property
    def laws(self) -> tuple[str, str, str]:
        """The interpretations it runs under: literal, its variant, the LQR baseline."""
        return (LITERAL, self.variant, LQR_BASELINE)

    def grounds(self, interpretation: str) -> tuple[Ground, ...]:
        """The grounds it runs on under ``interpretation``: all of ``GROUNDS``, but the
        LQR baseline on the endless field only (``LQR_GROUNDS``: it holds the pole
        wherever it runs, and a surviving run over debris is the dearest kind), and
        not at all over more than ``LQR_MOST_PIECES`` pieces."""
        if interpretation == LQR_BASELINE:
            if self.debris_count > LQR_MOST_PIECES:
                return ()
            return tuple(g for g in GROUNDS if g.key in LQR_GROUNDS)
        return GROUNDS


def debris_fields(count: int, size: float, ground: Ground) -> dict[str, object]:
    """``count`` pieces of ``size`` m on ``ground``: a patch of them, or the
    endless field of their density (``count / PATCH_WIDTH`` a metre)."""
    out: dict[str, object] = dict(ground.fields)
    if ground.endless:
        out["debris_per_metre"] = count / PATCH_WIDTH
    else:
        out["debris_count"] = count
    if count > 0:
        out["debris_size"] = size
    return out


def paper_settings(config: Config) -> list[Setting]:
    """Experiments 1 and 2 (Figs 6-12, 15-20, and the ">10 mm" run without a figure)."""
    more, large = config.more_count, config.large_size
    return [
        Setting("eom_no_debris", "eom, no debris", "eom", 0, 0.005, ("06", "07"), EOM_VARIANT),
        Setting("eom_22x5mm", "eom, 22 x 5 mm", "eom", 22, 0.005, ("08", "09"), EOM_VARIANT),
        Setting("pf_22x5mm", "pf, 22 x 5 mm", "pf", 22, 0.005, ("10", "11", "12"), PF_VARIANT),
        Setting(
            "pf_more5mm", f"pf, {more} x 5 mm", "pf", more, 0.005, ("15", "16", "17"), PF_VARIANT
        ),
        Setting(
            "pf_more10mm", f"pf, {more} x 10 mm", "pf", more, 0.010, ("18", "19", "20"), PF_VARIANT
        ),
        Setting(
            "pf_large",
            f"pf, {more} x {large * 1e3:g} mm",
            "pf",
            more,
            large,
            (),
            PF_VARIANT,
        ),
    ]


def setting_scenarios(
    setting: Setting,
    interpretation: str,
    config: Config,
    plant: str = "world",
    ground: str = PATCH,
) -> list[Scenario]:
    """One Scenario per seed 0..seeds-1 of a setting under a named
    interpretation, on a ground (``GROUNDS``; the ground's fields come last)."""
    g = GROUND[ground]
    fields = {
        **setting.fields(g),
        **INTERPRETATIONS[interpretation],
        **g.fields,
        "plant": plant,
        "duration": config.duration,
    }
    return [Scenario(seed=s, **fields) for s in range(config.seeds_on(ground))]


def particle_scenarios(config: Config, interpretation: str) -> dict[int, list[Scenario]]:
    """Fig. 5: the pf law over 22 x 5 mm, each K in ``particle_counts``, 5 trials."""
    base = {**INTERPRETATIONS[interpretation], "controller": "pf", "duration": config.duration}
    return {
        k: [Scenario(n_particles=k, seed=s, **base) for s in range(config.particle_trials)]
        for k in config.particle_counts
    }


@dataclass(frozen=True)
class SweepLaw:
    """A law of the debris-size sweep, with the plant it runs on."""

    name: str
    controller: str
    interpretation: str
    preset: str = "rapier"
    """The world preset (endless sweeps only; the patch sweep runs rapier)."""
    min_size: float = 0.0
    """m: the smallest nonzero debris side it is swept over."""

    def sizes(self, sizes: Sequence[float]) -> list[float]:
        """The sizes of ``sizes`` this law is swept over."""
        return [s for s in sizes if s == 0 or s >= self.min_size]


SWEEP_LAWS = (
    SweepLaw("eom (literal)", "eom", LITERAL),
    SweepLaw("pf (literal)", "pf", LITERAL),
    SweepLaw("eom variant", "eom", EOM_VARIANT),
    SweepLaw("pf variant", "pf", PF_VARIANT),
    SweepLaw("lqr (fixed plant)", "lqr", FIXED_PLANT),
)
"""The laws of every sweep (the LQR on the literal 5 m track is left out: it
costs as much as the fixed plant's and adds only off-track ends)."""

PHYSX_MIN_SIZE = 0.005
"""m: the PhysX rows of the size sweep start at 5 mm. Under both presets'
friction of 0.5 the skids shove small pieces instead of climbing them, and
2.5 mm pieces pile up under a skid (260 live pieces after 36 m under physx2,
seed 0): such an episode costs 8-18 s, a third of the default run's budget
for one cell, so it is left out."""

PHYSX_SWEEP_LAWS = (
    SweepLaw("pf variant, physx2", "pf", PF_VARIANT, "physx2", PHYSX_MIN_SIZE),
    SweepLaw("pf variant, physx3", "pf", PF_VARIANT, "physx3", PHYSX_MIN_SIZE),
)
"""The size sweep on the endless field also runs the pf variant under the
PhysX presets: does a 25 mm skin make 5-10 mm pieces harmless (VI-A)?"""

PATCH_SWEEP_LAWS = tuple(law for law in SWEEP_LAWS if law.controller != "lqr")
"""The patch's size sweep: the laws section VII compares (pf and eom), so that
its verdict on the patch stands beside the endless field's."""


def size_sweep_laws(ground: str) -> tuple[SweepLaw, ...]:
    """The laws of the size sweep on ``ground`` (PATCH or ENDLESS)."""
    return PATCH_SWEEP_LAWS if ground == PATCH else SWEEP_LAWS + PHYSX_SWEEP_LAWS


def _law_scenarios(law: SweepLaw, debris: dict[str, object], config: Config) -> list[Scenario]:
    fields = {
        **INTERPRETATIONS[law.interpretation],
        **debris,
        "controller": law.controller,
        "duration": config.duration,
    }
    if law.preset != "rapier":
        fields["world_preset"] = law.preset
    return [Scenario(seed=s, **fields) for s in range(config.side_seeds)]


def sweep_scenarios(
    config: Config, ground: str = ENDLESS
) -> dict[tuple[str, float], list[Scenario]]:
    """Beyond the paper: each law of ``size_sweep_laws(ground)`` at every debris
    size, ``side_seeds`` each: ``sweep_count`` pieces over the patch, or their
    density (11 a metre at 22) over the endless field."""
    g = GROUND[ground]
    return {
        (law.name, size): _law_scenarios(
            law, debris_fields(config.sweep_count if size > 0 else 0, size, g), config
        )
        for law in size_sweep_laws(ground)
        for size in law.sizes(config.sweep_sizes)
    }


DENSITY_SWEEP_LAWS = tuple(law for law in SWEEP_LAWS if law.controller != "lqr")
"""The density sweep's laws: the pf and eom laws. The LQR is left out: it
drives back and forth over the same few metres, and at 22 pieces a metre and
more its skids shove the pieces into piles that stay in the simulation (an
episode then takes minutes, not a second)."""


def density_scenarios(config: Config) -> dict[tuple[str, float], list[Scenario]]:
    """Beyond the paper: each law of ``DENSITY_SWEEP_LAWS`` over the endless field
    of 5 mm pieces at each density of ``sweep_densities`` (pieces a metre)."""
    g = GROUND[ENDLESS]
    return {
        (law.name, d): _law_scenarios(
            law, {**g.fields, "debris_per_metre": d, "debris_size": 0.005}, config
        )
        for law in DENSITY_SWEEP_LAWS
        for d in config.sweep_densities
    }


def ablation_scenarios(
    config: Config, ground: str = ENDLESS
) -> dict[tuple[str, str], list[Scenario]]:
    """The pf variant with one fix removed, for each pf setting of the paper, on ``ground``."""
    g = GROUND[ground]
    out = {}
    for setting in paper_settings(config):
        if setting.controller != "pf":
            continue
        for name, undo in PF_VARIANT_FIXES.items():
            fields = {
                **setting.fields(g),
                **INTERPRETATIONS[PF_VARIANT],
                **undo,
                **g.fields,
                "duration": config.duration,
            }
            n = config.seeds if ground == ENDLESS else config.side_seeds
            out[(setting.key, name)] = [Scenario(seed=s, **fields) for s in range(n)]
    return out


# --- one episode, reduced ---


@dataclass(frozen=True)
class Outcome:
    """What the report needs of one episode."""

    survived: bool
    end_time: float
    """s: the last recorded time; the failure time when not survived."""
    end_reason: str
    duration: float
    rms_angle: float
    """rad: sqrt(mean phi^2) over the recorded steps."""
    mean_estimation_error: float
    """rad: mean |phi_hat - phi| (|phi| when the filter sees |phi|); nan without a filter."""
    fraction_near_debris: float
    """Fraction of the recorded steps with a piece's starting centre under the
    cart's footprint (|x - p| < 0.2 m + half a side): how much of the run is
    spent over debris; 0 without debris."""
    final_distance: float
    """m: |p| at the end: how far from the start the cart ended."""
    distance_travelled: float = math.nan
    """m: the path length of the cart (Episode.distance_travelled)."""
    max_speed: float = math.nan
    """m/s: the largest |p_dot| (Episode.max_speed)."""
    contacts_per_second: float = math.nan
    """New cart-debris contact pairs a second: the sum of the rises of
    ``debris_contacts`` from one step to the next, over the episode's length."""
    error_near_zero: float = math.nan
    """rad: mean |phi_hat - phi| where |phi| < NEAR_ZERO (Fig. 10's remark); nan if none."""
    error_away_from_zero: float = math.nan
    """rad: the same where |phi| >= NEAR_ZERO."""
    force_estimate_correlation: float = math.nan
    """Pearson correlation of f_hat with f1(|phi|) of eq (5): V-D's "f_hat proportional to f"."""


NEAR_ZERO = 0.01
"""rad: "the amplitude ... is extremely small, that is, almost 0" (Fig. 10's discussion)."""


def _mean_finite(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def force_target(episode) -> tuple[np.ndarray, np.ndarray]:
    """V-D's pairs (f_hat, f1(|phi|)) of eq (5), over the steps with a finite estimate.

    f_hat is finite only on control steps, whose state passed the loop's checks
    (finite, |phi| <= pi/2): the core's f1 sees no other angle.
    """
    ok = np.isfinite(episode.force_estimate) & np.isfinite(episode.angle)
    return episode.force_estimate[ok], f1(np.abs(episode.angle[ok]))


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3 or np.std(a[ok]) == 0 or np.std(b[ok]) == 0:
        return math.nan
    return float(np.corrcoef(a[ok], b[ok])[0, 1])


def estimation_target(angle: np.ndarray, angle_input: str) -> np.ndarray:
    """What phi_hat estimates: |phi| when the filter observes |phi| (eq 7's range)."""
    return np.abs(angle) if angle_input == "abs" else angle


def estimation_error(episode) -> np.ndarray:
    """|phi_hat - phi| at each step (nan where there is no estimate; Fig. 5's y-axis)."""
    target = estimation_target(episode.angle, episode.scenario.angle_input)
    return np.abs(episode.angle_estimate - target)


CART_FOOTPRINT = 0.2
"""m: half the cart's length on the ground (its body and skids both end 0.2 m
from its centre; rust/plant/world.rs)."""


def fraction_near_debris(episode) -> float:
    """The fraction of rows with a piece's starting centre within the cart's
    footprint (``CART_FOOTPRINT`` plus half a side) of the cart's position."""
    s = episode.scenario
    p = np.asarray(episode.cart_position)
    p = p[np.isfinite(p)]
    if p.size == 0 or s.plant != "world":
        return 0.0
    reach = CART_FOOTPRINT + 0.5 * s.debris_size
    lo, hi = float(p.min()) - reach, float(p.max()) + reach
    try:
        xs = debris_layout(s, lo, np.nextafter(hi, np.inf))[:, 0]
    except ValueError:
        # An interval too long to lay out (a cart that fled beyond 1e9 m, or
        # past 1e7 pieces): not measured.
        return math.nan
    if xs.size == 0:
        return 0.0
    # The nearest piece to each row's position, from the sorted centres.
    i = np.clip(np.searchsorted(xs, p), 1, xs.size - 1) if xs.size > 1 else np.zeros(p.size, int)
    nearest = np.minimum(np.abs(xs[i] - p), np.abs(xs[np.maximum(i - 1, 0)] - p))
    return float(np.mean(nearest < reach))


def contacts_per_second(episode) -> float:
    """New cart-debris contact pairs a second (rises of ``debris_contacts``)."""
    c = np.asarray(episode.debris_contacts, dtype=np.int64)
    t = float(episode.time[-1])
    if c.size < 2 or t <= 0:
        return 0.0
    return float(np.sum(np.maximum(np.diff(c), 0)) + max(int(c[0]), 0)) / t


def outcome(episode) -> Outcome:
    """Reduces an Episode (or anything with its arrays and scenario) to an Outcome."""
    err = estimation_error(episode)
    near = np.abs(episode.angle) < NEAR_ZERO
    p = episode.cart_position
    return Outcome(
        survived=episode.end_reason == "duration",
        end_time=float(episode.time[-1]),
        end_reason=episode.end_reason,
        duration=float(episode.scenario.duration),
        rms_angle=float(np.sqrt(np.mean(np.square(episode.angle)))),
        mean_estimation_error=_mean_finite(err),
        fraction_near_debris=fraction_near_debris(episode),
        final_distance=float(abs(p[-1])),
        distance_travelled=float(episode.distance_travelled),
        max_speed=float(episode.max_speed),
        contacts_per_second=contacts_per_second(episode),
        error_near_zero=_mean_finite(err[near]),
        error_away_from_zero=_mean_finite(err[~near]),
        force_estimate_correlation=_correlation(*force_target(episode)),
    )


def series(episode) -> dict[str, np.ndarray]:
    """The arrays the paper's figures plot (Figs 6-12, 15-20) of one episode."""
    return {
        "t": episode.time,
        "abs_angle": np.abs(episode.angle),
        "angle_estimate": episode.angle_estimate,
        "pole_offset": pole_offset(episode.angle, episode.scenario.pole_half_length),
        "abs_force_estimate": np.abs(episode.force_estimate),
    }


# --- statistics ---


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927)."""
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n > 0, got {successes}/{n}")
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # The interval holds p; rounding could leave an end 1 ulp on the wrong
    # side of it (10/10 gave an upper end of 1 - 1e-16).
    return min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


def kaplan_meier(times: Sequence[float], events: Sequence[bool]) -> tuple[np.ndarray, np.ndarray]:
    """The Kaplan-Meier survival function: step times (starting at 0) and S(t) after each."""
    t = np.asarray(times, dtype=float)
    d = np.asarray(events, dtype=bool)
    steps, surv, s = [0.0], [1.0], 1.0
    for u in np.unique(t[d]):
        at_risk = np.count_nonzero(t >= u)
        s *= 1 - np.count_nonzero((t == u) & d) / at_risk
        steps.append(float(u))
        surv.append(s)
    return np.array(steps), np.array(surv)


def median_time(times: np.ndarray) -> float:
    """Median end time, survivors at the duration (the KM median with censoring at the end)."""
    return float(np.median(times))


@dataclass(frozen=True)
class Survival:
    """Survival of a set of episodes: rate with Wilson CI, median time to failure with CI."""

    n: int
    survived: int
    rate: float
    rate_ci: tuple[float, float]
    duration: float
    median_end: float
    median_end_ci: tuple[float, float]
    km_time: np.ndarray
    km_survival: np.ndarray
    reasons: dict[str, int] = field(default_factory=dict)
    rms_angle: float = math.nan
    mean_estimation_error: float = math.nan
    fraction_near_debris: float = math.nan
    median_final_distance: float = math.nan
    median_distance_travelled: float = math.nan
    max_speed: float = math.nan
    """m/s: the largest cart speed of any episode."""
    contacts_per_second: float = math.nan
    error_near_zero: float = math.nan
    error_away_from_zero: float = math.nan
    force_estimate_correlation: float = math.nan

    def km_curve(self) -> tuple[np.ndarray, np.ndarray]:
        """The Kaplan-Meier steps held to the duration: (times, S(t) from each time on)."""
        return np.append(self.km_time, self.duration), np.append(
            self.km_survival, self.km_survival[-1]
        )

    @property
    def median_censored(self) -> bool:
        """True when half or more survive: the median time to failure exceeds the duration."""
        return self.median_end >= self.duration


def survival(outcomes: Sequence[Outcome], resamples: int = 2000, seed: int = 0) -> Survival:
    """Aggregates outcomes of one setting (same duration) into a Survival."""
    if not outcomes:
        raise ValueError("survival needs at least one outcome")
    n = len(outcomes)
    k = sum(o.survived for o in outcomes)
    duration = max(o.duration for o in outcomes)
    times = np.array([o.duration if o.survived else o.end_time for o in outcomes])
    rng = np.random.default_rng(seed)
    boot = np.median(times[rng.integers(0, n, size=(resamples, n))], axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    km_t, km_s = kaplan_meier(times, [not o.survived for o in outcomes])
    reasons: dict[str, int] = {}
    for o in outcomes:
        if not o.survived:
            reasons[o.end_reason] = reasons.get(o.end_reason, 0) + 1

    def mean_of(name: str) -> float:
        values = [getattr(o, name) for o in outcomes]
        values = [v for v in values if math.isfinite(v)]
        return float(np.mean(values)) if values else math.nan

    return Survival(
        n=n,
        survived=k,
        rate=k / n,
        rate_ci=wilson_interval(k, n),
        duration=duration,
        median_end=median_time(times),
        median_end_ci=(float(lo), float(hi)),
        km_time=km_t,
        km_survival=km_s,
        reasons=dict(sorted(reasons.items())),
        rms_angle=mean_of("rms_angle"),
        mean_estimation_error=mean_of("mean_estimation_error"),
        fraction_near_debris=mean_of("fraction_near_debris"),
        median_final_distance=float(np.median([o.final_distance for o in outcomes])),
        median_distance_travelled=float(np.median([o.distance_travelled for o in outcomes])),
        max_speed=float(max(o.max_speed for o in outcomes)),
        contacts_per_second=mean_of("contacts_per_second"),
        error_near_zero=mean_of("error_near_zero"),
        error_away_from_zero=mean_of("error_away_from_zero"),
        force_estimate_correlation=mean_of("force_estimate_correlation"),
    )


def mostly_survives(s: Survival) -> bool:
    """The verdict rule for "the pole is held": the Wilson interval lies above 1/2."""
    return s.rate_ci[0] > 0.5


def mostly_fails(s: Survival) -> bool:
    """The verdict rule for "the pole falls": the Wilson interval lies below 1/2."""
    return s.rate_ci[1] < 0.5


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


# --- running ---


def run_batches(
    batches: dict[object, list[Scenario]],
    threads: int | None = None,
    progress: Callable[[int], None] | None = None,
    keep: Callable[[object, Scenario], bool] | None = None,
    executor: object = None,
) -> tuple[dict[object, list[Outcome]], dict[object, list]]:
    """Runs every batch in one Rust call (GIL released, one rayon pool over
    every episode), or, given an ``executor`` (a ``dask.distributed.Client``,
    say), in chunks on it (``parallel.run_chunks``): each episode is then reduced
    to its Outcome where it ran, and only the kept ones come back whole.

    Returns the outcomes per batch key, and the full Episodes for which
    ``keep(key, scenario)`` is true (the ones a figure draws). ``progress`` is
    called with the number of episodes finished since its last call.
    """
    flat = [(key, s) for key, scenarios in batches.items() for s in scenarios]
    outcomes: dict[object, list[Outcome]] = {key: [] for key in batches}
    kept: dict[object, list] = {}
    if executor is not None:
        from .parallel import run_chunks

        flags = [keep is not None and keep(key, s) for key, s in flat]
        entries = run_chunks(
            [s for _, s in flat], executor=executor, what="outcome", keep=flags, on_chunk=progress
        )
        for i, ((key, _), (ok, value)) in enumerate(zip(flat, entries, strict=True)):
            if not ok:
                raise ValueError(f"episode {i} of batch {key!r}: {value}")
            o, episode = value
            outcomes[key].append(o)
            if episode is not None:
                kept.setdefault(key, []).append(episode)
        return outcomes, kept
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
    episodes = [None] * len(flat)
    for i, e in zip(order, ran, strict=True):
        episodes[i] = e
    for (key, s), e in zip(flat, episodes, strict=True):
        outcomes[key].append(outcome(e))
        if keep is not None and keep(key, s):
            kept.setdefault(key, []).append(e)
    return outcomes, kept


def count(batches: Iterable[list[Scenario]]) -> int:
    """Number of episodes in a set of batches."""
    return sum(len(b) for b in batches)
