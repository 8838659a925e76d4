"""LinearGaussianModel (eqs 1-2), kalman_filter and BootstrapFilter from Python."""

import numpy as np
import pytest

import pfpendulum as pf

F = [[1.0, 0.1], [0.0, 1.0]]
G = np.eye(2)
H = [[1.0, 0.0]]
Q = np.diag([0.01, 0.04])
R = [[0.25]]
M0 = [0.0, 1.0]
P0 = np.eye(2)


def model():
    return pf.LinearGaussianModel(F, G, H, Q, R, M0, P0)


def joint_loglik(ys, F=F, G=G, H=H, Q=Q, R=R, m0=M0, P0=P0):
    """log p(y_0..y_{T-1}) from the joint Gaussian law of all observations,
    built directly from eqs (1)-(2): an independent check of the Kalman filter.
    The noise enters through G: x_t = F x_{t-1} + G v_t, so its covariance is
    G Q Gᵀ (G of any shape (n, q))."""
    Fm, Gm, Hm = np.array(F, float), np.array(G, float), np.array(H, float)
    GQG = Gm @ np.array(Q, float) @ Gm.T
    ys = np.asarray(ys, float).reshape(len(ys), -1)
    T, d = ys.shape
    # x_t = F^t x_0 + sum_{s<=t} F^{t-s} G v_s, with v_0 = 0.
    powers = [np.linalg.matrix_power(Fm, t) for t in range(T)]
    cov_y = np.zeros((T * d, T * d))
    for t in range(T):
        for u in range(T):
            c = powers[t] @ np.array(P0, float) @ powers[u].T
            for s in range(1, min(t, u) + 1):
                c = c + powers[t - s] @ GQG @ powers[u - s].T
            cov_y[t * d : (t + 1) * d, u * d : (u + 1) * d] = Hm @ c @ Hm.T
    cov_y += np.kron(np.eye(T), np.array(R, float))
    mean_y = np.concatenate([Hm @ powers[t] @ np.array(m0, float) for t in range(T)])
    r = ys.ravel() - mean_y
    _, logdet = np.linalg.slogdet(cov_y)
    return -0.5 * (T * d * np.log(2 * np.pi) + logdet + r @ np.linalg.solve(cov_y, r))


def test_model_properties_round_trip():
    m = model()
    assert m.state_dim == 2 and m.observation_dim == 1
    assert np.array_equal(m.F, np.array(F)) and np.array_equal(m.Q, Q)
    assert np.array_equal(m.m0, np.array(M0))


def test_simulate_shapes_and_seed():
    xs, ys = model().simulate(50, seed=3)
    assert xs.shape == (50, 2) and ys.shape == (50, 1)
    _, ys2 = model().simulate(50, seed=3)
    assert np.array_equal(ys, ys2)


def test_kalman_loglik_matches_the_joint_gaussian_density():
    _, ys = model().simulate(25, seed=5)
    kf = pf.kalman_filter(model(), ys)
    assert kf.mean.shape == (25, 2) and kf.cov.shape == (25, 2, 2) and kf.ess is None
    assert kf.loglik == pytest.approx(joint_loglik(ys), rel=1e-10)


# A model whose noise is not one per state: G of shape (n, q), q != n. With
# q = 1 < n = 2 (a constant-velocity model driven by one acceleration, G = (dt²/2,
# dt)), G Q Gᵀ is singular: the noise moves the state along G's column only.
# With q = 3 > n = 2, three noise inputs mix into two states.
NON_SQUARE_G = {
    "q1": {
        "F": [[1.0, 0.1], [0.0, 1.0]],
        "G": [[0.005], [0.1]],
        "H": [[1.0, 0.0]],
        "Q": [[4.0]],
        "R": [[0.01]],
        "m0": [0.0, 1.0],
        "P0": np.diag([0.1, 0.5]),
    },
    "q3": {
        "F": [[0.9, 0.2], [-0.1, 0.7]],
        "G": [[1.0, 0.0, 0.5], [0.0, 2.0, -1.0]],
        "H": [[1.0, 1.0], [0.0, 1.0]],
        "Q": np.diag([0.05, 0.02, 0.1]),
        "R": [[0.2, 0.05], [0.05, 0.1]],
        "m0": [1.0, -1.0],
        "P0": np.eye(2),
    },
}


