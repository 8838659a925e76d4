"""BootstrapFilter over state-space models written in Python (pf.StateSpaceModel):
the protocol, particles' models through from_particles, missing observations,
the ESS and resampling record, and what the filter does with bad callbacks."""

import pickle
import re
import traceback

import numpy as np
import pytest
from _reach import reached, reaches
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pfpendulum as pf

try:  # in the [test] extra; without it only its own tests are skipped
    import particles
    from particles import state_space_models as ssms
except ImportError:  # pragma: no cover
    particles = ssms = None
needs_particles = pytest.mark.skipif(particles is None, reason="particles is not installed")

Q, R, P0 = 0.1, 0.5, 1.0


class RandomWalk:
    """x_0 ~ N(0, P0), x_t = x_{t-1} + N(0, Q), y_t = x_t + N(0, R): the protocol,
    vectorised with numpy, drawing only from the filter's ``rng``."""

    def __init__(self):
        self.calls = {"initial": 0, "transition": 0, "log_likelihood": 0}
        self.seen = []

    def initial(self, rng, n):
        self.calls["initial"] += 1
        return np.sqrt(P0) * rng.standard_normal((n, 1))

    def transition(self, t, x, rng):
        self.calls["transition"] += 1
        return x + np.sqrt(Q) * rng.standard_normal(x.shape)

    def log_likelihood(self, t, x, y):
        self.calls["log_likelihood"] += 1
        self.seen.append((t, x.shape, x.dtype, y))
        return -0.5 * (np.log(2 * np.pi * R) + (y - x[:, 0]) ** 2 / R)


def linear_gaussian():
    return pf.LinearGaussianModel([[1.0]], [[1.0]], [[1.0]], [[Q]], [[R]], [0.0], [[P0]])


def observations(steps, seed=5):
    return linear_gaussian().simulate(steps, seed=seed)[1][:, 0]


# --- the protocol against the exact filter ---------------------------------------------


def test_python_random_walk_agrees_with_kalman_within_monte_carlo_error():
    """The means and the log-likelihood of a Python model against the Kalman filter.

    The Monte Carlo error is measured over R = 8 seeds, not assumed: at each step,
    (mean over runs - exact) / (sd over runs / sqrt(R)) is Student-t with 7
    degrees of freedom (mean square 7/5 = 1.4) when the filter is unbiased (its
    O(1/K) bias is negligible at K = 2000). The mean square of the 40 statistics
    must stay below 2.5 and every |t| below 10: wrong weights, a broken
    resampling or a transition applied twice miss by far more.

    The log-likelihood estimate is unbiased on the natural scale, so on the log
    scale its mean lies below the exact value by about half its variance (a
    delta-method bias, 0.5 var); the mean over the runs, corrected by that, must
    lie within 4 standard errors (sd / sqrt(R)) of the exact value.
    """
    ys = observations(40)
    exact = pf.kalman_filter(linear_gaussian(), ys)
    runs = [pf.BootstrapFilter(RandomWalk(), n_particles=2000, seed=s).run(ys) for s in range(8)]
    means = np.array([r.mean[:, 0] for r in runs])
    stat = (means.mean(0) - exact.mean[:, 0]) / (means.std(0, ddof=1) / np.sqrt(len(runs)))
    assert np.mean(stat**2) < 2.5 and np.max(np.abs(stat)) < 10, stat
    ll = np.array([r.loglik for r in runs])
    var = ll.var(ddof=1)
    gap = ll.mean() + 0.5 * var - exact.loglik
    assert abs(gap) < 4 * np.sqrt(var / len(runs)) + 1e-9, (ll, exact.loglik)


def test_python_model_is_called_once_a_step_with_the_whole_array():
    ys = observations(15)
    ys[[4, 9]] = np.nan
    m = RandomWalk()
    res = pf.BootstrapFilter(m, n_particles=300, seed=1).run(ys)
    assert m.calls == {"initial": 1, "transition": 14, "log_likelihood": 13}
    assert res.mean.shape == (15, 1) and res.cov.shape == (15, 1, 1)
    steps = [t for t, *_ in m.seen]
    assert steps == [t for t in range(15) if t not in (4, 9)]
    assert all(shape == (300, 1) and dtype == np.float64 for _, shape, dtype, _ in m.seen)
    # 1-D ys: y is a float, ys[t].
    assert all(isinstance(y, float) and y == ys[t] for t, _, _, y in m.seen)


def test_two_dimensional_ys_give_each_row_as_an_array():
    ys = np.column_stack([observations(6), observations(6, seed=8)])
    ys[2, 1] = np.nan  # one NaN makes the whole row missing

    class Two(RandomWalk):
        def log_likelihood(self, t, x, y):
            self.seen.append((t, y))
            return -0.5 * ((y[0] - x[:, 0]) ** 2 + (y[1] - x[:, 0]) ** 2) / R

    m = Two()
    pf.BootstrapFilter(m, n_particles=50, seed=1).run(ys)
    assert [t for t, _ in m.seen] == [0, 1, 3, 4, 5]
    for t, y in m.seen:
        assert isinstance(y, np.ndarray) and y.shape == (2,) and np.array_equal(y, ys[t])


