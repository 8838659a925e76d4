"""CompiledModel (issue 24): numba-compiled models that the core calls over
blocks of particles without the GIL, on several threads.

The Monte-Carlo tolerances: each comparison runs R independent filters (seeds
0..R-1) and compares means of per-run statistics with a z-score against the
runs' own spread, at 4 standard errors (a false alarm about once in 16 000
for a normal statistic). The seeds are fixed, so a test's outcome is too.
"""

from __future__ import annotations

import math
import pickle
import sys

import numpy as np
import pytest
from _reach import reached, reaches
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pfpendulum as pf
from pfpendulum import models

pytest.importorskip("numba")

LOG_2PI = math.log(2 * math.pi)
SV = {"mu": -1.02, "rho": 0.9702, "sigma": 0.178}  # particles' defaults


def sv_data(steps=100, seed=3):
    """StochVol observations, simulated in numpy."""
    rng = np.random.default_rng(seed)
    mu, rho, sigma = SV["mu"], SV["rho"], SV["sigma"]
    x = mu + sigma / math.sqrt(1 - rho**2) * rng.standard_normal()
    ys = []
    for _ in range(steps):
        ys.append(math.exp(x / 2) * rng.standard_normal())
        x = mu + rho * (x - mu) + sigma * rng.standard_normal()
    return np.array(ys)


class ProtocolStochVol:
    """The same model through the Python protocol (numpy)."""

    def __init__(self, mu, rho, sigma):
        self.mu, self.rho, self.sigma = mu, rho, sigma

    def initial(self, rng, n):
        return self.mu + self.sigma / math.sqrt(1 - self.rho**2) * rng.standard_normal((n, 1))

    def transition(self, t, x, rng):
        return self.mu + self.rho * (x - self.mu) + self.sigma * rng.standard_normal(x.shape)

    def log_likelihood(self, t, x, y):
        x = x[:, 0]
        return -0.5 * (LOG_2PI + x + y * y * np.exp(-x))


def z_score(a, b):
    a, b = np.asarray(a), np.asarray(b)
    se = math.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
    return (a.mean() - b.mean()) / se


# --- module-level callbacks (they pickle by reference) --------------------------


def ar_initial(params, z, u, out):
    out[0] = z[0]


def ar_transition(t, x_prev, params, z, u, out):
    out[0] = params[0] * x_prev[0] + params[1] * z[0]


def ar_log_likelihood(t, x, y, params):
    e = y[0] - x[0]
    return -0.5 * e * e


def ar_model(a=0.9, s=0.5):
    return pf.CompiledModel(
        ar_initial, ar_transition, ar_log_likelihood, state_dim=1, params=[a, s]
    )


# A transition that writes a chosen value into the state at step 2 (when
# params[4] is 1 or 3), and a log-likelihood that returns it at step 1 (when
# params[4] is 2 or 3): the fuzzed returns. The value is params[3] when
# params[2] is 0, else NaN, inf or -inf for 1, 2 or 3 (a parameter vector
# itself must be finite).
def fixed_transition(t, x_prev, params, z, u, out):
    c = params[2]
    v = params[3] if c == 0 else (math.nan if c == 1 else (math.inf if c == 2 else -math.inf))
    bad = t == 2 and (params[4] == 1 or params[4] == 3)
    out[0] = v if bad else params[0] * x_prev[0] + params[1] * z[0]


def fixed_log_likelihood(t, x, y, params):
    c = params[2]
    v = params[3] if c == 0 else (math.nan if c == 1 else (math.inf if c == 2 else -math.inf))
    bad = t == 1 and (params[4] == 2 or params[4] == 3)
    return v if bad else -0.5 * (y[0] - x[0]) ** 2


def fixed_model(value, where):
    """The model of the fixed callbacks that return ``value``: from the
    transition (``where`` 1), the log-likelihood (2) or both (3)."""
    if math.isnan(value):
        code = 1
    else:
        code = {math.inf: 2, -math.inf: 3}.get(value, 0)
    params = [0.9, 0.5, float(code), value if code == 0 else 0.0, float(where)]
    return pf.CompiledModel(
        ar_initial, fixed_transition, fixed_log_likelihood, state_dim=1, params=params
    )


