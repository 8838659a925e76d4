"""Property-based tests of Scenario, run_episode and run_episodes: any value for
any field is accepted or refused by name, and an accepted scenario runs to a
clean end (no panic, no NaN outside the documented places)."""

import math
import re

import numpy as np
from _reach import reached, reaches
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import pfpendulum as pf

FIELDS = pf.Scenario.fields()
INFO = {f["name"]: f for f in pf.Scenario.field_info()}
ARRAYS = ["cart_position", "cart_velocity", "angle", "angular_velocity"]

floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, 1e-300, -1e-300, 1e308, -1e308, 5e-324, 0.5, 2.0, 1e9]
)
ints = st.integers(min_value=-(2**70), max_value=2**70) | st.sampled_from(
    [0, 1, 2, 2**32, 2**63, 2**64 - 1, 2**64, -1]
)
names = st.sampled_from(
    [
        "world",
        "analytic",
        "pf",
        "lqr",
        "eom",
        "none",
        "rk4",
        "euler",
        "abs",
        "cart",
        "soft",
        "full",
        "",
    ]
) | st.text(max_size=8)
anything = st.one_of(
    floats,
    ints,
    names,
    st.none(),
    st.booleans(),
    st.just(np.bool_(True)),
    st.just(np.float64(0.3)),
    st.just(np.int64(3)),
    st.tuples(floats, floats),
    st.tuples(floats, floats, floats, floats),
    st.lists(floats, max_size=5),
    st.just(object()),
    st.just(10**400),
)


# --- valid and wrong values of each field, from its type and rule --------------------

# The optional fields: None is a value of their own (the seed's None draws one).
OPTIONAL = {f for f, i in INFO.items() if "None" in i["type"] and f != "seed"}
# Bounds on valid values that keep clear of the rules between fields, every
# other field at its default: 22 pieces of debris_size fit the patch's 2 m up
# to 0.037 m, and 160 pieces of 5 mm; a patch must be 0.27 m wide for 22;
# dt must not exceed duration (20 s), and the cost model caps an episode at
# an hour (at 500 particles, 2e6 control steps). Beyond them the rule between
# fields names debris_count or duration instead: see CROSS below. The Kalman
# estimator is for the LQR alone (the default law is pf): it is refused,
# naming estimator, with any other law.
ALONE = {
    "estimator_options": ["none"],
    "debris_size": 0.03,
    "debris_count": 100,
    "debris_spread": 0.5,  # the least |low| and |high|: a patch at least 1 m wide
    "dt": 20.0,
    "dt_min": 1e-3,
    "duration": 1000.0,
    "duration_min": 0.02,
    "n_particles": 10**5,
    "substeps": 1000,
    "solver_iterations": 1000,
    # |initial_angle| (0.1) + the angle's spread must stay below π/2.
    "initial_spread": 1.4,
}
# And bounds for a scenario that a property test runs, 0.2 s of it, in a few
# milliseconds, whatever else is changed along with it: at most 40 pieces of
# 1 cm over 2 m, 30 a metre, 0.01 s a step, 1000 particles, 10 substeps; and a
# plant and weights the LQR can be designed for (run_episode refuses others,
# naming lqr_r, lqr_q, dt or a parameter: rust/control/lqr.rs): every weight
# positive, so that the fall and the drift are penalised, and no parameter
# so extreme that the linearisation or the Riccati doubling overflows.
CHEAP = {
    **ALONE,
    "debris_size": 0.01,
    "debris_count": 40,
    "debris_per_metre": 30.0,
    "debris_spread": 1.0,
    "dt": 0.2,
    "dt_min": 0.01,
    "n_particles": 1000,
    "substeps": 10,
    "solver_iterations": 10,
    **{"pole_half_length": 10.0, "pole_half_length_min": 0.05},
    **{"pole_mass": 100.0, "pole_mass_min": 0.01, "cart_mass": 100.0, "cart_mass_min": 0.01},
    **{"gravity": 100.0, "gravity_min": 0.1, "hinge_damping": 10.0, "cart_damping": 10.0},
    **{"lqr_q": 1e3, "lqr_q_min": 1e-3, "lqr_r": 1e3, "lqr_r_min": 1e-3},
}
# A rule between fields names the field it points at: too much debris for its
# patch names debris_count, and a patch narrower than a piece, debris_spread;
# an episode the cost model refuses, duration; a dt longer than the
# duration, dt.
CROSS = {
    "debris_size": ["debris_count", "debris_spread"],
    "debris_spread": ["debris_count"],
    "dt": ["duration"],
    "duration": ["dt"],
    "n_particles": ["duration"],
    "initial_angle": ["initial_spread"],
    "substeps": ["duration"],
    "solver_iterations": ["duration"],
}
NOT_NUMBERS = [np.nan, np.inf, -np.inf, True, np.True_, "1", b"1", 1 + 1j, [1.0], {}, 10**400]