# --- missing observations, the ESS and the resampling record --------------------------


@pytest.mark.parametrize("kind", ["python", "linear"])
def test_a_nan_row_means_predict_only_for_every_model(kind):
    """With no resampling (ess_threshold 0), a step that is not weighed keeps the
    weights, so its ESS is the previous one (up to rounding); the next observed
    step reweighs. The log-likelihood of the steps before a gap is that of the
    run up to the gap: the missing step adds log sum W = 0."""
    model = RandomWalk() if kind == "python" else linear_gaussian()
    ys = observations(12)
    ys[6] = np.nan
    f = pf.BootstrapFilter(model, n_particles=500, ess_threshold=0.0, seed=2)
    res = f.run(ys)
    assert res.ess[6] == pytest.approx(res.ess[5], rel=1e-9)
    assert res.ess[7] != pytest.approx(res.ess[6], rel=1e-6)
    assert not res.resampled.any()
    assert f.run(ys[:7]).loglik == pytest.approx(f.run(ys[:6]).loglik, abs=1e-12)
    # Predicted, not held: the spread grows through the gap (Q > 0 is added).
    assert res.cov[6, 0, 0] > res.cov[5, 0, 0]
    # Nothing observed: uniform weights throughout, ESS = K, log-likelihood 0.
    empty = f.run(np.full(5, np.nan))
    assert np.allclose(empty.ess, 500, rtol=1e-12) and abs(empty.loglik) < 1e-12


@pytest.mark.parametrize("kind", ["python", "linear"])
@pytest.mark.parametrize("threshold", [0.0, 0.5, 0.9, 1.0])
def test_resampled_follows_the_ess_rule(kind, threshold):
    """Step t resamples first iff t > 0 and ESS_{t-1} < ess_threshold · K (always
    at threshold 1); both arrays are read-only, of length T."""
    model = RandomWalk() if kind == "python" else linear_gaussian()
    k = 200
    res = pf.BootstrapFilter(model, n_particles=k, ess_threshold=threshold, seed=3).run(
        observations(30)
    )
    expected = np.concatenate([[False], (res.ess[:-1] < threshold * k) | (threshold >= 1.0)])
    assert res.resampled.dtype == np.bool_ and np.array_equal(res.resampled, expected)
    assert np.all((res.ess >= 1 - 1e-9) & (res.ess <= k * (1 + 1e-12)))
    with pytest.raises(ValueError):
        res.resampled[0] = True
    if 0 < threshold < 1:
        assert 0 < res.resampled.sum() < 29  # the rule is exercised both ways


def test_kalman_results_have_no_particle_record():
    res = pf.kalman_filter(linear_gaussian(), observations(4))
    assert res.ess is None and res.resampled is None


# --- particles' models, unchanged ------------------------------------------------------


@needs_particles
@pytest.mark.parametrize("native_normal", [True, False])
def test_from_particles_stochvol_matches_particles_own_filter(native_normal):
    """Same model, same algorithm (bootstrap, systematic resampling at every step,
    N = 500): the two log-likelihood estimates have the same law, so the
    difference of their means over R = 6 seeds each, over its standard error
    sqrt(var_a / R + var_b / R), is about standard normal (Welch, ~10 degrees
    of freedom); |z| < 4.5 fails by chance about once in a thousand, a wrong
    PY or a misaligned xp by many standard errors. The filtered means must
    agree likewise, in mean square over the steps (< 2.5, as above)."""
    sv = ssms.StochVol()
    np.random.seed(11)  # particles simulates from np.random
    _, data = sv.simulate(30)
    ys = np.array(data, dtype=float).ravel()
    seeds = range(6)
    model = pf.from_particles(sv, native_normal=native_normal)
    ours = [pf.BootstrapFilter(model, n_particles=500, seed=s).run(ys) for s in seeds]
    theirs = []
    for s in seeds:
        np.random.seed(100 + s)
        alg = particles.SMC(
            fk=ssms.Bootstrap(ssm=sv, data=data),
            N=500,
            resampling="systematic",
            ESSrmin=1.0,
            collect=[particles.collectors.Moments()],
            verbose=False,
        )
        alg.run()
        theirs.append((alg.logLt, np.array([m["mean"] for m in alg.summaries.moments])))
    a = np.array([r.loglik for r in ours])
    b = np.array([ll for ll, _ in theirs])
    z = (a.mean() - b.mean()) / np.sqrt(a.var(ddof=1) / 6 + b.var(ddof=1) / 6)
    assert abs(z) < 4.5, (a, b)
    ma = np.array([r.mean[:, 0] for r in ours])
    mb = np.array([m for _, m in theirs])
    zs = (ma.mean(0) - mb.mean(0)) / np.sqrt(ma.var(0, ddof=1) / 6 + mb.var(0, ddof=1) / 6)
    assert np.mean(zs**2) < 2.5, zs


