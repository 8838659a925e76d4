"""The estimators' default process noise, from the undisturbed plant (issue 22).

    python docs/estimator_noise.py           # the model error and the selection (about 1 min)

A Kalman filter's process noise stands for what its linear model gets wrong
over one control period. This script measures that on the undisturbed world
(no debris) under the full-state LQR from the scenario's start (0.1 rad): the
one-step error ``x_{k+1} - (A_d x_k + B_d u_k)`` of the model the Kalman
filter predicts with (``Estimator.linear_model``), over the 20 s episode, as
a root mean square per state rounded up to one significant digit: ``q0``.

A bootstrap filter cannot run on so little noise: its resampled particles
stay copies of a few, and their velocity errors never shrink (at q0 and 10
q0 the LQR on it keeps the pole up in at most 1 of 20 undisturbed episodes
at K = 1000).
The default ``Scenario.estimator_process_std`` is one noise for both
filters, so that the comparison over debris is fair: the smallest ``10^k
q0`` at which the LQR on each filter keeps the pole up in 20 of 20
undisturbed world episodes at both sensor noise levels of the study. It is
chosen without debris, so that no estimator is tuned on the results it is
compared by; a debris hit is what the model does not know.
"""

from __future__ import annotations

import math

import numpy as np

import pfpendulum as pf
from pfpendulum.paper.experiments import NOISE_LEVELS


def one_step_error(scenario: pf.Scenario) -> np.ndarray:
    """The RMS per state of the linear model's one-step error along an
    episode of ``scenario`` (under its own law, reading the true state)."""
    probe = pf.Scenario(
        **{
            **scenario.to_dict(),
            "estimator": "kalman",
            "estimator_position_std": 1.0,
            "estimator_angle_std": 1.0,
        }
    )
    a, b = pf.Estimator(probe).linear_model
    e = pf.run_episode(scenario)
    x = np.c_[e.cart_position, e.cart_velocity, e.angle, e.angular_velocity]
    r = x[1:] - (x[:-1] @ a.T + np.outer(e.force[:-1], b))
    return np.sqrt(np.mean(r**2, axis=0))


def round_up(v: float) -> float:
    """``v`` rounded up to one significant digit."""
    if v <= 0:
        return 0.0
    scale = 10.0 ** math.floor(math.log10(v))
    return float(f"{math.ceil(v / scale - 1e-9) * scale:.1g}")


# The sensor noise levels (NOISE_LEVELS, rad and m) are the reproduction's:
# pfpendulum.paper.experiments justifies them.
#: The multiple of q0 the selection below chose (``python docs/estimator_noise.py``).
MULTIPLE = 1000


def model_error() -> tuple[float, float, float, float]:
    """q0: the undisturbed world's one-step model error, rounded up."""
    rms = one_step_error(pf.Scenario(plant="world", controller="lqr", debris_count=0))
    a, b, c, d = (round_up(float(v)) for v in rms)
    return a, b, c, d


def scaled(q: tuple[float, ...], factor: float) -> tuple[float, float, float, float]:
    a, b, c, d = (float(f"{v * factor:.1g}") for v in q)
    return a, b, c, d


def holds(q: tuple[float, ...], estimator: str, noise: dict, seeds: range) -> int:
    """How many undisturbed world episodes of ``seeds`` the LQR on
    ``estimator`` (process noise ``q``) keeps the pole up for 20 s."""
    eps = pf.run_episodes(
        [
            pf.Scenario(
                plant="world",
                debris_count=0,
                controller="lqr",
                estimator=estimator,
                estimator_process_std=q,
                seed=s,
                **noise,
            )
            for s in seeds
        ]
    )
    return sum(e.end_reason == "duration" for e in eps)


def default_process_std() -> tuple[float, float, float, float]:
    return scaled(model_error(), MULTIPLE)


def select(seeds: range = range(20)) -> int:
    """The smallest 10^k (k = 0..4) at which both filters hold every seed at
    both noise levels; prints the table it decides by."""
    q0 = model_error()
    for k in range(5):
        q = scaled(q0, 10**k)
        counts = {
            (level, est): holds(q, est, noise, seeds)
            for level, noise in NOISE_LEVELS.items()
            for est in ("kalman", "bootstrap")
        }
        cells = ", ".join(f"{e} at {lv} {n}/{len(seeds)}" for (lv, e), n in counts.items())
        print(f"  10^{k} q0 = {q}: {cells}")
        if all(n == len(seeds) for n in counts.values()):
            return 10**k
    raise RuntimeError("no multiple up to 10^4 q0 holds every seed")


def main() -> None:
    undisturbed = pf.Scenario(plant="world", controller="lqr", debris_count=0)
    rms = one_step_error(undisturbed)
    print("one-step error of the linear model, world without debris, LQR, 20 s (RMS):")
    for name, unit, v in zip(
        ["p", "p_dot", "phi", "phi_dot"], ["m", "m/s", "rad", "rad/s"], rms, strict=True
    ):
        print(f"  {name:8s} {v:.3e} {unit}")
    analytic = one_step_error(pf.Scenario(plant="analytic", controller="lqr"))
    print("the same on the analytic plant:", ", ".join(f"{v:.3e}" for v in analytic))
    print(f"q0 = {model_error()}")
    print("the LQR on each filter, 20 undisturbed world episodes:")
    multiple = select()
    print(f"chosen: {multiple} q0 = {scaled(model_error(), multiple)} (MULTIPLE = {MULTIPLE})")
    print(f"Scenario().estimator_process_std = {pf.Scenario().estimator_process_std}")


if __name__ == "__main__":
    main()
