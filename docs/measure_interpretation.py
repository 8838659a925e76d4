"""Measures every reading of eqs (6) and (9) for docs/interpretation.md.

Run from the repository root after building the extension (release build):

    python docs/measure_interpretation.py

It prints the markdown tables quoted in docs/interpretation.md. Each cell runs
20 s episodes for seeds 0..9 (the seed sets the debris layout and the filter's
draws) on one core and reports how many of the 10 kept the pole up for the
whole 20 s and the median time the others ended at.
"""

import itertools
import statistics
import sys
import time

import numpy as np

import pfpendulum as pf
from pfpendulum._laws import LAWS
from pfpendulum.paper import experiments as ex
from pfpendulum.paper.report import spread_text

SEEDS = range(10)
PLANTS = {
    "analytic": {"plant": "analytic"},
    "world, no debris": {"plant": "world", "debris_count": 0},
    "world, 22 x 5 mm": {"plant": "world", "debris_count": 22},
}


def cell(**fields):
    eps = pf.run_episodes([pf.Scenario(seed=s, **fields) for s in SEEDS], threads=1)
    up = sum(e.end_reason == "duration" for e in eps)
    ends = [e.time[-1] for e in eps if e.end_reason != "duration"]
    reasons = sorted({e.end_reason for e in eps if e.end_reason != "duration"})
    median = f"{statistics.median(ends):.2f} s ({', '.join(reasons)})" if ends else "-"
    return f"{up}/10, {median}"


def table(title, controller, options, extra=None):
    extra = extra or {}
    print(f"\n### {title}\n")
    names = list(options)
    print("| " + " | ".join(names) + " | " + " | ".join(PLANTS) + " |")
    print("|" + "---|" * (len(names) + len(PLANTS)))
    for values in itertools.product(*options.values()):
        fields = dict(zip(names, values, strict=True))
        row = [cell(controller=controller, **fields, **extra, **p) for p in PLANTS.values()]
        print("| " + " | ".join(str(v) for v in values) + " | " + " | ".join(row) + " |")


# The pf variant of the report (pfpendulum._laws), and the same on the default 5 m track.
PF_VARIANT = LAWS["pf-variant"].fields
WORKING_PF = {**PF_VARIANT, **ex.PF_VARIANT_FIXES["unbounded track"]}
DEBRIS = {
    "none": {"debris_count": 0},
    "22 x 5 mm": {"debris_count": 22, "debris_size": 0.005},
    "100 x 5 mm": {"debris_count": 100, "debris_size": 0.005},
    "60 x 10 mm": {"debris_count": 60, "debris_size": 0.010},
    "30 x 20 mm": {"debris_count": 30, "debris_size": 0.020},
}


def debris_table():
    print("\n### Debris (world plant)\n")
    laws = {
        "lqr": {"controller": "lqr"},
        "pf variant, 5 m track": WORKING_PF,
        "pf variant, unbounded track": PF_VARIANT,
        "pf literal (as_written)": {
            **WORKING_PF,
            **ex.PF_VARIANT_FIXES["sign flip"],
            **ex.PF_VARIANT_FIXES["hinge damping"],
        },
    }
    print("| law | " + " | ".join(DEBRIS) + " |")
    print("|" + "---|" * (len(DEBRIS) + 1))
    for name, law in laws.items():
        row = [cell(plant="world", **law, **d) for d in DEBRIS.values()]
        print(f"| {name} | " + " | ".join(row) + " |")


def rows(title, cases):
    print(f"\n### {title}\n")
    print("| case | " + " | ".join(PLANTS) + " |")
    print("|" + "---|" * (len(PLANTS) + 1))
    for name, fields in cases:
        row = [cell(**fields, **p) for p in PLANTS.values()]
        print(f"| {name} | " + " | ".join(row) + " |")


def variants():
    eom = {"controller": "eom", "force_sign": "flipped", "force_scale": 10.0}
    rows(
        "eom variants",
        [
            ("x10, flipped", eom),
            ("x10, flipped, hinge 0.2", {**eom, "hinge_damping": 0.2}),
            (
                "x10, flipped, hinge 0.2, unbounded",
                {**eom, "hinge_damping": 0.2, "track_half_length": 1e6},
            ),
        ],
    )
    rows(
        "pf variant with",
        [
            ("dt 1/60", {**WORKING_PF, "dt": 1 / 60}),
            ("dt 0.01", {**WORKING_PF, "dt": 0.01}),
            ("K = 50", {**WORKING_PF, "n_particles": 50}),
            ("K = 100", {**WORKING_PF, "n_particles": 100}),
            ("angle_input signed", {**WORKING_PF, "angle_input": "signed"}),
            ("position_signal cart", {**WORKING_PF, "position_signal": "cart"}),
        ],
    )


