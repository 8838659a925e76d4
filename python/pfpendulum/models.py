"""Ready-made compiled models (``CompiledModel``, numba), and the worked
examples of writing one:

- ``stochvol(mu, rho, sigma)``: the stochastic-volatility model of
  ``particles.state_space_models.StochVol``, X_t = mu + rho (X_{t-1} - mu) +
  sigma U_t, Y_t ~ N(0, exp(X_t)), X_0 ~ N(mu, sigma^2 / (1 - rho^2));
- ``stochvol_jumps(...)``: the same with a jump in the log-volatility at each
  step with probability ``jump_probability`` and size N(0, ``jump_std``^2):
  non-Gaussian noise built from the filter's normals and uniforms (two
  normals and one uniform a particle);
- ``linear_gaussian(model)``: a ``LinearGaussianModel`` (eqs 1-2) as a compiled
  model, whose exact log-likelihood ``kalman_filter`` gives;
- ``cartpole(forces, dt, ...)``: the nonlinear cart-pole of eqs (3)-(4),
  Euler steps of ``dt`` under a known force sequence (carried in the
  parameter vector, one force a step), with Gaussian process noise on the
  velocities, observed through noisy measurements of the cart's position and
  the pole's angle.

Each is built from module-level functions, so that a model (and a filter
over it) pickles. Importing this module needs nothing; building a model needs
numba (``pip install 'pfpendulum[numba]'``).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._compiled import CompiledModel
from ._core import CartPole, LinearGaussianModel

__all__ = ["cartpole", "linear_gaussian", "stochvol", "stochvol_jumps"]

_LOG_2PI = math.log(2.0 * math.pi)


# --- StochVol ----------------------------------------------------------------


def _sv_initial(params, z, u, out):
    mu, rho, sigma = params[0], params[1], params[2]
    out[0] = mu + sigma / math.sqrt(1.0 - rho * rho) * z[0]


def _sv_transition(t, x_prev, params, z, u, out):
    mu, rho, sigma = params[0], params[1], params[2]
    out[0] = mu + rho * (x_prev[0] - mu) + sigma * z[0]


def _sv_log_likelihood(t, x, y, params):
    return -0.5 * (_LOG_2PI + x[0] + y[0] * y[0] * math.exp(-x[0]))


def _check_stochvol(mu: float, rho: float, sigma: float) -> list[float]:
    values = {"mu": mu, "rho": rho, "sigma": sigma}
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise TypeError(f"{name}: must be a float, got {type(v).__name__}")
        if not math.isfinite(v):
            raise ValueError(f"{name}: must be finite, got {v}")
    if not -1.0 < rho < 1.0:
        raise ValueError(f"rho: must lie in (-1, 1) for a stationary start, got {rho}")
    if sigma <= 0.0:
        raise ValueError(f"sigma: must be positive, got {sigma}")
    return [float(mu), float(rho), float(sigma)]


def stochvol(mu: float = -1.02, rho: float = 0.9702, sigma: float = 0.178) -> CompiledModel:
    """particles' ``StochVol`` (its default parameters) as a compiled model."""
    return CompiledModel(
        _sv_initial,
        _sv_transition,
        _sv_log_likelihood,
        state_dim=1,
        params=_check_stochvol(mu, rho, sigma),
        normals=1,
        observation_dim=1,
    )


def _svj_transition(t, x_prev, params, z, u, out):
    mu, rho, sigma, p_jump, jump_std = params[0], params[1], params[2], params[3], params[4]
    jump = jump_std * z[1] if u[0] < p_jump else 0.0
    out[0] = mu + rho * (x_prev[0] - mu) + sigma * z[0] + jump


