"""The ``pfpendulum`` command.

``pfpendulum demo`` runs the likelihood-sharing filter of section IV on a
synthetic swinging angle and prints how well it tracks it.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from . import SharedLikelihoodFilter, __version__


def demo(steps: int = 400, n_particles: int = 500, seed: int = 0) -> dict[str, float]:
    """Filters a noisy damped swing phi(t) with the paper's filter (K = 500,
    ranges of eqs 7-8) and returns the tracking error of the observed set."""
    t = np.arange(steps) * 0.02
    phi = 0.25 + 0.2 * np.exp(-0.3 * t) * np.sin(2.0 * np.pi * 0.5 * t)
    rng = np.random.default_rng(seed)
    ys = phi + rng.normal(0.0, 0.02, steps)
    filt = SharedLikelihoodFilter(n_particles=n_particles, seed=seed)
    est = filt.run(ys)
    err = np.abs(est[:, 0] - phi)
    return {
        "steps": float(steps),
        "n_particles": float(n_particles),
        "mean_abs_error_phi": float(err.mean()),
        "mean_abs_error_observation": float(np.abs(ys - phi).mean()),
        "final_phi_hat": float(est[-1, 0]),
        "final_f_hat": float(est[-1, 1]),
        "loglik": filt.loglik,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pfpendulum", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"pfpendulum {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p_demo = sub.add_parser("demo", help="track a synthetic pole angle with the paper's filter")
    p_demo.add_argument("--steps", type=int, default=400)
    p_demo.add_argument("--particles", type=int, default=500)
    p_demo.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.command == "demo":
        result = demo(args.steps, args.particles, args.seed)
        print("likelihood-sharing filter (Saito & Kobayashi 2013, section IV)")
        for key, value in result.items():
            print(f"  {key:28s} {value:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
