"""The world's step against the convergence rule of docs/convergence.py on a
small seed set (issue 20): the default step stays within the rule where the
study calls it converged, the rule rejects a step the study rejects, and its
survival tolerance is the one derived."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import pfpendulum as pf

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("convergence", ROOT / "docs" / "convergence.py")
conv = importlib.util.module_from_spec(_spec)
sys.modules["convergence"] = conv  # its dataclasses look their module up by name
_spec.loader.exec_module(conv)

SEEDS = 12
"""A small seed set: the rule's survival tolerance at 12 seeds is 0.40."""

BY_NAME = {s.name: s for s in conv.SETTINGS}
REFERENCE = conv.Cell(conv.REFERENCE_SUBSTEPS, conv.DEFAULT_ITERATIONS)
DEFAULT = conv.Cell(conv.DEFAULT_SUBSTEPS, conv.DEFAULT_ITERATIONS)


def test_the_tolerance_is_what_two_independent_rates_differ_by_at_95_percent():
    """tolerance(n) = 1.96 sqrt(0.5 / n): the difference of two independent
    rates of n episodes has variance 2 p (1 - p) / n, largest at p = 1/2, and
    95 % of differences lie within 1.96 of its standard deviations. Checked
    against simulated pairs of binomial rates at p = 1/2: the 95 % quantile of
    |p1 - p2| matches to within a step of 1/n."""
    assert conv.tolerance(40) == pytest.approx(0.219, abs=5e-4)
    assert conv.tolerance(120) == pytest.approx(0.127, abs=5e-4)
    rng = np.random.default_rng(1)
    for n in (SEEDS, 40, 120):
        diff = np.abs(rng.binomial(n, 0.5, 200_000) - rng.binomial(n, 0.5, 200_000)) / n
        assert abs(np.quantile(diff, 0.95) - conv.tolerance(n)) <= 1 / n
        assert conv.tolerance(n) == pytest.approx(1.959964 * math.sqrt(0.5 / n), rel=1e-6)


def recording(s: pf.Scenario) -> dict:
    """An episode's arrays and end, without its scenario (which holds the
    substeps field as given: None or a number)."""
    return {k: v for k, v in pf.run_episode(s).to_dict().items() if k != "scenario"}


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        np.array_equal(a[k], b[k], equal_nan=True) if isinstance(a[k], np.ndarray) else a[k] == b[k]
        for k in a
    )


@pytest.mark.parametrize(
    ("preset", "substeps"),
    [("rapier", conv.DEFAULT_SUBSTEPS)] + [(p, conv.PRESET_DEFAULT_SUBSTEPS) for p in conv.PRESETS],
)
def test_a_scenario_without_substeps_runs_its_presets_studied_step(preset, substeps):
    """The preset's default step is the one the study chose (4 under "rapier",
    8 under the PhysX presets): a world episode without substeps records what
    one at that step records, bit for bit, and not what the next step does.
    The analytic plant keeps its 4 RK4 steps."""
    assert pf.Scenario().substeps is None
    s = pf.Scenario(world_preset=preset, debris_layout="endless", duration=1.0, seed=3)
    assert same(recording(s), recording(s.replace(substeps=substeps)))
    assert not same(recording(s), recording(s.replace(substeps=2 * substeps)))
    a = pf.Scenario(plant="analytic", duration=1.0)
    assert same(recording(a), recording(a.replace(substeps=4)))


@pytest.mark.parametrize("name", ["eom variant, endless, 5 mm", "pf variant, endless, 10 mm"])
def test_the_default_step_stays_within_the_rule_on_a_small_seed_set(name):
    """Survival, median end, contacts a metre and tunnelled crossings at the
    default step, against 16 substeps, on seeds 0-11: each interval overlaps
    the reference's and survival is within tolerance(12) = 0.40."""
    setting = BY_NAME[name]
    ref = conv.measure(setting, REFERENCE, SEEDS, threads=1)
    m = conv.measure(setting, DEFAULT, SEEDS, threads=1)
    assert ref.crossings > 0 and m.crossings > 0, "no piece crossed: nothing was tested"
    assert conv.converged(m, ref, SEEDS), (m, ref)


def test_the_rule_rejects_one_substep_whose_pieces_tunnel():
    """The rule is not vacuous at 12 seeds: at 1 substep the pf variant's cart
    moves up to ~0.4 m a rapier step and about a third of the skids'
    crossings pass through the piece (docs/convergence.md); the reference's
    none."""
    setting = BY_NAME["pf variant, endless, 5 mm"]
    ref = conv.measure(setting, REFERENCE, SEEDS, threads=1)
    coarse = conv.measure(setting, conv.Cell(1, conv.DEFAULT_ITERATIONS), SEEDS, threads=1)
    assert ref.tunnelled == 0 and coarse.tunnelled > 0
    assert not conv.converged(coarse, ref, SEEDS)
