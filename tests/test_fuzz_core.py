"""Property-based tests over the filter, model, resampling and plant API.

Whatever the arguments (extreme, NaN and infinite floats, ints beyond any
range, booleans, wrong types, arrays of other dtypes and shapes, arrays of
2**40 elements that take no memory), every call either returns finite outputs
of the documented shape, or raises ValueError, TypeError or MemoryError whose
message starts with the name of one of its arguments. Never a PanicException
(which derives from BaseException, so it fails these tests), never NaN or inf
in an output, never an abort.

Each call runs under an address-space limit a little above what the process
uses, so that a size the bindings fail to refuse shows as a MemoryError
rather than terabytes of swap.
"""

import contextlib
import copy
import pickle
import re
import resource

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pfpendulum as pf

SETTINGS = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
HEADROOM = 512 * 2**20


@contextlib.contextmanager
def memory_limit():
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as f:
        in_use = int(f.read().split()[0]) * resource.getpagesize()
    cap = in_use + HEADROOM
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def call(names, f, *args, **kwargs):
    """f(*args, **kwargs), or None when it raised a clean error naming one of
    ``names`` (an argument, possibly indexed: ``ranges[1]``, ``state0[2]``,
    ``phi[0, 3]``)."""
    pattern = r"^({})(\[\d+(, \d+)*\])*(:|\s)".format("|".join(re.escape(n) for n in names))
    try:
        with memory_limit():
            return f(*args, **kwargs)
    except (ValueError, TypeError, MemoryError) as e:
        assert re.match(pattern, str(e)), f"{type(e).__name__} names none of {names}: {e}"
        return None


def finite(a):
    a = np.asarray(a)
    return a.dtype.kind in "fiu" and bool(np.all(np.isfinite(a)))


# --- values --------------------------------------------------------------------------

EXTREME_FLOATS = st.sampled_from(
    [0.0, -0.0, 5e-324, 1e-310, 1e-300, 1e-100, 1e100, 1e300, 1.7e308, -1.7e308, np.nan, np.inf]
)
FLOATS = st.floats(allow_nan=True, allow_infinity=True) | EXTREME_FLOATS
HUGE_INTS = st.sampled_from([2**31, 2**32, 2**40, 2**62, 2**63, 2**64, 2**70, 10**400, -(10**400)])
WRONG = st.sampled_from(
    [True, False, np.True_, np.bool_(False), "1", b"1", 1 + 1j, [1.0], {}, object(), np.array(True)]
)
NUMPY_SCALARS = st.sampled_from([np.float64(0.5), np.float32(2.0), np.int64(3), np.uint8(7)])

# A float argument: any float, ints of any size, numpy scalars, or a wrong type.
FLOAT_ARG = FLOATS | st.integers(-5, 5) | HUGE_INTS | NUMPY_SCALARS | WRONG
# A count or seed: small ints, sizes no machine holds, or a wrong type.
COUNT_ARG = st.integers(-3, 60) | HUGE_INTS | NUMPY_SCALARS | WRONG | FLOATS
OPTIONAL = st.none()


def float_arrays(min_size=0, max_size=40):
    return st.lists(FLOATS, min_size=min_size, max_size=max_size).map(
        lambda v: np.array(v, dtype=float)
    )


# Arrays that are not what they seem: other dtypes, other shapes, strided,
# Fortran-ordered, and broadcast arrays of 2**40 elements over one value.
ODD_ARRAYS = st.sampled_from(
    [
        np.zeros((3, 2)),
        np.zeros((0,)),
        np.ones(5, dtype=bool),
        np.arange(6, dtype=np.int64),
        np.array(["a", "b"]),
        np.array([1 + 1j, 2.0]),
        np.ma.array([1.0, 2.0], mask=[0, 1]),
        np.arange(10.0)[::3],
        np.asfortranarray(np.ones((2, 2))),
        np.broadcast_to(0.5, (2**40,)),
        np.broadcast_to(np.int64(1), (2**40,)),
        np.broadcast_to(0.5, (2**20, 2**20)),
        [[1.0, 2.0], [3.0]],
        "weights",
        None,
        3.0,
    ]
)


def arrays_1d():
    return float_arrays() | ODD_ARRAYS | st.lists(FLOAT_ARG, max_size=5)


# --- resampling ----------------------------------------------------------------------