@needs_particles
def test_from_particles_passes_xp_row_for_row():
    """StochVolLeverage's PY depends on x_{t-1}: the xp handed to PY must be the
    parents of x, row for row (None at t = 0), as in particles."""
    seen = []

    class Spy(ssms.StochVolLeverage):
        def PX(self, t, xp):
            d = super().PX(t, xp)
            seen.append(("PX", t, xp.copy()))
            return d

        def PY(self, t, xp, x):
            seen.append(("PY", t, None if xp is None else xp.copy(), x.copy()))
            return super().PY(t, xp, x)

    m = Spy(phi=-0.5)
    res = pf.BootstrapFilter(pf.from_particles(m), n_particles=64, seed=4).run([0.1, -0.3, 0.2])
    assert np.all(np.isfinite(res.mean)) and np.isfinite(res.loglik)
    assert seen[0][0] == "PY" and seen[0][2] is None and seen[0][3].shape == (64,)
    for px, py in zip(seen[1::2], seen[2::2], strict=True):
        assert px[0] == "PX" and py[0] == "PY" and px[1] == py[1]
        assert np.array_equal(px[2], py[2])


@needs_particles
def test_from_particles_runs_are_a_function_of_the_filter_seed():
    """Native normals draw from the filter's rng; particles' own rvs draw from
    np.random, which by default each run seeds from the filter's rng. Either
    way runs repeat whatever np.random's state was. With native_normal and
    seed_global_rng both False, runs depend on np.random instead."""
    sv = ssms.StochVol()
    ys = [0.5, -0.2, 1.1, 0.0, -0.7]
    for native in (True, False):
        f = pf.BootstrapFilter(pf.from_particles(sv, native_normal=native), n_particles=100, seed=7)
        np.random.seed(1)
        a = f.run(ys)
        np.random.seed(2)
        b = f.run(ys)
        assert np.array_equal(a.mean, b.mean) and a.loglik == b.loglik
        other = pf.BootstrapFilter(f.model, n_particles=100, seed=8).run(ys)
        assert a.loglik != other.loglik
    g = pf.BootstrapFilter(
        pf.from_particles(sv, seed_global_rng=False, native_normal=False), n_particles=100, seed=7
    )
    np.random.seed(3)
    c = g.run(ys)
    np.random.seed(3)
    d = g.run(ys)
    np.random.seed(4)
    e = g.run(ys)
    assert c.loglik == d.loglik and c.loglik != e.loglik
    # Native normals never touch np.random.
    np.random.seed(5)
    before = np.random.get_state()
    pf.BootstrapFilter(pf.from_particles(sv), n_particles=10, seed=1).run(ys)
    after = np.random.get_state()
    assert np.array_equal(after[1], before[1]) and after[2] == before[2]


@needs_particles
def test_native_normal_weighs_as_scipy_does():
    """The native Normal density is scipy.stats.norm.logpdf's formula: the same
    values to rounding, for scalar and array locations and scales."""
    sv = ssms.StochVol()
    x = np.random.default_rng(0).normal(-1, 1, (50, 1))
    native, theirs = pf.from_particles(sv), pf.from_particles(sv, native_normal=False)
    for y in (0.0, 0.4, -3.0):
        a, b = native.log_likelihood(0, x, y), theirs.log_likelihood(0, x, y)
        assert np.allclose(a, b, rtol=1e-13, atol=0), np.max(np.abs(a - b))
    # A subclass of Normal is not assumed to be one: its own methods are used.
    from particles import distributions as dists

    class Shifted(dists.Normal):
        def logpdf(self, x):
            return super().logpdf(x) - 1.0

    class Model(ssms.StochVol):
        def PY(self, t, xp, x):
            return Shifted(loc=0.0, scale=np.exp(0.5 * x))

    shifted = pf.from_particles(Model()).log_likelihood(0, x, 0.4)
    assert np.allclose(shifted, native.log_likelihood(0, x, 0.4) - 1.0, rtol=1e-13)


@needs_particles
def test_from_particles_multivariate_states():
    """A model whose states are (n, d) arrays (MvNormal), seen as they are, is
    filtered as the same model written as a LinearGaussianModel, whose exact
    filter is kalman_filter. particles' MVLinearGauss is x_0 ~ N(mu0, cov0),
    x_t = F x_{t-1} + N(0, covX), y_t = G x_t + N(0, covY) (its G is our H, our
    G is I); here with coupled states, correlated noise (ρ = 0.85) and a
    hidden second state: against a reference with F transposed, covX's
    off-diagonal dropped or cov0 = covX, the worst statistic below is 1300, 25
    and 74 (measured), against 7.4 allowed.

    Over R = 10 seeds, (mean over runs - exact) / (sd over runs / sqrt(R)) is
    Student-t with R - 1 = 9 degrees of freedom at each step and component, if
    the filter is unbiased (its O(1/K) bias is negligible at K = 1000). Every
    one of the 2 T = 24 statistics must stay below t_9's 1 - 0.001 / (2 · 24)
    quantile (7.4): by Bonferroni, a correct filter fails with probability
    below 0.001, whatever the correlation between steps. The log-likelihood:
    mean + var/2 - exact (the estimate of the likelihood is unbiased), over its
    standard error, must stay below t_9's 1 - 0.0005 quantile (4.8)."""
    from particles import kalman
    from scipy import stats

    F = np.array([[0.9, 0.5], [0.0, 0.8]])
    H = np.array([[1.0, 0.0]])
    cov_x = np.array([[0.1, 0.12], [0.12, 0.2]])
    mu0, cov0 = np.array([0.5, -1.0]), np.array([[1.0, 0.3], [0.3, 0.5]])
    lg = kalman.MVLinearGauss(F=F, G=H, covX=cov_x, covY=np.array([[R]]), mu0=mu0, cov0=cov0)
    same = pf.LinearGaussianModel(F, np.eye(2), H, cov_x, [[R]], mu0, cov0)
    _, ys = same.simulate(12, seed=3)
    exact = pf.kalman_filter(same, ys)
    model = pf.from_particles(lg)
    runs = [pf.BootstrapFilter(model, n_particles=1000, seed=s).run(ys) for s in range(10)]
    assert runs[0].mean.shape == (12, 2) and runs[0].cov.shape == (12, 2, 2)
    r = len(runs)
    means = np.array([res.mean for res in runs])
    t_stat = (means.mean(0) - exact.mean) / (means.std(0, ddof=1) / np.sqrt(r))
    assert np.all(np.abs(t_stat) < stats.t.ppf(1 - 0.001 / (2 * t_stat.size), r - 1)), t_stat
    ll = np.array([res.loglik for res in runs])
    var = ll.var(ddof=1)
    gap = ll.mean() + var / 2 - exact.loglik
    se = np.sqrt(var / r + var**2 / (2 * (r - 1)))
    assert abs(gap) < stats.t.ppf(1 - 0.0005, r - 1) * se, (ll, exact.loglik)


