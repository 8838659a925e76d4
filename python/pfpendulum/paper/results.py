"""What a run of the reproduction gives: every cell's Survival, and the episodes
the figures draw. The runner (runner.py) makes it; the claims, the report and the
figures read it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core import Episode
from .._stats import Survival
from .cells import Cell
from .config import Config
from .experiments import Setting


@dataclass
class Results:
    """Everything the figures and the report are made of."""

    config: Config
    settings: list[Setting]
    survival: dict[Cell, Survival]
    """Every cell of the run (experiments' batches) -> the Survival of its episodes."""
    curves: dict[Cell, np.ndarray]
    """Fig. 5's cells (``Study.PARTICLES``) -> the mean |phi_hat - phi| at each
    step over the paper's trials (``Config.particle_trials``)."""
    errors: dict[Cell, np.ndarray]
    """The particle-count studies' cells (``PARTICLES``, ``ESTIMATOR_PARTICLES``)
    -> each seed's estimation error (``runner.seed_errors``), in seed order."""
    episodes: dict[Cell, Episode]
    """The paper's world cells on ``runner.FIGURE_GROUNDS`` -> the episode at the
    figure seed (``Config.figure_seed``)."""
    seconds: float = 0.0

    def setting(self, key: str) -> Setting:
        """The paper setting called ``key``."""
        for s in self.settings:
            if s.key == key:
                return s
        raise ValueError(f"setting: no paper setting {key!r}")