@SETTINGS
@given(
    weights=st.lists(st.floats(0, 1e308) | EXTREME_FLOATS, min_size=0, max_size=40).map(np.array)
    | arrays_1d(),
    scheme=OPTIONAL | st.sampled_from([*pf.RESAMPLING_SCHEMES, "nope", "", 3, True]),
    uniforms=OPTIONAL | st.lists(st.floats(0, 1, exclude_max=True), max_size=40) | arrays_1d(),
    seed=OPTIONAL | COUNT_ARG,
)
def test_resample_is_total(weights, scheme, uniforms, seed):
    names = ["weights", "scheme", "uniforms", "seed"]
    out = call(names, pf.resample, weights, scheme, uniforms=uniforms, seed=seed)
    if out is not None:
        k = np.asarray(weights).shape[0]
        assert out.dtype == np.int64 and out.shape == (k,)
        assert np.all((out >= 0) & (out < k)) and np.all(np.diff(out) >= 0)
    ess = call(["weights"], pf.effective_sample_size, weights)
    if ess is not None:
        k = np.asarray(weights).shape[0]
        assert np.isfinite(ess) and 1.0 - 1e-12 <= ess <= k * (1 + 1e-12)


# --- the likelihood-sharing filter ---------------------------------------------------

RANGES = (
    st.lists(st.tuples(FLOATS, FLOATS), min_size=0, max_size=4)
    | st.just([(0.0, 1.0), (0.0, 2.0)])
    | ODD_ARRAYS
)


@SETTINGS
@given(
    n_particles=OPTIONAL | COUNT_ARG,
    ranges=OPTIONAL | RANGES,
    process_std=OPTIONAL | arrays_1d(),
    observation_std=OPTIONAL | FLOAT_ARG,
    resampling=OPTIONAL | st.sampled_from([*pf.RESAMPLING_SCHEMES, "x", 1]),
    seed=OPTIONAL | COUNT_ARG,
    ys=arrays_1d(),
    y=FLOAT_ARG,
)
def test_shared_filter_is_total(
    n_particles, ranges, process_std, observation_std, resampling, seed, ys, y
):
    kwargs = {
        "n_particles": n_particles,
        "ranges": ranges,
        "process_std": process_std,
        "observation_std": observation_std,
        "resampling": resampling,
        "seed": seed,
    }
    f = call(list(kwargs), pf.SharedLikelihoodFilter, **kwargs)
    if f is None:
        return
    k, n = f.n_particles, f.n_sets
    est = call(["y"], f.step, y)
    if est is not None:
        assert est.shape == (n,) and finite(est)
    out = call(["ys"], f.run, ys)
    if out is not None:
        assert out.shape == (np.asarray(ys).shape[0], n) and finite(out)
    p, w = call(["particles"], lambda: f.particles), call(["weights"], lambda: f.weights)
    assert p is not None and p.shape == (k, n) and finite(p)
    assert w is not None and w.shape == (k,) and finite(w) and abs(w.sum() - 1) < 1e-9
    assert finite(f.estimate) and not np.isnan(f.loglik) and f.loglik != np.inf
    again = call(["particles", "weights", "n_particles"], lambda: pickle.loads(pickle.dumps(f)))
    if again is not None:
        assert np.array_equal(again.particles, f.particles) and again.steps == f.steps
        same = copy.deepcopy(f)
        assert np.array_equal(again.step(0.1), same.step(0.1))


# --- the linear-Gaussian model and its filters --------------------------------------

SMALL_MATRICES = st.integers(1, 3).flatmap(
    lambda n: st.lists(
        st.lists(FLOATS | st.floats(-2, 2), min_size=n, max_size=n), min_size=n, max_size=n
    ).map(lambda rows: (rows,))
)


@SETTINGS
@given(
    scale=st.sampled_from([1.0, 1e-150, 1e150, 1e200, 1e308]),
    F=SMALL_MATRICES | ODD_ARRAYS,
    q=FLOATS | st.floats(0, 2),
    r=FLOATS | st.floats(1e-3, 2),
    steps=COUNT_ARG,
    seed=OPTIONAL | COUNT_ARG,
    n_particles=OPTIONAL | COUNT_ARG,
    ess_threshold=OPTIONAL | FLOAT_ARG,
    ys=arrays_1d() | st.just(np.array([[1e300], [-1.8e308]])),
)
def test_model_and_filters_are_total(scale, F, q, r, steps, seed, n_particles, ess_threshold, ys):
    n = 1
    if isinstance(F, tuple):  # a SMALL_MATRICES draw, to scale
        with np.errstate(over="ignore"):
            F = np.array(F[0], dtype=float) * scale
        n = F.shape[0]
    args = {
        "F": F,
        "G": np.eye(n),
        "H": np.ones((1, n)),
        "Q": np.eye(n) * q,
        "R": [[r]],
        "m0": np.zeros(n),
        "P0": np.eye(n),
    }
    m = call(list(args), pf.LinearGaussianModel, **args)
    if m is None:
        return
    # An overflow may be blamed on the model, any of its matrices, or the data.
    blame = [*args, "model", "ys", "steps", "seed"]
    sim = call(blame, m.simulate, steps, seed)
    if sim is not None:
        xs, zs = sim
        assert xs.shape == (int(steps), n) and zs.shape == (int(steps), 1)
        assert finite(xs) and finite(zs)
    kf = call(blame, pf.kalman_filter, m, ys)
    if kf is not None:
        t = np.asarray(ys).shape[0]
        assert kf.mean.shape == (t, n) and kf.cov.shape == (t, n, n)
        assert finite(kf.mean) and finite(kf.cov) and not np.isnan(kf.loglik)
    bf = call(
        ["n_particles", "ess_threshold", "seed"],
        pf.BootstrapFilter,
        m,
        n_particles=n_particles,
        ess_threshold=ess_threshold,
        seed=seed,
    )
    if bf is not None and bf.n_particles <= 5000:
        res = call([*blame, "n_particles"], bf.run, ys)
        if res is not None:
            assert finite(res.mean) and finite(res.cov) and finite(res.ess)
            assert not np.isnan(res.loglik) and res.loglik != np.inf
            back = pickle.loads(pickle.dumps(res))
            assert np.array_equal(back.mean, res.mean)