def far_initial(params, z, u, out):
    out[0] = params[2] + params[3] * z[0]


def raising_transition(t, x_prev, params, z, u, out):
    out[int(params[0])] = 1.0  # out of bounds for params[0] >= 1


def dividing_log_likelihood(t, x, y, params):
    return 1.0 / (x[0] - x[0])


# --- the same model as the Python protocol --------------------------------------


def test_compiled_stochvol_agrees_with_the_protocol_model_within_monte_carlo_error():
    ys = sv_data()
    compiled = models.stochvol(**SV)
    protocol = ProtocolStochVol(**SV)
    runs = 30
    a = [pf.BootstrapFilter(compiled, n_particles=500, seed=s).run(ys) for s in range(runs)]
    b = [pf.BootstrapFilter(protocol, n_particles=500, seed=s).run(ys) for s in range(runs)]
    # The noise streams differ (the compiled model's come from the filter's
    # per-block generators, the protocol's from numpy), so the runs agree in
    # law, not in bits.
    assert abs(z_score([r.loglik for r in a], [r.loglik for r in b])) < 4
    for t in (0, 49, 99):
        za = [r.mean[t, 0] for r in a]
        zb = [r.mean[t, 0] for r in b]
        assert abs(z_score(za, zb)) < 4, t
    assert not np.array_equal(a[0].mean, b[0].mean)


@pytest.mark.parametrize("ess_threshold", [1.0, 0.5])
def test_linear_gaussian_model_matches_the_kalman_filter(ess_threshold):
    lg = pf.LinearGaussianModel(
        F=[[0.9, 0.1], [0.0, 0.95]],
        G=np.eye(2),
        H=[[1.0, 0.0]],
        Q=0.1 * np.eye(2),
        R=[[0.5]],
        m0=[0.0, 0.0],
        P0=np.eye(2),
    )
    _, ys = lg.simulate(100, seed=3)
    exact = pf.kalman_filter(lg, ys)
    model = models.linear_gaussian(lg)
    runs, k = 20, 2000
    results = [
        pf.BootstrapFilter(model, n_particles=k, ess_threshold=ess_threshold, seed=s).run(ys)
        for s in range(runs)
    ]
    if ess_threshold < 1:
        # The weights are carried between resamplings, and some steps do not
        # resample.
        assert not results[0].resampled[1:].all()
    # The likelihood estimate Z-hat is unbiased: E[Z-hat / Z] = 1.
    ratio = np.exp([r.loglik - exact.loglik for r in results])
    assert abs(ratio.mean() - 1) < 4 * ratio.std(ddof=1) / math.sqrt(runs)
    # The filtered means, standardised by the exact posterior sd: their
    # Monte-Carlo error is about sqrt(c / K) with an inflation c of a few
    # (resampling every step), under 0.05 at K = 2000; the RMS over the run
    # must stay within 3 times that.
    sd = np.sqrt(np.diagonal(exact.cov, axis1=1, axis2=2))
    z = (results[0].mean - exact.mean) / sd
    assert np.sqrt(np.mean(z**2)) < 0.15
    # And the variances, relative to the exact ones.
    var = np.diagonal(results[0].cov, axis1=1, axis2=2)
    assert np.median(np.abs(var / sd**2 - 1)) < 0.15


def cartpole_truth(steps=150, dt=0.02, seed=0):
    """A trajectory of eqs (3)-(4) by Euler steps through CartPole.derivatives,
    with process noise on the velocities, and its noisy (p, phi) readings."""
    plant = pf.CartPole()
    rng = np.random.default_rng(seed)
    forces = 2.0 * np.sin(0.1 * np.arange(steps))
    x = np.array([0.0, 0.0, 0.05, 0.0])
    states = [x]
    for t in range(1, steps):
        x = x + dt * np.asarray(plant.derivatives(x, forces[t - 1]))
        x[1] += 0.01 * rng.standard_normal()
        x[3] += 0.01 * rng.standard_normal()
        states.append(x)
    states = np.array(states)
    ys = np.c_[
        states[:, 0] + 0.001 * rng.standard_normal(steps),
        states[:, 2] + 0.005 * rng.standard_normal(steps),
    ]
    return forces, states, ys


