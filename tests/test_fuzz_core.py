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
from types import SimpleNamespace

import numpy as np
import pytest
from _reach import reached, reaches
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


def naming(names):
    """A message that starts with one of ``names`` (an argument, possibly
    indexed: ``ranges[1]``, ``state0[2]``, ``phi[0, 3]``)."""
    return r"^({})(\[\d+(, \d+)*\])*(:|\s)".format("|".join(re.escape(n) for n in names))


def call(names, f, *args, **kwargs):
    """f(*args, **kwargs), or None when it raised a clean error naming one of
    ``names``."""
    try:
        with memory_limit():
            return f(*args, **kwargs)
    except (ValueError, TypeError, MemoryError) as e:
        assert re.match(naming(names), str(e)), f"{type(e).__name__} names none of {names}: {e}"
        return None


# What a draw made wrong: None (every argument valid), the name of the one
# argument made wrong, or ANY (unconstrained values, any argument may be at
# fault). The strategies below give each kind: valid arguments from strategies
# of their own, one of them then replaced by a value its rule refuses whatever
# the others are, and the unconstrained values of the original fuzzing.
ANY = "<any argument>"


def expect(wrong, names, f, *args, **kwargs):
    """f(*args, **kwargs) when ``wrong`` is not among the arguments ``names``:
    they are all valid then, and f must succeed. When ``wrong`` is one of
    them, f must refuse, naming it, and None is returned. With ``wrong`` ANY,
    as ``call``: f succeeds or names one of ``names``."""
    if wrong == ANY:
        return call(names, f, *args, **kwargs)
    try:
        with memory_limit():
            out = f(*args, **kwargs)
    except (ValueError, TypeError, MemoryError) as e:
        assert wrong in names, f"valid arguments refused: {type(e).__name__}: {e}"
        assert re.match(naming([wrong]), str(e)), f"{wrong} is wrong, yet {type(e).__name__}: {e}"
        return None
    assert wrong not in names, f"{wrong} is wrong, yet accepted"
    return out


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


# Valid values, and values that no rule of a float, a count or a seed accepts.
# Hypothesis's floats cost about half a millisecond a draw here, so the many
# valid floats of an argument are drawn as m * 10**e (one integer), at any
# magnitude within an exponent range, or from a seeded numpy sample.
def magnitudes(lowest, highest, signed=True):
    """Floats m * 10**e, |m| <= 999, e in [lowest, highest], in one draw,
    small |m| and |e| first (Hypothesis draws small integers more often)."""
    exponents = sorted(range(lowest, highest + 1), key=abs)
    mantissas = sorted(range(-999 if signed else 0, 1000), key=abs)

    def value(i):
        m, e = divmod(i, len(exponents))
        return mantissas[m] * 10.0 ** exponents[e]

    return st.integers(0, len(mantissas) * len(exponents) - 1).map(value)


REALS = st.floats(allow_nan=False, allow_infinity=False) | st.floats(-10, 10) | NUMPY_SCALARS
BAD_REALS = st.sampled_from(
    [
        np.nan,
        np.inf,
        -np.inf,
        True,
        np.True_,
        "1",
        b"1",
        1 + 1j,
        [1.0],
        {},
        np.array([0.5]),
        10**400,
    ]
)
SEEDS = st.integers(0, 2**64 - 1) | st.sampled_from([np.uint64(2**64 - 1), np.int64(7)])
BAD_SEEDS = st.sampled_from(
    [-1, 2**64, 2**70, -(10**400), True, np.True_, 1.5, "0", np.float64(1.0), [1], 1 + 1j]
)
BAD_COUNTS = st.sampled_from(
    [0, -1, -(2**70), 2**64, 2**70, True, np.True_, 1.5, "3", np.float64(3.0), [3], 1 + 1j]
)
BAD_SCHEMES = st.sampled_from(["x", "", "Systematic", 1, True, b"systematic", ["systematic"]])
# Arrays no 1-D float argument accepts: other shapes, dtypes, a mask, ragged
# lists, a bool among numbers, and 2**40 elements (refused before allocating).
BAD_ARRAYS = st.sampled_from(
    [
        np.zeros((3, 2)),
        np.zeros((2, 1)),
        np.ones(5, dtype=bool),
        np.array(["a", "b"]),
        np.array([1 + 1j, 2.0]),
        np.ma.array([1.0, 2.0], mask=[0, 1]),
        np.broadcast_to(0.5, (2**40,)),
        np.broadcast_to(np.int64(1), (2**40,)),
        np.broadcast_to(0.5, (2**20, 2**20)),
        [[1.0, 2.0], [3.0]],
        [1.0, True],
        "weights",
        None,
        3.0,
    ]
)


def as_given(values, form):
    """A list of floats as an argument of another form: a list, a tuple, a
    float64 array, or a strided view of one."""
    if form == "list":
        return list(values)
    if form == "tuple":
        return tuple(values)
    if form == "strided":
        return np.repeat(np.array(values, dtype=float), 2)[::2]
    return np.array(values, dtype=float)


FORMS = st.sampled_from(["list", "tuple", "array", "strided"])


