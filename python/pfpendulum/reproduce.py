"""``pfpendulum reproduce``: every experiment of the paper, its figures and report.md.

One pass builds every batch of Scenarios (experiments.py), runs them all in one
Rust call (``run_episodes``, GIL released) behind a progress bar, reduces the
episodes to Survival statistics, draws the figures (plots.py) and writes
report.md (report.py).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import Scenario, debris_layout, plots, run_episode
from . import experiments as ex
from . import report as rp
from .animate import animate

PAPER_PLANTS = ("world", "analytic")
FIG5_INTERPRETATIONS = (ex.LITERAL, ex.PF_VARIANT)
FIGURE_GROUNDS = (ex.ENDLESS, ex.PATCH)
"""The grounds whose figure-seed episodes are kept: the paper's figures are
drawn on the endless field (what the verdicts stand on), the path figure on both."""
SWEEP_GROUNDS = (ex.ENDLESS, ex.PATCH)


@dataclass
class Results:
    """Everything the figures and the report are made of."""

    config: ex.Config
    settings: list[ex.Setting]
    paper: dict[tuple[str, str, str, str], ex.Survival]
    """(setting key, interpretation, plant, ground) -> Survival. The analytic
    plant (no debris) runs on the patch's ground only."""
    particles: dict[tuple[str, int], ex.Survival]
    particle_curves: dict[tuple[str, int], object]
    sweep: dict[tuple[str, str, float], ex.Survival]
    """(ground, law, size) -> Survival, ground PATCH or ENDLESS."""
    density: dict[tuple[str, float], ex.Survival]
    """(law, pieces a metre) -> Survival, endless field of 5 mm pieces."""
    ablation: dict[tuple[str, str, str], ex.Survival]
    """(ground, setting key, fix undone) -> Survival."""
    episodes: dict[tuple[str, str, str], object]
    """(setting key, interpretation, ground) -> the world episode at figure_seed
    (grounds FIGURE_GROUNDS)."""
    seconds: float = 0.0


def batches(config: ex.Config) -> dict[tuple, list]:
    """Every batch of the run, keyed by (kind, ...)."""
    out: dict[tuple, list] = {}
    for setting in ex.paper_settings(config):
        for interp in setting.laws:
            for ground in setting.grounds(interp):
                key = ("paper", setting.key, interp, "world", ground.key)
                out[key] = ex.setting_scenarios(setting, interp, config, "world", ground.key)
            key = ("paper", setting.key, interp, "analytic", ex.PATCH)
            out[key] = ex.setting_scenarios(setting, interp, config, "analytic")
    for interp in FIG5_INTERPRETATIONS:
        for k, scenarios in ex.particle_scenarios(config, interp).items():
            out[("particles", interp, k)] = scenarios
    for ground in SWEEP_GROUNDS:
        for key, scenarios in ex.sweep_scenarios(config, ground).items():
            out[("sweep", ground, *key)] = scenarios
        for key, scenarios in ex.ablation_scenarios(config, ground).items():
            out[("ablation", ground, *key)] = scenarios
    for key, scenarios in ex.density_scenarios(config).items():
        out[("density", *key)] = scenarios
    return out


def _keep(config: ex.Config):
    def keep(key, scenario) -> bool:
        if key[0] == "particles":
            return True
        return (
            key[0] == "paper"
            and key[3] == "world"
            and key[4] in FIGURE_GROUNDS
            and scenario.seed == config.figure_seed
        )

    return keep