@pytest.mark.parametrize("name", sorted(NON_SQUARE_G))
def test_a_non_square_G_is_filtered_as_G_Q_G_transposed(name):
    """The Kalman filter's log-likelihood equals the joint Gaussian density of
    eqs (1)-(2) built with G Q Gᵀ (it differs from Q itself, or the shapes
    would not even match). simulate moves the state by G v: with q = 1 every
    step's x_t - F x_{t-1} lies along G's one column. And the bootstrap filter
    agrees with the Kalman filter within its Monte Carlo error: over R = 8
    seeds, (mean over runs - exact) / (sd over runs / sqrt(R)) is Student-t
    with 7 degrees of freedom at each step and component; every one of the
    2 T = 60 must stay below the 1 - 0.001 / 120 quantile of t7, 10.4 (a
    correct filter fails with probability below 0.001, by Bonferroni, whatever
    the correlation between steps). A filter that ignored G (noise Q, or
    G Gᵀ) misses by far more: checked against the Kalman filter of the model
    with G Q Gᵀ replaced by Q (q = 3 cannot: its Q is 3 x 3)."""
    spec = NON_SQUARE_G[name]
    m = pf.LinearGaussianModel(*(spec[k] for k in ("F", "G", "H", "Q", "R", "m0", "P0")))
    xs, ys = m.simulate(30, seed=2)
    kf = pf.kalman_filter(m, ys)
    assert kf.loglik == pytest.approx(joint_loglik(ys, **spec), rel=1e-10)
    if name == "q1":
        step = xs[1:] - xs[:-1] @ np.array(spec["F"]).T
        g = np.array(spec["G"])[:, 0]
        assert np.allclose(step[:, 0] * g[1] - step[:, 1] * g[0], 0.0, atol=1e-12)
        assert np.std(step @ g / (g @ g)) > 1.0  # and moves along it: v has sd 2
    runs = [pf.BootstrapFilter(m, n_particles=2000, seed=s).run(ys) for s in range(8)]
    means = np.array([r.mean for r in runs])
    t_stat = (means.mean(0) - kf.mean) / (means.std(0, ddof=1) / np.sqrt(len(runs)))
    assert np.all(np.abs(t_stat) < 10.4), t_stat
    if name == "q1":
        spec_q = {**spec, "G": np.eye(2), "Q": np.array(spec["Q"]) * np.eye(2)}
        wrong = pf.kalman_filter(
            pf.LinearGaussianModel(*(spec_q[k] for k in ("F", "G", "H", "Q", "R", "m0", "P0"))),
            ys,
        )
        wrong_t = (means.mean(0) - wrong.mean) / (means.std(0, ddof=1) / np.sqrt(len(runs)))
        assert np.max(np.abs(wrong_t)) > 10.4


def test_kalman_first_step_is_the_conditional_of_x0_given_y0():
    """y_0 observes x_0 (no transition first): the first filtered mean is the
    Gaussian conditional E[x_0 | y_0]."""
    ys = np.array([[0.7]])
    kf = pf.kalman_filter(model(), ys)
    gain = P0 @ np.array(H).T / (np.array(H) @ P0 @ np.array(H).T + R)
    expected = np.array(M0) + (gain * (0.7 - M0[0])).ravel()
    assert np.allclose(kf.mean[0], expected)


def test_bootstrap_agrees_with_kalman():
    _, ys = model().simulate(60, seed=6)
    kf = pf.kalman_filter(model(), ys)
    res = pf.BootstrapFilter(model(), n_particles=20000, seed=1).run(ys)
    assert res.mean.shape == (60, 2) and res.cov.shape == (60, 2, 2) and res.ess.shape == (60,)
    # Monte Carlo error of a mean: a few sqrt(P/ESS) (see tests/bootstrap_vs_kalman.rs
    # for the calibrated version of this check).
    se = np.sqrt(np.diagonal(kf.cov, axis1=1, axis2=2) / res.ess[:, None])
    assert np.sqrt(np.mean(((res.mean - kf.mean) / se) ** 2)) < 3.5
    assert abs(res.loglik - kf.loglik) < 1.0


def test_bootstrap_run_is_a_pure_function_of_the_seed():
    _, ys = model().simulate(20, seed=7)
    f = pf.BootstrapFilter(model(), n_particles=500, seed=3)
    a, b = f.run(ys), f.run(ys)
    assert np.array_equal(a.mean, b.mean) and a.loglik == b.loglik
    c = pf.BootstrapFilter(model(), n_particles=500, seed=4).run(ys)
    assert not np.array_equal(a.mean, c.mean)


