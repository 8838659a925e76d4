"""How big a run of the reproduction is: seeds, durations, and the sweeps' values."""

from __future__ import annotations

from dataclasses import dataclass

from .grounds import VERDICT_GROUNDS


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
