"""A cell of the reproduction's results: which study, law, plant, ground and value.

Every batch of scenarios the reproduction runs, and the Survival it reduces
to, is keyed by a ``Cell``. A study sets the coordinates it varies and leaves
the others at None:

- ``PAPER``: a paper setting (``setting``) under a law, on a plant and a ground;
- ``PARTICLES``: Fig. 5's study, ``particles`` (K) under a law, on the patch;
- ``SWEEP``: the debris-size sweep, ``debris_size`` under a law on a ground (the
  PhysX rows are the pf variant on the endless grounds of those presets);
- ``DENSITY``: the density sweep, ``debris_per_metre`` under a law, endless field;
- ``ABLATION``: the pf variant of a pf ``setting`` ``without`` one of its fixes.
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
    """K (``PARTICLES``)."""
    debris_size: float | None = None
    """m (``SWEEP``)."""
    debris_per_metre: float | None = None
    """Pieces a metre (``DENSITY``)."""
    without: str | None = None
    """The fix undone (``ABLATION``), a key of ``FIXES``."""

    @staticmethod
    def paper(setting: str, law: Law, plant: str = "world", ground: str = ENDLESS) -> Cell:
        """A paper setting's cell. The analytic plant has no debris: its runs are
        the patch's (a ground it never sees)."""
        if plant == "analytic":
            ground = PATCH
        return Cell(Study.PAPER, law, ground, plant, setting=setting)

    @staticmethod
    def particle_count(law: Law, k: int) -> Cell:
        """Fig. 5's study at K = ``k``: over Scenario's default debris (the patch)."""
        return Cell(Study.PARTICLES, law, PATCH, particles=k)

    @staticmethod
    def size(law: Law, ground: str, debris_size: float) -> Cell:
        """The size sweep's cell."""
        return Cell(Study.SWEEP, law, ground, debris_size=debris_size)

    @staticmethod
    def density(law: Law, per_metre: float) -> Cell:
        """The density sweep's cell, on the endless field."""
        return Cell(Study.DENSITY, law, ENDLESS, debris_per_metre=per_metre)

    @staticmethod
    def ablation(setting: str, law: Law, without: str, ground: str) -> Cell:
        """The ``law`` (the pf variant) of a pf setting, without one of its fixes."""
        return Cell(Study.ABLATION, law, ground, setting=setting, without=without)