def stochvol_jumps(
    mu: float = -1.02,
    rho: float = 0.9702,
    sigma: float = 0.178,
    jump_probability: float = 0.05,
    jump_std: float = 1.0,
) -> CompiledModel:
    """StochVol with jumps: x_t = mu + rho (x_{t-1} - mu) + sigma z_0 + J,
    J = jump_std z_1 when u_0 < jump_probability, else 0 (a Bernoulli-Gaussian
    mixture, from two normals and one uniform a particle)."""
    params = _check_stochvol(mu, rho, sigma)
    for name, v in (("jump_probability", jump_probability), ("jump_std", jump_std)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise TypeError(f"{name}: must be a float, got {type(v).__name__}")
    if not 0.0 <= jump_probability <= 1.0:
        raise ValueError(f"jump_probability: must lie in [0, 1], got {jump_probability}")
    if not (math.isfinite(jump_std) and jump_std >= 0.0):
        raise ValueError(f"jump_std: must be finite and >= 0, got {jump_std}")
    return CompiledModel(
        _sv_initial,
        _svj_transition,
        _sv_log_likelihood,
        state_dim=1,
        params=[*params, float(jump_probability), float(jump_std)],
        normals=2,
        uniforms=1,
        initial_normals=1,
        initial_uniforms=0,
        observation_dim=1,
    )


# --- linear-Gaussian ------------------------------------------------------------
# params: n, m, q, then the offsets in params of row-major F (n x n), GS
# (n x q, G times a square root of Q), H (m x n), L^-1 (m x m, L the Cholesky
# factor of R), the constant -(m/2) ln 2 pi - (1/2) ln det R, m0 (n) and S0
# (n x n, S0 S0^T = P0), then those arrays.
_LG_HEADER = 10


def _lg_initial(params, z, u, out):
    n, m0, s0 = int(params[0]), int(params[8]), int(params[9])
    for i in range(n):
        v = params[m0 + i]
        for j in range(n):
            v += params[s0 + i * n + j] * z[j]
        out[i] = v


def _lg_transition(t, x_prev, params, z, u, out):
    n, q, f, gs = int(params[0]), int(params[2]), int(params[3]), int(params[4])
    for i in range(n):
        v = 0.0
        for j in range(n):
            v += params[f + i * n + j] * x_prev[j]
        for j in range(q):
            v += params[gs + i * q + j] * z[j]
        out[i] = v


def _lg_log_likelihood(t, x, y, params):
    n, m, h, li, c = int(params[0]), int(params[1]), int(params[5]), int(params[6]), int(params[7])
    total = 0.0
    for i in range(m):
        # e = L^-1 (y - H x), row i (L^-1 is lower-triangular).
        e = 0.0
        for k in range(i + 1):
            r = y[k]
            for j in range(n):
                r -= params[h + k * n + j] * x[j]
            e += params[li + i * m + k] * r
        total += e * e
    return params[c] - 0.5 * total


def _sqrt_psd(a: np.ndarray) -> np.ndarray:
    """S with S S^T = a, for a matrix the LinearGaussianModel has already
    checked to be symmetric positive semi-definite (to its tolerance): the
    eigenvalues within rounding below 0 count as 0, as the core's own factor
    does."""
    values, vectors = np.linalg.eigh(a)
    return vectors * np.sqrt(np.maximum(values, 0.0))


def linear_gaussian(model: LinearGaussianModel) -> CompiledModel:
    """``model`` (eqs 1-2) as a compiled model: x_0 = m0 + S0 z, x_t = F x_{t-1}
    + G S z (S S^T = Q), log p(y | x) the Gaussian N(H x, R) density."""
    if not isinstance(model, LinearGaussianModel):
        raise TypeError(f"model: must be a LinearGaussianModel, got {type(model).__name__}")
    F, G, H, Q, R = model.F, model.G, model.H, model.Q, model.R
    n, m, q = F.shape[0], H.shape[0], Q.shape[0]
    L = np.linalg.cholesky(R)
    constant = -0.5 * m * _LOG_2PI - float(np.log(np.diag(L)).sum())
    parts = [
        F.ravel(),
        (G @ _sqrt_psd(Q)).ravel(),
        H.ravel(),
        np.linalg.inv(L).ravel(),
        np.array([constant]),
        model.m0,
        _sqrt_psd(model.P0).ravel(),
    ]
    offsets = _LG_HEADER + np.cumsum([0] + [len(p) for p in parts[:-1]])
    params = np.concatenate([[n, m, q], offsets, *parts])
    return CompiledModel(
        _lg_initial,
        _lg_transition,
        _lg_log_likelihood,
        state_dim=n,
        params=params,
        normals=q,
        initial_normals=n,
        observation_dim=m,
    )


# --- the cart-pole of eqs (3)-(4) ---------------------------------------------
# params: cart mass, pole mass, pole half-length, gravity, dt, the process
# noise standard deviations of p_dot and phi_dot (a step), the measurement
# noise standard deviations of p and phi, the initial mean (4) and standard
# deviations (4), then one force a step.
_CP_FORCES = 17


def _cp_initial(params, z, u, out):
    for i in range(4):
        out[i] = params[9 + i] + params[13 + i] * z[i]


def _cp_transition(t, x_prev, params, z, u, out):
    mc, m, half, g, dt = params[0], params[1], params[2], params[3], params[4]
    force = params[_CP_FORCES + t - 1]
    p_dot, phi, phi_dot = x_prev[1], x_prev[2], x_prev[3]
    s, c = math.sin(phi), math.cos(phi)
    total = mc + m
    temp = (force + m * half * phi_dot * phi_dot * s) / total
    phi_acc = (g * s - c * temp) / (half * (4.0 / 3.0 - m * c * c / total))
    p_acc = temp - m * half * phi_acc * c / total
    out[0] = x_prev[0] + dt * p_dot
    out[1] = p_dot + dt * p_acc + params[5] * z[0]
    out[2] = phi + dt * phi_dot
    out[3] = phi_dot + dt * phi_acc + params[6] * z[1]


def _cp_log_likelihood(t, x, y, params):
    ep = (y[0] - x[0]) / params[7]
    ea = (y[1] - x[2]) / params[8]
    return -_LOG_2PI - math.log(params[7] * params[8]) - 0.5 * (ep * ep + ea * ea)


def cartpole(
    forces: ArrayLike,
    dt: float = 0.02,
    *,
    plant: CartPole | None = None,
    process_std: tuple[float, float] = (0.01, 0.01),
    measurement_std: tuple[float, float] = (0.001, 0.005),
    initial_mean: ArrayLike = (0.0, 0.0, 0.05, 0.0),
    initial_std: ArrayLike = (0.01, 0.01, 0.02, 0.02),
) -> CompiledModel:
    """The cart-pole of eqs (3)-(4) (``plant``'s masses, length and gravity;
    the default ``CartPole()``, without damping), stepped by Euler steps of
    ``dt`` under ``forces[t - 1]`` from step t - 1 to t, with process noise
    of standard deviations ``process_std`` on (p_dot, phi_dot) a step. It
    observes y_t = (p, phi) with noise ``measurement_std``: ``ys`` of shape
    (T, 2) needs T - 1 forces (more are ignored; with fewer, the transition
    of step len(forces) + 1 raises an IndexError naming it)."""
    plant = CartPole() if plant is None else plant
    if not isinstance(plant, CartPole):
        raise TypeError(f"plant: must be a CartPole, got {type(plant).__name__}")
    if plant.hinge_damping != 0.0 or plant.cart_damping != 0.0:
        raise ValueError("plant: this model has no damping; give a CartPole without it")
    try:
        f = np.asarray(forces, dtype=float)
    except (TypeError, ValueError) as e:
        raise TypeError(f"forces: must be a 1-D sequence of floats: {e}") from e
    if f.ndim != 1:
        raise ValueError(f"forces: must be 1-D, got shape {f.shape}")
    bad = np.flatnonzero(~np.isfinite(f))
    if bad.size:
        raise ValueError(f"forces[{bad[0]}]: must be finite, got {f[bad[0]]}")

    def pair(name: str, v: Any, size: int, positive: bool) -> np.ndarray:
        a = np.asarray(v, dtype=float)
        if a.shape != (size,):
            raise ValueError(f"{name}: must hold {size} values, got shape {a.shape}")
        if not np.all(np.isfinite(a)) or (positive and not np.all(a > 0.0)):
            raise ValueError(f"{name}: must be finite{' and positive' if positive else ''}")
        return a

    if isinstance(dt, bool) or not isinstance(dt, numbers.Real):
        raise TypeError(f"dt: must be a float, got {type(dt).__name__}")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt: must be positive and finite, got {dt!r}")
    params = np.concatenate(
        [
            [plant.cart_mass, plant.pole_mass, plant.pole_half_length, plant.gravity, dt],
            pair("process_std", process_std, 2, False),
            pair("measurement_std", measurement_std, 2, True),
            pair("initial_mean", initial_mean, 4, False),
            pair("initial_std", initial_std, 4, False),
            f,
        ]
    )
    assert len(params) == _CP_FORCES + len(f)
    return CompiledModel(
        _cp_initial,
        _cp_transition,
        _cp_log_likelihood,
        state_dim=4,
        params=params,
        normals=2,
        initial_normals=4,
        observation_dim=2,
    )
