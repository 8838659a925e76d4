"""Output feedback (issue 22): the position sensor, the measurement, and the
Kalman estimator in the loop (LQG)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import pfpendulum as pf

ROOT = Path(__file__).resolve().parents[1]
LOW_NOISE = {"sensor_noise": 0.005, "position_noise": 0.001}
LQG = {"controller": "lqr", "estimator": "kalman", **LOW_NOISE}
PF_LQR = {**LQG, "estimator": "bootstrap"}


def true_state(e: pf.Episode) -> np.ndarray:
    return np.c_[e.cart_position, e.cart_velocity, e.angle, e.angular_velocity]


def test_the_measurement_is_the_two_sensors_readings_drawn_once_a_step():
    s = pf.Scenario(plant="analytic", controller="lqr", seed=3, **LOW_NOISE)
    sim = pf.Simulator(s)
    y = sim.measure()
    assert y.shape == (2,) and np.array_equal(y, sim.measure())
    assert y[1] == sim.observe()
    e = pf.run_episode(s)
    # The recorded measurement is the simulator's, and a step whose
    # measurement nobody asked for draws it all the same: the noise of row 2
    # is the episode's though the forces (and so the states) differ.
    assert np.array_equal(y, e.measurement[0])
    sim.step(0.0)
    sim.step(0.0)
    noise = sim.measure() - sim.state[[0, 2]]
    recorded = e.measurement[2] - [e.cart_position[2], e.angle[2]]
    np.testing.assert_allclose(noise, recorded, rtol=1e-9, atol=1e-15)
    # The noise: about position_noise from the true p. The sample standard
    # deviation of the n = 1000 rows has relative error 1/sqrt(2n) = 0.022:
    # a bound of 5 of them.
    assert e.end_reason == "duration" and len(e) == 1001
    err = (e.measured_position - e.cart_position)[:-1]
    assert abs(err.std() / 0.001 - 1) < 5 / np.sqrt(2 * 1000)
    assert np.array_equal(e.measurement[:, 0], e.measured_position, equal_nan=True)


def test_no_position_noise_reads_p_exactly_and_changes_no_other_bit():
    s = pf.Scenario(plant="world", controller="pf", duration=2.0, sensor_noise=0.01, seed=4)
    plain = pf.run_episode(s)
    assert np.array_equal(plain.measured_position[:-1], plain.cart_position[:-1])
    noisy = pf.run_episode(pf.Scenario(**{**s.to_dict(), "position_noise": 0.01}))
    # The position sensor's stream is its own: the angle readings, the law
    # and the trajectory are the same, bit for bit.
    for name in ["observed_angle", "force", "angle", "angle_estimate", "force_estimate"]:
        assert np.array_equal(getattr(plain, name), getattr(noisy, name), equal_nan=True), name
    assert not np.array_equal(plain.measured_position, noisy.measured_position)


def test_lqg_holds_the_pole_on_every_seed_and_tracks_phi_better_than_the_sensor():
    # The bar: the analytic plant without debris, 20 seeds at the
    # lower noise level, every one up for 20 s, and phi's estimation RMSE
    # below sensor_noise.
    eps = pf.run_episodes([pf.Scenario(plant="analytic", seed=i, **LQG) for i in range(20)])
    assert [e.end_reason for e in eps] == ["duration"] * 20
    for e in eps:
        err = (e.state_estimate - true_state(e))[:-1]
        rmse = np.sqrt(np.mean(err**2, axis=0))
        assert rmse[2] < LOW_NOISE["sensor_noise"], rmse
        assert rmse[0] < LOW_NOISE["position_noise"], rmse
    assert np.isnan(eps[0].estimator_ess).all()


def test_a_loop_of_simulator_estimator_and_controller_is_run_episode():
    for plant in ["analytic", "world"]:
        s = pf.Scenario(plant=plant, duration=3.0, seed=7, **LQG)
        e = pf.run_episode(s)
        sim, est, law = pf.Simulator(s), pf.Estimator(s), pf.Controller(s)
        force, forces, estimates = None, [], []
        while not sim.done:
            x_hat = est.update(sim.measure(), force)
            force = law.act(x_hat, sim.observe())
            forces.append(force)
            estimates.append(x_hat)
            sim.step(force)
        assert np.array_equal(np.array(forces), e.force[:-1])
        assert np.array_equal(np.array(estimates), e.state_estimate[:-1])
        assert sim.end_reason == e.end_reason


def test_a_python_controller_reads_the_estimate_and_the_measurement_alone():
    s = pf.Scenario(plant="analytic", duration=2.0, seed=2, **LQG)
    reference = pf.run_episode(s)
    law = pf.Controller(s)
    seen = []

    def f(x_hat, y):
        seen.append((x_hat.copy(), y.copy()))
        return law.act(x_hat, y[1])

    e = pf.run_episode(s, controller=f)
    assert np.array_equal(e.force, reference.force, equal_nan=True)
    assert np.array_equal(np.array([x for x, _ in seen]), reference.state_estimate[:-1])
    assert np.array_equal(np.array([y for _, y in seen]), reference.measurement[:-1])
    # Without an estimator it reads the true state and the angle, as before.
    calls = []
    pf.run_episode(
        pf.Scenario(plant="analytic", controller="lqr", duration=0.1),
        controller=lambda x, a: calls.append((x.copy(), a)) or 0.0,
    )
    assert np.isscalar(calls[0][1]) and calls[0][0][2] == 0.1


def test_reruns_are_bit_identical_and_seeds_differ():
    s = pf.Scenario(plant="world", debris_layout="endless", duration=5.0, seed=11, **LQG)
    a, b = pf.run_episode(s), pf.run_episode(s)
    assert a == b
    c = pf.run_episode(pf.Scenario(**{**s.to_dict(), "seed": 12}))
    assert not np.array_equal(a.state_estimate, c.state_estimate, equal_nan=True)


def test_the_estimator_object_refuses_misuse_by_name_and_is_unchanged():
    est = pf.Estimator(pf.Scenario(**LQG))
    with pytest.raises(ValueError, match=r"^force:"):
        est.update([0.0, 0.1], 1.0)  # the first update has no force before it
    first = est.update([0.0, 0.1])
    with pytest.raises(ValueError, match=r"^force:"):
        est.update([0.0, 0.1])
    for y, match in [([0.0], "^y: shape"), ([np.nan, 0.0], "^y:"), ([0.0, np.inf], "^y:")]:
        with pytest.raises(ValueError, match=match):
            est.update(y, 0.0)
    with pytest.raises(TypeError, match=r"^force"):
        est.update([0.0, 0.1], "1")
    est.reset()
    assert np.array_equal(est.update([0.0, 0.1]), first)
    a, b = est.linear_model
    assert a.shape == (4, 4) and b.shape == (4,)
    with pytest.raises(ValueError, match=r"^scenario:"):
        pf.Estimator(pf.Scenario(controller="lqr"))


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"controller": "pf", "estimator": "kalman", **LOW_NOISE}, "estimator"),
        ({"controller": "eom", "estimator": "kalman", **LOW_NOISE}, "estimator"),
        (
            {"controller": "lqr", "estimator": "kalman", "sensor_noise": 0.01},
            "estimator_position_std",
        ),
        (
            {"controller": "lqr", "estimator": "kalman", "position_noise": 0.01},
            "estimator_angle_std",
        ),
        ({"estimator": "particles"}, "estimator"),
        ({"position_noise": -1.0}, "position_noise"),
        ({"position_noise": np.nan}, "position_noise"),
        ({**LQG, "estimator_angle_std": 0.0}, "estimator_angle_std"),
        ({**LQG, "estimator_process_std": (0.0, -1.0, 0.0, 0.0)}, "estimator_process_std"),
        ({**LQG, "estimator_initial_std": (0.0, 0.0, np.inf, 0.0)}, "estimator_initial_std"),
    ],
)
def test_bad_estimator_settings_are_refused_by_name(fields, name):
    # A tuple field names the element: estimator_process_std[1].
    with pytest.raises(ValueError, match=rf"^{name}(\[\d\])?:"):
        pf.Scenario(**fields)


def test_named_measurement_noise_replaces_the_sensors():
    # A noiseless sensor is refused without a named std, and accepted with one.
    s = pf.Scenario(
        plant="analytic",
        controller="lqr",
        estimator="kalman",
        estimator_position_std=0.001,
        estimator_angle_std=0.005,
        duration=2.0,
    )
    e = pf.run_episode(s)
    assert e.end_reason == "duration"
    assert np.array_equal(e.measured_position[:-1], e.cart_position[:-1])


def test_the_default_process_noise_is_what_its_script_measures():
    spec = importlib.util.spec_from_file_location(
        "estimator_noise", ROOT / "docs" / "estimator_noise.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    q = pf.Scenario().estimator_process_std
    assert q == module.default_process_std()
    assert module.round_up(1.03e-4) == 2e-4 and module.round_up(9.0e-7) == 9e-7
    # The selection's two facts, on 4 seeds (the script runs 20): at the
    # default both filters hold the undisturbed pole at the high noise level,
    # and a hundredth of it starves the particle filter (1 of 20 held at
    # 10 q0 in the script's run).
    seeds, high = range(4), module.NOISE_LEVELS["high"]
    assert module.holds(q, "kalman", high, seeds) == 4
    assert module.holds(q, "bootstrap", high, seeds) == 4
    assert module.holds(module.scaled(q, 0.01), "bootstrap", high, seeds) <= 1


# --- the bootstrap estimator ---

MODERATE_Q = (1e-3, 1e-2, 1e-3, 1e-2)


def test_the_bootstrap_estimator_converges_to_the_kalman_filter_in_the_near_linear_regime():
    # Gaussian noise and small angles (the LQR keeps |phi| <= 0.1): the
    # nonlinear model is nearly the linear one, so the bootstrap estimate
    # tends to the Kalman one as K grows, its Monte-Carlo error shrinking as
    # 1/sqrt(K). Both filters read the same measurements and forces (an LQG
    # episode's). Measured in units of the Kalman posterior's standard
    # deviation, the RMS difference over the episode was 0.058-0.13 at
    # K = 1000 and 0.029-0.063 at K = 4000 (seeds 0-2): the ratio 2 that
    # 1/sqrt(K) predicts, and no bias that stays as K grows. Bounds: at
    # K = 4000 below 0.15 (a bias of a seventh of the posterior's spread
    # would fail), and the ratio between 1.4 and 2.9 (what 1/sqrt(K) gives,
    # 2, within the spread of a ratio of RMS over 1000 correlated steps).
    s = pf.Scenario(plant="analytic", seed=0, **{**LQG, "estimator_process_std": MODERATE_Q})
    e = pf.run_episode(s)

    def rms_z(k: int, seed: int) -> np.ndarray:
        kalman = pf.Estimator(s)
        boot = pf.Estimator(
            pf.Scenario(
                **{**s.to_dict(), "estimator": "bootstrap", "estimator_particles": k, "seed": seed}
            )
        )
        z, force = [], None
        for row in range(len(e) - 1):
            xk = kalman.update(e.measurement[row], force)
            xb = boot.update(e.measurement[row], force)
            z.append((xb - xk) / np.sqrt(np.diag(kalman.covariance)))
            force = e.force[row]
        return np.sqrt(np.mean(np.square(z), axis=0))

    for seed in (0, 1):
        small, large = rms_z(1000, seed), rms_z(4000, seed)
        assert (large < 0.15).all(), large
        assert ((small / large > 1.4) & (small / large < 2.9)).all(), small / large


def test_lqr_on_the_bootstrap_filter_runs_reruns_bit_for_bit_and_records_the_ess():
    s = pf.Scenario(
        plant="analytic",
        estimator="bootstrap",
        estimator_process_std=MODERATE_Q,
        seed=5,
        **LOW_NOISE,
        controller="lqr",
        estimator_particles=300,
    )
    a, b = pf.run_episode(s), pf.run_episode(s)
    assert a == b and a.end_reason == "duration"
    ess = a.estimator_ess[:-1]
    assert ((ess >= 1) & (ess <= 300)).all()
    # A run that resamples below half of K: the ESS dips under 150 and
    # recovers.
    assert ess.min() < 150 < ess.max()
    # Another seed draws other particles (the estimator's stream is the seed's).
    c = pf.run_episode(pf.Scenario(**{**s.to_dict(), "seed": 6}))
    assert not np.array_equal(a.estimator_ess, c.estimator_ess, equal_nan=True)


def test_an_estimator_draws_from_its_own_stream_and_changes_nothing_else():
    # With no force at all, the estimator only watches: the plant, the
    # sensors' readings and everything recorded but the estimates are the
    # run without it, bit for bit.
    plain = pf.Scenario(plant="world", controller="none", seed=8, **LOW_NOISE)
    watched = pf.Scenario(
        **{**plain.to_dict(), "estimator": "bootstrap", "estimator_particles": 200}
    )
    a, b = pf.run_episode(plain), pf.run_episode(watched)
    for name in pf.Episode.__dict__:
        if name.startswith(("estimat", "state_estimate", "_")) or name in {"scenario", "to_dict"}:
            continue
        va, vb = getattr(a, name), getattr(b, name)
        if isinstance(va, np.ndarray):
            assert np.array_equal(va, vb, equal_nan=True), name
    assert np.isfinite(b.state_estimate[:-1]).all() and np.isnan(a.state_estimate).all()


def test_the_bootstrap_estimator_object_resets_to_the_same_draws():
    s = pf.Scenario(estimator_particles=100, **PF_LQR)
    est = pf.Estimator(s)
    ys = [[0.0, 0.1], [0.001, 0.098], [0.002, 0.095]]
    first = [est.update(ys[0])] + [est.update(y, 1.0) for y in ys[1:]]
    cov = est.covariance
    assert cov.shape == (4, 4) and np.allclose(cov, cov.T) and (np.diag(cov) > 0).all()
    assert est.linear_model is None and 1 <= est.ess <= 100
    est.reset()
    again = [est.update(ys[0])] + [est.update(y, 1.0) for y in ys[1:]]
    assert np.array_equal(np.array(first), np.array(again))


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"estimator_particles": 0}, "estimator_particles"),
        ({"estimator_particles": 2**40}, "estimator_particles"),
        ({"estimator_substeps": 0}, "estimator_substeps"),
        ({"estimator_integrator": "leapfrog"}, "estimator_integrator"),
        ({"estimator_jump_probability": 1.5}, "estimator_jump_probability"),
        ({"estimator_jump_probability": np.nan}, "estimator_jump_probability"),
        ({"estimator_jump_std": (-0.1, 1.0)}, "estimator_jump_std"),
        ({"estimator_resampling": "best"}, "estimator_resampling"),
        ({"estimator_ess_threshold": 2.0}, "estimator_ess_threshold"),
    ],
)
def test_bad_bootstrap_settings_are_refused_by_name(fields, name):
    with pytest.raises(ValueError, match=rf"^{name}(\[\d\])?:"):
        pf.Scenario(**PF_LQR, **fields)


def test_a_bootstrap_estimator_that_would_run_for_hours_is_refused_by_the_cost_model():
    with pytest.raises(ValueError, match=r"^duration:.*estimator_particles"):
        pf.Scenario(estimator_particles=5_000_000, duration=2000.0, **PF_LQR)
    # The same K over a short episode is accepted.
    pf.Scenario(estimator_particles=5_000_000, duration=0.1, **PF_LQR)


def test_the_readmes_output_feedback_example_runs_and_holds(capsys):
    import re

    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Output feedback") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[:2] for line in lines] == [
        ["kalman", "duration"],
        ["bootstrap", "duration"],
    ]


# --- fuzzing the estimator's API ---

from _reach import reached, reaches  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

MODERATE = st.floats(-10.0, 10.0)
WRONG_Y = st.sampled_from(
    [
        [np.nan, 0.0],
        [0.0, np.inf],
        [-np.inf, 0.0],
        [0.0],
        [0.0, 0.0, 0.0],
        [[0.0, 0.0]],
        "ab",
        [0.0, True],
        None,
        1e400,
    ]
)
WRONG_FORCE = st.sampled_from([np.nan, np.inf, -np.inf, "1", True, [1.0], 10**400])


@st.composite
def estimator_calls(draw):
    """An estimator (either kind, K small), a valid sequence of updates, and
    one update made wrong: a bad measurement or a bad force, or a force
    where none may be or none where one must be."""
    kind = draw(st.sampled_from(["kalman", "bootstrap"]))
    s = pf.Scenario(**{**LQG, "estimator": kind, "estimator_particles": draw(st.integers(1, 64))})
    steps = draw(
        st.lists(st.tuples(MODERATE, st.floats(-1.0, 1.0), MODERATE), min_size=1, max_size=6)
    )
    how = draw(st.sampled_from(["y", "force", "first with force", "later without force"]))
    wrong = {
        "y": (draw(WRONG_Y), 1.0, "y"),
        "force": ([0.0, 0.1], draw(WRONG_FORCE), "force"),
        "first with force": ([0.0, 0.1], 1.0, "force"),
        "later without force": ([0.0, 0.1], None, "force"),
    }[how]
    return s, steps, how, wrong


@reaches(updated=180, refused=180)  # every example runs both branches: floors 9/10 of 200
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(estimator_calls())
def test_an_estimator_updates_any_valid_sequence_and_refuses_the_wrong_argument_by_name(call):
    s, steps, how, (y_bad, f_bad, name) = call
    est = pf.Estimator(s)
    force = None
    for p, phi, f in steps:
        x = est.update([p, phi], force)
        assert x.shape == (4,) and np.isfinite(x).all()
        assert np.isfinite(est.covariance).all()
        force = f
    reached("updated")
    before = est.covariance.copy()
    if how == "first with force":
        est.reset()
        before = est.covariance.copy()
    args = (y_bad, f_bad if how != "later without force" else None)
    with pytest.raises((ValueError, TypeError)) as refused:
        est.update(*args)
    assert str(refused.value).startswith(name), (args, refused.value)
    # Nothing changed: the covariance is the one before, and a valid update
    # still runs.
    assert np.array_equal(est.covariance, before)
    est.update([0.0, 0.1], None if how == "first with force" else 0.0)
    reached("refused")
