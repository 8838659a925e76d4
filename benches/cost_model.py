"""Checks the cost model (rust/episode/cost.rs) against measured run times.

The cost model refuses a Scenario whose estimated run time exceeds an hour, so
its rates must be upper bounds of what an episode really costs. For each case
this script times run_episode (median of 3, release build, one thread) and
prints the measured time per control step against the model's estimate per
control step. A ratio above 1 means the model underestimates that case.

    python benches/cost_model.py
"""

from __future__ import annotations

import statistics
import time

import pfpendulum as pf

HOLD = {"force_sign": "flipped", "hinge_damping": 0.2, "track_half_length": 1e6}
CASES = {
    "analytic, lqr, 4 substeps": {"plant": "analytic", "controller": "lqr"},
    "analytic, lqr, 200 substeps": {"plant": "analytic", "controller": "lqr", "substeps": 200},
    "analytic, pf K=500": dict(plant="analytic", **HOLD),
    "analytic, pf K=100000": dict(plant="analytic", n_particles=100_000, duration=2.0, **HOLD),
    "world, lqr, no debris": {"controller": "lqr", "debris_count": 0},
    "world, pf, 22 debris": dict(**HOLD),
    "world, lqr, 200 debris, 50 iterations": {
        "controller": "lqr",
        "debris_count": 200,
        "debris_spread": (-5.0, 5.0),
        "solver_iterations": 50,
        "duration": 2.0,
    },
    "world, pf, endless, physx2 (8 substeps)": dict(
        debris_layout="endless", world_preset="physx2", duration=5.0, **HOLD
    ),
    "world, lqr, endless, full CCD": {
        "controller": "lqr",
        "debris_layout": "endless",
        "debris_size": 0.01,
        "cart_ccd": "full",
        "duration": 5.0,
        **HOLD,
    },
    "world, lqr, 1000 debris over 30 m, 8 iterations": {
        "controller": "lqr",
        "debris_count": 1000,
        "debris_spread": (-15.0, 15.0),
        "duration": 2.0,
    },
}


def main() -> None:
    print(f"{'case':48} {'measured/step':>14} {'model/step':>12} {'ratio':>6}")
    for name, kw in CASES.items():
        s = pf.Scenario(**kw)
        times, rows = [], 0
        for _ in range(3):
            t0 = time.perf_counter()
            e = pf.run_episode(s)
            times.append(time.perf_counter() - t0)
            rows = len(e) - 1
        measured = statistics.median(times) / max(rows, 1)
        model = s.estimated_seconds() / round(s.duration / s.dt)
        print(f"{name:48} {measured * 1e6:11.1f} µs {model * 1e6:9.1f} µs {measured / model:6.2f}")


if __name__ == "__main__":
    main()
