"""``pfpendulum reproduce``: every experiment of the paper, its figures and report.md.

One pass builds every batch of Scenarios (experiments.py), runs them all in one
Rust call (``run_episodes``, GIL released) behind a progress bar, reduces the
episodes to Survival statistics, draws the figures (plots.py) and writes
report.md (report.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import Scenario, plots
from . import experiments as ex
from . import report as rp

PAPER_PLANTS = ("world", "analytic")
FIG5_INTERPRETATIONS = (ex.LITERAL, ex.PF_VARIANT)


@dataclass
class Results:
    """Everything the figures and the report are made of."""

    config: ex.Config
    settings: list[ex.Setting]
    paper: dict[tuple[str, str, str], ex.Survival]
    """(setting key, interpretation, plant) -> Survival."""
    particles: dict[tuple[str, int], ex.Survival]
    particle_curves: dict[tuple[str, int], object]
    sweep: dict[tuple[str, float], ex.Survival]
    ablation: dict[tuple[str, str], ex.Survival]
    episodes: dict[tuple[str, str], object]
    """(setting key, interpretation) -> the world episode at figure_seed."""
    seconds: float = 0.0


def batches(config: ex.Config) -> dict[tuple, list]:
    """Every batch of the run, keyed by (kind, ...)."""
    out: dict[tuple, list] = {}
    for setting in ex.paper_settings(config):
        for interp in (ex.LITERAL, setting.variant):
            for plant in PAPER_PLANTS:
                key = ("paper", setting.key, interp, plant)
                out[key] = ex.setting_scenarios(setting, interp, config, plant)
    for interp in FIG5_INTERPRETATIONS:
        for k, scenarios in ex.particle_scenarios(config, interp).items():
            out[("particles", interp, k)] = scenarios
    for key, scenarios in ex.sweep_scenarios(config).items():
        out[("sweep", *key)] = scenarios
    for key, scenarios in ex.ablation_scenarios(config).items():
        out[("ablation", *key)] = scenarios
    return out


def _keep(config: ex.Config):
    def keep(key, scenario) -> bool:
        if key[0] == "particles":
            return True
        return key[0] == "paper" and key[3] == "world" and scenario.seed == config.figure_seed

    return keep


def run(config: ex.Config, threads: int | None = None, progress: bool = True) -> Results:
    """Runs every batch and aggregates it."""
    start = time.perf_counter()
    todo = batches(config)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=ex.count(todo.values()), unit="episode", desc="reproduce")
    outcomes, kept = ex.run_batches(
        todo, threads=threads, progress=bar.update if bar else None, keep=_keep(config)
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
        ablation={k[1:]: ex.survival(v) for k, v in outcomes.items() if k[0] == "ablation"},
        episodes={(k[1], k[2]): v[0] for k, v in kept.items() if k[0] == "paper"},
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
            interp: res.episodes[(setting.key, interp)] for interp in (ex.LITERAL, setting.variant)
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
            title = f"Fig. {int(number)}: {setting.title}, world plant"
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
    curves = {
        law.name: {f"{size * 1e3:g} mm": res.sweep[(law.name, size)].km_curve() for size in sizes}
        for law in ex.SWEEP_LAWS
    }
    paths.append(plots.survival_curves(out / "survival_curves.png", curves, res.config.sweep_count))
    rates = {
        law.name: [_interval(res.sweep[(law.name, size)]) for size in sizes]
        for law in ex.SWEEP_LAWS
    }
    paths.append(
        plots.survival_by_size(
            out / "survival_by_size.png", [s * 1e3 for s in sizes], rates, res.config.sweep_count
        )
    )

    columns = {}
    for plant in PAPER_PLANTS:
        columns[f"literal, {plant}"] = [
            _interval(res.paper[(s.key, ex.LITERAL, plant)]) for s in res.settings
        ]
        columns[f"named variant, {plant}"] = [
            _interval(res.paper[(s.key, s.variant, plant)]) for s in res.settings
        ]
    paths.append(plots.summary(out / "summary.png", [s.title for s in res.settings], columns))
    return paths


def reproduce(
    out: Path, config: ex.Config, threads: int | None = None, progress: bool = True
) -> tuple[Results, list[Path]]:
    """Runs everything and writes the figures and report.md into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = run(config, threads=threads, progress=progress)
    paths = figures(res, out)
    report = out / "report.md"
    report.write_text(rp.render(res, [p.name for p in paths]), encoding="utf-8")
    return res, [*paths, report]