def float_values(rule, high, low):
    """(valid, wrong) floats for a float field's ``rule``, valid ones at most
    ``high`` in magnitude (and at least ``low``, if given, for "> 0" and
    ">= 0")."""
    big = st.floats(-high, high) | st.sampled_from([0.0, -0.0, 5e-324])
    if rule == "> 0":
        valid = st.floats(0, high, exclude_min=True) if low is None else st.floats(low, high)
        return valid, [0.0, -0.0, -1.0, -5e-324]
    if rule == ">= 0":
        return st.floats(low or 0.0, high), [-1.0, -5e-324]
    if rule == "finite":
        return big.filter(math.isfinite), []
    if m := re.fullmatch(r"\[(\S+), (\S+)\]", rule):
        lo, hi = float(m[1]), float(m[2])
        wrong = [math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)]
        return st.floats(lo, min(hi, high)), wrong
    if m := re.fullmatch(r"\|x\| < (\S+)", rule):
        c = float(m[1])
        return st.floats(-c, c, exclude_min=True, exclude_max=True), [c, -c]
    raise AssertionError(f"no strategy for the float rule {rule!r}")


def field_values(field, bounds):
    """(valid, wrong): strategies of the values ``field`` accepts (within
    ``bounds``, keeping clear of the rules between fields) and of values its
    own rule refuses, whatever the other fields are."""
    info = INFO[field]
    kind, rule = info["type"], info["rule"]
    high = bounds.get(field, 1e300)
    none = [None] if field in OPTIONAL else []
    if kind.startswith("Literal["):
        options = re.findall(r'"([^"]*)"', kind)
        valid = st.sampled_from(bounds.get(f"{field}_options", options))
        return valid, st.sampled_from(
            ["bogus", "", options[0].upper() + "x", 3, True, None, b"x", [options[0]]]
        )
    if field == "seed":
        valid = st.none() | st.integers(0, 2**64 - 1) | st.just(np.uint64(2**64 - 1))
        return valid, st.sampled_from([-1, 2**64, 10**400, 1.5, True, "0", np.float64(1.0), [1]])
    if kind.startswith("int"):
        if m := re.fullmatch(r"\[(\d+), (\d+)\]", rule):
            lo, hi = int(m[1]), int(m[2])
        else:
            assert rule == ">= 0", f"no strategy for the int rule {rule!r}"
            lo, hi = 0, 2**64 - 1
        valid = st.integers(lo, min(hi, int(high))) | st.just(np.int64(lo + 1))
        wrong = [lo - 1, hi + 1, 2**64, 10**400, 1.5, True, np.True_, "3", np.float64(2.0)]
        if field not in OPTIONAL:
            wrong.append(None)
        return valid | st.none() if none else valid, st.sampled_from(wrong)
    if kind.startswith("float"):
        valid, wrong = float_values(rule, high, bounds.get(f"{field}_min"))
        wrong = [*wrong, *NOT_NUMBERS, *([] if none else [None])]
        valid = valid | st.just(np.float64(min(1.0, high)))
        return valid | st.none() if none else valid, st.sampled_from(wrong)
    if m := re.fullmatch(r"tuple\[float(, float)*\]", kind):
        n = kind.count("float")
        if field == "debris_spread":
            side = st.floats(high, 1e300)
            valid = st.tuples(side.map(lambda v: -v), side)
            bad = [(1.0, 0.0), (np.nan, 1.0), (-np.inf, 1.0), (-1.0, np.inf)]
        elif rule.startswith("low <= high"):
            assert n == 2, f"no strategy for the {n}-tuple rule {rule!r}"
            bound = st.floats(-1e100, 1e100)
            valid = st.tuples(bound, bound).map(lambda p: tuple(sorted(p)))
            bad = [(1.0, 0.0), (np.nan, 1.0), (0.0, 2e100), (-2e100, 0.0), (0.0, np.inf)]
        else:  # a rule for each element
            element, refused = float_values(rule, high, bounds.get(f"{field}_min"))
            valid = st.tuples(*[element] * n)
            ones = (1.0,) * (n - 1)
            bad = [(v, *ones) for v in [*refused, np.nan, np.inf]] + [(*ones, -np.inf)]
        wrong = [*bad, (1.0,) * (n + 1), (1.0,) * (n - 1), (True, *(1.0,) * (n - 1))]
        wrong += ["ab", 1.0, None, [(1.0,) * n]]
        return valid | valid.map(list) | valid.map(np.array), st.sampled_from(wrong)
    raise AssertionError(f"no strategy for the field type {kind!r}")