@st.composite
def with_one_replaced(draw, values, bad):
    """``values`` (a non-empty list) with one element replaced by a draw of ``bad``."""
    i = draw(st.integers(0, len(values) - 1))
    return [*values[:i], draw(bad), *values[i + 1 :]]


# --- resampling ----------------------------------------------------------------------


RESAMPLE = ["weights", "scheme", "uniforms", "seed"]
WEIGHT = magnitudes(-320, 299, signed=False) | st.sampled_from([0.0, 5e-324, 1e302])
MAYBE_SCHEME = OPTIONAL | st.sampled_from(pf.RESAMPLING_SCHEMES)
BAD_WEIGHTS = BAD_ARRAYS | st.sampled_from(
    [[], [0.0, 0.0], [-1.0, 1.0], [np.nan, 1.0], [np.inf, 1.0], [1e308, 1e308], [-0.0]]
)
BAD_UNIFORMS = st.sampled_from([-1e-300, -0.5, 1.0, 1.5, np.nan, np.inf])
BAD_UNIFORMS_HOW = st.sampled_from(["one more", "one fewer", "2-D", "text", "a bool", "a value"])


@st.composite
def uniforms_for(draw, scheme, k):
    """The uniforms ``scheme`` takes for ``k`` weights: one for systematic,
    else k; each in [0, 1), the largest below 1 among them now and then."""
    n = 1 if scheme in (None, "systematic") else k
    u = np.random.default_rng(draw(st.integers(0, 2**32))).random(n)
    if draw(st.booleans()):
        u[draw(st.integers(0, n - 1))] = draw(st.sampled_from([0.0, 1 - 2**-53]))
    return as_given(u.tolist(), draw(FORMS))


@st.composite
def weight_lists(draw, k):
    """k non-negative finite weights of a positive finite sum: uniform, over
    600 orders of magnitude, mostly zero, or one alone; with up to two of
    WEIGHT's values put in. (A seeded sample costs a few draws; a list of
    Hypothesis's floats costs one each.)"""
    rng = np.random.default_rng(draw(st.integers(0, 2**32)))
    kind = draw(st.sampled_from(["uniform", "magnitudes", "sparse", "one"]))
    if kind == "uniform":
        w = rng.random(k)
    elif kind == "magnitudes":
        w = 10.0 ** rng.uniform(-323, 300, k)
    elif kind == "sparse":
        w = rng.random(k) * (rng.random(k) < 0.2)
    else:
        w = np.zeros(k)
        w[rng.integers(k)] = 10.0 ** rng.uniform(-320, 300)
    for _ in range(draw(st.integers(0, 2))):
        w[draw(st.integers(0, k - 1))] = draw(WEIGHT)
    if not w.any():
        w[0] = 1.0
    return w.tolist()


@st.composite
def resample_args(draw):
    """Valid arguments (non-negative finite weights of a positive finite sum,
    and either uniforms of the scheme's count, a seed or neither), and the
    same with one of them made wrong: (valid, (arguments, its name))."""
    k = draw(st.integers(1, 40))
    w = draw(weight_lists(k))
    scheme = draw(MAYBE_SCHEME)
    by = draw(st.sampled_from(["uniforms", "seed", "neither"]))
    valid = {
        "weights": as_given(w, draw(FORMS)),
        "scheme": scheme,
        "uniforms": draw(uniforms_for(scheme, k)) if by == "uniforms" else None,
        "seed": draw(SEEDS) if by == "seed" else None,
    }
    wrong = draw(st.sampled_from(RESAMPLE))
    if wrong == "weights":
        if draw(st.booleans()):
            bad = draw(BAD_WEIGHTS)
        else:
            bad = list(w)
            bad[draw(st.integers(0, k - 1))] = draw(st.sampled_from([-1.0, np.nan, np.inf]))
    elif wrong == "scheme":
        bad = draw(BAD_SCHEMES)
    elif wrong == "uniforms":
        u = list(draw(uniforms_for(scheme, k)))
        bad = {
            "one more": [*u, 0.5],
            "one fewer": u[1:],
            "2-D": np.array([u]),
            "text": "u",
            "a bool": [*u[1:], True],
            "a value": [draw(BAD_UNIFORMS), *u[1:]],
        }[draw(BAD_UNIFORMS_HOW)]
    else:
        bad = draw(BAD_SEEDS)
    made_wrong = {**valid, wrong: bad}
    if wrong in ("uniforms", "seed"):
        # With the other of the two left out; or valid uniforms and a seed,
        # which the uniforms are refused for.
        made_wrong["seed" if wrong == "uniforms" else "uniforms"] = None
        if wrong == "uniforms" and draw(st.booleans()):
            made_wrong.update(uniforms=u, seed=draw(SEEDS))
    return valid, (made_wrong, wrong)