# --- the cart-pole -------------------------------------------------------------------

PARAMS = ["pole_half_length", "pole_mass", "cart_mass", "gravity", "hinge_damping", "cart_damping"]


@SETTINGS
@given(
    params=st.fixed_dictionaries({}, optional=dict.fromkeys(PARAMS, OPTIONAL | FLOAT_ARG)),
    state=st.lists(FLOATS | st.floats(-1, 1), min_size=4, max_size=4) | arrays_1d(),
    forces=st.lists(FLOATS | st.floats(-10, 10), max_size=20) | arrays_1d(),
    dt=FLOAT_ARG | st.floats(1e-4, 0.1),
    force=FLOAT_ARG,
    integrator=OPTIONAL | st.sampled_from([*pf.INTEGRATORS, "leapfrog", 2, True]),
)
def test_cart_pole_is_total(params, state, forces, dt, force, integrator):
    cp = call(PARAMS, pf.CartPole, **params)
    if cp is None:
        return
    assert pickle.loads(pickle.dumps(cp)).gravity == cp.gravity
    xs = call(["state0", "forces", "dt", "integrator"], cp.simulate, state, forces, dt, integrator)
    if xs is not None:
        assert xs.shape == (np.asarray(forces).shape[0] + 1, 4) and finite(xs)
    d = call(["state", "force"], cp.derivatives, state, force)
    if d is not None:
        assert d.shape == (4,) and finite(d)
    e = call(["state"], cp.energy, state)
    if e is not None:
        assert np.isfinite(e)


@SETTINGS
@given(
    phi=FLOAT_ARG | arrays_1d() | float_arrays(max_size=12).map(lambda a: a.reshape(-1, 1)),
    pole_half_length=FLOAT_ARG | st.floats(1e-3, 10.0),
)
def test_f1_and_pole_offset_are_total(phi, pole_half_length):
    """Eq (5)'s f1 and l sin(phi): a float for a scalar, an array of the
    input's shape for an array, equal element by element to the scalar calls,
    always finite; anything else is refused naming its argument."""
    for name, f, args, names in [
        ("f1", pf.f1, (phi,), ["phi"]),
        ("pole_offset", pf.pole_offset, (phi, pole_half_length), ["phi", "pole_half_length"]),
    ]:
        out = call(names, f, *args)
        if out is None:
            continue
        if isinstance(out, float):
            assert np.isfinite(out), name
            continue
        assert isinstance(out, np.ndarray) and out.dtype == np.float64, name
        assert out.shape == np.shape(phi) and finite(out), name
        flat = np.asarray(phi, dtype=float).ravel()[:8]
        for x, y in zip(flat, out.ravel()[:8], strict=True):
            assert y == f(float(x), *args[1:]), name


@SETTINGS
@given(x=st.floats(0, 1e308))
def test_reprs_write_floats_as_python_does(x):
    """The reprs are Python: every float reads back as itself."""
    cp = pf.CartPole(cart_damping=x)
    assert f"cart_damping={x!r})" in repr(cp)
    assert eval(repr(cp), vars(pf)).cart_damping == x


@pytest.mark.parametrize(
    "f, name",
    [
        (lambda: pf.resample(np.broadcast_to(0.5, (2**40,))), "weights"),
        (lambda: pf.SharedLikelihoodFilter().run(np.broadcast_to(0.1, (2**40,))), "ys"),
        (lambda: pf.SharedLikelihoodFilter(n_particles=2**31), "n_particles"),
        (
            lambda: pf.CartPole().simulate(np.zeros(4), np.broadcast_to(0.0, (2**40,)), 0.1),
            "forces",
        ),
    ],
)
def test_sizes_no_machine_holds_are_refused_without_allocating(f, name):
    """An array of 2**40 elements that takes no memory (a broadcast view) or a
    count of 2**31 particles must be refused at once, naming the argument."""
    with pytest.raises((MemoryError, ValueError), match="^" + name):
        with memory_limit():
            f()
