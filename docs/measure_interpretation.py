"""Measures every reading of eqs (6) and (9) and writes the figures of docs/interpretation.md.

Run from the repository root with the package installed (release build):

    python docs/measure_interpretation.py                  # prints every section
    python docs/measure_interpretation.py --only pf swing  # prints those sections
    python docs/measure_interpretation.py --write          # rewrites the page's figures
    python docs/measure_interpretation.py --check eom      # exit 1 where the page differs

The page marks what this script writes, so that no measured figure is typed by
hand:

- a table between the lines ``<!-- measured: SECTION.NAME -->`` and
  ``<!-- /measured -->``;
- a figure in prose as ``<!--m:SECTION.NAME-->text<!--/m-->``;
- a figure quoted from another generated page as ``<!--q:PATH-->text<!--/q-->``
  (PATH holds the text; ``tests/test_docs_figures.py`` checks it).

``--only SECTION`` prints what one section writes; tests/test_docs_figures.py
runs the cheap sections and checks that the page agrees with them. Each cell
runs 20 s episodes for seeds 0..9 (the seed sets the debris layout and the
filter's draws) and reports how many of the 10 kept the pole up for the whole
20 s, then the median time the others ended at and why.
"""

from __future__ import annotations

import argparse
import itertools
import math
import re
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import pfpendulum as pf
from pfpendulum import _outcome
from pfpendulum._laws import FIXES, LAWS

PAGE = Path(__file__).with_name("interpretation.md")
SEEDS = range(10)
THREADS = 2
PLANTS = {
    "analytic": {"plant": "analytic"},
    "world, no debris": {"plant": "world", "debris_count": 0},
    "world, 22 x 5 mm": {"plant": "world", "debris_count": 22},
}
READINGS = {
    "position_signal": ["cart", "pole_offset"],
    "angle_input": ["signed", "abs"],
    "force_sign": ["as_written", "flipped"],
}
RESTORING = {"position_signal": "pole_offset", "angle_input": "abs", "force_sign": "flipped"}
# The pf variant of the report (pfpendulum._laws), and the same on the default 5 m track.
PF_VARIANT = LAWS["pf-variant"].fields
WORKING_PF = {k: v for k, v in PF_VARIANT.items() if k not in FIXES["unbounded track"]}
EOM_X10 = {"controller": "eom", "force_sign": "flipped", "force_scale": 10.0}
DEBRIS = {
    "none": {"debris_count": 0},
    "22 x 5 mm": {"debris_count": 22, "debris_size": 0.005},
    "100 x 5 mm": {"debris_count": 100, "debris_size": 0.005},
    "60 x 10 mm": {"debris_count": 60, "debris_size": 0.010},
    "30 x 20 mm": {"debris_count": 30, "debris_size": 0.020},
}


@dataclass(frozen=True)
class Measured:
    """One cell: the episodes of seeds 0..9 under one set of fields."""

    episodes: tuple[pf.Episode, ...]

    @property
    def up(self) -> int:
        return sum(e.end_reason == "duration" for e in self.episodes)

    @property
    def ends(self) -> list[float]:
        return [float(e.time[-1]) for e in self.episodes if e.end_reason != "duration"]

    @property
    def median(self) -> float:
        """The median end time of those that did not last (nan if all did)."""
        return statistics.median(self.ends) if self.ends else math.nan

    @property
    def text(self) -> str:
        reasons = sorted({e.end_reason for e in self.episodes if e.end_reason != "duration"})
        median = f"{self.median:.2f} s ({', '.join(reasons)})" if self.ends else "-"
        return f"{self.up}/{len(self.episodes)}, {median}"


def measure(**fields: object) -> Measured:
    eps = pf.run_episodes([pf.Scenario(seed=s, **fields) for s in SEEDS], threads=THREADS)
    return Measured(tuple(eps))


def seconds(x: float, digits: int = 2) -> str:
    return f"{x:.{digits}f} s"


def span(values: Iterable[float], fmt: str) -> str:
    """``min-max`` of the values, each written with ``fmt``."""
    v = list(values)
    return f"{format(min(v), fmt)}-{format(max(v), fmt)}"