def test_the_cartpole_model_steps_eqs_3_4_and_tracks_the_angle():
    forces, states, ys = cartpole_truth()
    # Without noise every particle follows the same Euler path: the model's
    # transition is x + dt * CartPole.derivatives(x, f), to rounding.
    still = models.cartpole(
        forces, 0.02, process_std=(0.0, 0.0), initial_mean=(0, 0, 0.05, 0), initial_std=(0,) * 4
    )
    mean = pf.BootstrapFilter(still, n_particles=8, seed=0).run(ys).mean
    plant, x = pf.CartPole(), np.array([0.0, 0.0, 0.05, 0.0])
    for t in range(1, len(ys)):
        x = x + 0.02 * np.asarray(plant.derivatives(x, forces[t - 1]))
        np.testing.assert_allclose(mean[t], x, rtol=1e-9, atol=1e-12)
    # With noise, the filter tracks the angle to within its sensor's 5 mrad.
    result = pf.BootstrapFilter(models.cartpole(forces, 0.02), n_particles=2000, seed=1).run(ys)
    rmse = np.sqrt(np.mean((result.mean[:, 2] - states[:, 2]) ** 2))
    assert rmse < 0.005


def test_stochvol_with_jumps_runs_and_its_jumps_widen_the_filtered_spread():
    ys = sv_data()
    plain = pf.BootstrapFilter(models.stochvol(**SV), n_particles=2000, seed=0).run(ys)
    jumps = models.stochvol_jumps(**SV, jump_probability=0.2, jump_std=1.0)
    assert jumps.noise == {
        "initial_normals": 1,
        "initial_uniforms": 0,
        "normals": 2,
        "uniforms": 1,
    }
    jumpy = pf.BootstrapFilter(jumps, n_particles=2000, seed=0).run(ys)
    assert np.median(jumpy.cov[:, 0, 0]) > 2 * np.median(plain.cov[:, 0, 0])
    off = pf.BootstrapFilter(
        models.stochvol_jumps(**SV, jump_probability=0.0), n_particles=2000, seed=0
    ).run(ys)
    # With no jump the law is StochVol's, with other noise draws.
    assert abs(off.loglik - plain.loglik) < 2


def test_moments_far_from_the_last_mean_are_taken_again_about_the_mean():
    # The first step's pivot is 0 and its particles sit at 1e6 with an sd of
    # 1e-3: the one-pass formula would lose every digit of the variance (and
    # could make it negative); the filter takes it again about the mean.
    model = pf.CompiledModel(
        far_initial, ar_transition, ar_log_likelihood, state_dim=1, params=[1.0, 1e-3, 1e6, 1e-3]
    )
    r = pf.BootstrapFilter(model, n_particles=4000, seed=2).run(np.full(3, np.nan))
    # 4000 draws: the sample variance is within 10 % of 1e-6 (its relative sd
    # is sqrt(2 / 4000) = 2.2 %), and the later steps add 1e-6 a step.
    assert r.cov[0, 0, 0] == pytest.approx(1e-6, rel=0.1)
    assert r.cov[2, 0, 0] == pytest.approx(3e-6, rel=0.1)
    assert r.mean[0, 0] == pytest.approx(1e6, abs=1e-4)


# --- threads, seeds, missing rows, pickling -------------------------------------


def test_the_bits_do_not_depend_on_the_thread_count():
    ys = sv_data(40)
    k = 3 * 2048 + 77  # several blocks, the last one short
    for scheme in pf.RESAMPLING_SCHEMES:
        runs = [
            pf.BootstrapFilter(
                models.stochvol(),
                n_particles=k,
                resampling=scheme,
                ess_threshold=0.6,
                seed=5,
                threads=threads,
            ).run(ys)
            for threads in (1, 2, 3, None)
        ]
        first = runs[0]
        assert first.resampled.any() and not first.resampled.all()
        for r in runs[1:]:
            for name in ("mean", "cov", "ess", "resampled"):
                assert np.array_equal(getattr(r, name), getattr(first, name)), (scheme, name)
            assert r.loglik == first.loglik


