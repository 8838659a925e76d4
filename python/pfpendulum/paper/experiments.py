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

Every experiment is a dict of batches: each ``Cell`` to its Scenarios, one a
seed. Each claim is evaluated under the *literal* law first, and then under a
named interpretation from docs/interpretation.md; nothing here changes a law
silently.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from .._core import Scenario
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


def particle_scenarios(config: Config, law: Law) -> dict[Cell, list[Scenario]]:
    """Fig. 5: the pf law over 22 x 5 mm, each K in ``particle_counts``, 5 trials."""
    base = {**law.fields, "duration": config.duration}
    return {
        Cell.particle_count(law, k): [
            Scenario(n_particles=k, seed=s, **base) for s in range(config.particle_trials)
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
            n = config.seeds if ground == ENDLESS else config.side_seeds
            cell = Cell.ablation(setting.key, setting.variant, name, ground)
            out[cell] = [Scenario(seed=s, **fields) for s in range(n)]
    return out


def count(batches: Iterable[list[Scenario]]) -> int:
    """Number of episodes in a set of batches."""
    return sum(len(b) for b in batches)