def grid_table(controller: str, options: dict[str, list], extra: dict | None = None):
    """A table over the product of ``options`` (one column each) × PLANTS."""
    extra = extra or {}
    names = list(options)
    lines = [
        "| " + " | ".join(names) + " | " + " | ".join(PLANTS) + " |",
        "|" + "---|" * (len(names) + len(PLANTS)),
    ]
    cells: dict[tuple, dict[str, Measured]] = {}
    for values in itertools.product(*options.values()):
        fields = dict(zip(names, values, strict=True))
        row = {p: measure(controller=controller, **fields, **extra, **f) for p, f in PLANTS.items()}
        cells[values] = row
        lines.append(
            "| "
            + " | ".join(str(v) for v in values)
            + " | "
            + " | ".join(m.text for m in row.values())
            + " |"
        )
    return lines, cells


def case_table(head: str, cases: list[tuple[str, dict]]):
    """A table with a row per named case × PLANTS."""
    lines = [f"| {head} | " + " | ".join(PLANTS) + " |", "|" + "---|" * (len(PLANTS) + 1)]
    cells: dict[str, dict[str, Measured]] = {}
    for name, fields in cases:
        row = {p: measure(**fields, **f) for p, f in PLANTS.items()}
        cells[name] = row
        lines.append(f"| {name} | " + " | ".join(m.text for m in row.values()) + " |")
    return lines, cells


# --- the sections: each returns {name: text}; a table is several lines ---


def eom() -> dict[str, str]:
    """Eq (6) under every reading, force_scale 1, beside no force at all."""
    lines, cells = grid_table("eom", READINGS)
    none = {p: measure(controller="none", **f) for p, f in PLANTS.items()}
    lines.append('| no force ("none") | | | ' + " | ".join(m.text for m in none.values()) + " |")
    window = max(abs(m.median - none[p].median) for row in cells.values() for p, m in row.items())
    analytic = {
        k[2]: row["analytic"].median for k, row in cells.items() if k[:2] == ("pole_offset", "abs")
    }
    return {
        "table": "\n".join(lines),
        "none": seconds(none["analytic"].median),
        "window": seconds(window),
        "as_written": seconds(analytic["as_written"]),
        "flipped": seconds(analytic["flipped"]),
    }


def eom10() -> dict[str, str]:
    """Eq (6) at force_scale 10 with the sign flipped, and with the pf variant's plant fixes."""
    lines, cells = case_table(
        "eom, pole_offset / abs, force_scale 10, flipped, with",
        [
            ("nothing more", EOM_X10),
            ("hinge damping 0.2", {**EOM_X10, **FIXES["hinge damping"]}),
            (
                "hinge damping 0.2, unbounded track",
                {**EOM_X10, **FIXES["hinge damping"], **FIXES["unbounded track"]},
            ),
        ],
    )
    plain = cells["nothing more"]
    fixed = cells["hinge damping 0.2, unbounded track"]
    return {
        "table": "\n".join(lines),
        "analytic": seconds(plain["analytic"].median),
        "world": seconds(plain["world, no debris"].median),
        "debris": seconds(plain["world, 22 x 5 mm"].median),
        "fixed_clean": f"{fixed['world, no debris'].up}/10",
        "fixed_debris": f"{fixed['world, 22 x 5 mm'].up}/10",
    }


def pf_readings() -> dict[str, str]:
    """Eqs (7)-(9), r = 5, K = 500, under every reading."""
    lines, cells = grid_table("pf", READINGS)
    cart = [
        row[p].median
        for k, row in cells.items()
        if k[0] == "cart"
        for p in ("analytic", "world, no debris")
    ]
    flipped = cells[("pole_offset", "abs", "flipped")]["analytic"]
    return {
        "table": "\n".join(lines),
        "literal": seconds(cells[("pole_offset", "abs", "as_written")]["analytic"].median),
        "flipped": seconds(flipped.median),
        "flipped_span": span(flipped.ends, ".2f") + " s",
        "cart": seconds(max(cart)),
    }


