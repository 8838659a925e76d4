"""How big a run of the reproduction is: seeds, durations, and the sweeps' values."""

from __future__ import annotations

from dataclasses import dataclass

from .grounds import VERDICT_GROUNDS


@dataclass(frozen=True)
class Config:
    """How big a run is. ``default()`` fits 3 minutes on two cores, ``quick()`` 30 s."""

    seeds: int = 20
    """Seeds per paper setting and law on the grounds of ``VERDICT_GROUNDS`` (the
    endless field, whose verdicts the report gives, and the patch beside it),
    per cell of Fig. 5's study and of the filters in the loop at the low noise
    level, where its verdict stands."""
    side_seeds: int = 10
    """Seeds per cell of everything else: the paper settings on the PhysX and
    5 m grounds, the sweeps beyond the paper (size, density), the pf
    variant's ablation on both grounds, and the filters in the loop at the
    high noise level (experiments.VERDICT_NOISE). A surviving episode over
    debris costs about 0.5 s, and these cells are read beside the verdicts,
    not as them, so they take fewer seeds to fit the 3 minutes."""
    duration: float = 20.0
    particle_trials: int = 5
    """Fig. 5's trials: the paper's 5, the first seeds of ``particle_seeds``."""
    particle_seeds: int = 20
    """Seeds per cell of Fig. 5's study, on the patch and the endless field: the
    paper's 5 trials cannot order K = 50 and 100, so their means stand beside
    the 20 seeds' with bootstrap intervals."""
    particle_counts: tuple[int, ...] = (50, 100, 500)
    more_count: int = 44
    large_size: float = 0.015
    sweep_sizes: tuple[float, ...] = (0.0, 0.0025, 0.005, 0.0075, 0.010, 0.0125, 0.015, 0.020)
    sweep_count: int = 22
    sweep_densities: tuple[float, ...] = (0.0, 2.0, 5.0, 11.0, 22.0, 44.0)
    """Pieces a metre of the endless density sweep (5 mm pieces)."""
    loop_sizes: tuple[float, ...] = (0.0, 0.0025, 0.005, 0.010, 0.020)
    """m: the debris sizes of the filters in the loop (11 pieces a metre; ``seeds``
    seeds a cell): the size sweep's range, at the sizes where its verdicts turn."""
    estimator_study: tuple[tuple[float, tuple[int, ...]], ...] = (
        (0.0025, (100, 300, 1000)),
        (0.005, (100, 300, 1000, 3000, 10000)),
    )
    """The bootstrap estimator's K study: each debris size (m) with its Ks (1000,
    the default, is the loop's own cell). The sizes are where the LQR on the
    bootstrap filter first loses the pole. At 5 mm every episode falls within
    2 s, so K goes up to 10000 to ask whether particles are what it lacks; at
    2.5 mm most episodes run their 20 s, where a K = 3000 cell alone cost 9 s
    of CPU (10000 three times that), so K stops at 1000 there."""
    figure_seed: int = 0
    gif_every: int = 2
    """Control steps between the frames of ``reproduce``'s GIF (2: 25 frames a
    second, real time; quick: 5)."""

    @staticmethod
    def default(seeds: int = 20, side_seeds: int | None = None) -> Config:
        """The full run: 20 seeds a claim, 10 a sweep cell, 20 s episodes."""
        return Config(
            seeds=seeds,
            side_seeds=side_seeds or min(seeds, 10),
            particle_trials=min(seeds, 5),
            particle_seeds=seeds,
        )

    @staticmethod
    def quick(seeds: int = 3, side_seeds: int | None = None) -> Config:
        """The test run: every setting and figure, fewer seeds, 5 s episodes."""
        return Config(
            seeds=seeds,
            side_seeds=side_seeds or min(seeds, 2),
            duration=5.0,
            particle_trials=min(seeds, 2),
            particle_seeds=seeds,
            loop_sizes=(0.0, 0.005),
            estimator_study=((0.005, (100, 300, 1000, 3000, 10000)),),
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
        if not 1 <= self.particle_trials <= self.particle_seeds:
            raise ValueError(
                f"particle_trials must be between 1 and particle_seeds ({self.particle_seeds}),"
                f" got {self.particle_trials}"
            )
        if self.more_count < 1:
            raise ValueError(f"more_count must be at least 1, got {self.more_count}")
