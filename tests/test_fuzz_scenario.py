"""Property-based tests of Scenario, run_episode and run_episodes: any value for
any field is accepted or refused by name, and an accepted scenario runs to a
clean end (no panic, no NaN outside the documented places)."""

import math

import numpy as np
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


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=st.sampled_from(FIELDS), value=anything)
def test_any_value_for_any_field_is_accepted_or_refused_by_name(field, value):
    try:
        s = pf.Scenario(**{field: value})
    except (ValueError, TypeError) as exc:
        assert refused_by_name(exc), f"{field}={value!r}: {exc}"
        return
    # Accepted: the value reads back (the seed may have been drawn for None).
    got = getattr(s, field)
    # None stays None for the optional fields (no force limit; the world
    # preset's solver iterations and frictions); the seed's None draws one.
    optional = {"force_limit", "solver_iterations", "ground_friction", "debris_friction"}
    assert (got is None) == (value is None and field in optional)
    assert s == pf.Scenario.from_dict(s.to_dict())


short = {"duration": 0.2}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    changes=st.dictionaries(st.sampled_from(FIELDS), anything, max_size=4),
    plant=st.sampled_from(["analytic", "world"]),
    controller=st.sampled_from(pf.CONTROLLERS),
)
def test_accepted_scenarios_run_to_a_clean_end(changes, plant, controller):
    fixed = {"plant": plant, "controller": controller, **short}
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


@settings(max_examples=15, deadline=None)
@given(
    seeds=st.lists(st.integers(0, 2**64 - 1), min_size=0, max_size=6),
    threads=st.none() | st.integers(1, 4),
)
def test_a_batch_equals_its_episodes_in_order(seeds, threads):
    scenarios = [pf.Scenario(plant="analytic", duration=0.3, seed=s) for s in seeds]
    batch = pf.run_episodes(scenarios, threads=threads)
    assert batch == [pf.run_episode(s) for s in scenarios]


@settings(max_examples=100, deadline=None)
@given(threads=anything)
def test_any_threads_value_is_accepted_or_refused_by_name(threads):
    s = pf.Scenario(plant="analytic", duration=0.1)
    try:
        eps = pf.run_episodes([s], threads=threads)
    except (ValueError, TypeError) as exc:
        assert str(exc).startswith("threads"), f"{threads!r}: {exc}"
        return
    assert eps == [pf.run_episode(s)]
