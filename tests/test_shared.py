"""SharedLikelihoodFilter from Python: section IV of the paper."""

import numpy as np
import pytest

import pfpendulum as pf


def test_defaults_are_the_papers_setting():
    f = pf.SharedLikelihoodFilter()
    assert f.n_particles == 500 and f.n_sets == 2
    p = f.particles
    assert p.shape == (500, 2)
    # Step 1, eqs (7)-(8): uniform in [0, 0.5] and [0, 10].
    assert 0.0 <= p[:, 0].min() and p[:, 0].max() <= 0.5
    assert 0.0 <= p[:, 1].min() and p[:, 1].max() <= 10.0
    assert np.allclose(f.weights, 1 / 500)
    # Step 1 draws them uniformly over the whole of each range: the Kolmogorov-
    # Smirnov distance to U(0, 0.5) and U(0, 10) of 500 draws exceeds 0.1 with
    # probability 1e-4 (2 exp(-2 · 500 · 0.1²)), while a range a fifth too short
    # (or shifted by a fifth) is 0.2 away. Fixed seeds: the check cannot flake.
    for seed in range(3):
        p = pf.SharedLikelihoodFilter(seed=seed).particles
        for column, high in [(0, 0.5), (1, 10.0)]:
            u = np.sort(p[:, column]) / high
            i = np.arange(1, 501)
            assert max(np.max(i / 500 - u), np.max(u - (i - 1) / 500)) < 0.1, (seed, column)
    # The rest of the setting, as the paper (K, r's ranges) and the docstring
    # (the noise it leaves open, systematic resampling) give it: a filter given
    # these values runs as the default one, bit for bit; changing any one changes it.
    stated = {
        "n_particles": 500,
        "ranges": [(0.0, 0.5), (0.0, 10.0)],
        "process_std": (0.01, 0.2),
        "observation_std": 0.02,
        "resampling": "systematic",
    }
    ys = 0.2 + 0.05 * np.sin(np.arange(40) * 0.3)
    default = pf.SharedLikelihoodFilter(seed=6).run(ys)
    assert np.array_equal(default, pf.SharedLikelihoodFilter(**stated, seed=6).run(ys))
    for name, value in [
        ("ranges", [(0.0, 0.5), (0.0, 9.0)]),
        ("process_std", (0.01, 0.3)),
        ("observation_std", 0.03),
        ("resampling", "stratified"),
    ]:
        changed = pf.SharedLikelihoodFilter(**{**stated, name: value}, seed=6).run(ys)
        assert not np.array_equal(default, changed), name


def test_step_and_run_shapes_and_equivalence():
    ys = 0.2 + 0.05 * np.sin(np.arange(60) * 0.1)
    a = pf.SharedLikelihoodFilter(seed=4)
    b = pf.SharedLikelihoodFilter(seed=4)
    est = a.run(ys)
    assert est.shape == (60, 2) and est.dtype == np.float64
    stepped = np.array([b.step(y) for y in ys])
    assert np.array_equal(est, stepped)
    assert a.steps == 60
    assert np.array_equal(a.particles, b.particles)
    assert np.array_equal(a.weights, b.weights)


def test_particles_and_weights_describe_the_estimate():
    """After a step the columns are sorted (rank-aligned sets), the weights are
    the likelihood of y under set 0, and each estimate is weights @ column."""
    f = pf.SharedLikelihoodFilter(n_particles=1000, observation_std=0.03, seed=2)
    for y in [0.1, 0.15, 0.2, 0.22]:
        est = f.step(y)
        p, w = f.particles, f.weights
        assert np.all(np.diff(p, axis=0) >= 0)
        lik = np.exp(-0.5 * ((y - p[:, 0]) / 0.03) ** 2)
        assert np.allclose(w, lik / lik.sum(), rtol=1e-9, atol=1e-15)
        assert np.allclose(w @ p, est, rtol=1e-12)


def test_tracks_a_slowly_varying_observation():
    """With σ_p = 0.01 and σ_y = 0.02 the steady-state filtered sd of a random
    walk is about 0.009; an estimate of a smooth, noiseless signal must stay
    within a few of those, once the uniform prior is forgotten."""
    t = np.arange(400)
    ys = 0.25 + 0.1 * np.sin(t * 0.02)
    est = pf.SharedLikelihoodFilter(seed=0).run(ys)
    err = np.abs(est[50:, 0] - ys[50:])
    assert err.max() < 0.03 and err.mean() < 0.01