def test_a_run_is_a_pure_function_of_model_parameters_and_seed():
    ys = sv_data(30)
    f = pf.BootstrapFilter(ar_model(), n_particles=300, seed=9)
    a, b = f.run(ys), f.run(ys)
    assert np.array_equal(a.mean, b.mean) and a.loglik == b.loglik
    other_seed = pf.BootstrapFilter(ar_model(), n_particles=300, seed=10).run(ys)
    other_params = pf.BootstrapFilter(ar_model().with_params([0.8, 0.5]), n_particles=300, seed=9)
    assert other_seed.loglik != a.loglik
    assert other_params.run(ys).loglik != a.loglik


def test_missing_rows_predict_only():
    ys = sv_data(20)
    gaps = ys.copy()
    gaps[5:] = np.nan
    full = pf.BootstrapFilter(ar_model(), n_particles=400, seed=1).run(ys[:5])
    run = pf.BootstrapFilter(ar_model(), n_particles=400, seed=1).run(gaps)
    # A missing row adds log sum W = log 1 to the estimate.
    assert run.loglik == pytest.approx(full.loglik, abs=1e-9)
    np.testing.assert_array_equal(run.mean[:5], full.mean[:5])
    # Without resampling the weights are carried through the gap unchanged:
    # the ESS after the last observation stays, to rounding.
    carried = pf.BootstrapFilter(ar_model(), n_particles=400, ess_threshold=0.0, seed=1)
    r = carried.run(gaps)
    assert not r.resampled.any()
    np.testing.assert_allclose(r.ess[5:], r.ess[4], rtol=1e-9)
    assert r.ess[4] < 400 * 0.99  # the observed steps did move the weights


def test_without_resampling_the_likelihood_estimate_stays_unbiased():
    # Never resampling, over 15 steps (the weights degenerate beyond): the
    # carried log-weights (normalised by the last step's total) must give
    # E[Z-hat / Z] = 1 against the Kalman filter's exact likelihood.
    lg = pf.LinearGaussianModel(
        F=[[0.9]], G=[[1.0]], H=[[1.0]], Q=[[0.2]], R=[[0.5]], m0=[0.0], P0=[[1.0]]
    )
    _, ys = lg.simulate(15, seed=4)
    exact = pf.kalman_filter(lg, ys).loglik
    model = models.linear_gaussian(lg)
    runs = 40
    ratio = np.exp(
        [
            pf.BootstrapFilter(model, n_particles=2000, ess_threshold=0.0, seed=s).run(ys).loglik
            - exact
            for s in range(runs)
        ]
    )
    assert abs(ratio.mean() - 1) < 4 * ratio.std(ddof=1) / math.sqrt(runs)


def test_a_filter_over_a_compiled_model_pickles_and_resumes_its_runs():
    f = pf.BootstrapFilter(ar_model(), n_particles=500, seed=3, threads=2)
    g = pickle.loads(pickle.dumps(f))
    ys = sv_data(20)
    assert g.threads == 2 and g.model.params.tolist() == [0.9, 0.5]
    assert np.array_equal(g.run(ys).mean, f.run(ys).mean)
    assert "CompiledModel(ar_initial, ar_transition, ar_log_likelihood" in repr(f)
    # The repr, evaluated where the functions are defined, builds the filter.
    names = {"BootstrapFilter": pf.BootstrapFilter, "CompiledModel": pf.CompiledModel}
    again = eval(repr(f), {**globals(), **names})
    assert np.array_equal(again.run(ys).mean, f.run(ys).mean)


def test_a_model_of_local_functions_does_not_pickle_and_says_so():
    def initial(params, z, u, out):
        out[0] = z[0]

    model = pf.CompiledModel(initial, ar_transition, ar_log_likelihood, state_dim=1, params=[1, 1])
    with pytest.raises((pickle.PicklingError, AttributeError), match="initial"):
        pickle.dumps(pf.BootstrapFilter(model, seed=1))