def check_resample(args, wrong):
    """resample and the ESS over ``args``: valid ones succeed, in the
    documented range; a wrong one is refused by name."""
    out = expect(wrong, RESAMPLE, lambda a: pf.resample(a.pop("weights"), **a), dict(args))
    weights = args["weights"]
    if out is not None:
        k = np.asarray(weights).shape[0]
        assert out.dtype == np.int64 and out.shape == (k,)
        assert np.all((out >= 0) & (out < k)) and np.all(np.diff(out) >= 0)
        if wrong is None:
            reached("resampled")
    elif wrong != ANY:
        reached("refused")
    ess = expect(wrong, ["weights"], pf.effective_sample_size, weights)
    if ess is not None:
        k = np.asarray(weights).shape[0]
        assert np.isfinite(ess) and 1.0 - 1e-12 <= ess <= k * (1 + 1e-12)
        if wrong is None:
            reached("ess")


# Every example draws valid arguments (which must resample and give an ESS)
# and the same with one made wrong (which must be refused by name): each
# passing example reaches all three, and the floors are nine tenths of the
# 150 examples.
@reaches(resampled=135, ess=135, refused=135)
@SETTINGS
@given(
    args=resample_args(),
    weights=st.lists(st.floats(0, 1e308) | EXTREME_FLOATS, min_size=0, max_size=40).map(np.array)
    | arrays_1d(),
    scheme=OPTIONAL | st.sampled_from([*pf.RESAMPLING_SCHEMES, "nope", "", 3, True]),
    uniforms=OPTIONAL | st.lists(st.floats(0, 1, exclude_max=True), max_size=40) | arrays_1d(),
    seed=OPTIONAL | COUNT_ARG,
)
def test_resample_is_total(args, weights, scheme, uniforms, seed):
    valid, (made_wrong, wrong) = args
    check_resample(valid, None)
    check_resample(made_wrong, wrong)
    check_resample({"weights": weights, "scheme": scheme, "uniforms": uniforms, "seed": seed}, ANY)


# --- the likelihood-sharing filter ---------------------------------------------------

RANGES = (
    st.lists(st.tuples(FLOATS, FLOATS), min_size=0, max_size=4)
    | st.just([(0.0, 1.0), (0.0, 2.0)])
    | ODD_ARRAYS
)
SHARED = ["n_particles", "ranges", "process_std", "observation_std", "resampling", "seed"]
BOUNDS = magnitudes(-320, 97) | st.sampled_from([-1e100, -0.0, 1e100])
STDS = magnitudes(-320, 97, signed=False) | st.sampled_from([5e-324, 1e100])


# (Strategies are built once, here: building them inside a composite, at
# every draw, costs more than the draws.)
SHARED_K = st.none() | st.integers(1, 300) | st.just(np.int64(9))
SIGMA_Y = (
    st.none()
    | magnitudes(-100, 97).map(abs).filter(bool)
    | st.sampled_from([1e-100, 1e100, 2, np.float32(0.5)])
)
SCHEMES = st.none() | st.sampled_from(pf.RESAMPLING_SCHEMES)
RANGE_FORMS = st.sampled_from(["tuples", "array", "lists"])
MAYBE_SEED = OPTIONAL | SEEDS


@st.composite
def valid_shared(draw):
    """Arguments the filter must accept: 2-4 ordered ranges within 1e100
    (None: the default two), process noise in [0, 1e100] for each (None
    only for two sets), sigma_y in [1e-100, 1e100], each argument else None."""
    n_sets = draw(st.integers(2, 4))
    ranges = [tuple(sorted((draw(BOUNDS), draw(BOUNDS)))) for _ in range(n_sets)]
    std = [draw(STDS) for _ in range(n_sets)]
    form = draw(RANGE_FORMS)
    if form == "array":
        ranges = np.array(ranges)
    elif form == "lists":
        ranges = [list(r) for r in ranges]
    two = n_sets == 2
    return {
        "n_particles": draw(SHARED_K),
        "ranges": None if two and draw(st.booleans()) else ranges,
        "process_std": None if two and draw(st.booleans()) else as_given(std, draw(FORMS)),
        "observation_std": draw(SIGMA_Y),
        "resampling": draw(SCHEMES),
        "seed": draw(MAYBE_SEED),
    }


BAD_PAIRS = st.sampled_from(
    [
        *[(1.0, 0.0), (np.nan, 1.0), (0.0, np.nan), (-np.inf, 0.0), (0.0, np.inf)],
        *[(-2e100, 0.0), (0.0, 1.1e100), (True, 1.0), ("a", 1.0), (0.0, 1.0, 2.0)],
    ]
)
BAD_RANGES = st.sampled_from(
    [[], [(0.0, 1.0)], np.zeros(3), np.zeros((2, 3)), np.zeros((2, 2, 2)), "ranges", 3.0, {}]
)


BAD_K = BAD_COUNTS | st.just(2**32)  # K's ancestors are 32-bit
BAD_STD = {
    n: st.sampled_from([[0.1] * (n + 1), [0.1] * (n - 1), np.zeros((n, 1)), "std", 0.1, {}])
    | with_one_replaced([0.1] * n, st.sampled_from([-0.1, np.nan, np.inf, 2e100, True]))
    | (st.just(None) if n > 2 else st.nothing())  # needed beyond two sets
    for n in (2, 3, 4)
}
BAD_SIGMA_Y = BAD_REALS | st.sampled_from([0.0, -1.0, 5e-324, 0.99e-100, 1.01e100])
WRONG_SHARED = st.sampled_from(SHARED)


