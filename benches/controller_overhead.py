"""The per-step cost of a Python controller in ``run_episode``, against the
same episode with the law in Rust.

    python benches/controller_overhead.py [--repeats 9]

Two pairs, each timed interleaved (Rust, Python, Python, Rust, ...), the
figure the median over the repeats:

1. ``controller="none"`` against ``controller=lambda state, angle: 0.0``:
   the bare cost of calling Python once a step (the two episodes are equal,
   bit for bit);
2. ``controller="lqr"`` against ``controller=pf.Controller(scenario)`` (the
   same law through its Python object, ``.act`` called once a step): the
   cost of the object route.

The analytic plant and 20 s episodes of 1000 control steps (pair 1 starts
upright at rest, where no force keeps it).
"""

from __future__ import annotations

import argparse
import statistics
import time

import pfpendulum as pf


def timed(fn):
    t0 = time.perf_counter()
    e = fn()
    return time.perf_counter() - t0, len(e) - 1


def pair(rust, python, repeats):
    rs, ps, steps = [], [], 0
    for i in range(repeats):
        first, second = (rust, python) if i % 2 == 0 else (python, rust)
        a, steps = timed(first)
        b, _ = timed(second)
        (rs if first is rust else ps).append(a)
        (ps if first is rust else rs).append(b)
    return statistics.median(rs) / steps, statistics.median(ps) / steps, steps


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    args = parser.parse_args()
    # Upright at rest: with no force the analytic pole stays up all 1000 steps.
    none = pf.Scenario(
        plant="analytic", controller="none", duration=20.0, initial_angle=0.0, seed=0
    )
    lqr = none.replace(controller="lqr", initial_angle=0.1)
    rows = [
        (
            "none vs lambda: 0.0",
            *pair(
                lambda: pf.run_episode(none),
                lambda: pf.run_episode(none, controller=lambda s, y: 0.0),
                args.repeats,
            ),
        ),
        (
            "lqr vs pf.Controller(lqr).act",
            *pair(
                lambda: pf.run_episode(lqr),
                lambda: pf.run_episode(lqr, controller=pf.Controller(lqr)),
                args.repeats,
            ),
        ),
    ]
    head = ("pair", "steps", "Rust µs/step", "Python µs/step", "overhead")
    print(f"{head[0]:32s} {head[1]:>6s} {head[2]:>13s} {head[3]:>15s} {head[4]:>10s}")
    for name, r, p, steps in rows:
        print(f"{name:32s} {steps:6d} {r * 1e6:13.2f} {p * 1e6:15.2f} {(p - r) * 1e6:8.2f} µs")


if __name__ == "__main__":
    main()