def run(
    config: ex.Config, threads: int | None = None, progress: bool = True, executor: object = None
) -> Results:
    """Runs every batch and aggregates it; on ``executor`` (a
    ``dask.distributed.Client``, say) if given, else on this machine's
    ``threads``. The results do not depend on which."""
    start = time.perf_counter()
    todo = batches(config)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=ex.count(todo.values()), unit="episode", desc="reproduce")
    outcomes, kept = ex.run_batches(
        todo,
        threads=threads,
        progress=bar.update if bar else None,
        keep=_keep(config),
        executor=executor,
    )
    if bar is not None:
        bar.close()
    steps = round(config.duration / Scenario().dt) + 1
    res = Results(
        config=config,
        settings=ex.paper_settings(config),
        paper={k[1:]: ex.survival(v) for k, v in outcomes.items() if k[0] == "paper"},
        particles={k[1:]: ex.survival(v) for k, v in outcomes.items() if k[0] == "particles"},
        particle_curves={
            k[1:]: ex.mean_error_curve(v, steps) for k, v in kept.items() if k[0] == "particles"
        },
        sweep={k[1:]: ex.survival(v) for k, v in outcomes.items() if k[0] == "sweep"},
        density={k[1:]: ex.survival(v) for k, v in outcomes.items() if k[0] == "density"},
        ablation={k[1:]: ex.survival(v) for k, v in outcomes.items() if k[0] == "ablation"},
        episodes={(k[1], k[2], k[4]): v[0] for k, v in kept.items() if k[0] == "paper"},
    )
    res.seconds = time.perf_counter() - start
    return res


def _interval(s: ex.Survival) -> plots.Interval:
    return plots.Interval(s.rate, *s.rate_ci)