@st.composite
def one_wrong_shared(draw, kwargs):
    """The valid ``kwargs`` with one argument made wrong: (arguments, its name)."""
    n_sets = 2 if kwargs["ranges"] is None else len(kwargs["ranges"])
    wrong = draw(WRONG_SHARED)
    if wrong == "n_particles":
        bad = draw(BAD_K)
    elif wrong == "ranges":
        # As many ranges as process_std has values, one of them wrong; or
        # fewer than two, or not pairs at all.
        bad = [tuple(r) for r in kwargs["ranges"]] if n_sets > 2 else [(0.0, 0.5), (0.0, 1.0)]
        if draw(st.booleans()):
            bad[draw(st.integers(0, n_sets - 1))] = draw(BAD_PAIRS)
        else:
            bad = draw(BAD_RANGES)
    elif wrong == "process_std":
        bad = draw(BAD_STD[n_sets])
    elif wrong == "observation_std":
        bad = draw(BAD_SIGMA_Y)
    elif wrong == "resampling":
        bad = draw(BAD_SCHEMES)
    else:
        bad = draw(BAD_SEEDS)
    return {**kwargs, wrong: bad}, wrong


@st.composite
def shared_settings(draw):
    """Valid arguments, and the same with one of them made wrong."""
    valid = draw(valid_shared())
    return valid, draw(one_wrong_shared(valid))


ANY_SHARED = st.fixed_dictionaries(
    {
        "n_particles": OPTIONAL | COUNT_ARG,
        "ranges": OPTIONAL | RANGES,
        "process_std": OPTIONAL | arrays_1d(),
        "observation_std": OPTIONAL | FLOAT_ARG,
        "resampling": OPTIONAL | st.sampled_from([*pf.RESAMPLING_SCHEMES, "x", 1]),
        "seed": OPTIONAL | COUNT_ARG,
    }
)
# An observation: finite or NaN (missing).
OBSERVED = st.floats(allow_infinity=False) | st.floats(-1, 1)


SCALES = st.sampled_from([1e-300, 1e-3, 1.0, 1e3, 1e100, 1e300])
MISSING = st.sampled_from([0.0, 0.1, 0.5, 1.0])


@st.composite
def observations(draw, max_size=20):
    """1 to ``max_size`` finite or NaN observations: a normal sample at any
    scale, some missing, and up to two of Hypothesis's own floats."""
    n = draw(st.integers(1, max_size))
    rng = np.random.default_rng(draw(st.integers(0, 2**32)))
    v = rng.standard_normal(n) * draw(SCALES)
    v[rng.random(n) < draw(MISSING)] = np.nan
    for _ in range(draw(st.integers(0, 2))):
        v[draw(st.integers(0, n - 1))] = draw(OBSERVED)
    return v.tolist()


BAD_OBSERVED = st.sampled_from(
    [np.inf, -np.inf, True, np.True_, "1", b"1", 1 + 1j, [1.0], {}, None, np.array([0.5]), 10**400]
)
GOOD_YS = st.tuples(observations(), FORMS).map(lambda a: as_given(*a))
BAD_YS = BAD_ARRAYS | st.tuples(
    observations(8).flatmap(lambda v: with_one_replaced(v, st.sampled_from([np.inf, -np.inf]))),
    FORMS,
).map(lambda a: as_given(*a))


# Each example builds a filter of valid settings (which must succeed) and
# runs valid observations through it, and has one of a second set of valid
# settings made wrong (which must be refused by that argument's name); so
# every passing example reaches "built", "stepped", "ran" and "refused", and
# the floors are nine tenths of the 150 (shrinking or a replayed database
# entry only add examples). "unconstrained built" (the original fuzzing's
# settings, accepted in 6-14 of the 150) has no floor.
@reaches(built=135, refused=135, stepped=135, ran=135)
@SETTINGS
@given(
    settings=shared_settings(),
    unconstrained=ANY_SHARED,
    y=OBSERVED | REALS,
    bad_y=BAD_OBSERVED,
    any_y=FLOAT_ARG,
    ys=GOOD_YS,
    bad_ys=BAD_YS,
    any_ys=arrays_1d(),
)
def test_shared_filter_is_total(settings, unconstrained, y, bad_y, any_y, ys, bad_ys, any_ys):
    valid, (kwargs, wrong) = settings
    assert expect(wrong, SHARED, pf.SharedLikelihoodFilter, **kwargs) is None
    reached("refused")
    for kwargs, wrong in [(valid, None), (unconstrained, ANY)]:
        f = expect(wrong, SHARED, pf.SharedLikelihoodFilter, **kwargs)
        if f is not None:
            reached("built" if wrong is None else "unconstrained built")
            check_shared_filter(f, wrong, [y, bad_y, any_y], [ys, bad_ys, any_ys])