# Every field has both, or the module fails to import: a new field needs its
# rule understood here.
VALUES = {f: field_values(f, ALONE) for f in FIELDS}
CHEAP_VALUES = {f: field_values(f, CHEAP) for f in FIELDS}


def refused_by_name(exc: Exception) -> bool:
    msg = str(exc)
    # A field's own rule names it; a rule between fields names the field it
    # points at (debris_count for debris too large for its spread, duration
    # for the cost model); a wrong or unknown field name names "Scenario".
    return any(msg.startswith((f"{f}:", f"{f}[")) for f in [*FIELDS, "Scenario"])


def check_episode(e: pf.Episode):
    n = len(e)
    assert n >= 1 and e.end_reason in pf.END_REASONS
    states = np.stack([getattr(e, a) for a in ARRAYS])
    # A diverging plant ends the episode on its last finite state.
    assert np.all(np.isfinite(states)), "a recorded state is not finite"
    assert np.all(np.isfinite(e.force[:-1]))
    # The last row has no control, unless its force ended the episode: a
    # non-finite force, or one that diverged the plant.
    assert math.isnan(e.force[-1]) or e.end_reason == "non_finite"
    assert np.all(e.debris_contacts >= 0)
    assert np.all(np.isfinite(e.debris_penetration)) and np.all(e.debris_penetration >= 0)
    assert np.all((e.debris_tunnelled >= 0) & (e.debris_tunnelled <= e.debris_crossings))


@st.composite
def one_field(draw):
    """A field, a valid value of it and a wrong one."""
    field = draw(st.sampled_from(FIELDS))
    valid, wrong = VALUES[field]
    return field, draw(valid), draw(wrong)


def reads_back(field, value, s):
    """An accepted value reads back (the seed may have been drawn for None);
    None stays None for the optional fields (no force limit; the world
    preset's step, solver iterations and frictions)."""
    got = getattr(s, field)
    assert (got is None) == (value is None and field in OPTIONAL)
    assert s == pf.Scenario.from_dict(s.to_dict())
    return got


# Every example sets one field to a valid value (accepted, read back as it
# is) and to a value its rule refuses (refused by that field's name), and
# to an unconstrained value (accepted, or refused naming the field, or the
# field a rule between fields points at): each passing example reaches
# "accepted" and "refused"; the floors are nine tenths of the 400 examples.
@reaches(accepted=360, refused=360)
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field_values=one_field(), field=st.sampled_from(FIELDS), value=anything)
def test_any_value_for_any_field_is_accepted_or_refused_by_name(field_values, field, value):
    name, valid, wrong = field_values
    got = reads_back(name, valid, pf.Scenario(**{name: valid}))
    if valid is not None and not isinstance(valid, np.ndarray | list | tuple):
        assert got == valid or (name == "seed" and valid is None), f"{name}={valid!r}: {got!r}"
    elif valid is not None:
        assert tuple(got) == tuple(valid), f"{name}={valid!r}: {got!r}"
    reached("accepted")
    try:
        pf.Scenario(**{name: wrong})
    except (ValueError, TypeError) as exc:
        assert str(exc).startswith((f"{name}:", f"{name}[")), f"{name}={wrong!r}: {exc}"
        reached("refused")
    else:
        raise AssertionError(f"{name}={wrong!r} accepted")
    try:
        s = pf.Scenario(**{field: value})
    except (ValueError, TypeError) as exc:
        blamed = [field, *CROSS.get(field, [])]
        assert str(exc).startswith(tuple(f"{f}{c}" for f in blamed for c in ":[")), (
            f"{field}={value!r}: {exc}"
        )
        return
    reads_back(field, value, s)


short = {"duration": 0.2}


RUN_FIELDS = [f for f in FIELDS if f not in ("plant", "controller", "duration", "pose_every")]


@st.composite
def run_changes(draw):
    """Up to four fields changed to valid values a short run can afford
    (CHEAP), and the same with one field (maybe another) made wrong:
    (valid, (made wrong, that field))."""
    fields = draw(st.lists(st.sampled_from(RUN_FIELDS), unique=True, max_size=4))
    valid = {f: draw(CHEAP_VALUES[f][0]) for f in fields}
    wrong = draw(st.sampled_from(RUN_FIELDS))
    return valid, ({**valid, wrong: draw(CHEAP_VALUES[wrong][1])}, wrong)