def swing() -> dict[str, str]:
    """How the flipped pf law loses the pole: seed 0 on the analytic plant."""
    e = pf.run_episode(pf.Scenario(plant="analytic", controller="pf", seed=0, **RESTORING))
    a = np.abs(e.angle)
    # The swing's peaks: local maxima of |φ| (the start is the first), up to the fall.
    peaks = [0] + [i for i in range(1, len(a) - 1) if a[i - 1] < a[i] >= a[i + 1] and a[i] < 1.0]
    i = int(np.argmin(np.abs(e.time - 0.2)))
    return {
        "peaks": " → ".join(f"{a[k]:.2f}" for k in peaks)
        + " rad at "
        + ", ".join(f"{e.time[k]:g}" for k in peaks)
        + " s",
        "lag": f"φ = {e.angle[i]:.3f}, φ̂ = {e.angle_estimate[i]:.3f}",
        "end": seconds(float(e.time[-1])),
    }


def hinge() -> dict[str, str]:
    """What makes the flipped pf law hold: hinge damping, and the filter's noise levels."""
    pf_flipped = {"controller": "pf", **RESTORING}
    cases = [
        (f"hinge_damping {b:g}", {**pf_flipped, "hinge_damping": b})
        for b in (0, 0.05, 0.1, 0.2, 0.5)
    ]
    for q, r in itertools.product([(0.01, 0.2), (0.05, 0.2), (0.01, 0.05)], [0.02, 0.005]):
        if (q, r) != ((0.01, 0.2), 0.02):  # the defaults: the first row
            cases.append(
                (
                    f"process_std {q}, observation_std {r:g}",
                    {**pf_flipped, "pf_process_std": q, "pf_observation_std": r},
                )
            )
    lines, _ = case_table("pf (pole_offset, abs, flipped) with", cases)
    return {"table": "\n".join(lines)}


def variant() -> dict[str, str]:
    """The pf variant (5 m track) against its settings."""
    cases = [
        ("dt 0.02 (default)", WORKING_PF),
        ("dt 1/60", {**WORKING_PF, "dt": 1 / 60}),
        ("dt 0.01", {**WORKING_PF, "dt": 0.01}),
        ("K = 50", {**WORKING_PF, "n_particles": 50}),
        ("K = 100", {**WORKING_PF, "n_particles": 100}),
        ("sensor_noise 0.01 rad", {**WORKING_PF, "sensor_noise": 0.01}),
        ("sensor_noise 0.05 rad", {**WORKING_PF, "sensor_noise": 0.05}),
        ("angle_input signed", {**WORKING_PF, "angle_input": "signed"}),
        ("position_signal cart", {**WORKING_PF, "position_signal": "cart"}),
    ]
    lines, cells = case_table("pf variant with", cases)
    return {
        "table": "\n".join(lines),
        "analytic_up": cells["dt 0.02 (default)"]["analytic"].text.split(",")[0],
    }


def debris() -> dict[str, str]:
    """The laws over the patch's debris sizes and counts (world plant)."""
    laws = {
        "lqr": {"controller": "lqr"},
        "pf variant, 5 m track": WORKING_PF,
        "pf variant, unbounded track": PF_VARIANT,
        "pf literal (as_written)": {**WORKING_PF, "force_sign": "as_written", "hinge_damping": 0.0},
    }
    lines = ["| law | " + " | ".join(DEBRIS) + " |", "|" + "---|" * (len(DEBRIS) + 1)]
    cells = {}
    for name, law in laws.items():
        cells[name] = {d: measure(plant="world", **law, **f) for d, f in DEBRIS.items()}
        lines.append(f"| {name} | " + " | ".join(m.text for m in cells[name].values()) + " |")
    five = [d for d in DEBRIS if d == "none" or d.endswith("5 mm")]
    lqr = cells["lqr"]
    losses = [
        f"seed {s} at {d} ({e.end_reason} at {e.time[-1]:.2f} s)"
        for d in five
        for s, e in zip(SEEDS, lqr[d].episodes, strict=True)
        if e.end_reason != "duration"
    ]
    ups = [lqr[d].up for d in five]
    return {
        "table": "\n".join(lines),
        "lqr_5mm": f"{span(ups, 'd')} of 10" if min(ups) < max(ups) else f"{ups[0]}/10",
        "lqr_losses": "; ".join(losses) if losses else "none",
        "pf_unbounded_22": f"{cells['pf variant, unbounded track']['22 x 5 mm'].up}/10",
    }


