"""The reproduction's figures and its GIF, drawn from its Results (``_plots`` draws).

Fig. 5 (the particle-count study), Figs 6-12 and 15-20 (experiments 1 and 2,
on the endless field at the figure seed, the literal law beside its variant),
and beyond the paper: Kaplan-Meier curves and survival against debris size and
density, a summary of every setting, the cart's path over the debris, the
filters in the loop's survival against debris size, and one GIF of the pf
variant over the endless field.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import pfpendulum.paper.experiments as ex

from .. import _plots as plots
from .._animate import animate
from .._core import Episode, debris_layout, pole_offset, run_episode
from .._laws import LITERAL
from .._stats import Survival
from .cells import Cell
from .grounds import ENDLESS, GROUND, GROUNDS, PATCH, PATCH_WIDTH
from .results import Results
from .runner import FIG5_LAWS, PARTICLE_GROUNDS

PATH_SETTING = "pf_22x5mm"
"""The setting whose figure-seed runs the path figure draws."""

GIF_NAME = "pf_variant_endless.gif"
"""The animation ``reproduce`` writes: the pf variant over the endless field."""


def series(episode: Episode) -> dict[str, np.ndarray]:
    """The arrays the paper's figures plot (Figs 6-12, 15-20) of one episode."""
    return {
        "t": episode.time,
        "abs_angle": np.abs(episode.angle),
        "angle_estimate": episode.angle_estimate,
        "pole_offset": pole_offset(episode.angle, episode.scenario.pole_half_length),
        "abs_force_estimate": np.abs(episode.force_estimate),
    }


def _interval(s: Survival) -> plots.Interval:
    return plots.Interval(s.rate, *s.rate_ci)


def particle_count_figure(res: Results, out: Path) -> Path:
    """Fig. 5: one panel per law and ground, a line per K (the paper's trials)."""
    panels = {}
    for law in FIG5_LAWS:
        for ground in PARTICLE_GROUNDS:
            lines = []
            for k in res.config.particle_counts:
                curve = res.curves[Cell.particle_count(law, k, ground)]
                lines.append(plots.Line(np.arange(curve.size), curve, f"K = {k}"))
            title = f"{law.interpretation}, 22 x 5 mm, {GROUND[ground].title}"
            panels[f"{title}, {res.config.particle_trials} trials"] = lines
    return plots.particle_count(out / "fig05_particle_count.png", panels)


def loop_figure(res: Results, out: Path) -> Path:
    """The filters in the loop: survival against debris size, a panel per noise
    level, a line per law (the true-state LQR's in both)."""
    panels = {}
    for noise, v in ex.NOISE_LEVELS.items():
        rates = {}
        for law in ex.LOOP_LAWS:
            level = noise if ex.reads_sensors(law) else None
            label = law.label if level else f"{law.label}, true state"
            rates[label] = [
                _interval(res.survival[Cell.loop(law, s, level)]) for s in res.config.loop_sizes
            ]
        name = f"{noise} noise: {v['sensor_noise']:g} rad, {v['position_noise'] * 1e3:g} mm"
        panels[name] = rates
    return plots.survival_by_size_panels(
        out / "filters_in_the_loop.png",
        [s * 1e3 for s in res.config.loop_sizes],
        panels,
        f"debris side (mm), {res.config.sweep_count / PATCH_WIDTH:g} pieces a metre",
        "The filters in the loop: survival against debris size, world plant, endless field",
    )


def _series_figure(path: Path, kind: str, title: str, series: dict[str, dict]) -> Path:
    """One of the paper's time-series figures: ``kind`` says which."""
    if kind == "angle":
        p = {name: [plots.Line(s["t"], s["abs_angle"], "|φ|")] for name, s in series.items()}
        return plots.angle(path, title, p)
    if kind == "angle_pf":
        p = {
            name: [
                plots.Line(s["t"], s["abs_angle"], "|φ| observed", 2.2),
                plots.Line(s["t"], s["angle_estimate"], "φ̂ estimated", 0.9),
            ]
            for name, s in series.items()
        }
        return plots.angle_and_estimate(path, title, p)
    if kind == "position":
        p = {name: [plots.Line(s["t"], s["pole_offset"], "l sin φ")] for name, s in series.items()}
        return plots.position(path, title, p)
    p = {name: [plots.Line(s["t"], s["abs_force_estimate"], "|f̂|")] for name, s in series.items()}
    return plots.force_estimate(path, title, p)


def setting_figures(res: Results, setting: ex.Setting, out: Path) -> list[Path]:
    """A setting's figures of the paper: the literal law beside its variant on
    the endless field, at the figure seed (none for a setting without)."""
    if not setting.figures:
        return []
    seed = res.config.figure_seed
    series_of = {
        f"{law.interpretation} (seed {seed})": series(
            res.episodes[Cell.paper(setting.key, law, "world", ENDLESS)]
        )
        for law in setting.laws[:2]
    }
    kinds = (
        ["angle", "position"] if setting.controller == "eom" else ["angle_pf", "position", "force"]
    )
    paths = []
    for number, kind in zip(setting.figures, kinds, strict=True):
        name = f"fig{number}_{kind.split('_')[0]}_{setting.key}.png"
        title = f"Fig. {int(number)}: {setting.title}, world plant, endless field"
        paths.append(_series_figure(out / name, kind, title, series_of))
    return paths