@needs_particles
def test_from_particles_refuses_what_is_not_a_particles_model():
    with pytest.raises(TypeError, match=r"^ssm: .*lacks PX0, PX, PY"):
        pf.from_particles(object())
    with pytest.raises(TypeError, match=r"^seed_global_rng"):
        pf.from_particles(ssms.StochVol(), seed_global_rng=1)
    with pytest.raises(TypeError, match=r"^native_normal"):
        pf.from_particles(ssms.StochVol(), native_normal="yes")
    assert isinstance(pf.from_particles(ssms.StochVol()), pf.StateSpaceModel)


# --- bad callbacks ---------------------------------------------------------------------


def with_method(name, fn):
    """A RandomWalk whose method ``name`` is ``fn(self, *args)``."""
    return type("Broken", (RandomWalk,), {name: fn})()


BAD = [
    ("initial", lambda s, rng, n: rng.standard_normal(n), ValueError, "2-D"),
    ("initial", lambda s, rng, n: np.zeros((n - 1, 1)), ValueError, "shape"),
    ("initial", lambda s, rng, n: np.zeros((n, 0)), ValueError, "shape"),
    ("initial", lambda s, rng, n: np.full((n, 1), np.nan), ValueError, "finite"),
    ("initial", lambda s, rng, n: np.zeros((n, 1), complex), TypeError, "real numbers"),
    ("initial", lambda s, rng, n: np.zeros((n, 1), bool), TypeError, "real numbers"),
    ("initial", lambda s, rng, n: None, TypeError, "real numbers"),
    ("initial", lambda s, rng, n: [["a"]] * n, TypeError, "real numbers"),
    ("transition", lambda s, t, x, rng: x[:, 0], ValueError, "2-D"),
    ("transition", lambda s, t, x, rng: np.hstack([x, x]), ValueError, "shape"),
    ("transition", lambda s, t, x, rng: x * np.inf, ValueError, "finite"),
    ("transition", lambda s, t, x, rng: x.astype(object), TypeError, "real numbers"),
    ("log_likelihood", lambda s, t, x, y: -(x**2), ValueError, "1-D"),
    ("log_likelihood", lambda s, t, x, y: np.zeros(len(x) + 1), ValueError, "shape"),
    ("log_likelihood", lambda s, t, x, y: 0.0, ValueError, "1-D"),
    ("log_likelihood", lambda s, t, x, y: np.full(len(x), np.nan), ValueError, "finite"),
    ("log_likelihood", lambda s, t, x, y: np.full(len(x), np.inf), ValueError, "finite"),
    ("log_likelihood", lambda s, t, x, y: np.full(len(x), -np.inf), ValueError, "impossible"),
    ("log_likelihood", lambda s, t, x, y: np.zeros(len(x), complex), TypeError, "real numbers"),
]


@pytest.mark.parametrize("name, fn, error, words", BAD)
def test_bad_returns_are_errors_that_name_the_callback(name, fn, error, words):
    f = pf.BootstrapFilter(with_method(name, fn), n_particles=20, seed=1)
    with pytest.raises(error, match=rf"^model\.{name}\b") as info:
        f.run(observations(4))
    assert words in str(info.value)
    assert "step" in str(info.value)