def test_a_second_model_over_the_same_functions_compiles_nothing():
    a, b = ar_model(), ar_model(0.5, 0.1)
    for fa, fb in zip(a._compiled_kernel.cfuncs, b._compiled_kernel.cfuncs, strict=True):
        assert fa is fb


def test_a_run_releases_the_gil():
    # Another Python thread keeps running while a long compiled run does.
    import threading
    import time

    ys = sv_data(100)
    f = pf.BootstrapFilter(models.stochvol(), n_particles=200_000, seed=0, threads=1)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    f.run(ys)
    end = time.perf_counter()
    done.set()
    t.join()
    during = [x for x in ticks if start < x < end]
    # Held GIL: the counter would stop for the whole run (switch interval 5
    # ms at best, between chunks). Released: it ticks about once a ms.
    assert len(during) > 0.2 * (end - start) / 0.001


# --- errors ---------------------------------------------------------------------


def test_a_function_numba_cannot_compile_is_named_with_numbas_message():
    def opens_a_file(t, x_prev, params, z, u, out):
        out[0] = len(open("x").read())

    with pytest.raises(TypeError, match=r"transition: numba cannot compile .*opens_a_file.*") as e:
        pf.CompiledModel(ar_initial, opens_a_file, ar_log_likelihood, state_dim=1)
    assert "nopython" in str(e.value) or "Untyped" in str(e.value)


def test_a_transition_that_returns_its_state_is_told_to_write_it():
    def returns(t, x_prev, params, z, u, out):
        return x_prev

    with pytest.raises(TypeError, match="write the state into out and return None"):
        pf.CompiledModel(ar_initial, returns, ar_log_likelihood, state_dim=1)


def test_a_log_likelihood_of_the_wrong_shape_is_refused():
    def an_array(t, x, y, params):
        return x

    with pytest.raises(TypeError, match=r"log_likelihood: numba cannot compile .*an_array"):
        pf.CompiledModel(ar_initial, ar_transition, an_array, state_dim=1)


@pytest.mark.parametrize(
    ("value", "where", "match"),
    [
        (math.nan, 1, r"model\.transition: returned NaN for particle 0, component 0 at step 2"),
        (math.inf, 1, r"model\.transition: returned inf for particle 0, component 0 at step 2"),
        (math.nan, 2, r"model\.log_likelihood: returned NaN for particle 0 at step 1"),
        (math.inf, 2, r"model\.log_likelihood: returned inf for particle 0 at step 1"),
        (-math.inf, 2, r"model\.log_likelihood: returned -inf for every particle at step 1"),
    ],
)
def test_bad_returns_are_named_as_for_python_models(value, where, match):
    model = fixed_model(value, where)
    with pytest.raises(ValueError, match=match):
        pf.BootstrapFilter(model, n_particles=50, seed=0).run(np.zeros(5))


def test_an_exception_in_a_callback_is_raised_with_the_particle_and_step():
    model = pf.CompiledModel(
        ar_initial, raising_transition, ar_log_likelihood, state_dim=1, params=[1.0]
    )
    with pytest.raises(IndexError) as e:
        pf.BootstrapFilter(model, n_particles=5000, seed=0, threads=2).run(np.zeros(3))
    assert e.value.__notes__ == [
        "in model.transition (raising_transition) for particle 0 at step 1"
    ]
    model = pf.CompiledModel(ar_initial, ar_transition, dividing_log_likelihood, state_dim=1)
    with pytest.raises(ZeroDivisionError) as e:
        pf.BootstrapFilter(model, n_particles=10, seed=0).run(np.zeros(3))
    assert (
        "model.log_likelihood (dividing_log_likelihood) for particle 0 at step 0"
        in (e.value.__notes__[0])
    )