def test_hidden_estimate_is_the_hidden_quantile_at_the_observed_rank():
    """Section IV: f̂ is estimated through the shared weights alone. The weights
    peak at y's rank among the φ̂ (uniform on [0, 0.5] at first); sharing puts
    them on the same rank of f̂ (uniform on [0, 10]), so y = 0.4 (rank 0.8)
    gives f̂ near 8 and y = 0.1 (rank 0.2) near 2, within ±1 (the weights span
    ranks ±2σ_y/0.5 = ±0.08 and the noise of f̂ is 0.2)."""
    for seed in range(5):
        hi = pf.SharedLikelihoodFilter(n_particles=5000, seed=seed).step(0.4)[1]
        lo = pf.SharedLikelihoodFilter(n_particles=5000, seed=seed).step(0.1)[1]
        assert abs(hi - 8.0) < 1.0 and abs(lo - 2.0) < 1.0


def test_missing_and_far_off_observations_stay_finite():
    f = pf.SharedLikelihoodFilter(seed=1)
    out = f.run([0.2, np.nan, np.nan, 1e6, -1e300, 0.2])
    assert np.all(np.isfinite(out))
    assert np.all(np.isfinite(f.particles)) and np.all(np.isfinite(f.weights))
    g = pf.SharedLikelihoodFilter(seed=1)
    g.step(0.2)
    g.step(np.nan)
    assert np.allclose(g.weights, 1 / 500)


def test_infinite_observation_is_an_error_and_changes_nothing():
    f = pf.SharedLikelihoodFilter(seed=1)
    f.run([0.2, 0.21])
    before = f.particles, f.weights, f.steps
    with pytest.raises(ValueError, match=r"^y"):
        f.step(np.inf)
    with pytest.raises(ValueError, match=r"^ys"):
        f.run([0.2, -np.inf])
    assert np.array_equal(f.particles, before[0]) and f.steps == before[2]


def test_determinism_and_seeds():
    ys = np.full(30, 0.3)
    a = pf.SharedLikelihoodFilter(seed=11).run(ys)
    assert np.array_equal(a, pf.SharedLikelihoodFilter(seed=11).run(ys))
    assert not np.array_equal(a, pf.SharedLikelihoodFilter(seed=12).run(ys))


def test_more_hidden_sets():
    """Each hidden set is weighted through its own ranks (the loop for more than
    one hidden set). After the first step the weights peak at y's rank r among
    the observed set, uniform on [0, 1] (so r = y, 10 σ_y from either end), and
    hidden set s, uniform on [a, b] with its own noise (every quantile used
    lies 8 σ_s or more inside its ends), is expected at its quantile
    a + r (b - a). In mid-range (y = 0.5) that is also the plain mean, so
    y = 0.8 and 0.3. The error: the rank where set 0 meets y and set s's value
    at a rank each fluctuate by the order statistics' sd sqrt(r (1 - r) / K),
    independently, so the estimate's sd is at most (b - a) sqrt(2 r (1 - r) / K)
    (0.97 of it measured over 300 seeds). Each of 8 seeds within 5 of those,
    their mean within 5 / sqrt(8); and each estimate is weights @ its column."""
    k, seeds = 4000, 8
    ranges = [(0, 1), (0, 10), (-1, 1), (100, 300)]
    for y in (0.8, 0.3):
        expected = np.array([a + y * (b - a) for a, b in ranges])
        sd = np.array([(b - a) * np.sqrt(2 * y * (1 - y) / k) for a, b in ranges])
        z = []
        for seed in range(seeds):
            f = pf.SharedLikelihoodFilter(
                n_particles=k, ranges=ranges, process_std=[0.01, 0.1, 0.05, 2.0], seed=seed
            )
            est = f.step(y)
            assert est.shape == (4,) and f.particles.shape == (k, 4)
            assert np.allclose(f.weights @ f.particles, est, rtol=1e-12)
            z.append((est[1:] - expected[1:]) / sd[1:])
        z = np.array(z)
        assert np.all(np.abs(z) < 5), (y, z)
        assert np.all(np.abs(z.mean(axis=0)) < 5 / np.sqrt(seeds)), (y, z.mean(axis=0))