def occupancy() -> dict[str, str]:
    """How long the cart stays on the patch (|p| < 1 m, 22 x 5 mm), and how far it ends."""
    lo, hi = pf.Scenario().debris_spread

    def inside(law: dict) -> tuple[tuple[pf.Episode, ...], list[np.ndarray]]:
        eps = measure(**law).episodes
        return eps, [(e.cart_position > lo) & (e.cart_position < hi) for e in eps]

    # Frames at the start and the end (every 1000th step): where the pieces are.
    eps, on = inside({**PF_VARIANT, "pose_every": 1000})
    _, lqr_on = inside({"controller": "lqr"})
    # The last time the cart was inside (it may come back before it leaves).
    left = [float(e.time[np.flatnonzero(o)[-1]]) for e, o in zip(eps, on, strict=True)]
    return {
        "pf_inside": span((100 * float(np.mean(o)) for o in on), ".0f") + " %",
        "pf_left": span(left, ".2f") + " s",
        "pf_far": span((float(abs(e.cart_position[-1])) for e in eps), ".1f") + " m",
        "lqr_inside": span((100 * float(np.mean(o)) for o in lqr_on), ".0f") + " %",
        "carried": carried(eps, hi - lo),
    }


def carried(eps: tuple[pf.Episode, ...], width: float) -> str:
    """The seeds whose cart pushes pieces along, far beyond the patch: at the
    end, pieces more than a patch's width beyond its edge."""
    counts = []
    for e in eps:
        debris = e.poses[-1][2:, 0]
        counts.append(int(np.count_nonzero(np.abs(debris) > 1.5 * width)))
    pushing = [n for n in counts if n > 0]
    if not pushing:
        return "none of the 10 seeds"
    return f"{len(pushing)} of the 10 seeds ({span(pushing, 'd')} of the 22 pieces)"


def estimation() -> dict[str, str]:
    """What the pf variant's filter estimates: analytic plant, and the world over the patch."""
    eps = measure(plant="analytic", **PF_VARIANT).episodes
    err, err_small, early, late = [], [], [], []
    for e in eps:
        ok = np.isfinite(e.angle_estimate)
        target = np.abs(e.observed_angle[ok])
        d = e.angle_estimate[ok] - target
        err.append(np.sqrt(np.mean(d**2)))
        small = target < 0.01
        err_small.append(np.sqrt(np.mean(d[small] ** 2)) if small.any() else np.nan)
        fh, ph, t = e.force_estimate[ok], e.angle_estimate[ok], e.time[ok]
        early.append(np.median(fh[t < 0.5] / ph[t < 0.5]))
        late.append(np.median(fh[t > 10] / ph[t > 10]))
    world = [_outcome.outcome(e) for e in measure(plant="world", **PF_VARIANT).episodes]
    gain = pf.Scenario().pf_gain
    return {
        "rms": f"{np.mean(err):.4f} rad",
        "rms_small": f"{np.nanmean(err_small):.4f} rad",
        "early": f"{np.mean(early):.1f} /rad",
        "late": f"{np.mean(late):.1f} /rad",
        "gain_early": f"{gain * np.mean(early):.0f}",
        "gain_late": f"{gain * np.mean(late):.0f}",
        "world_near": f"{np.nanmean([o.error_near_zero for o in world]):.4f}",
        "world_away": f"{np.nanmean([o.error_away_from_zero for o in world]):.4f} rad",
    }