def check_shared_filter(f, wrong, y, ys):
    """A built filter steps a valid y and runs valid ys, refuses a wrong one by
    name, steps or refuses an unconstrained one, and its state stays finite."""
    k, n = f.n_particles, f.n_sets
    for value, value_wrong in zip(y, [None, "y", ANY], strict=True):
        est = expect(value_wrong, ["y"], f.step, value)
        if est is not None:
            assert est.shape == (n,) and finite(est)
            if value_wrong is None:
                reached("stepped")
    for values, values_wrong in zip(ys, [None, "ys", ANY], strict=True):
        out = expect(values_wrong, ["ys"], f.run, values)
        if out is not None:
            assert out.shape == (np.asarray(values).shape[0], n) and finite(out)
            if values_wrong is None:
                reached("ran")
    p, w = call(["particles"], lambda: f.particles), call(["weights"], lambda: f.weights)
    assert p is not None and p.shape == (k, n) and finite(p)
    assert w is not None and w.shape == (k,) and finite(w) and abs(w.sum() - 1) < 1e-9
    assert finite(f.estimate) and not np.isnan(f.loglik) and f.loglik != np.inf
    # A filter of valid settings always pickles.
    again = expect(
        None if wrong is None else ANY,
        ["particles", "weights", "n_particles"],
        lambda: pickle.loads(pickle.dumps(f)),
    )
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


MODEL = ["F", "G", "H", "Q", "R", "m0", "P0"]
BAD_STEPS = st.sampled_from([-1, -(2**70), 2**64, 2**70, True, 1.5, "3", np.float64(3.0), [3]])
BAD_ESS = st.sampled_from([-0.1, 1.5, -np.inf, np.nan, True, "0.5", [0.5], 10**400])
WRONG_MODEL = st.sampled_from(
    ["F", "Q", "R", "steps", "seed", "n_particles", "ess_threshold", "ys"]
)
SIMULATED = "<the model's own observations>"
STEPS = st.integers(0, 60) | st.just(np.int64(7))
MAYBE_K = OPTIONAL | st.integers(1, 300)
MAYBE_ESS = OPTIONAL | st.floats(0, 1)
NOT_FINITE = st.sampled_from([np.nan, np.inf, -np.inf])
BAD_F_HOW = st.sampled_from(["not square", "1-D", "3-D", "text", "bool", "not finite"])
BAD_MODEL_YS = st.sampled_from(
    [
        *[np.zeros((3, 2)), np.zeros((2, 1, 1)), "ys", np.ones(3, dtype=bool), [0.1, True]],
        *[[0.1, np.inf], [-np.inf], np.broadcast_to(0.5, (2**40,))],
    ]
)


@st.composite
def model_args(draw):
    """Valid arguments (F of 1-3 states with entries in [-1.5, 1.5], which
    over 60 steps grows states by at most 4.5**60 = 1e39; q in [0, 2], r in
    [1e-3, 2]; observations of the model itself or at any scale up to 1e6,
    some missing), and the same with one made wrong: (valid, (args, name))."""
    n = draw(st.integers(1, 3))
    rng = np.random.default_rng(draw(st.integers(0, 2**32)))
    F = rng.uniform(-1.5, 1.5, (n, n)) * (rng.random((n, n)) < draw(st.sampled_from([0.5, 1])))
    if draw(st.booleans()):
        F[draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))] = draw(st.floats(-1.5, 1.5))
    steps = draw(STEPS)
    t = draw(st.integers(0, 30))
    if draw(st.booleans()):  # observations at any scale, some missing
        ys = rng.standard_normal(t) * draw(st.sampled_from([1e-300, 1.0, 1e6]))
        ys[rng.random(t) < 0.2] = np.nan
    else:  # the model's own, from its random walk (simulated below)
        ys = SIMULATED
    valid = {
        "n": n,
        "F": F,
        "q": draw(st.floats(0, 2)),
        "r": draw(st.floats(1e-3, 2)),
        "steps": steps,
        "seed": draw(MAYBE_SEED),
        "n_particles": draw(MAYBE_K),
        "ess_threshold": draw(MAYBE_ESS),
        "ys": ys if ys is SIMULATED or draw(st.booleans()) else ys[:, None],
        "t": t,
    }
    wrong = draw(WRONG_MODEL)
    made_wrong = dict(valid)
    if wrong == "F":
        made_wrong["F"] = {
            "not square": np.zeros((n, n + 1)),
            "1-D": np.zeros(n),
            "3-D": np.zeros((n, n, 1)),
            "text": "F",
            "bool": np.full((n, n), True),
            "not finite": np.where(np.eye(n), draw(NOT_FINITE), F),
        }[draw(BAD_F_HOW)]
    elif wrong == "Q":
        made_wrong["q"] = draw(st.sampled_from([-1e-3, -2.0, np.nan, np.inf]))
    elif wrong == "R":
        made_wrong["r"] = draw(st.sampled_from([0.0, -1.0, np.nan, np.inf]))
    elif wrong == "steps":
        made_wrong["steps"] = draw(BAD_STEPS)
    elif wrong == "seed":
        made_wrong["seed"] = draw(BAD_SEEDS)
    elif wrong == "n_particles":
        made_wrong["n_particles"] = draw(BAD_COUNTS)
    elif wrong == "ess_threshold":
        made_wrong["ess_threshold"] = draw(BAD_ESS)
    else:
        made_wrong["ys"] = draw(BAD_MODEL_YS)
    return valid, (made_wrong, wrong)