def test_minus_inf_for_some_particles_is_weight_zero():
    """Particles given -inf weigh exactly nothing, at every step: the filtered
    mean and variance are those of the finite subset alone, to rounding; the
    log-likelihood estimate is sum_t log (1/K) sum_k exp(ll_k) with exp(-inf)
    = 0; and no such particle survives resampling (every parent handed to the
    next transition is one of the finite ones). The observations lie near 0,
    so a tenth to a half of the particles are below 0 (impossible) each step."""
    seen, parents = [], []

    class Truncated(RandomWalk):
        def transition(self, t, x, rng):
            parents.append(x[:, 0].copy())
            return super().transition(t, x, rng)

        def log_likelihood(self, t, x, y):
            out = super().log_likelihood(t, x, y)
            out[x[:, 0] < 0] = -np.inf
            seen.append((x[:, 0].copy(), out.copy()))
            return out

    ys = 0.1 * np.abs(observations(10))
    res = pf.BootstrapFilter(Truncated(), n_particles=400, seed=1).run(ys)
    assert np.all(res.resampled[1:])  # ess_threshold 1: after every step
    loglik = 0.0
    for t, (x, ll) in enumerate(seen):
        finite = np.isfinite(ll)
        assert 40 <= np.sum(~finite) <= 300, t  # many are impossible, not all
        w = np.exp(ll[finite] - ll[finite].max())
        w /= w.sum()
        mean = w @ x[finite]
        assert res.mean[t, 0] == pytest.approx(mean, rel=1e-12, abs=1e-15)
        assert res.cov[t, 0, 0] == pytest.approx(w @ (x[finite] - mean) ** 2, rel=1e-9)
        loglik += np.log(np.exp(ll[finite]).sum() / len(x))
        if t + 1 < len(seen):
            assert np.all(np.isin(parents[t], x[finite])), t
    assert res.loglik == pytest.approx(loglik, rel=1e-12)


class Boom(Exception):
    pass


def test_an_exception_in_a_callback_propagates_with_its_traceback():
    def ll(self, t, x, y):
        if t == 3:
            raise Boom(f"at {t}")
        return RandomWalk.log_likelihood(self, t, x, y)

    with pytest.raises(Boom, match="at 3") as info:
        pf.BootstrapFilter(with_method("log_likelihood", ll), n_particles=10, seed=1).run(
            observations(6)
        )
    frames = [f.name for f in traceback.extract_tb(info.value.__traceback__)]
    assert frames[-1] == "ll", frames
    # Not wrapped: no PanicException, no chained core error.
    assert info.value.__cause__ is None and info.value.__context__ is None


def test_keyboard_interrupt_in_a_callback_stops_the_run():
    def tr(self, t, x, rng):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        pf.BootstrapFilter(with_method("transition", tr), n_particles=10, seed=1).run(
            observations(3)
        )


class TwoMethods:
    def initial(self, rng, n):
        return np.zeros((n, 1))

    def transition(self, t, x, rng):
        return x


@pytest.mark.parametrize(
    "model, lacks",
    [
        (object(), "initial, transition, log_likelihood"),
        (TwoMethods(), "log_likelihood"),
        (type("NotCallable", (TwoMethods,), {"log_likelihood": 3})(), "log_likelihood"),
        (np.eye(2), "initial, transition, log_likelihood"),
    ],
)
def test_an_object_that_is_not_a_model_is_a_type_error_naming_model(model, lacks):
    with pytest.raises(TypeError, match=rf"^model: .*lacks {lacks}$"):
        pf.BootstrapFilter(model)


def test_settings_are_checked_for_python_models_too():
    with pytest.raises(ValueError, match=r"^n_particles"):
        pf.BootstrapFilter(RandomWalk(), n_particles=0)
    with pytest.raises(ValueError, match=r"^ess_threshold"):
        pf.BootstrapFilter(RandomWalk(), ess_threshold=1.5)
    f = pf.BootstrapFilter(RandomWalk(), n_particles=5, seed=1)
    for ys, error in [(np.ones((3, 2, 1)), ValueError), ([np.inf], ValueError), ("ab", TypeError)]:
        with pytest.raises(error, match=r"^ys"):
            f.run(ys)


# --- determinism, pickling, the record --------------------------------------------------


