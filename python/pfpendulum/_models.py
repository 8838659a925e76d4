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

import threading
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


class _Run:
    """What one run of a ``ParticlesModel`` keeps between its calls: its
    generator, the previous states ``xp`` (with the step of the transition
    that moved them) for ``PY``, and whether it has seeded numpy's global
    generator."""

    def __init__(self, rng: np.random.Generator | None) -> None:
        self.rng = rng
        self.xp: tuple[int, NDArray[np.float64]] | None = None
        self.global_seeded = False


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
        # Whether PX0 draws arrays of shape (n,): a property of the model.
        self._univariate = False
        # What a run keeps between its calls, one run a thread: runs in other
        # threads over the same model each have their own.
        self._local = threading.local()

    def _run(self, rng: np.random.Generator | None) -> _Run:
        """The run in this thread whose generator is ``rng`` (None: the one
        that called last). Each method sets it back to its own run when it
        returns, so that a run begun inside one of ``ssm``'s methods (a nested
        run over this same model) leaves the outer run intact. A method
        called outside any run (by hand, to try the model) gets a run of its
        own."""
        run = getattr(self._local, "run", None)
        if run is None or (rng is not None and run.rng is not rng):
            return _Run(rng)
        return run

    def _view(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x[:, 0] if self._univariate else x

    def _draw(self, method: str, dist: Any, n: int, run: _Run) -> NDArray[np.float64]:
        if self.native_normal and _native_normal(dist):
            x = dist.loc + dist.scale * run.rng.standard_normal(n)
        else:
            if self.seed_global_rng and not run.global_seeded:
                # particles draws from numpy's global RandomState: seed it
                # from the filter's generator (once a run, before its first
                # such draw), so that a run depends on its seed alone.
                np.random.seed(int(run.rng.integers(2**32)))
                run.global_seeded = True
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

    def initial(self, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
        run = _Run(rng)
        try:
            x = self._draw("PX0().rvs", self.ssm.PX0(), n, run)
            self._univariate = x.ndim == 1
            return self._states(x, n)
        finally:
            self._local.run = run

    def transition(
        self, t: int, x: NDArray[np.float64], rng: np.random.Generator
    ) -> NDArray[np.float64]:
        run = self._run(rng)
        try:
            xp = self._view(x)
            run.xp = (t, xp)
            moved = self._draw("PX(t, xp).rvs", self.ssm.PX(t, xp), len(x), run)
            return self._states(moved, len(x))
        finally:
            self._local.run = run

    def log_likelihood(
        self, t: int, x: NDArray[np.float64], y: float | NDArray[np.float64]
    ) -> NDArray[np.float64]:
        run = self._run(None)
        try:
            return self._log_likelihood(run, t, x, y)
        finally:
            self._local.run = run

    def _log_likelihood(
        self, run: _Run, t: int, x: NDArray[np.float64], y: float | NDArray[np.float64]
    ) -> NDArray[np.float64]:
        xp = run.xp[1] if run.xp is not None and run.xp[0] == t else None
        dist = self.ssm.PY(t, xp, self._view(x))
        if self.native_normal and _native_normal(dist):
            # scipy.stats.norm.logpdf's formula, without its per-call overhead.
            z = (y - dist.loc) / dist.scale
            ll = np.asarray(-(z**2) / 2.0 - _LOG_SQRT_2PI - np.log(dist.scale))
        else:
            ll = np.asarray(dist.logpdf(y))
        # A PY that does not depend on x gives one value for every particle:
        # a 0-d value, or one of shape (1,) for a 1-value y (particles
        # broadcasts either over the particles).
        return np.broadcast_to(ll.reshape(()), (len(x),)) if ll.shape in ((), (1,)) else ll

    def __getstate__(self) -> dict[str, Any]:
        # A thread's run in progress is not part of the model.
        return {k: v for k, v in self.__dict__.items() if k != "_local"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._local = threading.local()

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