def check_model(F, q, r, steps, seed, n_particles, ess_threshold, ys, wrong, n=1, t=None):
    """The model, simulate, the Kalman filter and a bootstrap filter: valid
    arguments succeed with finite outputs of the documented shapes, a wrong
    one is refused by name, and unconstrained ones (wrong ANY) either."""
    args = {
        "F": F,
        "G": np.eye(n),
        "H": np.ones((1, n)),
        "Q": np.eye(n) * q,
        "R": [[r]],
        "m0": np.zeros(n),
        "P0": np.eye(n),
    }
    strict = wrong != ANY
    m = expect(wrong, MODEL, pf.LinearGaussianModel, **args)
    if m is None:
        if strict:
            reached("refused")
        return
    if ys is SIMULATED:
        ys = m.simulate(t, 1)[1]
    # An overflow may be blamed on the model, any of its matrices, or the data.
    blame = [*args, "model", "ys", "steps", "seed"]
    sim = expect(wrong, ["steps", "seed"] if strict else blame, m.simulate, steps, seed)
    if sim is not None:
        xs, zs = sim
        assert xs.shape == (int(steps), n) and zs.shape == (int(steps), 1)
        assert finite(xs) and finite(zs)
        if wrong is None:
            reached("simulated")
    kf = expect(wrong, ["ys"] if strict else blame, pf.kalman_filter, m, ys)
    if kf is not None:
        t = np.asarray(ys).shape[0]
        assert kf.mean.shape == (t, n) and kf.cov.shape == (t, n, n)
        assert finite(kf.mean) and finite(kf.cov) and not np.isnan(kf.loglik)
        if wrong is None:
            reached("kalman")
    bf = expect(
        wrong,
        ["n_particles", "ess_threshold", "seed"],
        pf.BootstrapFilter,
        m,
        n_particles=n_particles,
        ess_threshold=ess_threshold,
        seed=seed,
    )
    if bf is not None and bf.n_particles <= 5000:
        res = expect(wrong, ["ys"] if strict else [*blame, "n_particles"], bf.run, ys)
        if res is not None:
            assert finite(res.mean) and finite(res.cov) and finite(res.ess)
            assert not np.isnan(res.loglik) and res.loglik != np.inf
            back = pickle.loads(pickle.dumps(res))
            assert np.array_equal(back.mean, res.mean)
            if wrong is None:
                reached("filtered")
    if strict and wrong is not None:
        reached("refused")