def test_runs_are_a_pure_function_of_the_seed_and_rng_is_default_rng_of_it():
    ys = observations(20)
    states = []

    def initial(self, rng, n):
        states.append(rng.bit_generator.state)
        return RandomWalk.initial(self, rng, n)

    f = pf.BootstrapFilter(with_method("initial", initial), n_particles=300, seed=9)
    a, b = f.run(ys), f.run(ys)
    for name in ("mean", "cov", "ess", "resampled"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.loglik == b.loglik
    assert states[0] == states[1] == np.random.default_rng(9).bit_generator.state
    c = pf.BootstrapFilter(RandomWalk(), n_particles=300, seed=10).run(ys)
    assert not np.array_equal(a.mean, c.mean)


def test_a_filter_over_a_python_model_pickles_and_reprs():
    f = pf.BootstrapFilter(RandomWalk(), n_particles=50, ess_threshold=0.5, seed=3)
    back = pickle.loads(pickle.dumps(f))
    assert isinstance(back.model, RandomWalk) and back.seed == 3
    ys = observations(5)
    assert np.array_equal(back.run(ys).mean, f.run(ys).mean)
    assert re.match(
        r"^BootstrapFilter\(<.*RandomWalk object at .*>, n_particles=50, resampling='systematic', "
        r"ess_threshold=0.5, seed=3\)$",
        repr(f),
    )


def test_filter_result_carries_resampled_through_pickle_and_checks_it():
    res = pf.BootstrapFilter(linear_gaussian(), n_particles=50, seed=1).run(observations(5))
    back = pickle.loads(pickle.dumps(res))
    assert np.array_equal(back.resampled, res.resampled) and np.array_equal(back.ess, res.ess)
    made = pf.FilterResult(res.mean, res.cov, res.loglik, res.ess, [False, True, True, True, True])
    assert made.resampled.tolist() == [False, True, True, True, True]
    with pytest.raises(TypeError, match=r"^resampled"):
        pf.FilterResult(res.mean, res.cov, res.loglik, res.ess, [0, 1, 1, 1, 1])
    with pytest.raises(ValueError, match=r"^resampled"):
        pf.FilterResult(res.mean, res.cov, res.loglik, res.ess, [True])
    with pytest.raises(TypeError, match=r"^resampled"):
        pf.FilterResult(res.mean, res.cov, res.loglik, res.ess, np.ones((5, 1), bool))


# --- properties ------------------------------------------------------------------------

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
ODD_VALUES = st.sampled_from([0.0, -1.0, 1e300, -1e308, np.nan, np.inf, -np.inf])


class Scripted:
    """A model that returns what it is told: the given shapes, filled with the
    given values, so that any return a model could make is tried."""

    def __init__(self, d, shapes, value):
        self.d, self.shapes, self.value = d, shapes, value

    def _make(self, which, n, good):
        shape = self.shapes.get(which)
        if shape is None:
            return good
        out = np.zeros(tuple(n if s == "n" else s for s in shape))
        out.flat[: min(out.size, 3)] = self.value
        return out

    def initial(self, rng, n):
        x = self._make("initial", n, rng.standard_normal((n, self.d)))
        self.drawn_shape = x.shape
        return x

    def transition(self, t, x, rng):
        return self._make("transition", len(x), x + 0.1 * rng.standard_normal(x.shape))

    def log_likelihood(self, t, x, y):
        return self._make("log_likelihood", len(x), -0.5 * np.sum((x - np.mean(y)) ** 2, 1))


SHAPES = st.sampled_from([None, ("n",), ("n", 1), ("n", 2), (1,), (), ("n", "n"), (0, 1)])
NAMES = r"^(n_particles|ess_threshold|ys|model(\.(initial|transition|log_likelihood))?)\b"
FINITE_VALUES = st.sampled_from([0.0, -1.0, 0.5])
# Observations the Scripted model weighs finitely (its -(x - mean y)**2 is
# -inf for every particle at y = 1e300); NaN marks a missing one.
OBSERVATIONS = st.lists(st.sampled_from([0.1, -2.0, 1e3, np.nan]), max_size=8) | st.integers(
    0, 6
).map(lambda t: np.full((t, 2), 0.3))
# A wrong return of each callback: a shape it must not have, or values it
# must not give (filled into a right shape).
WRONG_RETURNS = {
    "model.initial": st.sampled_from([("n",), (1,), (), (0, 1)]).map(lambda s: (s, 0.0))
    | st.sampled_from([np.nan, np.inf, -np.inf]).map(lambda v: ("d", v)),
    "model.transition": st.sampled_from([("n",), (1,), (), (0, 1), ("n", "d+1")]).map(
        lambda s: (s, 0.0)
    )
    | st.sampled_from([np.nan, np.inf, -np.inf]).map(lambda v: ("d", v)),
    "model.log_likelihood": st.sampled_from([("n", 1), (1,), (), (0, 1)]).map(lambda s: (s, 0.0))
    | st.sampled_from([np.nan, np.inf]).map(lambda v: (("n",), v)),
}
WRONG_ARGUMENTS = {
    "n_particles": st.sampled_from([0, -1, 2**64, True, 1.5, "3", np.float64(4.0)]),
    "ess_threshold": st.sampled_from([-0.1, 2.0, np.nan, np.inf, True, "0.5"]),
    "ys": st.sampled_from(
        [[0.1, np.inf], [-np.inf], np.zeros((3, 2, 2)), ["a"], np.ones(2, bool), [0.1, True]]
    ),
}


@st.composite
def python_model_runs(draw):
    """A valid run (a Scripted model of 1-3 state dimensions whose callbacks
    return right shapes, some filled with finite values or, for the
    log-likelihood, -inf for three particles of at least four; valid settings
    and observations) and the same with one thing made wrong: a setting, the
    observations or one callback's return. (valid, (made wrong, its name))."""
    d = draw(st.integers(1, 3))
    k = draw(st.none() | st.integers(4, 40) | st.just(np.int64(8)))
    shapes = {}
    if draw(st.booleans()):
        shapes["initial"] = ("n", d)
    if draw(st.booleans()):
        shapes["transition"] = ("n", d)
    if draw(st.booleans()):
        shapes["log_likelihood"] = ("n",)
    value = draw(FINITE_VALUES | st.sampled_from([-np.inf, -1e308, 1e300]))
    if value in (-np.inf, -1e308, 1e300):  # only the log-likelihood may return them
        shapes.pop("initial", None)
        shapes.pop("transition", None)
    valid = {
        "d": d,
        "shapes": shapes,
        "value": value,
        "n_particles": k,
        "ess_threshold": draw(st.none() | st.sampled_from([0.0, 1.0]) | st.floats(0, 1)),
        "ys": draw(OBSERVATIONS),
    }
    wrong = draw(st.sampled_from([*WRONG_ARGUMENTS, *WRONG_RETURNS]))
    if wrong in WRONG_ARGUMENTS:
        return valid, ({**valid, wrong: draw(WRONG_ARGUMENTS[wrong])}, wrong)
    shape, v = draw(WRONG_RETURNS[wrong])
    shape = {"d": ("n", d), ("n", "d+1"): ("n", d + 1)}.get(shape, shape)
    # Two observed steps, so that every callback is called.
    return valid, (
        {**valid, "shapes": {wrong.split(".")[1]: shape}, "value": v, "ys": [0.1, 0.2]},
        wrong,
    )


def run_python_model(d, shapes, value, n_particles, ess_threshold, ys, wrong):
    """A run that succeeds with finite outputs of the documented shapes, or
    (wrong is not None) raises a ValueError/TypeError that names ``wrong``
    (ANY: an argument or the callback at fault)."""
    model = Scripted(d, shapes, value)
    try:
        f = pf.BootstrapFilter(model, n_particles=n_particles, ess_threshold=ess_threshold, seed=1)
        res = f.run(ys)
    except (ValueError, TypeError) as e:
        assert wrong is not None, f"a valid run refused: {type(e).__name__}: {e}"
        pattern = NAMES if wrong == "any" else rf"^{re.escape(wrong)}\b"
        assert re.match(pattern, str(e)), f"{wrong} is wrong, yet {type(e).__name__}: {e}"
        return
    assert wrong in (None, "any"), f"{wrong} is wrong, yet the run succeeded"
    t, d = len(ys), model.drawn_shape[1]  # the state dimension is what initial drew
    assert res.mean.shape == (t, d) and res.cov.shape == (t, d, d)
    assert res.ess.shape == (t,) and res.resampled.shape == (t,)
    assert np.all(np.isfinite(res.mean)) and np.all(np.isfinite(res.cov))
    assert np.all(np.isfinite(res.ess)) and np.isfinite(res.loglik)
    reached("filtered" if wrong is None else "unconstrained filtered")


# Every example runs a valid model and settings (which must filter) and the
# same with one thing made wrong (which must be refused, naming it), besides
# the original unconstrained draw (filtered in 4-20 of the 60): each passing
# example reaches both branches, and the floors are nine tenths of the 60.
@reaches(filtered=54, refused=54)
@SETTINGS
@given(
    run=python_model_runs(),
    d=st.integers(1, 3),
    shapes=st.fixed_dictionaries(
        {}, optional=dict.fromkeys(["initial", "transition", "log_likelihood"], SHAPES)
    ),
    value=ODD_VALUES,
    n_particles=st.integers(-2, 40) | st.sampled_from([2**64, True, 1.5, None]),
    ess_threshold=st.sampled_from([None, 0.0, 0.5, 1.0, -0.1, 2.0, np.nan]),
    ys=st.lists(st.sampled_from([0.1, -2.0, 1e10, np.nan, np.inf]), max_size=8)
    | st.integers(0, 6).map(lambda t: np.full((t, 2), 0.3)),
)
def test_bootstrap_over_any_python_model_is_total(
    run, d, shapes, value, n_particles, ess_threshold, ys
):
    """Whatever the model returns and whatever the settings, a run either gives
    finite outputs of the documented shapes, or raises a ValueError/TypeError
    that names an argument or the callback at fault: a valid run succeeds, and
    a run with one thing wrong is refused by its name."""
    valid, (made_wrong, wrong) = run
    run_python_model(**valid, wrong=None)
    run_python_model(**made_wrong, wrong=wrong)
    reached("refused")
    run_python_model(d, shapes, value, n_particles, ess_threshold, ys, "any")


# Every draw is refused: each passing example reaches "refused". The strategy
# has 6 x 5 = 30 values, which Hypothesis runs once each and then stops:
# the floor is nine tenths of the 30.
@reaches(refused=27)
@SETTINGS
@given(
    thing=st.sampled_from([None, 3, "StochVol", object(), TwoMethods, np.zeros(3)]),
    flag=st.sampled_from([True, False, 0, None, "yes"]),
)
def test_from_particles_refuses_cleanly(thing, flag):
    with pytest.raises(TypeError, match=r"^(ssm|seed_global_rng)\b"):
        pf.from_particles(thing, seed_global_rng=flag)
    reached("refused")


class Still:
    """A model whose particles stay at 0 and weigh alike."""

    def initial(self, rng, n):
        return np.zeros((n, 1))

    def transition(self, t, x, rng):
        return x

    def log_likelihood(self, t, x, y):
        return np.zeros(len(x))


def test_minus_inf_for_every_particle_still_carrying_weight_says_so():
    """Without resampling, particles given -inf keep weight 0; when the one
    left carrying weight is given -inf too, no density is left, though the
    others' values are finite: the error says so (not an overflow)."""

    class M:
        def initial(self, rng, n):
            return np.arange(n, dtype=float)[:, None]

        def transition(self, t, x, rng):
            return x

        def log_likelihood(self, t, x, y):
            ll = np.zeros(len(x))
            if t == 0:
                ll[1:] = -np.inf
            else:
                ll[0] = -np.inf
            return ll

    f = pf.BootstrapFilter(M(), n_particles=4, ess_threshold=0.0, seed=0)
    with pytest.raises(ValueError, match=r"^ys: .*-inf at step 1 for every particle that carries"):
        f.run(np.zeros(2))


def test_a_model_holding_its_own_filter_is_freed():
    """model.filter = BootstrapFilter(model) is a cycle the collector sees."""
    import gc
    import weakref

    def make():
        m = Still()
        m.filter = pf.BootstrapFilter(m, n_particles=4)
        m.filter.run(np.zeros(2))
        return weakref.ref(m)

    refs = [make() for _ in range(50)]
    gc.collect()
    assert sum(r() is not None for r in refs) == 0


def test_a_model_class_or_a_raising_attribute_is_not_called_missing():
    """The class instead of an instance is refused naming model; an exception
    other than AttributeError while looking a method up is raised as it is."""

    with pytest.raises(
        TypeError, match=r"^model: .*the class Still: make one first, Still\(\.\.\.\)"
    ):
        pf.BootstrapFilter(Still)

    class Broken(Still):
        @property
        def transition(self):
            raise RuntimeError("broken property")

    with pytest.raises(RuntimeError, match="broken property"):
        pf.BootstrapFilter(Broken())


MEMORY_CHILD = """
import resource, sys, types
import numpy as np, pfpendulum as pf

still = types.SimpleNamespace(
    initial=lambda rng, n: np.zeros((n, 1)),
    transition=lambda t, x, rng: x,
    log_likelihood=lambda t, x, y: np.zeros(len(x)),
)
f = pf.BootstrapFilter(still, n_particles=10**7, seed=0)
with open("/proc/self/statm") as fh:
    in_use = int(fh.read().split()[0]) * resource.getpagesize()
resource.setrlimit(resource.RLIMIT_AS, (in_use + int(sys.argv[1]) * 2**20, resource.RLIM_INFINITY))
try:
    f.run(np.zeros(3))
    print("finished")
except (MemoryError, ValueError) as e:
    print(type(e).__name__, e)
"""


@pytest.mark.parametrize("megabytes", [100, 200, 350, 500, 600, 800])
def test_memory_running_out_in_a_python_model_run_is_an_error_not_an_abort(megabytes):
    """10**7 particles (80 MB an array) under an address-space limit a little
    above what the process uses: the run finishes or raises MemoryError or
    the core's ValueError, whichever copy runs short; never an abort or a
    PanicException."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", MEMORY_CHILD, str(megabytes)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**__import__("os").environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    assert done.returncode == 0, done.stderr[-2000:]
    out = done.stdout.strip()
    assert out == "finished" or out.startswith(("MemoryError", "ValueError n_particles")), out
    assert "Panic" not in done.stderr, done.stderr[-2000:]


def normal_walk(rho, scale, py):
    """A particles model x_0 ~ N(0, 1), x_t ~ N(rho x_{t-1}, scale^2), whose
    PY(t, xp, x) is ``py``."""
    from particles import distributions as dists

    class Walk(ssms.StateSpaceModel):
        def PX0(self):
            return dists.Normal()

        def PX(self, t, xp):
            return dists.Normal(loc=rho * xp, scale=scale)

        def PY(self, t, xp, x):
            return py(t, xp, x)

    return Walk()


@needs_particles
def test_from_particles_model_runs_in_threads_as_alone():
    """The run's state (the previous states for PY, the global seeding) is
    kept a run a thread: one model run from two threads at once gives each
    run the result it gives alone."""
    import sys
    import threading

    from particles import distributions as dists

    def py(t, xp, x):
        return dists.Normal(loc=x - (0 if xp is None else 0.5 * xp), scale=1.0)

    ys = np.sin(np.arange(200) / 10.0)
    f = pf.BootstrapFilter(pf.from_particles(normal_walk(0.9, 0.5, py)), n_particles=100, seed=1)
    alone = f.run(ys).loglik
    out = []

    def work():
        for _ in range(5):
            out.append(f.run(ys).loglik)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=work) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert out == [alone] * 10


@needs_particles
def test_from_particles_py_that_ignores_x_broadcasts_for_one_value_rows():
    """A PY that does not depend on x gives one log-density: 0-d for a float
    y, shape (1,) for a row of one value; either weighs every particle alike."""
    from particles import distributions as dists

    const_y = normal_walk(1.0, 1.0, lambda t, xp, x: dists.Normal(loc=0.0, scale=1.0))
    ys = np.linspace(-1, 1, 5)
    flat = pf.BootstrapFilter(pf.from_particles(const_y), n_particles=50, seed=0).run(ys)
    rows = pf.BootstrapFilter(pf.from_particles(const_y), n_particles=50, seed=0).run(ys[:, None])
    expected = float(np.sum(-0.5 * ys**2 - 0.5 * np.log(2 * np.pi)))
    assert flat.loglik == pytest.approx(expected, rel=1e-12)
    assert rows.loglik == flat.loglik
