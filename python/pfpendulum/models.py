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


_LOG_SQRT_2PI = 0.5 * float(np.log(2 * np.pi))


def _native_normal(dist: Any) -> bool:
    """Whether ``dist`` is exactly particles' ``Normal`` (not a subclass, which
    may draw or weigh otherwise)."""
    cls = type(dist)
    return cls.__name__ == "Normal" and cls.__module__ == "particles.distributions"


class ParticlesModel:
    """A ``particles`` state-space model seen through the protocol: what
    ``from_particles`` returns (see there for the options).

    Its states are (n, d) arrays; a univariate ``particles`` model (whose
    distributions draw arrays of shape (n,)) is seen with d = 1, and handed
    1-D arrays, as ``particles`` itself would. ``PY(t, xp, x)`` receives the
    particles' previous states ``xp`` (None at t = 0), row for row, as in
    ``particles``.
    """

    def __init__(self, ssm: Any, seed_global_rng: bool = True, native_normal: bool = True) -> None:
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
        for name, value in (("seed_global_rng", seed_global_rng), ("native_normal", native_normal)):
            if not isinstance(value, bool):
                raise TypeError(f"{name}: must be a bool, got {type(value).__name__}")
        self.ssm = ssm
        self.seed_global_rng = seed_global_rng
        self.native_normal = native_normal
        self._univariate = False
        self._global_seeded = False
        self._xp: tuple[int, NDArray[np.float64]] | None = None

    def _draw(
        self, method: str, dist: Any, n: int, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        if self.native_normal and _native_normal(dist):
            x = dist.loc + dist.scale * rng.standard_normal(n)
        else:
            if self.seed_global_rng and not self._global_seeded:
                # particles draws from numpy's global RandomState: seed it
                # from the filter's generator (once a run, before its first
                # such draw), so that a run depends on its seed alone.
                np.random.seed(int(rng.integers(2**32)))
                self._global_seeded = True
            x = dist.rvs(size=n)
        a = np.asarray(x)
        if a.dtype.names is not None:
            raise TypeError(
                f"ssm.{method}: draws a structured array (dtype {a.dtype}); BootstrapFilter "
                "needs plain float states"
            )
        return a

    def _states(self, x: NDArray[np.float64], n: int) -> NDArray[np.float64]:
        # The filter checks (n, d) and names the method.
        return x.reshape(n, 1) if x.ndim == 1 and len(x) == n else x

    def _view(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x[:, 0] if self._univariate else x

    def initial(self, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
        self._global_seeded = False
        self._xp = None
        x = self._draw("PX0().rvs", self.ssm.PX0(), n, rng)
        self._univariate = x.ndim == 1
        return self._states(x, n)

    def transition(
        self, t: int, x: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        xp = self._view(x)
        self._xp = (t, xp)
        return self._states(self._draw("PX(t, xp).rvs", self.ssm.PX(t, xp), len(x), rng), len(x))

    def log_likelihood(
        self, t: int, x: NDArray[np.float64], y: float | NDArray[np.float64]
    ) -> NDArray[np.float64]:
        xp = self._xp[1] if self._xp is not None and self._xp[0] == t else None
        dist = self.ssm.PY(t, xp, self._view(x))
        if self.native_normal and _native_normal(dist):
            # scipy.stats.norm.logpdf's formula, without its per-call overhead.
            z = (y - dist.loc) / dist.scale
            ll = np.asarray(-(z**2) / 2.0 - _LOG_SQRT_2PI - np.log(dist.scale))
        else:
            ll = np.asarray(dist.logpdf(y))
        # A PY that does not depend on x gives one value for every particle.
        return np.broadcast_to(ll, (len(x),)) if ll.ndim == 0 else ll

    def __repr__(self) -> str:
        return (
            f"from_particles({self.ssm!r}, seed_global_rng={self.seed_global_rng}, "
            f"native_normal={self.native_normal})"
        )


def from_particles(
    ssm: Any, *, seed_global_rng: bool = True, native_normal: bool = True
) -> ParticlesModel:
    """``ssm``, a ``particles.state_space_models.StateSpaceModel``, as a model for
    ``BootstrapFilter``: x_0 ~ ``ssm.PX0()``, x_t ~ ``ssm.PX(t, x_{t-1})``,
    y_t ~ ``ssm.PY(t, x_{t-1}, x_t)``, drawn with ``.rvs(size=n)`` and weighed
    with ``.logpdf(y)``, so that a model written for ``particles`` runs as it is.
    Each is called once a step with the whole particle array, as ``particles``'
    own bootstrap filter calls them.

    ``native_normal`` (default True): a distribution that is exactly
    ``particles.distributions.Normal`` is drawn as ``loc + scale *
    rng.standard_normal(n)`` from the filter's ``rng`` and weighed with
    ``scipy.stats.norm.logpdf``'s formula in numpy: the same law and the same
    density, without scipy.stats' overhead of some 100 µs a call and
    ``np.random``'s slow broadcasting path (benches/README.md). False calls
    particles' own ``rvs`` and ``logpdf`` for every distribution.

    The RNG caveat: ``particles``' distributions draw from numpy's *global*
    generator (``np.random``), not from the filter's ``rng``. With
    ``seed_global_rng`` True (the default), a run seeds that global generator
    (``np.random.seed``) from the filter's own ``rng`` before its first such
    draw, so that a run is a pure function of the filter's seed, like every
    other model; this changes ``np.random``'s state, as any draw by
    ``particles`` would. With False, ``np.random`` is left alone and those
    draws depend on its state: seed it yourself before each run for a
    reproducible result. (Native normals never touch ``np.random``.)
    """
    return ParticlesModel(ssm, seed_global_rng=seed_global_rng, native_normal=native_normal)