def test_hidden_sets_spread_by_their_own_noise_under_missing_observations():
    """NaN observations only predict (no weighting, no resampling), and nothing
    bounds the walk, so after n steps each set's K particles have variance
    w²/12 + n σ² exactly in law (w its range's width, σ its own noise): for the
    paper's setting 0.5²/12 + n 0.01² and 100/12 + n 0.2², and their mean is
    the range's middle. Tolerance: the sample variance of K iid values has sd
    sqrt((μ4 - σ⁴ (K - 3)/(K - 1)) / K), with uniform-plus-normal
    μ4 = w⁴/80 + 6 (w²/12)(n σ²) + 3 (n σ²)²; within 5 of it at each of
    n = 10, ..., 50 (for the hidden set at K = 10^5, an sd of 0.036 against
    the 2.0 that 50 steps add)."""
    k = 100_000
    f = pf.SharedLikelihoodFilter(n_particles=k, seed=3)
    for n in range(10, 51, 10):
        est = f.run(np.full(10, np.nan))[-1]
        assert np.all(f.weights == 1 / k)
        p = f.particles
        for s, (width, sigma) in enumerate([(0.5, 0.01), (10.0, 0.2)]):
            walk = n * sigma**2
            var = width**2 / 12 + walk
            mu4 = width**4 / 80 + 6 * (width**2 / 12) * walk + 3 * walk**2
            var_sd = np.sqrt((mu4 - var**2 * (k - 3) / (k - 1)) / k)
            assert abs(p[:, s].var(ddof=1) - var) < 5 * var_sd, (n, s, p[:, s].var(ddof=1), var)
            assert abs(p[:, s].mean() - width / 2) < 5 * np.sqrt(var / k)
            assert est[s] == pytest.approx(p[:, s].mean(), rel=1e-12)


def _uniform_start_loglik(ys, a, b, sp, sy):
    """The exact log p(y) of the shared filter's observed set: u ~ U[a, b],
    x_0 = u + sp ε_0 (its first step predicts), x_t = x_{t-1} + sp ε_t,
    y_t = x_t + sy η_t, NaN rows missing. Given u, y ~ N(u 1, Σ) with
    Σ_ts = sp² (min(t, s) + 1) + sy² [t = s]; in u that is a Gaussian of
    precision λ = 1ᵀΣ⁻¹1 about û = 1ᵀΣ⁻¹y / λ, so
    p(y) = N(y; û 1, Σ) sqrt(2π/λ) [Φ(√λ (b - û)) - Φ(√λ (a - û))] / (b - a)."""
    import math

    seen = ~np.isnan(ys)
    t, y = np.arange(len(ys))[seen], ys[seen]
    cov = sp**2 * (np.minimum.outer(t, t) + 1) + sy**2 * np.eye(len(t))
    inv_ones = np.linalg.solve(cov, np.ones(len(t)))
    lam = inv_ones.sum()
    u_hat = inv_ones @ y / lam
    d = y - u_hat
    _, logdet = np.linalg.slogdet(cov)
    gauss = -0.5 * (len(t) * np.log(2 * np.pi) + logdet + d @ np.linalg.solve(cov, d))

    def phi(z):
        return 0.5 * (1 + math.erf(z / math.sqrt(2)))

    mass = phi(math.sqrt(lam) * (b - u_hat)) - phi(math.sqrt(lam) * (a - u_hat))
    return gauss + 0.5 * np.log(2 * np.pi / lam) + np.log(mass) - np.log(b - a)