def size_sweep_figures(res: Results, out: Path) -> list[Path]:
    """Kaplan-Meier curves of the endless size sweep, and survival against size
    on the endless field and on the patch."""
    sizes = res.config.sweep_sizes
    per_metre = f"{res.config.sweep_count / PATCH_WIDTH:g} pieces a metre"
    curves = {
        row.label: {
            f"{size * 1e3:g} mm": res.survival[row.cell(ENDLESS, size)].km_curve()
            for size in row.sizes(sizes)
        }
        for row in ex.size_sweep_laws(ENDLESS)
    }
    paths = [plots.survival_curves(out / "survival_curves.png", curves, per_metre)]
    missing = plots.Interval(math.nan, math.nan, math.nan)
    for ground, name in ((ENDLESS, "survival_by_size.png"), (PATCH, "survival_by_size_patch.png")):
        g = GROUND[ground]
        rates = {
            row.label: [
                _interval(res.survival[row.cell(ground, size)])
                if row.cell(ground, size) in res.survival
                else missing
                for size in sizes
            ]
            for row in ex.size_sweep_laws(ground)
        }
        amount = per_metre if g.endless else f"{res.config.sweep_count} pieces"
        paths.append(
            plots.survival_by_size(
                out / name,
                [s * 1e3 for s in sizes],
                rates,
                amount,
                title=f"Survival against debris size, world plant, {g.title}",
            )
        )
    return paths


def density_figure(res: Results, out: Path) -> Path:
    """Survival against the density of the endless field of 5 mm pieces."""
    densities = res.config.sweep_densities
    rates = {
        row.label: [_interval(res.survival[Cell.density(row.law, d)]) for d in densities]
        for row in ex.DENSITY_SWEEP_LAWS
    }
    return plots.survival_by_size(
        out / "survival_by_density.png",
        list(densities),
        rates,
        "",
        title="Survival against debris density, world plant, endless field of 5 mm pieces",
        xlabel="pieces per metre (5 mm)",
    )


def summary_figure(res: Results, out: Path) -> Path:
    """Every paper setting's survival: literal on the endless field, the variant
    on every ground and on the analytic plant."""

    def column(plant: str, ground: str, literal: bool = False) -> list[plots.Interval]:
        return [
            _interval(
                res.survival[
                    Cell.paper(s.key, s.law_under(LITERAL) if literal else s.variant, plant, ground)
                ]
            )
            for s in res.settings
        ]

    columns = {"literal, world, endless": column("world", ENDLESS, literal=True)}
    for g in GROUNDS:
        columns[f"named variant, {g.title}"] = column("world", g.key)
    columns["named variant, analytic"] = column("analytic", PATCH)
    return plots.summary(out / "summary.png", [s.title for s in res.settings], columns)


def debris_path_figure(res: Results, path: Path) -> Path:
    """The cart's path over the field, the pf variant of ``PATH_SETTING`` on the
    patch and on the endless field, at the figure seed."""
    setting = res.setting(PATH_SETTING)
    panels = {}
    for ground in (PATCH, ENDLESS):
        e = res.episodes[Cell.paper(setting.key, setting.variant, "world", ground)]
        p = np.asarray(e.cart_position)
        ok = np.isfinite(p)
        lo, hi = float(p[ok].min()) - 0.5, float(p[ok].max()) + 0.5
        xs = debris_layout(e.scenario, lo, hi)[:, 0]
        panels[f"{setting.variant.interpretation}, {GROUND[ground].title}"] = plots.Path_(
            np.asarray(e.time)[ok], p[ok], np.asarray(e.debris_contacts)[ok] > 0, xs
        )
    return plots.debris_path(
        path,
        f"{setting.title}: the cart's path over the debris (seed {res.config.figure_seed})",
        panels,
    )


def figures(res: Results, out: Path) -> list[Path]:
    """Draws every figure into ``out`` and returns the paths."""
    paths = [particle_count_figure(res, out)]
    for setting in res.settings:
        paths += setting_figures(res, setting, out)
    paths += size_sweep_figures(res, out)
    paths.append(density_figure(res, out))
    paths.append(summary_figure(res, out))
    paths.append(debris_path_figure(res, out / "debris_path.png"))
    paths.append(loop_figure(res, out))
    return paths


def animation(res: Results, path: Path) -> Path:
    """One GIF of the pf variant of ``PATH_SETTING`` over the endless field at
    the figure seed, a frame every ``Config.gif_every`` control steps, in real
    time."""
    setting = res.setting(PATH_SETTING)
    scenario = ex.setting_scenarios(setting, setting.variant, res.config, "world", ENDLESS)[
        0
    ].replace(seed=res.config.figure_seed, pose_every=res.config.gif_every)
    return animate(run_episode(scenario), path, fps=1.0 / (res.config.gif_every * scenario.dt))