def test_without_numba_the_error_names_the_extra(monkeypatch):
    def fresh(t, x, y, params):
        return 0.0

    monkeypatch.setitem(sys.modules, "numba", None)
    with pytest.raises(ImportError, match=r"pip install 'pfpendulum\[numba\]'"):
        pf.CompiledModel(ar_initial, ar_transition, fresh, state_dim=1)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"state_dim": 0}, ValueError, r"state_dim: must lie in \[1"),
        ({"state_dim": True}, TypeError, "state_dim: must be an int"),
        ({"state_dim": 1.0}, TypeError, "state_dim: must be an int"),
        ({"state_dim": 1, "normals": -1}, ValueError, r"normals: must lie in \[0"),
        ({"state_dim": 1, "uniforms": 2**40}, ValueError, "uniforms: must lie in"),
        ({"state_dim": 1, "initial_normals": "2"}, TypeError, "initial_normals: must be an int"),
        ({"state_dim": 1, "params": [1.0, math.nan]}, ValueError, r"params\[1\]: must be finite"),
        ({"state_dim": 1, "params": [[1.0]]}, ValueError, "params: must be 1-D"),
        ({"state_dim": 1, "params": "ab"}, TypeError, "params: must be a 1-D sequence"),
        ({"state_dim": 1, "params": [True]}, TypeError, "params: must be floats"),
    ],
)
def test_bad_construction_is_named(kwargs, error, match):
    with pytest.raises(error, match=match):
        pf.CompiledModel(ar_initial, ar_transition, ar_log_likelihood, **kwargs)


def test_threads_are_checked_and_refused_for_models_that_cannot_use_them():
    with pytest.raises(ValueError, match="threads: must be at least 1"):
        pf.BootstrapFilter(ar_model(), threads=0)
    with pytest.raises(TypeError, match="threads"):
        pf.BootstrapFilter(ar_model(), threads="2")
    with pytest.raises(ValueError, match="threads: only a CompiledModel runs on several"):
        pf.BootstrapFilter(ProtocolStochVol(**SV), threads=2)
    assert pf.BootstrapFilter(ProtocolStochVol(**SV), threads=1).threads == 1
    with pytest.raises(TypeError, match="initial: must be a function"):
        pf.CompiledModel(3, ar_transition, ar_log_likelihood, state_dim=1)


def half_transition(t, x_prev, params, z, u, out):
    out[0] = x_prev[0] + z[0]  # out[1] is never written


def rare_initial(params, z, u, out):
    if z[0] > 3.0:  # about 1 particle in 740
        raise ValueError("too far out")
    out[0] = z[0]


def writes_params(t, x_prev, params, z, u, out):
    params[0] = 0.0
    out[0] = x_prev[0]


def test_a_component_left_unwritten_is_reported():
    model = pf.CompiledModel(
        ar_initial2, half_transition, ar_log_likelihood, state_dim=2, initial_normals=2
    )
    with pytest.raises(
        ValueError,
        match=r"model\.transition: returned NaN for particle 0, "
        r"component 1 at step 1.*is every component written",
    ):
        pf.BootstrapFilter(model, n_particles=10, seed=0).run(np.zeros(3))


def ar_initial2(params, z, u, out):
    out[0] = z[0]
    out[1] = z[1]


def test_the_first_failing_particle_is_named_whatever_the_thread_count():
    model = pf.CompiledModel(rare_initial, ar_transition, ar_log_likelihood, state_dim=1)
    named = set()
    for threads in (1, 2, 3):
        with pytest.raises(ValueError, match="too far out") as e:
            pf.BootstrapFilter(model, n_particles=3 * 2048, seed=7, threads=threads).run([0.0])
        named.add(e.value.__notes__[0])
    assert len(named) == 1
    (note,) = named
    assert note.startswith("in model.initial (rare_initial) for particle ")


def test_the_inputs_are_read_only():
    with pytest.raises(TypeError, match=r"transition: numba cannot compile .*writes_params"):
        pf.CompiledModel(ar_initial, writes_params, ar_log_likelihood, state_dim=1)


def test_params_are_the_models_own():
    p = np.array([0.9, 0.5])
    model = pf.CompiledModel(ar_initial, ar_transition, ar_log_likelihood, state_dim=1, params=p)
    p[0] = 0.1  # the caller's array stays writable, and the model keeps its copy
    assert model.params.tolist() == [0.9, 0.5]
    with pytest.raises(ValueError, match="read-only"):
        model.params[0] = 0.0


