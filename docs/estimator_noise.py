"""The estimators' default process noise, from the undisturbed plant (issue 22).

    python docs/estimator_noise.py

A Kalman filter's process noise stands for what its linear model gets wrong
over one control period. This script measures that on the undisturbed world
(no debris) under the full-state LQR from the scenario's start (0.1 rad): the
one-step error ``x_{k+1} - (A_d x_k + B_d u_k)`` of the model the Kalman
filter predicts with (``Estimator.linear_model``), over the 20 s episode. The
default ``Scenario.estimator_process_std`` is its root mean square per state,
rounded up to one significant digit. It is chosen without debris, so that no
estimator is tuned on the results it is compared by; a debris hit is what the
model does not know.
"""

from __future__ import annotations

import math

import numpy as np

import pfpendulum as pf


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


def default_process_std() -> tuple[float, float, float, float]:
    rms = one_step_error(pf.Scenario(plant="world", controller="lqr", debris_count=0))
    a, b, c, d = (round_up(float(v)) for v in rms)
    return a, b, c, d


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
    print(f"estimator_process_std = {default_process_std()}")
    print(f"Scenario().estimator_process_std = {pf.Scenario().estimator_process_std}")


if __name__ == "__main__":
    main()
