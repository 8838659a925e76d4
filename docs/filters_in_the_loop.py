"""The filters in the loop (issue 22): does a particle filter make an LQR that
sees only noisy sensors robust to debris, better than a Kalman filter does?

    python docs/filters_in_the_loop.py                 # writes docs/filters_in_the_loop.md
    python docs/filters_in_the_loop.py --seeds 4 --out /tmp/f.md   # a quick look

On the endless field (11 pieces a metre), for each debris size, each sensor
noise level and each law, 20 s episodes of ``--seeds`` seeds (20):

- the LQR on the true state (the bound; it reads no sensor), on the plant of
  the report's LQR baseline, the pf variant's (hinge damping 0.2, an
  unbounded track), as are the rows below;
- LQG: the LQR on the Kalman filter's estimate;
- the LQR on the bootstrap filter's estimate (K = 1000), Gaussian;
- the same with the jump component (a hit's impulse in p_dot and phi_dot);
- the paper's pf variant (it reads the sensed angle).

The Kalman and both bootstrap filters share one process and measurement
noise: ``Scenario``'s default process noise, chosen on the undisturbed world
(docs/estimator_noise.py), and the sensors' noise. The jump component is the
only difference between the two bootstrap rows. Its parameters are
calibrated on the disturbance itself, not on any filter's results: under the
true-state LQR over 5 mm pieces (the paper's size), the steps whose one-step
model error in phi_dot exceeds 4 of the process noise's standard deviations
are the hits; their share is the jump probability, and the RMS of their
errors in p_dot and phi_dot the jump's standard deviations (``calibrate``).

Per cell: survivors with the Wilson 95 % interval, the median end time (the
sample median with survivors at 20 s), and each state's estimation RMSE over
the episodes (RMS over all their rows).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import pfpendulum as pf
from pfpendulum._laws import LAWS
from pfpendulum._stats import wilson_interval

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import estimator_noise  # noqa: E402

SIZES = [0.0, 0.0025, 0.005, 0.01, 0.02]
ENDLESS = {"plant": "world", "debris_layout": "endless", "debris_per_metre": 11.0}
NOISE = estimator_noise.NOISE_LEVELS
STATES = ["p", "p_dot", "phi", "phi_dot"]


def calibrate(seeds: range) -> tuple[float, tuple[float, float]]:
    """The jump component from the hits of the true-state LQR over 5 mm
    pieces (module doc): (probability, (std of p_dot, std of phi_dot))."""
    q = np.array(pf.Scenario().estimator_process_std)
    hits, steps = [], 0
    lqr = dict(LAWS["lqr"].fields)
    probe = pf.Scenario(**lqr, estimator="kalman", **NOISE["low"])
    a, b = pf.Estimator(probe).linear_model
    for e in pf.run_episodes(
        [pf.Scenario(**lqr, debris_size=0.005, seed=s, **ENDLESS) for s in seeds]
    ):
        x = np.c_[e.cart_position, e.cart_velocity, e.angle, e.angular_velocity]
        r = x[1:] - (x[:-1] @ a.T + np.outer(e.force[:-1], b))
        steps += len(r)
        hits.append(r[np.abs(r[:, 3]) > 4 * q[3]])
    h = np.concatenate(hits)
    std = np.sqrt(np.mean(h**2, axis=0))
    return float(f"{len(h) / steps:.2g}"), (float(f"{std[1]:.2g}"), float(f"{std[3]:.2g}"))


def debris(size: float) -> dict:
    """The field of pieces of ``size`` (none at 0)."""
    return {"debris_per_metre": 0.0} if size == 0 else {"debris_size": size}


def laws(jump: tuple[float, tuple[float, float]]) -> dict[str, dict]:
    p, std = jump
    # Every LQR row on the report's LQR plant: the pf variant's (hinge
    # damping 0.2, an unbounded track), so that only the law differs.
    lqr = dict(LAWS["lqr"].fields)
    return {
        "LQR, true state": lqr,
        "LQG (Kalman)": {**lqr, "estimator": "kalman"},
        "LQR on the bootstrap filter": {**lqr, "estimator": "bootstrap"},
        "the same with jumps": {
            **lqr,
            "estimator": "bootstrap",
            "estimator_jump_probability": p,
            "estimator_jump_std": std,
        },
        "pf variant (the paper's law)": dict(LAWS["pf-variant"].fields),
    }


def cell(fields: dict, seeds: range) -> dict:
    eps = pf.run_episodes([pf.Scenario(seed=s, **fields) for s in seeds])
    n = len(eps)
    up = sum(e.end_reason == "duration" for e in eps)
    ends = [e.time[-1] for e in eps]
    out = {"up": up, "n": n, "ci": wilson_interval(up, n), "median": statistics.median(ends)}
    if fields.get("estimator", "none") != "none":
        err = np.concatenate(
            [
                (
                    e.state_estimate
                    - np.c_[e.cart_position, e.cart_velocity, e.angle, e.angular_velocity]
                )[:-1]
                for e in eps
            ]
        )
        out["rmse"] = np.sqrt(np.mean(err**2, axis=0))
    return out


def text(c: dict) -> str:
    lo, hi = c["ci"]
    median = "> 20 s" if 2 * c["up"] > c["n"] else f"{c['median']:.2f} s"
    rmse = ""
    if "rmse" in c:
        rmse = "; RMSE " + ", ".join(f"{v:.3g}" for v in c["rmse"])
    return f"{c['up']}/{c['n']} [{lo:.2f}, {hi:.2f}]; {median}{rmse}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--out", default=str(HERE / "filters_in_the_loop.md"))
    args = parser.parse_args()
    seeds = range(args.seeds)
    start = time.perf_counter()
    jump = calibrate(range(10))
    lines = [
        "# The filters in the loop (issue 22)",
        "",
        "Written by `python docs/filters_in_the_loop.py` (its docstring gives the method);"
        f" {args.seeds} seeds a cell, 20 s episodes on the endless field at 11 pieces a metre.",
        "",
        f"- Process noise, both filters: {pf.Scenario().estimator_process_std}"
        " (docs/estimator_noise.py, chosen without debris).",
        f"- The jump component, from the true-state LQR's hits over 5 mm: probability {jump[0]}"
        f" a step, standard deviations {jump[1]} (m/s, rad/s).",
        "- The bootstrap filters: K = 1000, RK4 with one step a control period,"
        " systematic resampling below ESS = K/2.",
        "- Each cell: survivors [Wilson 95 %]; median end; the estimate's RMSE on"
        " p (m), p_dot (m/s), phi (rad), phi_dot (rad/s).",
        "",
    ]
    for level, noise in NOISE.items():
        lines += [
            f"## {level.capitalize()} sensor noise: {noise['sensor_noise']} rad,"
            f" {noise['position_noise']} m",
            "",
            "| law | " + " | ".join(f"{s * 1e3:g} mm" for s in SIZES) + " |",
            "|" + "---|" * (len(SIZES) + 1),
        ]
        for name, law in laws(jump).items():
            row = [text(cell({**ENDLESS, **noise, **law, **debris(s)}, seeds)) for s in SIZES]
            lines.append(f"| {name} | " + " | ".join(row) + " |")
            print(lines[-1], flush=True)
        lines.append("")
    lines.append(f"({time.perf_counter() - start:.0f} s on this machine's cores)")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
