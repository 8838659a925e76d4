"""The reproduction's filters in the loop (issue 22): its cells, its verdict, and
what it reduces an episode to; Fig. 5's study over more seeds; the runner runs a
Scenario shared by two cells once."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import pfpendulum as pf
from pfpendulum import _outcome as oc
from pfpendulum import _stats as st
from pfpendulum._laws import HIT_JUMPS, LAWS
from pfpendulum.paper import claims, report, runner
from pfpendulum.paper import experiments as ex
from pfpendulum.paper import grounds as gr
from pfpendulum.paper.cells import Cell, Study
from pfpendulum.paper.config import Config
from pfpendulum.paper.results import Results


def test_the_hit_jumps_are_what_their_calibration_measures():
    """HIT_JUMPS is calibrate_hit_jumps' output on the true-state LQR's hits
    over 5 mm pieces (10 world episodes), not a number tuned on any filter."""
    assert ex.calibrate_hit_jumps(range(10)) == dict(HIT_JUMPS)


def test_the_loops_cells():
    config = Config(seeds=3, side_seeds=2)
    cells = ex.loop_scenarios(config)
    sizes = config.loop_sizes
    bound, lqg, gauss, jumps, pfv = ex.LOOP_LAWS
    # The true-state LQR runs once, without sensor noise; the others at each level.
    assert {c.noise for c in cells if c.law == bound} == {None}
    for law in (lqg, gauss, jumps, pfv):
        assert {c.noise for c in cells if c.law == law} == set(ex.NOISE_LEVELS)
    assert len(cells) == len(sizes) * (1 + 4 * len(ex.NOISE_LEVELS))
    for cell, v in cells.items():
        at_verdict = cell.noise in (None, ex.VERDICT_NOISE)
        assert len(v) == (config.seeds if at_verdict else config.side_seeds)
    truth = cells[Cell.loop(bound, 0.005, None)][0]
    assert (truth.sensor_noise, truth.position_noise, truth.estimator) == (0.0, 0.0, "none")
    # It is the size sweep's LQR row: the runner runs those Scenarios once.
    sweep = ex.sweep_scenarios(config)
    for size in sizes:
        assert cells[Cell.loop(bound, size, None)][:2] == sweep[Cell.size(bound, gr.ENDLESS, size)]
    for noise, levels in ex.NOISE_LEVELS.items():
        at = {law.name: cells[Cell.loop(law, 0.01, noise)][1] for law in (lqg, gauss, jumps, pfv)}
        for s in at.values():
            assert (s.sensor_noise, s.position_noise) == (
                levels["sensor_noise"],
                levels["position_noise"],
            )
            assert (s.debris_layout, s.debris_per_metre, s.debris_size) == ("endless", 11.0, 0.01)
            assert (s.seed, s.hinge_damping, s.track_half_length) == (1, 0.2, 1e6)
        # One process and measurement noise for LQG and the Gaussian bootstrap
        # filter; the jump component is the only difference between the two
        # bootstrap rows.
        k, g, j = at["lqg"], at["lqr-bootstrap"], at["lqr-bootstrap-jumps"]
        assert (k.estimator, g.estimator) == ("kalman", "bootstrap")
        differ = {f for f, v in g.to_dict().items() if j.to_dict()[f] != v}
        assert differ == set(HIT_JUMPS)
        differ = {f for f, v in k.to_dict().items() if g.to_dict()[f] != v}
        assert differ == {"estimator"}
        assert g.estimator_jump_probability == 0.0
        assert (at["pf-variant"].controller, at["pf-variant"].estimator) == ("pf", "none")
    # No size makes debris where there is none.
    assert cells[Cell.loop(lqg, 0.0, "low")][0].debris_per_metre == 0.0


def test_the_estimators_k_study_shares_the_loops_default_cell():
    config = Config(seeds=2)
    k_study = ex.estimator_particle_scenarios(config)
    loop = ex.loop_scenarios(config)
    default = pf.Scenario().estimator_particles
    assert len(k_study) == sum(len(ks) for _, ks in config.estimator_study)
    for size, counts in config.estimator_study:
        assert default in counts
        for k in counts:
            cell = Cell.estimator_particles(ex.ESTIMATOR_LAW, k, size, ex.ESTIMATOR_NOISE)
            assert [s.estimator_particles for s in k_study[cell]] == [k] * 2
        at_default = Cell.estimator_particles(ex.ESTIMATOR_LAW, default, size, ex.ESTIMATOR_NOISE)
        assert k_study[at_default] == loop[Cell.loop(ex.ESTIMATOR_LAW, size, ex.ESTIMATOR_NOISE)]


def test_a_scenario_in_two_cells_runs_once():
    """run_batches runs each distinct Scenario once and gives every cell that
    holds it the same outcome; an episode is kept if any of its cells keeps it."""
    shared = [pf.Scenario(plant="analytic", controller="lqr", duration=0.4, seed=s) for s in (0, 1)]
    other = pf.Scenario(plant="analytic", controller="eom", duration=0.4)
    a = Cell(Study.SWEEP, LAWS["lqr"], gr.ENDLESS, debris_size=0.0)
    b = Cell(Study.LOOP, LAWS["lqr"], gr.ENDLESS, debris_size=0.0)
    c = Cell(Study.PAPER, LAWS["eom"], gr.PATCH, setting="eom_no_debris")
    batches = {a: shared, b: [shared[1], shared[0]], c: [other, other]}
    done: list[int] = []
    outcomes, kept = runner.run_batches(
        batches, threads=1, progress=done.append, keep=lambda cell, s: cell == b and s.seed == 0
    )
    assert sum(done) == 3  # three distinct Scenarios
    assert outcomes[b] == outcomes[a][::-1]
    assert outcomes[c][0] == outcomes[c][1]
    assert list(kept) == [b] and kept[b][0].scenario == shared[0]
    assert ex.count(batches.values()) == 6 and ex.count(batches.values(), unique=True) == 3


def _estimated(errors: np.ndarray) -> SimpleNamespace:
    """An episode-like record whose estimator is off by ``errors`` (rows x 4), the
    last row without an estimate (as at an episode's end)."""
    n = len(errors)
    truth = np.arange(4.0 * n).reshape(n, 4)
    est = truth + errors
    est[-1] = np.nan
    return SimpleNamespace(
        cart_position=truth[:, 0],
        cart_velocity=truth[:, 1],
        angle=truth[:, 2],
        angular_velocity=truth[:, 3],
        state_estimate=est,
    )


def test_the_estimators_rmse_per_state_and_pooled():
    errors = np.array([[1.0, 0.0, -2.0, 3.0], [-1.0, 0.0, 2.0, 4.0], [9.0, 9.0, 9.0, 9.0]])
    rmse, rows = oc.estimate_error(_estimated(errors))
    # The third row has no estimate.
    assert rows == 2
    assert rmse == pytest.approx((1.0, 0.0, 2.0, math.sqrt(12.5)))
    # Without an estimator (no such array, or nan throughout): nan over no rows.
    none, zero = oc.estimate_error(SimpleNamespace())
    assert zero == 0 and all(math.isnan(v) for v in none)
    # Pooled over episodes, by their rows: sqrt((2 * 1 + 1 * 16) / 3) on p.
    outs = [
        SimpleNamespace(estimate_rmse=(1.0, 0.0, 0.0, 0.0), estimate_rows=2),
        SimpleNamespace(estimate_rmse=(4.0, 0.0, 0.0, 0.0), estimate_rows=1),
        SimpleNamespace(estimate_rmse=(math.nan,) * 4, estimate_rows=0),
    ]
    assert st.pooled_rmse(outs)[0] == pytest.approx(math.sqrt(6.0))
    assert all(math.isnan(v) for v in st.pooled_rmse(outs[2:]))


def test_an_episodes_outcome_carries_its_estimators_error():
    s = pf.Scenario(
        plant="analytic",
        controller="lqr",
        estimator="kalman",
        sensor_noise=0.005,
        position_noise=0.001,
        duration=2.0,
    )
    e = pf.run_episode(s)
    o = oc.outcome(e)
    err = (
        e.state_estimate[:-1]
        - np.c_[e.cart_position, e.cart_velocity, e.angle, e.angular_velocity][:-1]
    )
    assert o.estimate_rows == len(e.time) - 1
    assert o.estimate_rmse == pytest.approx(tuple(np.sqrt(np.mean(err**2, axis=0))), rel=1e-12)
    # The angle's estimate is better than the sensor alone.
    assert o.estimate_rmse[2] < s.sensor_noise
    assert oc.outcome(pf.run_episode(s.replace(estimator="none"))).estimate_rows == 0


def test_the_bootstrap_intervals():
    rng = np.random.default_rng(1)
    x = rng.normal(1.0, 0.5, 40)
    lo, hi = st.bootstrap_mean_interval(x)
    assert lo < x.mean() < hi and hi - lo < 0.5
    # About 2 standard errors each side.
    assert (hi - lo) / 2 == pytest.approx(1.96 * x.std() / math.sqrt(40), rel=0.2)
    assert st.bootstrap_mean_interval(np.full(5, 0.25)) == (0.25, 0.25)
    assert all(math.isnan(v) for v in st.bootstrap_mean_interval(np.array([np.nan])))
    lo, hi = st.bootstrap_difference_interval(x + 1.0, x)
    assert lo < 1.0 < hi
    assert all(math.isnan(v) for v in st.bootstrap_difference_interval(x, np.array([])))


def _results_with(config, errors) -> Results:
    """Results that hold only Fig. 5's cells, each seed's error ``errors(cell)``."""
    cells = {}
    for law in runner.FIG5_LAWS:
        for ground in runner.PARTICLE_GROUNDS:
            cells.update(ex.particle_scenarios(config, law, ground))
    up = st.survival([_outcome(True)] * config.particle_seeds)
    return Results(
        config=config,
        settings=ex.paper_settings(config),
        survival=dict.fromkeys(cells, up),
        curves={},
        errors={c: errors(c) for c in cells},
        episodes={},
    )


def _outcome(survived: bool) -> oc.Outcome:
    """An episode's outcome: up for 20 s, or fallen at 1 s."""
    return oc.Outcome(
        survived=survived,
        end_time=20.0 if survived else 1.0,
        end_reason="duration" if survived else "fallen",
        duration=20.0,
        rms_angle=0.1,
        mean_estimation_error=math.nan,
        fraction_near_debris=0.0,
        final_distance=0.0,
    )


def test_fig5s_rule_needs_every_step_resolved_over_the_seeds():
    """The error must fall from each K to the next with a bootstrap interval above
    0: means that fall with overlapping spreads do not count."""
    config = Config(seeds=20)
    [fig5] = [c for c in claims.claims(config) if c.ref == "Fig. 5"]
    spread = np.random.default_rng(0).normal(0.0, 1.0, config.particle_seeds)

    def falls_by(step):
        def errors(cell):
            return 0.01 - step * config.particle_counts.index(cell.particles) + spread * 1e-3

        return errors

    clear = _results_with(config, falls_by(2e-3))
    blurred = _results_with(config, falls_by(1e-4))
    for ground in runner.PARTICLE_GROUNDS:
        assert fig5.rule(clear, "pf variant", ground)
        assert not fig5.rule(blurred, "pf variant", ground)
    # Its measure shows the paper's trials beside every seed.
    text = fig5.measure(clear, "pf variant", gr.ENDLESS)
    assert f"({config.particle_trials} trials)" in text
    assert f"({config.particle_seeds} seeds" in text


def _loop_results(config, up) -> Results:
    """Results holding only the loop's cells; ``up(cell)`` survivors of 20 each."""
    made = {}

    def survival(k):
        if k not in made:
            made[k] = st.survival([_outcome(i < k) for i in range(20)])
        return made[k]

    cells = ex.loop_scenarios(config)
    return Results(
        config=config,
        settings=ex.paper_settings(config),
        survival={c: survival(up(c)) for c in cells},
        curves={},
        errors={},
        episodes={},
    )


def test_the_loops_verdict_says_where_the_particle_filter_wins_or_loses():
    config = Config(seeds=20)
    n_cells = 2 * len(config.loop_sizes) * len(ex.NOISE_LEVELS)

    def kalman_wins(cell):
        return 20 if cell.law.name in ("lqr", "lqg") else 2

    text = report.loop_verdict(_loop_results(config, kalman_wins))
    assert text[0].startswith("**The particle filter does not make the LQR more robust")
    assert f"in none of the {n_cells} cells" in text[0]
    assert text[1].startswith(f"LQG survives significantly more often in {n_cells} of them")
    assert "lifts the bootstrap filter significantly at no size" in text[2]

    def jumps_win_at_5mm_low(cell):
        if cell.law.name == "lqr-bootstrap-jumps" and cell.debris_size == 0.005:
            return 19 if cell.noise == "low" else 12
        return 10

    text = report.loop_verdict(_loop_results(config, jumps_win_at_5mm_low))
    assert text[0] == (
        "**The particle filter makes the LQR more robust to debris than the Kalman filter "
        f"in 1 of {n_cells} cells**: LQR on the bootstrap filter with jumps at 5 mm, low "
        "noise (19/20 against 10/20)."
    )
    # 12/20 against 10/20 is within the intervals: not a win, nor a loss.
    assert not any("LQG survives" in line for line in text)
    assert "5 mm, low noise (19/20 against 10/20)" in text[1]
    assert text[2].endswith("at no size or level.")


def test_the_report_has_the_loop_section(tmp_path):
    """A quick run renders the section with both levels, every law and the K study."""
    config = Config.quick(seeds=2)
    batches = {
        **ex.loop_scenarios(config),
        **ex.estimator_particle_scenarios(config),
    }
    outcomes, _ = runner.run_batches(batches, threads=2)
    res = Results(
        config=config,
        settings=ex.paper_settings(config),
        survival={c: st.survival(v) for c, v in outcomes.items()},
        curves={},
        errors={
            c: runner.seed_errors(v)
            for c, v in outcomes.items()
            if c.study is Study.ESTIMATOR_PARTICLES
        },
        episodes={},
    )
    lines = report._loop(res)
    text = "\n".join(lines)
    assert "## Beyond the paper: the filters in the loop" in text
    for law in ex.LOOP_LAWS:
        assert f"| {law.label}" in text
    assert text.count("### ") == len(ex.NOISE_LEVELS) + 2  # the levels, verdict, K study
    # An estimator's cell shows its RMSE on the four states; the bound's none.
    row = next(line for line in lines if line.startswith("| LQG"))
    assert row.count("RMSE p ") == len(config.loop_sizes)
    bound = next(line for line in lines if "true state" in line and line.startswith("|"))
    assert "RMSE" not in bound
    from pfpendulum.paper.figures import loop_figure

    assert loop_figure(res, tmp_path).read_bytes()[:4] == b"\x89PNG"


def test_the_estimators_k_verdict():
    config = Config(seeds=20)
    cells = ex.estimator_particle_scenarios(config)

    def up(cell):
        if cell.debris_size == 0.0025:
            return {100: 5, 300: 11, 1000: 16}[cell.particles]
        return 0

    made = {k: st.survival([_outcome(i < k) for i in range(20)]) for k in (0, 5, 11, 16)}
    res = Results(
        config=config,
        settings=ex.paper_settings(config),
        survival={c: made[up(c)] for c in cells},
        curves={},
        errors={},
        episodes={},
    )
    small, large = report.estimator_k_verdict(res)
    assert small == (
        "At 2.5 mm, from K = 100 to 1000 significantly more survive: 5/20 to 16/20 "
        "(median ends 1.00 s, > 20 s, > 20 s)."
    )
    assert large.startswith(
        "At 5 mm, from K = 100 to 10000 survival does not change significantly: 0/20 to 0/20"
    )
