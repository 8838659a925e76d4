"""pfpendulum: fast particle filters and the likelihood-sharing filter of
Saito & Kobayashi, "A Study on Using Multiple Sets of Particle Filters to Control
an Inverted Pendulum" (WCECS 2013).

The compiled core (``pfpendulum._core``, written in Rust) does every loop over
particles and time steps; this package re-exports it.

- ``resample(weights, scheme, *, uniforms, seed)`` and ``effective_sample_size``;
- ``SharedLikelihoodFilter``: section IV of the paper;
- ``LinearGaussianModel`` (eqs 1-2), ``BootstrapFilter`` (section III) and the
  exact ``kalman_filter``; ``BootstrapFilter`` also runs any model written in
  Python (the protocol ``StateSpaceModel``) and, through ``from_particles``, the
  models of the ``particles`` package;
- ``CompiledModel``: a model of three per-particle Python functions compiled
  by numba (extra ``[numba]``), which ``BootstrapFilter`` calls from Rust
  without the GIL, on several threads (``threads=``); ready-made ones
  (StochVol, a linear-Gaussian model, the cart-pole) are in
  ``pfpendulum.models``;
- ``CartPole``: the analytic cart-pole of eqs (3)-(4);
- ``Scenario``, ``run_episode``, ``run_episodes`` and ``Episode``: closed-loop
  episodes of the paper's controllers (and an LQR baseline) on the analytic
  plant or the rapier2d world with debris (section V; docs/interpretation.md);
- ``Simulator``, ``Estimator`` and ``Controller``: the step API (a scenario's
  plant, sensors and end, its state estimator, and its law, as objects);
  ``run_episode(scenario, controller=f)`` puts a Python controller in the
  loop, reading the true state or, with ``Scenario(estimator="kalman")``, the
  estimate and the measurements alone;
- ``sweep(scenarios, executor=...)``: many episodes in chunks, on this
  machine's cores, a Dask cluster or any ``concurrent.futures`` executor,
  returning the same episodes (or a summary DataFrame, ``SUMMARY_COLUMNS``)
  wherever they ran;
- ``animate(episode, path)``: an episode's frames as a GIF or an MP4;
  ``pfpendulum.envs``: gymnasium environments (optional extra ``[gym]``);
- ``f1`` (eq 5) and ``pole_offset`` (l sin phi): the core's definitions, for
  measures and figures.

The names above (``__all__``) are the API, and ``dir(pfpendulum)`` shows no
other public name: the modules behind them are private (``_models``,
``_sweep``, ...). Three modules are imported by their path: ``pfpendulum.envs``
(gymnasium environments), ``pfpendulum.models`` (compiled models) and
``pfpendulum.paper``, the reproduction of the paper, an application of the
library that no library module imports; the ``pfpendulum`` command is
``pfpendulum.cli``.
"""

from ._animate import animate
from ._compiled import CompiledModel
from ._core import (
    ANGLE_INPUTS,
    CART_CCDS,
    CONTROLLERS,
    DEBRIS_LAYOUTS,
    END_REASONS,
    ESTIMATORS,
    FORCE_SIGNS,
    INTEGRATORS,
    MAX_DEBRIS,
    PLANTS,
    POSITION_SIGNALS,
    RESAMPLING_SCHEMES,
    WORLD_PRESETS,
    BootstrapFilter,
    CartPole,
    Controller,
    Episode,
    Estimator,
    FilterResult,
    LinearGaussianModel,
    Scenario,
    SharedLikelihoodFilter,
    Simulator,
    __version__,
    debris_layout,
    effective_sample_size,
    episode_seed,
    f1,
    kalman_filter,
    pole_offset,
    resample,
    run_episode,
    run_episodes,
)
from ._models import StateSpaceModel, from_particles
from ._sweep import SUMMARY_COLUMNS, SweepError, sweep

__all__ = [
    "ANGLE_INPUTS",
    "CART_CCDS",
    "CONTROLLERS",
    "DEBRIS_LAYOUTS",
    "END_REASONS",
    "ESTIMATORS",
    "FORCE_SIGNS",
    "INTEGRATORS",
    "MAX_DEBRIS",
    "PLANTS",
    "POSITION_SIGNALS",
    "RESAMPLING_SCHEMES",
    "SUMMARY_COLUMNS",
    "WORLD_PRESETS",
    "BootstrapFilter",
    "CartPole",
    "CompiledModel",
    "Controller",
    "Episode",
    "Estimator",
    "FilterResult",
    "LinearGaussianModel",
    "Scenario",
    "SharedLikelihoodFilter",
    "Simulator",
    "StateSpaceModel",
    "SweepError",
    "__version__",
    "animate",
    "debris_layout",
    "effective_sample_size",
    "episode_seed",
    "f1",
    "from_particles",
    "kalman_filter",
    "pole_offset",
    "resample",
    "run_episode",
    "run_episodes",
    "sweep",
]