def occupancy():
    default = pf.Scenario()
    lo, hi = default.debris_spread
    print(
        f"\n### Time within the debris field ({spread_text((lo, hi))}), world, "
        f"{default.debris_count} x {default.debris_size * 1e3:g} mm\n"
    )
    for name, law in [
        ("pf variant, unbounded", PF_VARIANT),
        ("lqr", {"controller": "lqr"}),
    ]:
        eps = pf.run_episodes([pf.Scenario(seed=s, **law) for s in SEEDS], threads=1)
        inside = [float(np.mean((e.cart_position > lo) & (e.cart_position < hi))) for e in eps]
        far = [float(abs(e.cart_position[-1])) for e in eps]
        # The last time the cart was inside (it may come back before it leaves).
        left = [
            float(e.time[np.flatnonzero((e.cart_position > lo) & (e.cart_position < hi))[-1]])
            for e in eps
        ]
        print(
            f"- {name}: {min(inside):.0%}-{max(inside):.0%} of the time inside, last inside "
            f"at {min(left):.2f}-{max(left):.2f} s; final |p| {min(far):.1f}-{max(far):.1f} m"
        )


def estimation():
    print("\n### What the filter estimates (pf variant, analytic plant, seeds 0..9)\n")
    eps = pf.run_episodes(
        [pf.Scenario(plant="analytic", seed=s, **PF_VARIANT) for s in SEEDS],
        threads=1,
    )
    err, err_small, ratio_early, ratio_late = [], [], [], []
    for e in eps:
        ok = np.isfinite(e.angle_estimate)
        target = np.abs(e.observed_angle[ok])
        d = e.angle_estimate[ok] - target
        err.append(np.sqrt(np.mean(d**2)))
        small = target < 0.01
        err_small.append(np.sqrt(np.mean(d[small] ** 2)) if small.any() else np.nan)
        fh, ph = e.force_estimate[ok], e.angle_estimate[ok]
        t = e.time[ok]
        ratio_early.append(np.median(fh[t < 0.5] / ph[t < 0.5]))
        ratio_late.append(np.median(fh[t > 10] / ph[t > 10]))
    print(f"- RMS(phi_hat - |phi|) over the episode: {np.mean(err):.4f} rad")
    print(f"- the same where |phi| < 0.01 rad: {np.nanmean(err_small):.4f} rad")
    print(f"- median f_hat / phi_hat over t < 0.5 s: {np.mean(ratio_early):.1f} (per rad)")
    print(f"- median f_hat / phi_hat over t > 10 s: {np.mean(ratio_late):.1f} (per rad)")


def main():
    start = time.perf_counter()
    readings = {
        "position_signal": ["cart", "pole_offset"],
        "angle_input": ["signed", "abs"],
        "force_sign": ["as_written", "flipped"],
    }
    table("eom, eqs (5)-(6), force_scale 1", "eom", readings)
    table(
        "eom with force_scale 10 (slope 50.7 N/rad > 32.3)",
        "eom",
        {"angle_input": ["abs"], "position_signal": ["pole_offset"], "force_sign": ["flipped"]},
        {"force_scale": 10.0},
    )
    table("pf, eqs (7)-(9), r = 5", "pf", readings)
    table(
        "pf, pole_offset / abs / flipped, with hinge damping (N·m·s/rad)",
        "pf",
        {"hinge_damping": [0.0, 0.05, 0.1, 0.2, 0.5]},
        {"position_signal": "pole_offset", "angle_input": "abs", "force_sign": "flipped"},
    )
    table(
        "pf, pole_offset / abs / flipped, filter noise levels",
        "pf",
        {
            "pf_process_std": [(0.01, 0.2), (0.05, 0.2), (0.01, 0.05)],
            "pf_observation_std": [0.02, 0.005],
        },
        {"position_signal": "pole_offset", "angle_input": "abs", "force_sign": "flipped"},
    )
    table("none (no force)", "none", {"sensor_noise": [0.0]})
    table("lqr (reads the true state)", "lqr", {"sensor_noise": [0.0]})
    table(
        "pf variant: flipped, hinge damping 0.2, against sensor noise (rad)",
        "pf",
        {"sensor_noise": [0.0, 0.01, 0.05]},
        {k: v for k, v in WORKING_PF.items() if k != "controller"},
    )
    variants()
    debris_table()
    occupancy()
    estimation()
    print(f"\n({time.perf_counter() - start:.0f} s)", file=sys.stderr)


if __name__ == "__main__":
    main()