def test_one_dimensional_observations_may_be_flat():
    m = pf.LinearGaussianModel([[1.0]], [[1.0]], [[1.0]], [[0.1]], [[0.5]], [0.0], [[1.0]])
    ys = np.array([0.1, 0.2, np.nan, 0.4])
    flat = pf.kalman_filter(m, ys)
    column = pf.kalman_filter(m, ys[:, None])
    assert np.array_equal(flat.mean, column.mean)
    assert np.all(np.isfinite(flat.mean))
    assert np.all(np.isfinite(pf.BootstrapFilter(m, seed=1).run(ys).mean))


@pytest.mark.parametrize(
    "which, value",
    [
        ("F", np.ones((2, 3))),
        ("G", np.eye(3)),
        ("H", [[1.0, 0.0, 0.0]]),
        ("Q", -np.eye(2)),
        ("Q", [[1.0, 0.5], [0.0, 1.0]]),
        ("R", [[0.0]]),
        ("R", [[np.nan]]),
        ("m0", [0.0]),
        ("P0", np.ones((2, 3))),
        ("F", [[np.inf, 0.0], [0.0, 1.0]]),
    ],
)
def test_bad_model_arguments_name_the_matrix(which, value):
    args = {"F": F, "G": G, "H": H, "Q": Q, "R": R, "m0": M0, "P0": P0}
    args[which] = value
    with pytest.raises(ValueError, match=f"^{which}"):
        pf.LinearGaussianModel(**args)


def test_bad_filter_arguments():
    with pytest.raises(ValueError, match=r"^n_particles"):
        pf.BootstrapFilter(model(), n_particles=0)
    with pytest.raises(ValueError, match=r"^ess_threshold"):
        pf.BootstrapFilter(model(), ess_threshold=1.5)
    with pytest.raises(ValueError, match=r"^resampling"):
        pf.BootstrapFilter(model(), resampling="x")
    with pytest.raises(TypeError):
        pf.BootstrapFilter("not a model")
    with pytest.raises(ValueError, match=r"^ys"):
        pf.kalman_filter(model(), np.zeros((5, 2)))
    with pytest.raises(ValueError, match=r"^ys"):
        pf.kalman_filter(model(), [[np.inf]])
    with pytest.raises(ValueError, match=r"^ys"):
        pf.BootstrapFilter(model()).run([[0.0], [np.inf]])


def test_fortran_ordered_inputs_are_read_in_logical_order():
    """Regression: a Fortran-ordered matrix (what np.vstack(...).T gives) was
    copied in memory order, i.e. transposed."""
    a = np.asfortranarray([[1.0, 2.0], [3.0, 4.0]])
    m = pf.LinearGaussianModel(F=a, G=np.eye(2), H=a, Q=np.eye(2), R=np.eye(2), m0=[0, 0], P0=P0)
    assert m.F.tolist() == [[1.0, 2.0], [3.0, 4.0]] and m.H.tolist() == m.F.tolist()
    m2 = pf.LinearGaussianModel(np.eye(2), np.eye(2), np.eye(2), np.eye(2), np.eye(2), [0, 0], P0)
    ys = np.vstack([np.arange(5.0), -np.arange(5.0)]).T
    assert not ys.flags.c_contiguous
    assert pf.kalman_filter(m2, ys).loglik == pf.kalman_filter(m2, np.ascontiguousarray(ys)).loglik


def test_impossible_sizes_are_value_errors_not_aborts():
    m = pf.LinearGaussianModel([[1.0]], [[1.0]], [[1.0]], [[0.1]], [[0.5]], [0.0], [[1.0]])
    with pytest.raises(ValueError, match=r"^n_particles"):
        pf.BootstrapFilter(m, n_particles=2**62).run([[0.1]])
    with pytest.raises(ValueError, match=r"^steps"):
        m.simulate(2**62, seed=0)


def test_explosive_model_is_an_error_not_nan():
    m = pf.LinearGaussianModel([[1e308]], [[1.0]], [[1.0]], [[0.1]], [[0.5]], [1.0], [[1.0]])
    with pytest.raises(ValueError, match=r"^model"):
        pf.BootstrapFilter(m, n_particles=10).run([[0.1]] * 5)


def test_model_arguments_must_be_models():
    with pytest.raises(TypeError, match=r"^model"):
        pf.kalman_filter(None, [[0.0]])
    with pytest.raises(TypeError, match=r"^model"):
        pf.BootstrapFilter("not a model")


# --- pickling, seeds, repr, FilterResult ---------------------------------------------


