"""A cell of the reproduction's results: which study, law, plant, ground and value.

Every batch of scenarios the reproduction runs, and the Survival it reduces
to, is keyed by a ``Cell``. A study sets the coordinates it varies and leaves
the others at None:

- ``PAPER``: a paper setting (``setting``) under a law, on a plant and a ground;
- ``PARTICLES``: Fig. 5's study, ``particles`` (K) under a law, on a ground (the
  patch, as in the paper, and the endless field);
- ``SWEEP``: the debris-size sweep, ``debris_size`` under a law on a ground (the
  PhysX rows are the pf variant on the endless grounds of those presets);
- ``DENSITY``: the density sweep, ``debris_per_metre`` under a law, endless field;
- ``ABLATION``: the pf variant of a pf ``setting`` ``without`` one of its fixes;
- ``LOOP``: the filters in the loop, a law at a ``debris_size`` and a sensor
  ``noise`` level on the endless field (None for the true-state LQR, which
  reads no sensor);
- ``ESTIMATOR_PARTICLES``: the bootstrap estimator's K (``particles``) under the
  LQR on it, at a ``debris_size`` and ``noise`` level, on the endless field.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from .._laws import Law
from .grounds import ENDLESS, PATCH


class Study(str, Enum):
    """The runs of the reproduction."""

    PAPER = "paper"
    PARTICLES = "particles"
    SWEEP = "sweep"
    DENSITY = "density"
    ABLATION = "ablation"
    LOOP = "loop"
    ESTIMATOR_PARTICLES = "estimator particles"


@dataclass(frozen=True)
class Cell:
    """One cell of results: a batch of scenarios, and the Survival of its episodes."""

    study: Study
    law: Law
    ground: str
    """A key of ``grounds.GROUND``."""
    plant: str = "world"
    setting: str | None = None
    """A paper setting's key (``PAPER``, ``ABLATION``)."""
    particles: int | None = None
    """K (``PARTICLES``, ``ESTIMATOR_PARTICLES``)."""
    debris_size: float | None = None
    """m (``SWEEP``, ``LOOP``, ``ESTIMATOR_PARTICLES``)."""
    debris_per_metre: float | None = None
    """Pieces a metre (``DENSITY``)."""
    without: str | None = None
    """The fix undone (``ABLATION``), a key of ``FIXES``."""
    noise: str | None = None
    """The sensor noise level (``LOOP``, ``ESTIMATOR_PARTICLES``), a key of
    ``experiments.NOISE_LEVELS``."""

    @staticmethod
    def paper(setting: str, law: Law, plant: str = "world", ground: str = ENDLESS) -> Cell:
        """A paper setting's cell. The analytic plant has no debris: its runs are
        the patch's (a ground it never sees)."""
        if plant == "analytic":
            ground = PATCH
        return Cell(Study.PAPER, law, ground, plant, setting=setting)

    @staticmethod
    def particle_count(law: Law, k: int, ground: str = PATCH) -> Cell:
        """Fig. 5's study at K = ``k`` over 22 x 5 mm on ``ground``: the paper's
        patch (Scenario's default debris) or the endless field of its density."""
        return Cell(Study.PARTICLES, law, ground, particles=k)

    @staticmethod
    def size(law: Law, ground: str, debris_size: float) -> Cell:
        """The size sweep's cell."""
        return Cell(Study.SWEEP, law, ground, debris_size=debris_size)

    @staticmethod
    def density(law: Law, per_metre: float) -> Cell:
        """The density sweep's cell, on the endless field."""
        return Cell(Study.DENSITY, law, ENDLESS, debris_per_metre=per_metre)

    @staticmethod
    def loop(law: Law, debris_size: float, noise: str | None) -> Cell:
        """The filters in the loop: ``law`` at ``debris_size`` and sensor ``noise``
        (None: a law that reads no sensor) on the endless field."""
        return Cell(Study.LOOP, law, ENDLESS, debris_size=debris_size, noise=noise)

    @staticmethod
    def estimator_particles(law: Law, k: int, debris_size: float, noise: str) -> Cell:
        """The estimator's K study: ``law`` (an LQR on the bootstrap filter) at K = ``k``."""
        return Cell(
            Study.ESTIMATOR_PARTICLES,
            law,
            ENDLESS,
            particles=k,
            debris_size=debris_size,
            noise=noise,
        )

    @staticmethod
    def ablation(setting: str, law: Law, without: str, ground: str) -> Cell:
        """The ``law`` (the pf variant) of a pf setting, without one of its fixes."""
        return Cell(Study.ABLATION, law, ground, setting=setting, without=without)