def figures(res: Results, out: Path) -> list[Path]:
    """Draws every figure into ``out`` and returns the paths."""
    paths = []
    panels = {}
    # Fig. 5's study runs over Scenario's default debris (experiments.particle_scenarios).
    default = Scenario()
    debris = f"{default.debris_count} x {default.debris_size * 1e3:g} mm"
    for interp in FIG5_INTERPRETATIONS:
        lines = []
        for k in res.config.particle_counts:
            curve = res.particle_curves[(interp, k)]
            lines.append(plots.Line(np.arange(curve.size), curve, f"K = {k}"))
        panels[f"{interp}, {debris}, {res.config.particle_trials} trials"] = lines
    paths.append(plots.particle_count(out / "fig05_particle_count.png", panels))

    for setting in res.settings:
        if not setting.figures:
            continue
        views = {
            interp: res.episodes[(setting.key, interp, ex.ENDLESS)]
            for interp in (ex.LITERAL, setting.variant)
        }
        series = {interp: ex.series(e) for interp, e in views.items()}

        def label(interp: str) -> str:
            return f"{interp} (seed {res.config.figure_seed})"

        kinds = (
            ["angle", "position"]
            if setting.controller == "eom"
            else ["angle_pf", "position", "force"]
        )
        for number, kind in zip(setting.figures, kinds, strict=True):
            name = f"fig{number}_{kind.split('_')[0]}_{setting.key}.png"
            title = f"Fig. {int(number)}: {setting.title}, world plant, endless field"
            if kind == "angle":
                p = {
                    label(i): [plots.Line(s["t"], s["abs_angle"], "|φ|")] for i, s in series.items()
                }
                paths.append(plots.angle(out / name, title, p))
            elif kind == "angle_pf":
                p = {
                    label(i): [
                        plots.Line(s["t"], s["abs_angle"], "|φ| observed", 2.2),
                        plots.Line(s["t"], s["angle_estimate"], "φ̂ estimated", 0.9),
                    ]
                    for i, s in series.items()
                }
                paths.append(plots.angle_and_estimate(out / name, title, p))
            elif kind == "position":
                p = {
                    label(i): [plots.Line(s["t"], s["pole_offset"], "l sin φ")]
                    for i, s in series.items()
                }
                paths.append(plots.position(out / name, title, p))
            else:
                p = {
                    label(i): [plots.Line(s["t"], s["abs_force_estimate"], "|f̂|")]
                    for i, s in series.items()
                }
                paths.append(plots.force_estimate(out / name, title, p))

    sizes = res.config.sweep_sizes
    per_metre = f"{res.config.sweep_count / ex.PATCH_WIDTH:g} pieces a metre"
    endless_laws = ex.size_sweep_laws(ex.ENDLESS)
    curves = {
        law.name: {
            f"{size * 1e3:g} mm": res.sweep[(ex.ENDLESS, law.name, size)].km_curve()
            for size in law.sizes(sizes)
        }
        for law in endless_laws
    }
    paths.append(plots.survival_curves(out / "survival_curves.png", curves, per_metre))
    for ground, name in (
        (ex.ENDLESS, "survival_by_size.png"),
        (ex.PATCH, "survival_by_size_patch.png"),
    ):
        g = ex.GROUND[ground]
        rates = {
            law.name: [
                _interval(res.sweep[(ground, law.name, size)])
                if (ground, law.name, size) in res.sweep
                else plots.Interval(math.nan, math.nan, math.nan)
                for size in sizes
            ]
            for law in ex.size_sweep_laws(ground)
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
    densities = res.config.sweep_densities
    rates = {
        law.name: [_interval(res.density[(law.name, d)]) for d in densities]
        for law in ex.DENSITY_SWEEP_LAWS
    }
    paths.append(
        plots.survival_by_size(
            out / "survival_by_density.png",
            list(densities),
            rates,
            "",
            title="Survival against debris density, world plant, endless field of 5 mm pieces",
            xlabel="pieces per metre (5 mm)",
        )
    )

    columns = {}
    columns["literal, world, endless"] = [
        _interval(res.paper[(s.key, ex.LITERAL, "world", ex.ENDLESS)]) for s in res.settings
    ]
    for g in ex.GROUNDS:
        columns[f"named variant, {g.title}"] = [
            _interval(res.paper[(s.key, s.variant, "world", g.key)]) for s in res.settings
        ]
    columns["named variant, analytic"] = [
        _interval(res.paper[(s.key, s.variant, "analytic", ex.PATCH)]) for s in res.settings
    ]
    paths.append(plots.summary(out / "summary.png", [s.title for s in res.settings], columns))
    paths.append(debris_path_figure(res, out / "debris_path.png"))
    return paths


PATH_SETTING = "pf_22x5mm"
"""The setting whose figure-seed runs the path figure draws."""


def debris_path_figure(res: Results, path: Path) -> Path:
    """The cart's path over the field, the pf variant of ``PATH_SETTING`` on the
    patch and on the endless field, at the figure seed."""
    setting = next(s for s in res.settings if s.key == PATH_SETTING)
    panels = {}
    for ground in (ex.PATCH, ex.ENDLESS):
        e = res.episodes[(setting.key, setting.variant, ground)]
        p = np.asarray(e.cart_position)
        ok = np.isfinite(p)
        lo, hi = float(p[ok].min()) - 0.5, float(p[ok].max()) + 0.5
        xs = debris_layout(e.scenario, lo, hi)[:, 0]
        panels[f"{setting.variant}, {ex.GROUND[ground].title}"] = plots.Path_(
            np.asarray(e.time)[ok], p[ok], np.asarray(e.debris_contacts)[ok] > 0, xs
        )
    return plots.debris_path(
        path,
        f"{setting.title}: the cart's path over the debris (seed {res.config.figure_seed})",
        panels,
    )


GIF_NAME = "pf_variant_endless.gif"
"""The animation ``reproduce`` writes: the pf variant over the endless field."""


def animation(res: Results, path: Path) -> Path:
    """One GIF of the pf variant of ``PATH_SETTING`` over the endless field at
    the figure seed, a frame every ``Config.gif_every`` control steps, in real
    time."""
    setting = next(s for s in res.settings if s.key == PATH_SETTING)
    scenario = ex.setting_scenarios(setting, setting.variant, res.config, "world", ex.ENDLESS)[
        0
    ].replace(seed=res.config.figure_seed, pose_every=res.config.gif_every)
    return animate(run_episode(scenario), path, fps=1.0 / (res.config.gif_every * scenario.dt))


def reproduce(
    out: Path,
    config: ex.Config,
    threads: int | None = None,
    progress: bool = True,
    executor: object = None,
) -> tuple[Results, list[Path]]:
    """Runs everything (on ``executor`` if given) and writes the figures and
    report.md into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = run(config, threads=threads, progress=progress, executor=executor)
    paths = [*figures(res, out), animation(res, out / GIF_NAME)]
    report = out / "report.md"
    report.write_text(rp.render(res, [p.name for p in paths]), encoding="utf-8")
    return res, [*paths, report]