# Every example builds and runs a scenario of valid changes (which must
# run to a clean end) and refuses the same with one field made wrong (by
# that field's name), besides the unconstrained changes of the original
# test (run in 2-10 of the 60): each passing example reaches "ran" and
# "refused", and the floors are nine tenths of the 60.
@reaches(ran=54, refused=54)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    run=run_changes(),
    changes=st.dictionaries(st.sampled_from(FIELDS), anything, max_size=4),
    plant=st.sampled_from(["analytic", "world"]),
    controller=st.sampled_from(pf.CONTROLLERS),
)
def test_accepted_scenarios_run_to_a_clean_end(run, changes, plant, controller):
    fixed = {"plant": plant, "controller": controller, **short}
    valid, (made_wrong, wrong) = run
    check_episode(pf.run_episode(pf.Scenario(**fixed, **valid)))
    reached("ran")
    try:
        pf.Scenario(**fixed, **made_wrong)
    except (ValueError, TypeError) as exc:
        assert str(exc).startswith((f"{wrong}:", f"{wrong}[")), f"{made_wrong}: {exc}"
        reached("refused")
    else:
        raise AssertionError(f"{wrong}={made_wrong[wrong]!r} accepted")
    changes = {k: v for k, v in changes.items() if k not in (*fixed, "pose_every")}
    try:
        s = pf.Scenario(**fixed, **changes)
    except (ValueError, TypeError) as exc:
        assert refused_by_name(exc), f"{changes}: {exc}"
        return
    # Keep every run short: a long accepted run is bounded by the cost model,
    # which other tests check; here each case must end cleanly.
    assume(s.dt >= 0.01 and s.n_particles <= 5000 and (s.substeps or 8) <= 50)
    assume((s.solver_iterations or 8) <= 50 and s.debris_count <= 200)
    assume(s.debris_layout == "patch" or s.debris_per_metre <= 50)
    check_episode(pf.run_episode(s))
    reached("unconstrained ran")


# No branch: every passing example compares a batch with its episodes; the
# floor is nine tenths of the 15 examples.
@reaches(equal=13)
@settings(max_examples=15, deadline=None)
@given(
    seeds=st.lists(st.integers(0, 2**64 - 1), min_size=0, max_size=6),
    threads=st.none() | st.integers(1, 4),
)
def test_a_batch_equals_its_episodes_in_order(seeds, threads):
    scenarios = [pf.Scenario(plant="analytic", duration=0.3, seed=s) for s in seeds]
    batch = pf.run_episodes(scenarios, threads=threads)
    assert batch == [pf.run_episode(s) for s in scenarios]
    reached("equal")


THREADS_SCENARIO = pf.Scenario(plant="analytic", duration=0.1)
THREADS_EPISODE = pf.run_episode(THREADS_SCENARIO)
# (Not 1024, the most: run_episodes starts that many threads even for one
# scenario, 1.5 s.)
GOOD_THREADS = st.none() | st.integers(1, 8) | st.sampled_from([np.int64(2), np.uint8(3)])
BAD_THREADS = st.sampled_from([0, -1, 1025, 2**64, 10**400, True, np.True_, 1.5, 2.0, "2", [2]])


def run_with_threads(threads, wrong):
    """run_episodes([s], threads) equals run_episode(s) for a valid value,
    and is refused naming threads for a wrong one (wrong None: either)."""
    try:
        eps = pf.run_episodes([THREADS_SCENARIO], threads=threads)
    except (ValueError, TypeError) as exc:
        assert wrong is not False, f"threads={threads!r} refused: {exc}"
        assert str(exc).startswith("threads"), f"{threads!r}: {exc}"
        return "refused"
    assert wrong is not True, f"threads={threads!r} accepted"
    assert eps == [THREADS_EPISODE]
    return "accepted"


# Every example runs a valid threads value (None, 1-8, numpy ints) and
# a wrong one (out of range, a bool, a float, text): both branches in each
# passing example; the floors are nine tenths of the 100.
@reaches(accepted=90, refused=90)
@settings(max_examples=100, deadline=None)
@given(good=GOOD_THREADS, bad=BAD_THREADS, threads=anything)
def test_any_threads_value_is_accepted_or_refused_by_name(good, bad, threads):
    reached(run_with_threads(good, wrong=False))
    reached(run_with_threads(bad, wrong=True))
    run_with_threads(threads, wrong=None)