@pytest.mark.parametrize(
    "a, b, sp, sy, u, bounds_matter",
    [(-5.0, 5.0, 0.1, 0.1, 0.3, False), (0.0, 0.5, 0.01, 0.02, 0.49, True)],
)
def test_loglik_is_the_exact_log_likelihood_of_the_random_walk(a, b, sp, sy, u, bounds_matter):
    """loglik = sum over observed t of log (1/K) sum_k N(y_t; x̂_t^k, sy²): the
    bootstrap estimate for the observed set alone (sorting permutes it, sharing
    leaves it alone), whose model starts uniform on set 0's range. Its exact
    log-likelihood is _uniform_start_loglik. On [-5, 5] with the data near 0
    the range's ends do not matter, and that equals the Kalman log-likelihood
    from a diffuse prior N(0, V), plus ½ log(2π V) - log(b - a) (within 1e-6
    at V = 1e8); in the paper's setting, the walk starting at 0.49 of [0, 0.5],
    they do (the Kalman value is off by many standard errors) and only the
    exact one fits.

    The likelihood estimate is unbiased, so with the R = 16 runs' L_r about
    normal, their mean sits var/2 below the exact value: mean + var/2 - exact
    has standard error sqrt(var/R + var²/(2 (R - 1))), and must be within 5."""
    rng = np.random.default_rng(1)
    x = u + np.cumsum(sp * rng.standard_normal(60))
    ys = x + sy * rng.standard_normal(60)
    ys[25] = np.nan  # missing: no update, no term
    exact = _uniform_start_loglik(ys, a, b, sp, sy)
    v = 1e8
    diffuse = pf.LinearGaussianModel(
        [[1.0]], [[1.0]], [[1.0]], [[sp**2]], [[sy**2]], [(a + b) / 2], [[v + sp**2]]
    )
    kalman = pf.kalman_filter(diffuse, ys).loglik + 0.5 * np.log(2 * np.pi * v) - np.log(b - a)
    lls = []
    for seed in range(16):
        f = pf.SharedLikelihoodFilter(
            n_particles=2000,
            ranges=[(a, b), (0, 10)],
            process_std=[sp, 0.2],
            observation_std=sy,
            seed=seed,
        )
        f.run(ys)
        lls.append(f.loglik)
    lls = np.array(lls)
    runs, var = len(lls), lls.var(ddof=1)
    se = np.sqrt(var / runs + var**2 / (2 * (runs - 1)))
    assert abs(lls.mean() + var / 2 - exact) < 5 * se, (lls.mean(), var, exact)
    if bounds_matter:
        assert abs(lls.mean() + var / 2 - kalman) > 5 * se
    else:
        assert abs(kalman - exact) < 1e-6


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_particles": 0}, "n_particles"),
        ({"n_particles": -5}, "n_particles"),
        ({"ranges": [(1.0, 0.0), (0.0, 1.0)]}, "ranges[0]"),
        ({"ranges": [(0.0, np.nan), (0.0, 1.0)]}, "ranges[0]"),
        ({"ranges": [(0.0, 1.0), (0.0, np.inf)]}, "ranges[1]"),
        ({"ranges": [(0.0, 1.0)], "process_std": [0.1]}, "ranges"),
        ({"ranges": [(0, 1), (0, 1), (0, 1)]}, "process_std"),
        ({"process_std": [0.1]}, "process_std"),
        ({"process_std": [0.1, -1.0]}, "process_std[1]"),
        ({"process_std": [np.nan, 0.1]}, "process_std[0]"),
        ({"observation_std": 0.0}, "observation_std"),
        ({"observation_std": np.nan}, "observation_std"),
        ({"resampling": "nope"}, "resampling"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_arguments_are_value_errors_naming_the_argument(kwargs, name):
    pattern = "^" + name.replace("[", r"\[").replace("]", r"\]")
    with pytest.raises(ValueError, match=pattern):
        pf.SharedLikelihoodFilter(**kwargs)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_particles": 2.5}, "n_particles"),
        ({"seed": "x"}, "seed"),
        ({"process_std": "ab"}, "process_std"),
    ],
)
def test_wrong_types_are_type_errors_naming_the_argument(kwargs, name):
    with pytest.raises(TypeError, match="^" + name):
        pf.SharedLikelihoodFilter(**kwargs)


def test_extreme_settings_are_refused_so_no_output_can_be_nan():
    """Regression (review): bounds whose width overflows panicked; σ_y so large
    or small that 1/σ_y² under- or overflows gave NaN weights; process noise of
    1e308 overflowed the particles. Magnitudes are capped at 1e100."""
    for kwargs, name in [
        ({"ranges": [(-1e308, 1e308), (0, 1)]}, r"ranges\[0\]"),
        ({"observation_std": 1e200}, "observation_std"),
        ({"observation_std": 1e-160}, "observation_std"),
        ({"process_std": [0.01, 1e308]}, r"process_std\[1\]"),
        ({"n_particles": 10**12}, "n_particles"),
        ({"n_particles": 2**32}, "n_particles: must be at most 4294967295"),
    ]:
        with pytest.raises(ValueError, match="^" + name):
            pf.SharedLikelihoodFilter(**kwargs)
    f = pf.SharedLikelihoodFilter(observation_std=1e50)
    assert np.all(np.isfinite(f.step(1e308)))


