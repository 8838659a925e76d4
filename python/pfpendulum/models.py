"""State-space models written in Python, for ``BootstrapFilter``.

A model is any object with three methods (the protocol ``StateSpaceModel``);
each is called with the whole particle array, once a step at most, never once
a particle, and the filter's weights, ESS, resampling, moments and
log-likelihood run in Rust:

- ``initial(rng, n)``: x_0 for ``n`` particles, shape (n, d);
- ``transition(t, x, rng)``: x_t given x_{t-1} = ``x`` (shape (n, d)), shape (n, d);
- ``log_likelihood(t, x, y)``: log p(y_t | x_t) for each row of ``x``, shape (n,);
  -inf marks an impossible particle (weight 0), but not every particle at once.

``rng`` is a ``numpy.random.Generator``: ``default_rng(seed)`` of the filter's
seed, made afresh for each ``run``, so that a model that draws only from it
makes ``run`` a pure function of the seed. ``y`` is ``ys[t]``: a float when
``ys`` is 1-D, else a 1-D array; a row of ``ys`` holding a NaN is missing, and
``log_likelihood`` is not called for it (predict only). The filter checks each
return value (shape, a real dtype, finite values) and names the method in its
errors; an exception raised in a method reaches the caller as it was raised.

``from_particles(ssm)`` runs a model of N. Chopin's ``particles`` package
(``particles.state_space_models.StateSpaceModel``) unchanged, through its
``PX0``, ``PX`` and ``PY`` distributions (the bootstrap filter of Gordon,
Salmond & Smith 1993, as ``particles.state_space_models.Bootstrap``).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ParticlesModel", "StateSpaceModel", "from_particles"]


@runtime_checkable
class StateSpaceModel(Protocol):
    """What ``BootstrapFilter`` needs of a model written in Python (see the module)."""

    def initial(self, rng: np.random.Generator, n: int) -> ArrayLike:
        """x_0 for ``n`` particles, shape (n, d)."""
        ...

    def transition(self, t: int, x: NDArray[np.float64], rng: np.random.Generator) -> ArrayLike:
        """x_t for each row x_{t-1} of ``x``, shape (n, d)."""
        ...

    def log_likelihood(
        self, t: int, x: NDArray[np.float64], y: float | NDArray[np.float64]
    ) -> ArrayLike:
        """log p(y_t | x_t) for each row of ``x``, shape (n,)."""
        ...


class ParticlesModel:
    """A ``particles`` state-space model seen through the protocol: what
    ``from_particles`` returns.

    Its states are (n, d) arrays; a univariate ``particles`` model (whose
    distributions draw arrays of shape (n,)) is seen with d = 1, and handed
    1-D arrays, as ``particles`` itself would. ``PY(t, xp, x)`` receives the
    particles' previous states ``xp`` (None at t = 0), row for row, as in
    ``particles``.
    """

    def __init__(self, ssm: Any, seed_global_rng: bool = True) -> None:
        if isinstance(ssm, type):
            raise TypeError(
                f"ssm: must be a particles state-space model, got the class {ssm.__name__}: "
                f"make one first, {ssm.__name__}(...)"
            )
        missing = [m for m in ("PX0", "PX", "PY") if not callable(getattr(ssm, m, None))]
        if missing:
            raise TypeError(
                "ssm: must be a particles.state_space_models.StateSpaceModel (with PX0, PX "
                f"and PY), got {type(ssm).__name__}, which lacks {', '.join(missing)}"
            )
        if not isinstance(seed_global_rng, bool):
            raise TypeError(
                f"seed_global_rng: must be a bool, got {type(seed_global_rng).__name__}"
            )
        self.ssm = ssm
        self.seed_global_rng = seed_global_rng
        self._univariate = False
        self._xp: tuple[int, NDArray[np.float64]] | None = None

    def _states(self, method: str, x: Any, n: int) -> NDArray[np.float64]:
        a = np.asarray(x)
        if a.dtype.names is not None:
            raise TypeError(
                f"ssm.{method}: draws a structured array (dtype {a.dtype}); BootstrapFilter "
                "needs plain float states"
            )
        if a.ndim == 1 and len(a) == n:
            return a.reshape(n, 1)
        return a  # the filter checks (n, d) and names the method

    def _view(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x[:, 0] if self._univariate else x

    def initial(self, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
        if self.seed_global_rng:
            # particles draws from numpy's global RandomState: seed it from
            # the filter's generator, so that a run depends on its seed alone.
            np.random.seed(int(rng.integers(2**32)))
        x = np.asarray(self.ssm.PX0().rvs(size=n))
        self._univariate = x.ndim == 1
        self._xp = None
        return self._states("PX0().rvs", x, n)

    def transition(
        self, t: int, x: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        xp = self._view(x)
        self._xp = (t, xp)
        return self._states("PX(t, xp).rvs", self.ssm.PX(t, xp).rvs(size=len(x)), len(x))

    def log_likelihood(
        self, t: int, x: NDArray[np.float64], y: float | NDArray[np.float64]
    ) -> NDArray[np.float64]:
        xp = self._xp[1] if self._xp is not None and self._xp[0] == t else None
        ll = np.asarray(self.ssm.PY(t, xp, self._view(x)).logpdf(y))
        # A PY that does not depend on x gives one value for every particle.
        return np.broadcast_to(ll, (len(x),)) if ll.ndim == 0 else ll

    def __repr__(self) -> str:
        return f"from_particles({self.ssm!r}, seed_global_rng={self.seed_global_rng})"


def from_particles(ssm: Any, *, seed_global_rng: bool = True) -> ParticlesModel:
    """``ssm``, a ``particles.state_space_models.StateSpaceModel``, as a model for
    ``BootstrapFilter``: x_0 ~ ``ssm.PX0()``, x_t ~ ``ssm.PX(t, x_{t-1})``,
    y_t ~ ``ssm.PY(t, x_{t-1}, x_t)``, drawn with ``.rvs(size=n)`` and weighed
    with ``.logpdf(y)``, so that a model written for ``particles`` runs as it is.

    The RNG caveat: ``particles``' distributions draw from numpy's *global*
    generator (``np.random``), not from the filter's ``rng``. With
    ``seed_global_rng`` True (the default), each run first seeds that global
    generator (``np.random.seed``) from the filter's own ``rng``, so that a run
    is a pure function of the filter's seed, like every other model; this
    changes ``np.random``'s state, as any draw by ``particles`` would. With
    False, ``np.random`` is left alone and the run depends on its state: seed it
    yourself (``np.random.seed``) before each run for a reproducible result.

    The ``particles`` model is called once a step with the whole particle
    array, as ``particles``' own bootstrap filter calls it. Its speed is that of
    its distributions: ``particles.distributions.Normal.logpdf`` is
    ``scipy.stats.norm.logpdf``, some 10-20 µs a call at K = 1000
    (benches/README.md).
    """
    return ParticlesModel(ssm, seed_global_rng=seed_global_rng)
