"""The paper's experiments as data: its settings and the sweeps beyond it, as Scenarios.

Saito & Kobayashi (WCECS 2013), sections V-D to VI:

- the particle-count study (Fig. 5): K in {50, 100, 500}, 5 trials, the mean
  error |phi_hat - phi| at each time step;
- experiment 1 (Figs 6-12): the eom law of eqs (5)-(6) without debris and with
  22 pieces of 5 mm, and the pf law of eqs (7)-(9) with 22 pieces of 5 mm;
- experiment 2 (Figs 15-20): the pf law over "more" pieces of 5 mm and of
  10 mm, and over pieces larger than 10 mm (where the paper reports failure).

Beyond the paper, every setting is run over many seeds, under the literal law,
its named variant and an LQR baseline (``LAWS``), on five grounds
(``grounds.GROUNDS``): the paper's patch of debris, which the cart can drive
out of, and an endless field of the same density (debris wherever the cart
goes) under rapier, under the PhysX 2 and 3 presets, and on the 5 m track. The
eom, pf and LQR laws are swept over debris sizes from 0 to 20 mm on the
endless field; the eom and pf laws also over sizes on the patch and over
densities (PATCH_SWEEP_LAWS and DENSITY_SWEEP_LAWS leave the LQR out), on the
world plant and (for the paper's settings) on the analytic plant.

Beyond the paper, too, the filters in the loop (``loop_scenarios``): the LQR
on the fixed plant reading the true state, a Kalman filter's estimate (LQG)
or the bootstrap filter's (Gaussian, and with a hit's jumps), beside the pf
variant, over the endless field at debris sizes from 0 to 20 mm and two
sensor noise levels; and the bootstrap estimator's K
(``estimator_particle_scenarios``).

Every experiment is a dict of batches: each ``Cell`` to its Scenarios, one a
seed. Each claim is evaluated under the *literal* law first, and then under a
named interpretation from docs/interpretation.md; nothing here changes a law
silently.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .._core import Scenario, run_episodes
from .._laws import FIXES, LAWS, LITERAL, LQR_BASELINE, Law, literal
from .cells import Cell
from .config import Config
from .grounds import ENDLESS, GROUND, GROUNDS, PATCH, Ground, debris_fields

PF_VARIANT_FIXES: dict[str, dict[str, object]] = {
    name: {k: getattr(Scenario(), k) for k in fields} for name, fields in FIXES.items()
}
"""Each fix of the pf variant, undone (its fields back at Scenario's defaults): the
pf variant without one of them shows whether a verdict depends on it (the
report's ablation)."""

LQR = LAWS["lqr"]
"""The baseline each paper setting is shown beside: the LQR on the fixed plant."""

LQR_GROUNDS = (ENDLESS,)
"""Where a paper setting's LQR baseline runs (Setting.grounds)."""

LQR_MOST_PIECES = 22
"""The LQR baseline runs on the settings of at most 22 pieces (11 a metre on the
endless field). Over experiment 2's 44 (22 a metre) the LQR, which drives back
and forth over the same few metres, shoves the pieces into piles that stay in
the simulation: one such episode took minutes (the default run's whole budget
is 3), so it is left out there, as in the density sweep."""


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
    variant: Law
    """The named variant shown beside the literal law."""

    def fields(self, ground: Ground = GROUND[PATCH]) -> dict[str, object]:
        """Scenario fields of the setting itself on ``ground`` (not of a law's
        interpretation): the patch's count, or the endless field of its density."""
        return {
            "controller": self.controller,
            **debris_fields(self.debris_count, self.debris_size, ground),
        }

    @property
    def laws(self) -> tuple[Law, Law, Law]:
        """The laws it runs under: its literal law, its variant, the LQR baseline."""
        return (literal(self.controller), self.variant, LQR)

    def law_under(self, interpretation: str) -> Law:
        """Its law under an interpretation: the literal law, the LQR baseline,
        or (any other) its own variant."""
        if interpretation == LITERAL:
            return literal(self.controller)
        if interpretation == LQR_BASELINE:
            return LQR
        return self.variant

    def grounds(self, law: Law) -> tuple[Ground, ...]:
        """The grounds it runs on under ``law``: all of ``GROUNDS``, but the LQR
        baseline on the endless field only (``LQR_GROUNDS``: it holds the pole
        wherever it runs, and a surviving run over debris is the dearest kind), and
        not at all over more than ``LQR_MOST_PIECES`` pieces."""
        if law == LQR:
            if self.debris_count > LQR_MOST_PIECES:
                return ()
            return tuple(g for g in GROUNDS if g.key in LQR_GROUNDS)
        return GROUNDS


def paper_settings(config: Config) -> list[Setting]:
    """Experiments 1 and 2 (Figs 6-12, 15-20, and the ">10 mm" run without a figure)."""
    more, large = config.more_count, config.large_size
    eom, pf = LAWS["eom-variant"], LAWS["pf-variant"]
    return [
        Setting("eom_no_debris", "eom, no debris", "eom", 0, 0.005, ("06", "07"), eom),
        Setting("eom_22x5mm", "eom, 22 x 5 mm", "eom", 22, 0.005, ("08", "09"), eom),
        Setting("pf_22x5mm", "pf, 22 x 5 mm", "pf", 22, 0.005, ("10", "11", "12"), pf),
        Setting("pf_more5mm", f"pf, {more} x 5 mm", "pf", more, 0.005, ("15", "16", "17"), pf),
        Setting("pf_more10mm", f"pf, {more} x 10 mm", "pf", more, 0.010, ("18", "19", "20"), pf),
        Setting("pf_large", f"pf, {more} x {large * 1e3:g} mm", "pf", more, large, (), pf),
    ]


def setting_scenarios(
    setting: Setting,
    law: Law,
    config: Config,
    plant: str = "world",
    ground: str = PATCH,
) -> list[Scenario]:
    """One Scenario per seed 0..seeds-1 of a setting under a law, on a ground
    (``GROUNDS``; the ground's fields come last)."""
    g = GROUND[ground]
    fields = {
        **setting.fields(g),
        **law.fields,
        **g.fields,
        "plant": plant,
        "duration": config.duration,
    }
    return [Scenario(seed=s, **fields) for s in range(config.seeds_on(ground))]


def paper_scenarios(config: Config) -> dict[Cell, list[Scenario]]:
    """Every paper setting under each of its laws on each of its grounds (world
    plant), and on the analytic plant (no debris: the patch's cell)."""
    out: dict[Cell, list[Scenario]] = {}
    for setting in paper_settings(config):
        for law in setting.laws:
            for ground in setting.grounds(law):
                out[Cell.paper(setting.key, law, "world", ground.key)] = setting_scenarios(
                    setting, law, config, "world", ground.key
                )
            out[Cell.paper(setting.key, law, "analytic")] = setting_scenarios(
                setting, law, config, "analytic"
            )
    return out


FIG5_SETTING = "pf_22x5mm"
"""Fig. 5's debris: experiment 1's 22 pieces of 5 mm (V-D runs the study before it)."""


def particle_scenarios(config: Config, law: Law, ground: str = PATCH) -> dict[Cell, list[Scenario]]:
    """Fig. 5: the pf law over 22 x 5 mm on ``ground`` (the paper's patch, or
    the endless field of its density), each K in ``particle_counts``, seeds
    0..particle_seeds-1. The paper's 5 trials are its first
    ``particle_trials`` seeds; at K = 500 (the default) a cell is the paper
    setting's own (the runner runs such a Scenario once)."""
    setting = next(s for s in paper_settings(config) if s.key == FIG5_SETTING)
    g = GROUND[ground]
    base = {**setting.fields(g), **law.fields, **g.fields, "duration": config.duration}
    return {
        Cell.particle_count(law, k, ground): [
            Scenario(n_particles=k, seed=s, **base) for s in range(config.particle_seeds)
        ]
        for k in config.particle_counts
    }


# --- beyond the paper: the sweeps ---


@dataclass(frozen=True)
class SweepLaw:
    """A row of the debris-size sweep: a law, and the ground it runs on if not the sweep's."""

    law: Law
    ground: str | None = None
    """A key of ``GROUND`` for the rows of the endless sweep under a PhysX
    preset (an endless ground of that preset); None: the sweep's own ground."""
    min_size: float = 0.0
    """m: the smallest nonzero debris side it is swept over."""

    @property
    def label(self) -> str:
        """Its row's name in the report and the figures."""
        if self.ground is None:
            return self.law.label
        return f"{self.law.label}, {GROUND[self.ground].fields['world_preset']}"

    def sizes(self, sizes: Sequence[float]) -> list[float]:
        """The sizes of ``sizes`` this law is swept over."""
        return [s for s in sizes if s == 0 or s >= self.min_size]

    def cell(self, ground: str, size: float) -> Cell:
        """Its cell at ``size`` in the sweep over ``ground``."""
        return Cell.size(self.law, self.ground or ground, size)


SWEEP_LAWS = tuple(
    SweepLaw(LAWS[name]) for name in ("eom", "pf", "eom-variant", "pf-variant", "lqr")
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
    SweepLaw(LAWS["pf-variant"], "endless_physx2", PHYSX_MIN_SIZE),
    SweepLaw(LAWS["pf-variant"], "endless_physx3", PHYSX_MIN_SIZE),
)
"""The size sweep on the endless field also runs the pf variant under the
PhysX presets: does a 25 mm skin make 5-10 mm pieces harmless (VI-A)?"""

PATCH_SWEEP_LAWS = tuple(row for row in SWEEP_LAWS if row.law.controller != "lqr")
"""The patch's size sweep: the laws section VII compares (pf and eom), so that
its verdict on the patch stands beside the endless field's."""


def size_sweep_laws(ground: str) -> tuple[SweepLaw, ...]:
    """The laws of the size sweep on ``ground`` (PATCH or ENDLESS)."""
    return PATCH_SWEEP_LAWS if ground == PATCH else SWEEP_LAWS + PHYSX_SWEEP_LAWS


def _law_scenarios(law: Law, debris: dict[str, object], config: Config) -> list[Scenario]:
    fields = {**law.fields, **debris, "duration": config.duration}
    return [Scenario(seed=s, **fields) for s in range(config.side_seeds)]


def sweep_scenarios(config: Config, ground: str = ENDLESS) -> dict[Cell, list[Scenario]]:
    """Beyond the paper: each law of ``size_sweep_laws(ground)`` at every debris
    size, ``side_seeds`` each: ``sweep_count`` pieces over the patch, or their
    density (11 a metre at 22) over the endless field."""
    return {
        row.cell(ground, size): _law_scenarios(
            row.law,
            debris_fields(
                config.sweep_count if size > 0 else 0, size, GROUND[row.ground or ground]
            ),
            config,
        )
        for row in size_sweep_laws(ground)
        for size in row.sizes(config.sweep_sizes)
    }


DENSITY_SWEEP_LAWS = tuple(row for row in SWEEP_LAWS if row.law.controller != "lqr")
"""The density sweep's laws: the pf and eom laws. The LQR is left out: it
drives back and forth over the same few metres, and at 22 pieces a metre and
more its skids shove the pieces into piles that stay in the simulation (an
episode then takes minutes, not a second)."""


def density_scenarios(config: Config) -> dict[Cell, list[Scenario]]:
    """Beyond the paper: each law of ``DENSITY_SWEEP_LAWS`` over the endless field
    of 5 mm pieces at each density of ``sweep_densities`` (pieces a metre)."""
    g = GROUND[ENDLESS]
    return {
        Cell.density(row.law, d): _law_scenarios(
            row.law, {**g.fields, "debris_per_metre": d, "debris_size": 0.005}, config
        )
        for row in DENSITY_SWEEP_LAWS
        for d in config.sweep_densities
    }


def ablation_scenarios(config: Config, ground: str = ENDLESS) -> dict[Cell, list[Scenario]]:
    """The pf variant with one fix removed, for each pf setting of the paper, on ``ground``."""
    g = GROUND[ground]
    out = {}
    for setting in paper_settings(config):
        if setting.controller != "pf":
            continue
        for name, undo in PF_VARIANT_FIXES.items():
            fields = {
                **setting.fields(g),
                **setting.variant.fields,
                **undo,
                **g.fields,
                "duration": config.duration,
            }
            cell = Cell.ablation(setting.key, setting.variant, name, ground)
            out[cell] = [Scenario(seed=s, **fields) for s in range(config.side_seeds)]
    return out


# --- beyond the paper: the filters in the loop ---


NOISE_LEVELS: dict[str, dict[str, float]] = {
    "low": {"sensor_noise": 0.005, "position_noise": 0.001},
    "high": {"sensor_noise": 0.02, "position_noise": 0.005},
}
"""The sensor noise levels of the filters in the loop: the angle's standard
deviation (rad) and the cart position's (m). *Low*: 0.005 rad (0.3 degrees)
and 1 mm, the order of an encoder on the hinge and one on the cart's drive.
*High*: 0.02 rad (1.1 degrees) and 5 mm, four and five times that, the order
of a tilt estimated from an IMU and a position from wheel odometry. Both are
chosen without debris: at each, the LQR on either filter holds the
undisturbed pole in 20 of 20 world episodes (``python docs/estimator_noise.py``,
which picks the process noise at these levels)."""

LOOP_LAWS: tuple[Law, ...] = tuple(
    LAWS[name] for name in ("lqr", "lqg", "lqr-bootstrap", "lqr-bootstrap-jumps", "pf-variant")
)
"""The rows of the filters in the loop: the true-state LQR (the bound), LQG,
the LQR on the bootstrap filter (Gaussian; with the hit's jumps, the only
difference), and the paper's pf variant (it reads the sensed angle). Every
LQR row runs on the pf variant's plant (the LQR baseline's)."""

ESTIMATOR_LAW = LAWS["lqr-bootstrap"]
"""The law of the estimator's K study: the LQR on the Gaussian bootstrap filter."""

ESTIMATOR_NOISE = "low"
"""The noise level of the estimator's K study."""


def reads_sensors(law: Law) -> bool:
    """Whether ``law`` reads the sensors (an estimator, or the eom and pf laws'
    sensed angle) and so runs at each noise level; the true-state LQR runs once,
    without sensor noise (its cells' noise is None)."""
    return law.controller != "lqr" or dict(law.estimator).get("estimator", "none") != "none"


def loop_fields(law: Law, size: float, noise: str | None, config: Config) -> dict[str, object]:
    """The Scenario fields of a cell of the filters in the loop: ``law`` over the
    endless field of 11 pieces of ``size`` a metre (none at 0) with the sensors
    of ``noise`` (none for None)."""
    g = GROUND[ENDLESS]
    return {
        **law.fields,
        **debris_fields(config.sweep_count if size > 0 else 0, size, g),
        **(NOISE_LEVELS[noise] if noise is not None else {}),
        "duration": config.duration,
    }


VERDICT_NOISE = "low"
"""The noise level whose cells of the filters in the loop run ``seeds`` seeds
(as does the true-state bound); the other runs ``side_seeds``, beside it, as
the report's other grounds do. At the high level LQG's carts over 5 mm pieces
often shove a pile of them ahead (over a hundred in contact at once): 6 of its
20 episodes cost 6-12 s each, and its 20 seeds cost 48 s of CPU, so the
level's 20 seeds would not fit the 3 minutes."""


def loop_seeds(noise: str | None, config: Config) -> int:
    """The seeds of the loop's cells at ``noise`` (None: the true-state bound)."""
    return config.seeds if noise in (None, VERDICT_NOISE) else config.side_seeds


def loop_scenarios(config: Config) -> dict[Cell, list[Scenario]]:
    """The filters in the loop: each law of ``LOOP_LAWS`` at each size of
    ``loop_sizes`` and each noise level (once, without noise, for a law that
    reads no sensor), ``loop_seeds`` seeds each, on the endless field."""
    out: dict[Cell, list[Scenario]] = {}
    for law in LOOP_LAWS:
        for noise in NOISE_LEVELS if reads_sensors(law) else (None,):
            for size in config.loop_sizes:
                fields = loop_fields(law, size, noise, config)
                out[Cell.loop(law, size, noise)] = [
                    Scenario(seed=s, **fields) for s in range(loop_seeds(noise, config))
                ]
    return out


def estimator_particle_scenarios(config: Config) -> dict[Cell, list[Scenario]]:
    """The bootstrap estimator's K study: ``ESTIMATOR_LAW`` at each size and K
    of ``Config.estimator_study``, at the ``ESTIMATOR_NOISE`` level, ``seeds``
    seeds each (at the default K a cell is the loop's own)."""
    out: dict[Cell, list[Scenario]] = {}
    for size, counts in config.estimator_study:
        fields = loop_fields(ESTIMATOR_LAW, size, ESTIMATOR_NOISE, config)
        for k in counts:
            out[Cell.estimator_particles(ESTIMATOR_LAW, k, size, ESTIMATOR_NOISE)] = [
                Scenario(seed=s, estimator_particles=k, **fields) for s in range(config.seeds)
            ]
    return out


HIT_THRESHOLD = 4.0
"""A step is a hit when its one-step model error in phi_dot exceeds this many
standard deviations of the process noise (``calibrate_hit_jumps``)."""


def calibrate_hit_jumps(seeds: Sequence[int] = range(10)) -> dict[str, object]:
    """The jump component of ``HIT_JUMPS``, measured on the disturbance itself:
    under the true-state LQR over the endless field of 5 mm pieces (11 a
    metre), the steps whose one-step error of the Kalman filter's linear model
    in phi_dot exceeds ``HIT_THRESHOLD`` process-noise standard deviations are
    the hits; their share of the steps is the probability, and the RMS of their
    errors in p_dot and phi_dot the standard deviations (two significant digits).
    No filter's result enters it."""
    from .._core import Estimator

    q = np.array(Scenario().estimator_process_std)
    lqr = LAWS["lqr"].fields
    probe = Scenario(**lqr, estimator="kalman", **NOISE_LEVELS["low"])
    a, b = Estimator(probe).linear_model
    g = GROUND[ENDLESS]
    field = debris_fields(22, 0.005, g)
    hits, steps = [], 0
    for e in run_episodes([Scenario(**lqr, **field, seed=s) for s in seeds]):
        x = np.c_[e.cart_position, e.cart_velocity, e.angle, e.angular_velocity]
        r = x[1:] - (x[:-1] @ a.T + np.outer(e.force[:-1], b))
        steps += len(r)
        hits.append(r[np.abs(r[:, 3]) > HIT_THRESHOLD * q[3]])
    h = np.concatenate(hits)
    std = np.sqrt(np.mean(h**2, axis=0))
    return {
        "estimator_jump_probability": float(f"{len(h) / steps:.2g}"),
        "estimator_jump_std": (float(f"{std[1]:.2g}"), float(f"{std[3]:.2g}")),
    }


def count(batches: Iterable[list[Scenario]], unique: bool = False) -> int:
    """Number of episodes in a set of batches; with ``unique``, of distinct
    Scenarios (what the runner runs)."""
    if unique:
        return len({s for b in batches for s in b})
    return sum(len(b) for b in batches)