def test_an_observation_of_the_wrong_length_is_refused():
    with pytest.raises(ValueError, match=r"ys: shape mismatch: the model observes rows of 1"):
        pf.BootstrapFilter(models.stochvol(), n_particles=10, seed=0).run(np.zeros((5, 2)))
    with pytest.raises(ValueError, match=r"ys: shape mismatch: the model observes rows of 2"):
        pf.BootstrapFilter(models.cartpole(np.zeros(4)), n_particles=10, seed=0).run(np.zeros(5))


def test_an_edited_function_is_compiled_again():
    def loglik(t, x, y, params):
        return -0.5 * (y[0] - x[0]) ** 2

    def wider(t, x, y, params):
        return -0.125 * (y[0] - x[0]) ** 2

    ys = sv_data(10)
    a = pf.BootstrapFilter(
        pf.CompiledModel(ar_initial, ar_transition, loglik, state_dim=1, params=[0.9, 0.5]), seed=1
    ).run(ys)
    loglik.__code__ = wider.__code__  # as an editor's reload does
    b = pf.BootstrapFilter(
        pf.CompiledModel(ar_initial, ar_transition, loglik, state_dim=1, params=[0.9, 0.5]), seed=1
    ).run(ys)
    assert a.loglik != b.loglik


# --- fuzzing --------------------------------------------------------------------

finite_or_not = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0]),
)


def mostly(valid, *invalid):
    """``valid`` in two draws of three, else one of ``invalid``: Hypothesis
    weighs the branches of ``one_of`` by their simplicity, not evenly, so the
    branch is drawn first, from a uniform choice."""
    return st.sampled_from([True, True, False]).flatmap(
        lambda ok: valid if ok else st.one_of(*invalid)
    )


# A draw is valid with probability about 2/3 x 2/3 x 2/3 (state_dim,
# normals, params), 0.3: some 44 of the 150 examples. The floors are a tenth
# of the examples each.
@reaches(success=15, refused=15)
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    state_dim=mostly(st.integers(1, 6), st.integers(-2, 0), st.just(True), st.floats(0, 3)),
    normals=mostly(st.integers(0, 4), st.integers(-2, -1), st.just(2**20), st.just("1")),
    params=mostly(
        st.lists(st.floats(-1e300, 1e300), max_size=4),
        st.lists(finite_or_not, min_size=1, max_size=4).filter(
            lambda v: not all(math.isfinite(x) for x in v)
        ),
        st.just([[1.0]]),
    ),
)
def test_fuzz_the_constructor(state_dim, normals, params):
    try:
        model = pf.CompiledModel(
            ar_initial,
            ar_transition,
            ar_log_likelihood,
            state_dim=state_dim,
            normals=normals,
            params=params,
        )
    except (TypeError, ValueError) as e:
        assert str(e).split(":")[0] in {
            "state_dim",
            "normals",
            "initial_normals",
        } or str(e).startswith("params")
        reached("refused")
        return
    assert model.state_dim == state_dim and model.params.tolist() == params
    reached("success")


# Two in three draws of `value` are finite and ordinary; the others are
# NaN, infinite or 1e308 (whose states or moments overflow). Floors: a fifth
# of the 60 examples each.
@reaches(success=12, refused=12)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    value=st.one_of(
        st.floats(-50, 50),
        st.floats(-50, 50),
        st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308]),
    ),
    where=st.integers(1, 3),
    k=st.integers(1, 300),
    threads=st.sampled_from([1, 2]),
)
def test_fuzz_the_callbacks_returns(value, where, k, threads):
    model = fixed_model(value, where)
    f = pf.BootstrapFilter(model, n_particles=k, seed=1, threads=threads)
    try:
        r = f.run(np.zeros(6))
    except ValueError as e:
        assert str(e).startswith(("model.transition", "model.log_likelihood", "model:", "ys:"))
        reached("refused")
        return
    assert np.all(np.isfinite(r.mean)) and np.all(np.isfinite(r.cov))
    assert math.isfinite(r.loglik) and np.all((r.ess >= 1 - 1e-9) & (r.ess <= k + 1e-9))
    reached("success")


def test_the_readmes_compiled_example_runs(capsys):
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = text[text.index("### Your own model, compiled") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {"__name__": "readme"})
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "True True"
    assert math.isfinite(float(lines[1]))