def test_ranges_accept_lists_and_arrays():
    a = pf.SharedLikelihoodFilter(ranges=[[0, 1], [0, 2]], process_std=[0.1, 0.1], seed=1)
    b = pf.SharedLikelihoodFilter(ranges=np.array([[0, 1], [0, 2]]), process_std=[0.1, 0.1], seed=1)
    assert np.array_equal(a.particles, b.particles)
    with pytest.raises(ValueError, match=r"^ranges"):
        pf.SharedLikelihoodFilter(ranges=[])


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: pf.SharedLikelihoodFilter(resampling=5), "resampling"),
        (lambda: pf.SharedLikelihoodFilter(observation_std="x"), "observation_std"),
        (lambda: pf.SharedLikelihoodFilter().step("x"), "y"),
        (lambda: pf.resample([0.5, 0.5], 5), "scheme"),
    ],
)
def test_scalar_type_errors_name_the_argument(call, name):
    with pytest.raises(TypeError, match="^" + name):
        call()


def test_ctrl_c_interrupts_a_long_run(tmp_path):
    """Regression (review): a long run ignored SIGINT. It now stops between
    chunks of steps and leaves the filter after its last whole step."""
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "run.py"
    script.write_text(
        "import sys, numpy as np, pfpendulum as pf\n"
        "f = pf.SharedLikelihoodFilter(n_particles=200_000)\n"
        "print('ready', flush=True)\n"
        "try:\n"
        "    f.run(np.full(10**6, 0.2))\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', f.steps, flush=True)\n"
        "    sys.exit(0)\n"
        "sys.exit(3)\n"
    )
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0 and out.startswith("interrupted")
    assert 0 < int(out.split()[1]) < 10**6


# --- pickling, copying, seeds, repr -------------------------------------------------


@pytest.mark.parametrize(
    "k, how", [(300, "pickle"), (300, "copy"), (300, "deepcopy"), (20_000, "pickle")]
)
def test_a_saved_filter_resumes_bit_for_bit(k, how):
    """Pickled (or copied) mid-run, a filter continues exactly as the one that
    was never interrupted: the particles, the pending ancestors of step 7 and
    the generator's state all come along. K = 20 000 takes the large-set path
    (the sort fused into the noise loop); a NaN observation before the save
    leaves no ancestors pending."""
    import copy
    import pickle

    save = {
        "pickle": lambda f: pickle.loads(pickle.dumps(f)),
        "copy": copy.copy,
        "deepcopy": copy.deepcopy,
    }[how]
    ys = 0.2 + 0.05 * np.sin(np.arange(24) * 0.3)
    for cut, missing_before_cut in [(0, False), (11, False), (11, True)]:
        ys_run = ys.copy()
        if missing_before_cut:
            ys_run[cut - 1] = np.nan
        whole = pf.SharedLikelihoodFilter(n_particles=k, seed=5)
        expected = whole.run(ys_run)
        first = pf.SharedLikelihoodFilter(n_particles=k, seed=5)
        head = first.run(ys_run[:cut])
        resumed = save(first)
        assert resumed.steps == cut and resumed.loglik == first.loglik
        assert np.array_equal(resumed.particles, first.particles)
        assert np.array_equal(resumed.weights, first.weights)
        assert np.array_equal(resumed.estimate, first.estimate)
        tail = resumed.run(ys_run[cut:])
        assert np.array_equal(np.vstack([head, tail]), expected)
        assert resumed.loglik == whole.loglik
        assert np.array_equal(resumed.particles, whole.particles)
        # The copy is independent: the original has not moved.
        assert first.steps == cut


def test_seed_none_draws_fresh_entropy_and_is_recorded():
    """seed=None means fresh OS entropy, as numpy's default_rng(None): two such
    filters differ. The drawn seed is recorded, so the run can be repeated
    and the filter pickles exactly."""
    import pickle

    ys = np.full(10, 0.25)
    a, b = pf.SharedLikelihoodFilter(), pf.SharedLikelihoodFilter(seed=None)
    assert a.seed != b.seed
    assert not np.array_equal(a.particles, b.particles)
    again = pf.SharedLikelihoodFilter(seed=a.seed)
    assert np.array_equal(again.run(ys), a.run(ys))
    a.step(0.3)
    c = pickle.loads(pickle.dumps(a))
    assert np.array_equal(c.run(ys), a.run(ys))