# Every example draws a valid model with valid arguments (which must
# simulate, Kalman-filter and bootstrap-filter) and the same with one made
# wrong (which must be refused by name): each passing example reaches all
# four branches; the floors are nine tenths of the 150 examples.
@reaches(simulated=135, kalman=135, filtered=135, refused=135)
@SETTINGS
@given(
    args=model_args(),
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
def test_model_and_filters_are_total(
    args, scale, F, q, r, steps, seed, n_particles, ess_threshold, ys
):
    valid, (made_wrong, wrong) = args
    check_model(**valid, wrong=None)
    check_model(**made_wrong, wrong=wrong)
    n = 1
    if isinstance(F, tuple):  # a SMALL_MATRICES draw, to scale
        with np.errstate(over="ignore"):
            F = np.array(F[0], dtype=float) * scale
        n = F.shape[0]
    check_model(F, q, r, steps, seed, n_particles, ess_threshold, ys, ANY, n)


# --- the cart-pole -------------------------------------------------------------------

PARAMS = ["pole_half_length", "pole_mass", "cart_mass", "gravity", "hinge_damping", "cart_damping"]


POSITIVE = ["pole_half_length", "pole_mass", "cart_mass", "gravity"]
CART_POLE = [*PARAMS, "state", "forces", "dt", "force", "integrator"]
# Moderate parameters: the slowest time constant of the hinge's damping,
# b / (m l**2) <= 0.05 / (0.1 * 0.2**2) = 12.5 /s, of the cart's, 5 / 0.5 = 10
# /s, and the pole's sqrt(g / l) <= 10 /s, times dt <= 0.02 s, stay at most
# 0.25: no integrator diverges in 20 steps. (Stiffer settings are refused
# naming dt, "dt, forces or the parameters are too large for the integrator".)
MODERATE = {
    "pole_half_length": st.floats(0.2, 2),
    "pole_mass": st.floats(0.1, 5),
    "cart_mass": st.floats(0.5, 10),
    "gravity": st.floats(1, 20),
    "hinge_damping": st.floats(0, 0.05),
    "cart_damping": st.floats(0, 5),
}
BAD_STATES = st.sampled_from(
    [[0.0] * 3, [0.0] * 5, np.zeros((2, 4)), "abcd", [0.0, 0.0, True, 0.0], None, 3.0]
) | st.sampled_from([np.nan, np.inf, -np.inf]).flatmap(
    lambda v: st.integers(0, 3).map(lambda i: [*[0.1] * i, v, *[0.1] * (3 - i)])
)
BAD_FORCES = st.sampled_from(
    [[np.nan], [0.0, np.inf], [-np.inf], np.zeros((2, 2)), "ab", [1.0, True], None]
)
BAD_DTS = st.sampled_from([0.0, -0.1, -np.inf, np.nan, np.inf, True, "0.1", [0.1], 10**400])
BAD_INTEGRATORS = st.sampled_from(["leapfrog", "", "RK4", 2, True, ["rk4"]])
HOW = st.sampled_from(["left out", "None", "value"])
MAYBE_INTEGRATOR = OPTIONAL | st.sampled_from(pf.INTEGRATORS)
WRONG_CART_POLE = st.sampled_from(CART_POLE)
BAD_NON_NEGATIVE = BAD_REALS | st.sampled_from([-1.0, -1e-300])
BAD_POSITIVE = BAD_NON_NEGATIVE | st.just(0.0)


@st.composite
def cart_pole_args(draw):
    """Valid arguments (each parameter left out, None, or a MODERATE value; a
    state in [-1, 1]^4, up to 20 forces in [-10, 10] N, dt in [1e-4, 0.02] s),
    and the same with one made wrong: (valid, (arguments, its name))."""
    params = {}
    for name in PARAMS:
        how = draw(HOW)
        if how != "left out":
            params[name] = None if how == "None" else draw(MODERATE[name])
    rng = np.random.default_rng(draw(st.integers(0, 2**32)))
    valid = {
        "params": params,
        "state": as_given(rng.uniform(-1, 1, 4).tolist(), draw(FORMS)),
        "forces": as_given(rng.uniform(-10, 10, draw(st.integers(0, 20))).tolist(), draw(FORMS)),
        "dt": draw(st.floats(1e-4, 0.02)),
        "force": draw(st.floats(-10, 10)),
        "integrator": draw(MAYBE_INTEGRATOR),
    }
    wrong = draw(WRONG_CART_POLE)
    made_wrong = {**valid}
    if wrong in PARAMS:
        bad = BAD_POSITIVE if wrong in POSITIVE else BAD_NON_NEGATIVE
        made_wrong["params"] = {**params, wrong: draw(bad)}
    else:
        made_wrong[wrong] = draw(
            {
                "state": BAD_STATES,
                "forces": BAD_FORCES,
                "dt": BAD_DTS,
                "force": BAD_REALS,
                "integrator": BAD_INTEGRATORS,
            }[wrong]
        )
    return valid, (made_wrong, wrong)


def check_cart_pole(params, state, forces, dt, force, integrator, wrong):
    """A cart-pole of valid parameters simulates, differentiates and gives
    the energy of valid arguments, finite; a wrong argument is refused by
    name, by each call that takes it (simulate calls the state state0)."""
    cp = expect(wrong, PARAMS, pf.CartPole, **params)
    if cp is None:
        return
    assert pickle.loads(pickle.dumps(cp)).gravity == cp.gravity
    xs = expect(
        "state0" if wrong == "state" else wrong,
        ["state0", "forces", "dt", "integrator"],
        cp.simulate,
        state,
        forces,
        dt,
        integrator,
    )
    if xs is not None:
        assert xs.shape == (np.asarray(forces).shape[0] + 1, 4) and finite(xs)
        if wrong is None:
            reached("simulated")
    d = expect(wrong, ["state", "force"], cp.derivatives, state, force)
    if d is not None:
        assert d.shape == (4,) and finite(d)
        if wrong is None:
            reached("derivatives")
    e = expect(wrong, ["state"], cp.energy, state)
    if e is not None:
        assert np.isfinite(e)
        if wrong is None:
            reached("energy")


# Every example draws valid arguments (which must simulate, differentiate and
# give the energy) and the same with one made wrong (which its call must
# refuse by name): each passing example reaches all four branches, and the
# floors are nine tenths of the 150 examples.
@reaches(simulated=135, derivatives=135, energy=135, refused=135)
@SETTINGS
@given(
    args=cart_pole_args(),
    params=st.fixed_dictionaries({}, optional=dict.fromkeys(PARAMS, OPTIONAL | FLOAT_ARG)),
    state=st.lists(FLOATS | st.floats(-1, 1), min_size=4, max_size=4) | arrays_1d(),
    forces=st.lists(FLOATS | st.floats(-10, 10), max_size=20) | arrays_1d(),
    dt=FLOAT_ARG | st.floats(1e-4, 0.1),
    force=FLOAT_ARG,
    integrator=OPTIONAL | st.sampled_from([*pf.INTEGRATORS, "leapfrog", 2, True]),
)
def test_cart_pole_is_total(args, params, state, forces, dt, force, integrator):
    valid, (made_wrong, wrong) = args
    check_cart_pole(**valid, wrong=None)
    check_cart_pole(**made_wrong, wrong=wrong)  # expect() checks the refusal
    reached("refused")
    check_cart_pole(params, state, forces, dt, force, integrator, ANY)


BAD_PHIS = st.sampled_from(
    [
        *[np.nan, np.inf, -np.inf, True, np.True_, "1", b"1", 1 + 1j, {}, None, 10**400],
        *[[0.1, np.nan], [[0.1], [np.inf]], np.ones(3, dtype=bool), np.ma.array([0.1])],
        [0.1, True],
    ]
)
BAD_LENGTHS = BAD_REALS | st.sampled_from([0.0, -1.0, -5e-324, None])


PHI = magnitudes(-320, 150)
PHI_FORMS = st.sampled_from(["float", "array", "column", "list", "2-D", "int", "float32", "int64"])
LENGTH = magnitudes(-320, 305, signed=False).filter(bool) | st.floats(1e-3, 10.0)
WRONG_PHI = st.sampled_from(["phi", "pole_half_length"])


@st.composite
def phi_args(draw):
    """A valid phi (finite, |phi| < 1e153, so that f1's 0.8 phi**2 stays
    finite: a float, an int, a numpy scalar, or an array of any shape) and
    pole_half_length (finite, > 0); and the same with one made wrong."""
    values = [draw(PHI) for _ in range(draw(st.integers(0, 6)))]
    phi = {
        "float": values[0] if values else 0.0,
        "array": np.array(values),
        "column": np.array(values).reshape(-1, 1),
        "list": values,
        "2-D": np.array(values + values).reshape(2, -1),
        "int": 3,
        "float32": np.float32(0.25),
        "int64": np.int64(-2),
    }[draw(PHI_FORMS)]
    length = draw(LENGTH)
    wrong = draw(WRONG_PHI)
    bad = draw(BAD_PHIS if wrong == "phi" else BAD_LENGTHS)
    made_wrong = (bad, length) if wrong == "phi" else (phi, bad)
    return (phi, length), (made_wrong, wrong)


def check_phi(phi, pole_half_length, wrong):
    for name, f, args, names in [
        ("f1", pf.f1, (phi,), ["phi"]),
        ("pole_offset", pf.pole_offset, (phi, pole_half_length), ["phi", "pole_half_length"]),
    ]:
        out = expect(wrong, names, f, *args)
        if out is None:
            continue
        if wrong is None:
            reached(name)
        if isinstance(out, float):
            assert np.isfinite(out), name
            continue
        assert isinstance(out, np.ndarray) and out.dtype == np.float64, name
        assert out.shape == np.shape(phi) and finite(out), name
        flat = np.asarray(phi, dtype=float).ravel()[:8]
        for x, y in zip(flat, out.ravel()[:8], strict=True):
            assert y == f(float(x), *args[1:]), name


# Every example draws a valid phi and length (both functions must succeed)
# and the same with one made wrong (refused by name): each passing example
# reaches the three branches; the floors are nine tenths of the 150.
@reaches(f1=135, pole_offset=135, refused=135)
@SETTINGS
@given(
    args=phi_args(),
    phi=FLOAT_ARG | arrays_1d() | float_arrays(max_size=12).map(lambda a: a.reshape(-1, 1)),
    pole_half_length=FLOAT_ARG | st.floats(1e-3, 10.0),
)
def test_f1_and_pole_offset_are_total(args, phi, pole_half_length):
    """Eq (5)'s f1 and l sin(phi): a float for a scalar, an array of the
    input's shape for an array, equal element by element to the scalar calls,
    always finite; anything else is refused naming its argument."""
    valid, (made_wrong, wrong) = args
    check_phi(*valid, None)
    check_phi(*made_wrong, wrong)
    reached("refused")
    check_phi(phi, pole_half_length, ANY)


# A Python model whose particles stay at 0 and weigh alike.
_STILL = SimpleNamespace(
    initial=lambda rng, n: np.zeros((n, 1)),
    transition=lambda t, x, rng: x,
    log_likelihood=lambda t, x, y: np.zeros(len(x)),
)


@pytest.mark.parametrize(
    "f, name",
    [
        (pf.f1, "phi"),
        (lambda phi: pf.pole_offset(phi, 0.5), "phi"),
        (lambda ys: pf.BootstrapFilter(_STILL, n_particles=4, seed=0).run(ys), "ys"),
    ],
    ids=["f1", "pole_offset", "BootstrapFilter(python model).run"],
)
def test_a_bool_among_numbers_is_refused(f, name):
    """A bool among numbers is refused like a bare one (issue 21, item 10),
    as every other entry point does. These three converted with numpy before
    the check, and read [0.1, True] as [0.1, 1.0]."""
    with pytest.raises(TypeError, match=rf"^{name}: .*bool"):
        f([0.1, True])


# Every float in [0, 1e308] is a valid damping: every passing example reads
# back, and the floor is nine tenths of the 150.
@reaches(**{"read back": 135})
@SETTINGS
@given(x=st.floats(0, 1e308))
def test_reprs_write_floats_as_python_does(x):
    """The reprs are Python: every float reads back as itself."""
    cp = pf.CartPole(cart_damping=x)
    assert f"cart_damping={x!r})" in repr(cp)
    assert eval(repr(cp), vars(pf)).cart_damping == x
    reached("read back")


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