def lqr() -> dict[str, str]:
    """The LQR's gain, and its steadiest lean over the patch (22 x 5 mm, seeds 0..9)."""
    ctrl = pf.Controller(pf.Scenario(controller="lqr"))
    # f = -K x: the gain is minus the force at each unit state.
    k = [-ctrl.act(np.eye(4)[i], 0.0) for i in range(4)]
    # A lean held: the median |φ| over an episode's last 5 s.
    leans = [
        float(np.median(np.abs(e.angle[e.time >= e.time[-1] - 5.0])))
        for e in measure(controller="lqr").episodes
    ]
    worst = int(np.argmax(leans))
    return {
        "gain": "[" + ", ".join(f"{v:.3g}".replace("-", "−") for v in k) + "]",
        "lean": f"{leans[worst]:.3f} rad (seed {SEEDS[worst]})",
    }


SECTIONS: dict[str, Callable[[], dict[str, str]]] = {
    "eom": eom,
    "eom10": eom10,
    "pf": pf_readings,
    "swing": swing,
    "hinge": hinge,
    "variant": variant,
    "debris": debris,
    "occupancy": occupancy,
    "estimation": estimation,
    "lqr": lqr,
}

# A block's text runs from the line after its opening marker to the line
# before its closing one (an empty block is the two markers alone).
BLOCK = re.compile(r"^(<!-- measured: ([\w.]+) -->\n)(.*?)^(<!-- /measured -->)$", re.S | re.M)
INLINE = re.compile(r"(<!--m:([\w.]+)-->)(.*?)(<!--/m-->)", re.S)
QUOTE = re.compile(r"<!--q:([\w./-]+)-->(.*?)<!--/q-->", re.S)


def marked(page: str) -> dict[str, str]:
    """Every marked figure and table of the page: {SECTION.NAME: text}."""
    found = {m.group(2): m.group(3).removesuffix("\n") for m in BLOCK.finditer(page)}
    for m in INLINE.finditer(page):
        if found.setdefault(m.group(2), m.group(3)) != m.group(3):
            raise ValueError(f"{m.group(2)}: marked twice with different text")
    return found


def measured(sections: Iterable[str]) -> dict[str, str]:
    """Runs the sections: {SECTION.NAME: text}."""
    out = {}
    for name in sections:
        out.update({f"{name}.{k}": v for k, v in SECTIONS[name]().items()})
    return out


def rewrite(page: str, figures: dict[str, str]) -> str:
    """The page with every marked figure of ``figures`` replaced."""

    def block(m: re.Match) -> str:
        key = m.group(2)
        return m.group(1) + figures[key] + "\n" + m.group(4) if key in figures else m.group(0)

    def inline(m: re.Match) -> str:
        key = m.group(2)
        return m.group(1) + figures[key] + m.group(4) if key in figures else m.group(0)

    return INLINE.sub(inline, BLOCK.sub(block, page))


def differences(page: str, figures: dict[str, str]) -> list[str]:
    """Where the page disagrees with ``figures``, and what of them it lacks."""
    have = marked(page)
    out = []
    for key, text in figures.items():
        if key not in have:
            out.append(f"{key}: not on the page (measured {text!r})")
        elif have[key] != text:
            out.append(f"{key}: the page says {have[key]!r}, measured {text!r}")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sections", nargs="*", help=f"sections (all): {', '.join(SECTIONS)}")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--write", action="store_true", help="rewrite docs/interpretation.md")
    mode.add_argument("--check", action="store_true", help="exit 1 where the page differs")
    parser.add_argument("--only", nargs="+", default=[], help="the same as naming sections")
    args = parser.parse_args(argv)
    names = args.sections + args.only or list(SECTIONS)
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        parser.error(f"unknown sections {unknown}; known: {', '.join(SECTIONS)}")
    start = time.perf_counter()
    figures = measured(names)
    page = PAGE.read_text()
    if args.write:
        PAGE.write_text(rewrite(page, figures))
    elif args.check:
        wrong = differences(page, figures)
        print("\n".join(wrong) if wrong else f"{PAGE.name} agrees with {', '.join(names)}")
        return 1 if wrong else 0
    else:
        for key, text in figures.items():
            print(f"\n{key}:\n{text}" if "\n" in text else f"{key}: {text}")
    print(f"({time.perf_counter() - start:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
