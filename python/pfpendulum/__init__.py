"""pfpendulum: fast particle filters and the likelihood-sharing filter of
Saito & Kobayashi, "A Study on Using Multiple Sets of Particle Filters to Control
an Inverted Pendulum" (WCECS 2013).

The compiled core (``pfpendulum._core``, written in Rust) does every loop over
particles and time steps; this package re-exports it.

- ``resample(weights, scheme, *, uniforms, seed)`` and ``effective_sample_size``;
- ``SharedLikelihoodFilter``: section IV of the paper;
- ``LinearGaussianModel`` (eqs 1-2), ``BootstrapFilter`` (section III) and the
  exact ``kalman_filter``.
"""

from ._core import (
    RESAMPLING_SCHEMES,
    BootstrapFilter,
    FilterResult,
    LinearGaussianModel,
    SharedLikelihoodFilter,
    __version__,
    effective_sample_size,
    kalman_filter,
    resample,
)

__all__ = [
    "RESAMPLING_SCHEMES",
    "BootstrapFilter",
    "FilterResult",
    "LinearGaussianModel",
    "SharedLikelihoodFilter",
    "__version__",
    "effective_sample_size",
    "kalman_filter",
    "resample",
]
