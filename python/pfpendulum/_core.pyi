# Stubs of the compiled core, pfpendulum._core. Keep in step with rust/python/.
from collections.abc import Sequence
from typing import Literal, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str
RESAMPLING_SCHEMES: list[str]

Scheme: TypeAlias = Literal["multinomial", "residual", "stratified", "systematic"]

def resample(
    weights: ArrayLike,
    scheme: Scheme = "systematic",
    *,
    uniforms: ArrayLike | None = None,
    seed: int | None = None,
) -> NDArray[np.int64]: ...
def effective_sample_size(weights: ArrayLike) -> float: ...

class SharedLikelihoodFilter:
    def __init__(
        self,
        n_particles: int | None = None,
        ranges: Sequence[tuple[float, float]] | None = None,
        process_std: ArrayLike | None = None,
        observation_std: float | None = None,
        resampling: Scheme = "systematic",
        seed: int | None = None,
    ) -> None: ...
    def step(self, y: float) -> NDArray[np.float64]: ...
    def run(self, ys: ArrayLike) -> NDArray[np.float64]: ...
    @property
    def particles(self) -> NDArray[np.float64]: ...
    @property
    def weights(self) -> NDArray[np.float64]: ...
    @property
    def estimate(self) -> NDArray[np.float64]: ...
    @property
    def loglik(self) -> float: ...
    @property
    def n_particles(self) -> int: ...
    @property
    def n_sets(self) -> int: ...
    @property
    def steps(self) -> int: ...

class LinearGaussianModel:
    def __init__(
        self,
        F: ArrayLike,
        G: ArrayLike,
        H: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        m0: ArrayLike,
        P0: ArrayLike,
    ) -> None: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def observation_dim(self) -> int: ...
    @property
    def F(self) -> NDArray[np.float64]: ...
    @property
    def G(self) -> NDArray[np.float64]: ...
    @property
    def H(self) -> NDArray[np.float64]: ...
    @property
    def Q(self) -> NDArray[np.float64]: ...
    @property
    def R(self) -> NDArray[np.float64]: ...
    @property
    def m0(self) -> NDArray[np.float64]: ...
    @property
    def P0(self) -> NDArray[np.float64]: ...
    def simulate(
        self, steps: int, seed: int | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

class FilterResult:
    @property
    def mean(self) -> NDArray[np.float64]: ...
    @property
    def cov(self) -> NDArray[np.float64]: ...
    @property
    def loglik(self) -> float: ...
    @property
    def ess(self) -> NDArray[np.float64] | None: ...

class BootstrapFilter:
    def __init__(
        self,
        model: LinearGaussianModel,
        n_particles: int | None = None,
        resampling: Scheme = "systematic",
        ess_threshold: float = 1.0,
        seed: int | None = None,
    ) -> None: ...
    def run(self, ys: ArrayLike) -> FilterResult: ...
    @property
    def n_particles(self) -> int: ...

def kalman_filter(model: LinearGaussianModel, ys: ArrayLike) -> FilterResult: ...