def test_model_pickles_copies_and_reprs_as_python():
    import copy
    import pickle

    m = model()
    for other in (pickle.loads(pickle.dumps(m)), copy.copy(m), copy.deepcopy(m)):
        for name in ["F", "G", "H", "Q", "R", "m0", "P0"]:
            assert np.array_equal(getattr(other, name), getattr(m, name))
    text = repr(m)
    assert text.startswith("LinearGaussianModel(F=[[1.0, 0.1], [0.0, 1.0]], G=[[1.0, 0.0]")
    again = eval(text, {"LinearGaussianModel": pf.LinearGaussianModel})
    assert repr(again) == text
    assert np.array_equal(again.simulate(5, seed=1)[1], m.simulate(5, seed=1)[1])


def test_simulate_seed_none_is_fresh_entropy():
    """Regression (issue 9): seed=None was taken as 0."""
    m = model()
    _, a = m.simulate(20)
    _, b = m.simulate(20, seed=None)
    assert not np.array_equal(a, b)
    assert not np.array_equal(a, m.simulate(20, seed=0)[1])


def test_bootstrap_seed_none_is_drawn_once_and_recorded():
    """Regression (issue 9): seed=None was taken as 0. Now it draws a seed from
    the OS at construction: two filters differ, one filter's runs repeat (run
    is a pure function of its seed), and the seed is shown and pickled."""
    import pickle

    _, ys = model().simulate(15, seed=2)
    f, g = (
        pf.BootstrapFilter(model(), n_particles=200),
        pf.BootstrapFilter(model(), n_particles=200),
    )
    assert f.seed != g.seed
    assert f.run(ys).loglik != g.run(ys).loglik
    assert f.run(ys).loglik == f.run(ys).loglik
    assert f"seed={f.seed})" in repr(f)
    h = pickle.loads(pickle.dumps(f))
    assert h.seed == f.seed and np.array_equal(h.run(ys).mean, f.run(ys).mean)
    assert pf.BootstrapFilter(model(), seed=0).seed == 0


def test_bootstrap_filter_repr_is_its_construction():
    f = pf.BootstrapFilter(
        model(), n_particles=300, resampling="stratified", ess_threshold=0.5, seed=8
    )
    text = repr(f)
    assert text.endswith("n_particles=300, resampling='stratified', ess_threshold=0.5, seed=8)")
    g = eval(text, vars(pf))
    _, ys = model().simulate(10, seed=1)
    assert np.array_equal(g.run(ys).mean, f.run(ys).mean)
    assert repr(f.model) == repr(model())


def test_filter_result_pickles_and_round_trips():
    import copy
    import pickle

    _, ys = model().simulate(12, seed=4)
    for res in (pf.kalman_filter(model(), ys), pf.BootstrapFilter(model(), seed=1).run(ys)):
        for other in (pickle.loads(pickle.dumps(res)), copy.deepcopy(res), copy.copy(res)):
            assert np.array_equal(other.mean, res.mean) and np.array_equal(other.cov, res.cov)
            assert other.loglik == res.loglik
            assert (other.ess is None) == (res.ess is None)
            if res.ess is not None:
                assert np.array_equal(other.ess, res.ess)
            assert not other.mean.flags.writeable
        assert repr(res).startswith("<FilterResult: 12 steps, state_dim 2, loglik ")


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"mean": np.zeros(3)}, "mean"),
        ({"cov": np.zeros((3, 2, 3))}, "cov"),
        ({"cov": np.zeros((3, 4))}, "cov"),
        ({"mean": np.full((3, 2), np.nan)}, "mean"),
        ({"loglik": np.nan}, "loglik"),
        ({"loglik": np.inf}, "loglik"),
        ({"ess": np.ones(4)}, "ess"),
        ({"ess": [np.inf] * 3}, "ess"),
    ],
)
def test_filter_result_checks_what_it_is_given(kwargs, name):
    args = {"mean": np.zeros((3, 2)), "cov": np.zeros((3, 2, 2)), "loglik": -1.0, "ess": None}
    args.update(kwargs)
    with pytest.raises(ValueError, match="^" + name):
        pf.FilterResult(**args)
    with pytest.raises(TypeError, match=r"^loglik"):
        pf.FilterResult(np.zeros((3, 2)), np.zeros((3, 2, 2)), True)
    assert pf.FilterResult(np.zeros((3, 2)), np.zeros((3, 2, 2)), -np.inf).loglik == -np.inf