def test_int_seeds_repeat():
    ys = np.full(10, 0.25)
    assert np.array_equal(
        pf.SharedLikelihoodFilter(seed=2**64 - 1).run(ys),
        pf.SharedLikelihoodFilter(seed=2**64 - 1).run(ys),
    )
    assert pf.SharedLikelihoodFilter(seed=np.uint64(7)).seed == 7


def test_repr_is_the_construction_in_python():
    f = pf.SharedLikelihoodFilter(
        n_particles=200,
        ranges=[(-1.0, 1.0), (0.0, 1e-5), (2.0, 3.0)],
        process_std=[0.01, 1e-7, 0.5],
        observation_std=0.25,
        resampling="residual",
        seed=9,
    )
    text = repr(f)
    assert text.startswith(
        "SharedLikelihoodFilter(n_particles=200, ranges=[(-1.0, 1.0), (0.0, 1e-05)"
    )
    g = eval(text, {"SharedLikelihoodFilter": pf.SharedLikelihoodFilter})
    assert repr(g) == text
    assert np.array_equal(g.particles, f.particles)


@pytest.mark.parametrize(
    "change, name, exc",
    [
        (lambda s: s.update(ancestors=np.full(300, 300, np.uint32)), "state.ancestors", ValueError),
        (
            lambda s: s.update(ancestors=np.arange(300)[::-1].astype(np.uint32)),
            "state.ancestors",
            ValueError,
        ),
        (
            lambda s: s.update(ancestors=np.arange(300, dtype=np.int64)),
            "state.ancestors",
            TypeError,
        ),
        (lambda s: s.update(rng=(0, 0, 0, 0)), "state.rng", ValueError),
        (lambda s: s.update(rng=(1, 2, 3)), "state.rng", ValueError),
        (lambda s: s.update(sets=np.zeros((2, 299))), "state.sets", ValueError),
        (lambda s: s.update(sets=np.full((2, 300), np.nan)), r"state.sets\[0\]", ValueError),
        (lambda s: s.update(weights=-np.ones(300)), "state.weights", ValueError),
        (lambda s: s.update(loglik=np.nan), "state.loglik", ValueError),
        (lambda s: s.update(format=2), "state.format", ValueError),
        (lambda s: s.pop("steps"), "state", ValueError),
    ],
)
def test_a_tampered_state_is_refused_by_name(change, name, exc):
    f = pf.SharedLikelihoodFilter(n_particles=300, seed=1)
    f.step(0.2)
    cls, args, state = f.__reduce__()
    assert state["ancestors"] is not None
    change(state)
    g = cls(*args)
    with pytest.raises(exc, match="^" + name):
        g.__setstate__(state)
    with pytest.raises(TypeError, match=r"^state"):
        g.__setstate__([1, 2])


def test_getters_under_a_memory_limit_raise_memory_error(tmp_path):
    """Regression (issue 9): .particles and .weights allocated their copies
    outside the fallible path, so under a memory limit the interpreter aborted
    (SIGABRT). With the address space capped just above what the filter holds,
    each getter must raise MemoryError and the filter keep working."""
    script = tmp_path / "limit.py"
    script.write_text(
        "import resource, numpy as np, pfpendulum as pf\n"
        "f = pf.SharedLikelihoodFilter(n_particles=4 * 10**6, seed=1)\n"
        "f.step(0.2)\n"
        "pages = int(open('/proc/self/statm').read().split()[0])\n"
        "vm = pages * resource.getpagesize()\n"
        "resource.setrlimit(resource.RLIMIT_AS, (vm + 16 * 2**20, resource.RLIM_INFINITY))\n"
        "for name in ['particles', 'weights']:\n"
        "    try:\n"
        "        getattr(f, name)\n"
        "        print(name, 'allocated')\n"
        "    except MemoryError as e:\n"
        "        assert str(e).startswith(name), e\n"
        "        print(name, 'MemoryError')\n"
        "print('estimate', f.estimate.shape)\n"
    )
    import subprocess
    import sys

    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:3] == [
        "particles MemoryError",
        "weights MemoryError",
        "estimate (2,)",
    ]
