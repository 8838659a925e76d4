# Stubs of the compiled core, pfpendulum._core. Keep in step with rust/python/.
from collections.abc import Sequence
from typing import Any, Literal, TypeAlias, overload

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

class SharedLikelihoodFilter:
    def __init__(
        self,
        n_particles: int | None = None,
        ranges: Sequence[tuple[float, float]] | ArrayLike | None = None,
        process_std: ArrayLike | None = None,
        observation_std: float | None = None,
        resampling: Scheme | None = None,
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
        resampling: Scheme | None = None,
        ess_threshold: float | None = None,
        seed: int | None = None,
    ) -> None: ...
    def run(self, ys: ArrayLike) -> FilterResult: ...
    @property
    def n_particles(self) -> int: ...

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

class CartPole:
    def __init__(
        self,
        pole_half_length: float = 0.5,
        pole_mass: float = 0.3,
        cart_mass: float = 3.0,
        gravity: float = 9.8,
        hinge_damping: float = 0.0,
        cart_damping: float = 0.0,
    ) -> None: ...
    def simulate(
        self,
        state0: ArrayLike,
        forces: ArrayLike,
        dt: float,
        integrator: Integrator = "euler",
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

# --- the laws' quantities (rust/python/control.rs) ---

@overload
def f1(phi: float) -> float: ...
@overload
def f1(phi: NDArray[Any] | Sequence[Any]) -> NDArray[np.float64]: ...
@overload
def pole_offset(phi: float, pole_half_length: float) -> float: ...
@overload
def pole_offset(
    phi: NDArray[Any] | Sequence[Any], pole_half_length: float
) -> NDArray[np.float64]: ...
