# Stubs of the compiled core, pfpendulum._core. Keep in step with rust/python/.
from collections.abc import Sequence
from typing import Literal, TypeAlias, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str
RESAMPLING_SCHEMES: list[str]

Scheme: TypeAlias = Literal["multinomial", "residual", "stratified", "systematic"]

def resample(
    weights: ArrayLike,
    scheme: Scheme | None = None,
    *,
    uniforms: ArrayLike | None = None,
    seed: int | None = None,
) -> NDArray[np.int64]: ...
def effective_sample_size(weights: ArrayLike) -> float: ...

@final
class SharedLikelihoodFilter:
    def __new__(
        cls,
        n_particles: int | None = None,
        ranges: Sequence[tuple[float, float]] | ArrayLike | None = None,
        process_std: ArrayLike | None = None,
        observation_std: float | None = None,
        resampling: Scheme | None = None,
        seed: int | None = None,
    ) -> SharedLikelihoodFilter: ...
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
    @property
    def seed(self) -> int: ...
    def __reduce__(self) -> tuple[object, ...]: ...
    def __setstate__(self, state: dict[str, object]) -> None: ...

@final
class LinearGaussianModel:
    def __new__(
        cls,
        F: ArrayLike,
        G: ArrayLike,
        H: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        m0: ArrayLike,
        P0: ArrayLike,
    ) -> LinearGaussianModel: ...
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
    def __reduce__(self) -> tuple[object, ...]: ...

@final
class FilterResult:
    def __new__(
        cls,
        mean: ArrayLike,
        cov: ArrayLike,
        loglik: float,
        ess: ArrayLike | None = None,
    ) -> FilterResult: ...
    def __reduce__(self) -> tuple[object, ...]: ...
    @property
    def mean(self) -> NDArray[np.float64]: ...
    @property
    def cov(self) -> NDArray[np.float64]: ...
    @property
    def loglik(self) -> float: ...
    @property
    def ess(self) -> NDArray[np.float64] | None: ...

@final
class BootstrapFilter:
    def __new__(
        cls,
        model: LinearGaussianModel,
        n_particles: int | None = None,
        resampling: Scheme | None = None,
        ess_threshold: float | None = None,
        seed: int | None = None,
    ) -> BootstrapFilter: ...
    def run(self, ys: ArrayLike) -> FilterResult: ...
    @property
    def n_particles(self) -> int: ...
    @property
    def model(self) -> LinearGaussianModel: ...
    @property
    def seed(self) -> int: ...
    def __reduce__(self) -> tuple[object, ...]: ...

def kalman_filter(model: LinearGaussianModel, ys: ArrayLike) -> FilterResult: ...

# --- the cart-pole (rust/python/plant.rs, rust/python/episode.rs) ---

INTEGRATORS: list[str]
MAX_DEBRIS: int
PLANTS: list[str]
CONTROLLERS: list[str]
POSITION_SIGNALS: list[str]
ANGLE_INPUTS: list[str]
FORCE_SIGNS: list[str]
END_REASONS: list[str]

Integrator: TypeAlias = Literal["euler", "semi-implicit", "rk4"]
EndReason: TypeAlias = Literal["duration", "fallen", "off_track", "non_finite", "engine_panic"]

@final
class CartPole:
    # None takes the core's default: 0.5 m, 0.3 kg, 3.0 kg, 9.8 m/s², no damping.
    def __new__(
        cls,
        pole_half_length: float | None = None,
        pole_mass: float | None = None,
        cart_mass: float | None = None,
        gravity: float | None = None,
        hinge_damping: float | None = None,
        cart_damping: float | None = None,
    ) -> CartPole: ...
    def simulate(
        self,
        state0: ArrayLike,
        forces: ArrayLike,
        dt: float,
        integrator: Integrator | None = None,
    ) -> NDArray[np.float64]: ...
    def derivatives(self, state: ArrayLike, force: float) -> NDArray[np.float64]: ...
    def energy(self, state: ArrayLike) -> float: ...
    @property
    def pole_half_length(self) -> float: ...
    @property
    def pole_mass(self) -> float: ...
    @property
    def cart_mass(self) -> float: ...
    @property
    def gravity(self) -> float: ...
    @property
    def hinge_damping(self) -> float: ...
    @property
    def cart_damping(self) -> float: ...
    def __reduce__(self) -> tuple[object, ...]: ...

# Immutable; every field is a keyword argument with a default.
class Scenario:
    plant: Literal["analytic", "world"]
    controller: Literal["eom", "pf", "lqr", "none"]
    n_particles: int
    debris_count: int
    debris_size: float
    dt: float
    duration: float
    initial_angle: float
    initial_angular_velocity: float
    sensor_noise: float
    seed: int
    position_signal: Literal["cart", "pole_offset"]
    angle_input: Literal["signed", "abs"]
    force_sign: Literal["as_written", "flipped"]
    force_scale: float
    force_limit: float | None
    pf_gain: float
    pf_angle_range: tuple[float, float]
    pf_force_range: tuple[float, float]
    pf_process_std: tuple[float, float]
    pf_observation_std: float
    pf_resampling: Scheme
    lqr_q: tuple[float, float, float, float]
    lqr_r: float
    pole_half_length: float
    pole_mass: float
    cart_mass: float
    gravity: float
    hinge_damping: float
    cart_damping: float
    integrator: Integrator
    substeps: int
    solver_iterations: int
    cart_friction: float
    ground_friction: float
    debris_spread: tuple[float, float]
    debris_density: float
    debris_friction: float
    track_half_length: float
    pose_every: int
    def __init__(self, **fields: object) -> None: ...
    def replace(self, **changes: object) -> Scenario: ...
    @staticmethod
    def from_dict(fields: dict[str, object]) -> Scenario: ...
    def __hash__(self) -> int: ...
    @staticmethod
    def fields() -> list[str]: ...
    def to_dict(self) -> dict[str, object]: ...

class Episode:
    @property
    def time(self) -> NDArray[np.float64]: ...
    @property
    def cart_position(self) -> NDArray[np.float64]: ...
    @property
    def cart_velocity(self) -> NDArray[np.float64]: ...
    @property
    def angle(self) -> NDArray[np.float64]: ...
    @property
    def angular_velocity(self) -> NDArray[np.float64]: ...
    @property
    def observed_angle(self) -> NDArray[np.float64]: ...
    @property
    def force(self) -> NDArray[np.float64]: ...
    @property
    def angle_estimate(self) -> NDArray[np.float64]: ...
    @property
    def force_estimate(self) -> NDArray[np.float64]: ...
    @property
    def debris_contacts(self) -> NDArray[np.int64]: ...
    @property
    def fallen(self) -> bool: ...
    @property
    def fall_time(self) -> float | None: ...
    @property
    def end_reason(self) -> EndReason: ...
    @property
    def scenario(self) -> Scenario: ...
    @property
    def pose_time(self) -> NDArray[np.float64] | None: ...
    @property
    def poses(self) -> NDArray[np.float64] | None: ...
    @property
    def body_kinds(self) -> list[Literal["cart", "pole", "debris"]]: ...
    def __len__(self) -> int: ...

def run_episode(scenario: Scenario) -> Episode: ...
def run_episodes(scenarios: Sequence[Scenario], threads: int | None = None) -> list[Episode]: ...
