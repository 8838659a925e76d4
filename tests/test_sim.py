"""The step API: a Python loop over Simulator and Controller is run_episode, bit
for bit; a Python controller in run_episode; bad input is refused by name."""

import math
import traceback

import numpy as np
import pytest
from _reach import reached, reaches
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pfpendulum as pf

TOUCH = ["debris_contacts", "debris_penetration", "debris_crossings", "debris_tunnelled"]
ROWS = ["cart_position", "cart_velocity", "angle", "angular_velocity", *TOUCH]
CONTROLS = ["observed_angle", "force", "angle_estimate", "force_estimate"]


def scenario(**changes):
    base = {"duration": 1.5, "n_particles": 100, "sensor_noise": 0.01, "seed": 11}
    return pf.Scenario(**{**base, **changes})


def python_loop(s):
    """The issue's loop, recording what run_episode records."""
    sim, ctrl = pf.Simulator(s), pf.Controller(s)
    rows = {k: [] for k in ROWS + CONTROLS + ["time"]}
    state = sim.reset()
    while True:
        for k, v in zip(ROWS[:4], state, strict=True):
            rows[k].append(v)
        for k in TOUCH:
            rows[k].append(getattr(sim, k))
        rows["time"].append(sim.time)
        if sim.done:
            for k in CONTROLS:
                rows[k].append(math.nan)
            return sim, rows
        y = sim.observe()
        f = ctrl.act(state, y)
        for k, v in zip(CONTROLS, [y, f, ctrl.angle_estimate, ctrl.force_estimate], strict=True):
            rows[k].append(v)
        state = sim.step(f)


def assert_bits_equal(a, b, name):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    assert a.shape == b.shape, name
    assert np.array_equal(a.view(np.int64), b.view(np.int64)), name


CASES = [
    {"plant": plant, "controller": law}
    for plant in ("analytic", "world")
    for law in ("eom", "pf", "lqr", "none")
] + [
    {"plant": "world", "controller": "lqr", "debris_layout": "endless", "world_preset": "physx3"},
    {"plant": "world", "controller": "pf", "debris_layout": "endless", "debris_per_metre": 30.0},
    {"plant": "world", "controller": "eom", "world_preset": "physx2", "debris_size": 0.01},
]


@pytest.mark.parametrize("changes", CASES, ids=lambda c: "-".join(map(str, c.values())))
def test_the_python_loop_is_run_episode_bit_for_bit(changes):
    s = scenario(**changes)
    e = pf.run_episode(s)
    sim, rows = python_loop(s)
    assert sim.end_reason == e.end_reason
    for k in [*ROWS, *CONTROLS, "time"]:
        assert_bits_equal(rows[k], getattr(e, k), k)


def test_run_episode_with_the_scenarios_own_law_as_an_object_is_run_episode():
    for law in ("pf", "lqr"):
        s = scenario(controller=law, plant="world")
        assert pf.run_episode(s, controller=pf.Controller(s)) == pf.run_episode(s)


def test_a_python_controller_returning_zero_is_controller_none():
    for plant in ("analytic", "world"):
        s = scenario(plant=plant, controller="none", pose_every=5)
        calls = []

        def zero(state, angle, calls=calls):
            calls.append((state.shape, state.dtype, type(angle)))
            return 0.0

        # The scenario's own law is pf: the controller replaces it.
        e = pf.run_episode(s.replace(controller="pf"), controller=zero)
        ref = pf.run_episode(s)
        assert len(calls) == len(ref) - 1
        assert calls[0] == ((4,), np.float64, float)
        for k in [*ROWS, *CONTROLS, "time"]:
            assert_bits_equal(getattr(e, k), getattr(ref, k), k)
        assert_bits_equal(e.poses, ref.poses, "poses")


def test_an_object_with_act_is_called_and_its_estimates_recorded():
    class Law:
        angle_estimate = 0.25
        force_estimate = -1.5

        def act(self, state, angle):
            return -30.0 * state[2]

    e = pf.run_episode(scenario(plant="analytic"), controller=Law())
    assert np.all(e.angle_estimate[:-1] == 0.25)
    assert np.all(e.force_estimate[:-1] == -1.5)
    assert_bits_equal(e.force[:-1], -30.0 * e.angle[:-1], "force")


def test_an_exception_raised_by_the_controller_reaches_the_caller_with_its_traceback():
    class Boom(RuntimeError):
        pass

    def law(state, angle):
        if state[2] > 0.11:
            raise Boom("deliberate")
        return -1.0

    with pytest.raises(Boom, match="deliberate") as info:
        pf.run_episode(scenario(plant="analytic"), controller=law)
    frames = [f.name for f in traceback.extract_tb(info.value.__traceback__)]
    assert "law" in frames


@pytest.mark.parametrize(
    ("value", "error"),
    [
        (math.nan, ValueError),
        (math.inf, ValueError),
        (-math.inf, ValueError),
        ("1.0", TypeError),
        (None, TypeError),
        (np.array([1.0, 2.0]), TypeError),
        (np.array([1.0]), TypeError),
        (10**400, ValueError),
    ],
)
def test_a_controller_returning_a_bad_force_is_refused_naming_controller(value, error):
    with pytest.raises(error, match=r"^controller: "):
        pf.run_episode(scenario(plant="analytic"), controller=lambda s, y: value)


def test_a_controller_that_is_not_callable_is_a_type_error():
    with pytest.raises(TypeError, match=r"^controller: "):
        pf.run_episode(scenario(), controller=3.0)
    with pytest.raises(TypeError, match=r"^controller: "):
        pf.run_episode(scenario(), controller="lqr")


def test_bad_forces_are_refused_by_name_and_change_nothing():
    sim = pf.Simulator(scenario(plant="analytic"))
    s0 = sim.state.copy()
    for bad, error in [
        (math.nan, ValueError),
        (math.inf, ValueError),
        ("x", TypeError),
        (None, TypeError),
        (True, TypeError),
        ([1.0], TypeError),
        (np.array([1.0]), TypeError),
        (10**400, ValueError),
    ]:
        with pytest.raises(error, match=r"^force: "):
            sim.step(bad)
        assert sim.step_index == 0
        assert_bits_equal(sim.state, s0, "state")


def test_stepping_after_the_end_is_a_clear_error():
    sim = pf.Simulator(scenario(plant="analytic", controller="none", duration=0.1))
    while not sim.done:
        sim.step(0.0)
    assert sim.end_reason == "duration"
    assert sim.time == pytest.approx(0.1)
    state = sim.state.copy()
    with pytest.raises(ValueError, match=r"^step: the episode has ended"):
        sim.step(0.0)
    assert_bits_equal(sim.state, state, "state")
    assert_bits_equal(sim.reset(), [0.0, 0.0, 0.1, 0.0], "reset")
    assert not sim.done and sim.time == 0.0


def test_observe_draws_once_a_step_and_reset_replays_the_episode():
    sim = pf.Simulator(scenario(plant="world", sensor_noise=0.05))
    sim.reset()
    first = [sim.observe()]
    assert sim.observe() == first[0]
    for _ in range(5):
        sim.step(1.0)
        first.append(sim.observe())
    sim.reset()
    again = [sim.observe()]
    for _ in range(5):
        sim.step(1.0)
        again.append(sim.observe())
    assert again == first
    sim.reset(seed=12)
    assert sim.scenario.seed == 12
    assert sim.observe() != first[0]


def test_a_smaller_fall_angle_ends_sooner_and_bad_ones_are_refused():
    s = scenario(plant="analytic", controller="none")
    sim = pf.Simulator(s, fall_angle=math.radians(12))
    while not sim.done:
        sim.step(0.0)
    assert sim.end_reason == "fallen"
    assert abs(sim.state[2]) > math.radians(12)
    assert sim.step_index < len(pf.run_episode(s)) - 1
    for bad in (0.0, -0.1, 2.0, math.nan):
        with pytest.raises(ValueError, match=r"^fall_angle: "):
            pf.Simulator(s, fall_angle=bad)


def test_the_controller_checks_its_arguments_by_name():
    ctrl = pf.Controller(scenario(controller="lqr"))
    with pytest.raises(ValueError, match=r"^state: "):
        ctrl.act([0.0, 0.0, 0.1], 0.1)
    with pytest.raises(ValueError, match=r"^state\[1\]: "):
        ctrl.act([0.0, math.nan, 0.1, 0.0], 0.1)  # state[1]
    with pytest.raises(ValueError, match=r"^observed_angle: "):
        ctrl.act([0.0, 0.0, 0.1, 0.0], math.inf)
    with pytest.raises(TypeError, match=r"^scenario: "):
        pf.Controller("lqr")
    with pytest.raises(TypeError, match=r"^scenario: "):
        pf.Simulator(None)


def test_a_reset_controller_starts_afresh():
    s = scenario(controller="pf")
    ctrl = pf.Controller(s)
    state = np.array([0.0, 0.0, 0.1, 0.0])
    first = [ctrl.act(state, 0.1) for _ in range(3)]
    ctrl.reset()
    assert [ctrl.act(state, 0.1) for _ in range(3)] == first


def test_the_poses_are_the_episodes_frames():
    s = scenario(plant="world", controller="lqr", pose_every=1, debris_layout="endless")
    e = pf.run_episode(s)
    sim = pf.Simulator(s)
    assert sim.body_kinds == e.body_kinds
    for k in range(4):
        assert_bits_equal(sim.poses(), e.poses[k], f"frame {k}")
        sim.step(e.force[k])


# Every example offers a fresh simulator a non-finite force (refused by
# name) and steps another 0-5 times with a finite force (any, 1e308 too):
# "refused" in every passing example, "stepped" in those of 1-5 steps (5 in
# 6 by the strategy, fewer as Hypothesis favours 0; 36-54 of the 60 in 30
# runs, 47 on average). Floors: nine tenths of the 60, and 24 (half the
# expected 47).
@reaches(refused=54, stepped=24)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    force=st.floats(allow_nan=False, allow_infinity=False)
    | st.sampled_from([1e308, -1e308, 5e-324, 0.0]),
    bad=st.sampled_from([math.nan, math.inf, -math.inf]),
    plant=st.sampled_from(["analytic", "world"]),
    steps=st.integers(0, 5),
)
def test_any_force_steps_or_is_refused_and_no_state_is_nan_unless_the_end_says(
    force, bad, plant, steps
):
    with pytest.raises(ValueError, match=r"^force: "):
        pf.Simulator(scenario(plant=plant, duration=0.1)).step(bad)
    reached("refused")
    sim = pf.Simulator(scenario(plant=plant, duration=0.1))
    for _ in range(steps):
        if sim.done:
            break
        state = sim.step(force)
        # A force that diverges the plant ends the episode on the last finite state.
        assert np.all(np.isfinite(state)) and np.all(np.isfinite(sim.state))
        assert np.isfinite(sim.observe()) or sim.done
        reached("stepped")
        if sim.done:
            reached("ended by the force")
    assert sim.time <= 0.1 + 1e-12


# Valid seeds and episodes, [0, 2**64), are drawn on purpose, as well as
# any integers (mostly small, so valid too): in 30 runs 36-59 of the 80
# examples were in range for both (50 on average) and 21-44 refused (30).
# Floors: 20 and 10, about half the fewest seen.
@reaches(derived=20, refused=10)
@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**64 - 1)
    | st.integers(-(2**70), 2**70)
    | st.sampled_from([0, 2**64 - 1, 2**64, -1]),
    episode=st.integers(0, 2**64 - 1)
    | st.integers(-(2**70), 2**70)
    | st.sampled_from([0, 1, 2**64 - 1]),
)
def test_episode_seeds_are_seeds_or_refused_by_name(seed, episode):
    """Episode 0 of a sequence is its seed; every later one is the seed that
    rust/episode/sim.rs documents (the first draw of the generator keyed by
    (seed, stream 3, episode)), recomputed here from the published algorithms.
    Out of [0, 2**64), the argument refused is the one out of range (seed
    first)."""
    seed_ok, episode_ok = 0 <= seed < 2**64, 0 <= episode < 2**64
    if seed_ok and episode_ok:
        assert pf.episode_seed(seed, episode) == reference_episode_seed(seed, episode)
        reached("derived")
    else:
        name = "episode" if seed_ok else "seed"
        with pytest.raises(ValueError, match=rf"^{name}: "):
            pf.episode_seed(seed, episode)
        reached("refused")


M64 = 2**64 - 1


def splitmix64(x):
    """One step of SplitMix64 (xoshiro.di.unimi.it/splitmix64.c): the new state and the output."""
    x = (x + 0x9E3779B97F4A7C15) & M64
    z = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return x, z ^ (z >> 31)


def xoshiro256pp(s):
    """One draw of xoshiro256++ (xoshiro.di.unimi.it/xoshiro256plusplus.c); ``s``, the
    four state words, is advanced in place."""

    def rotl(x, k):
        return ((x << k) | (x >> (64 - k))) & M64

    out = (rotl((s[0] + s[3]) & M64, 23) + s[0]) & M64
    t = (s[1] << 17) & M64
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = rotl(s[3], 45)
    return out


def reference_episode_seed(seed, episode):
    """episode_seed as documented: the seed itself for episode 0, else the first
    draw of xoshiro256++ seeded (rand's seed_from_u64: four SplitMix64 outputs)
    from rng::keyed's key, SplitMix64's finaliser applied to seed, then
    ^ stream 3, then ^ episode."""
    if episode == 0:
        return seed
    key = splitmix64(splitmix64(splitmix64(seed)[1] ^ 3)[1] ^ episode)[1]
    state = []
    for _ in range(4):
        key, out = splitmix64(key)
        state.append(out)
    return xoshiro256pp(state)


def test_the_reference_generators_give_the_published_sequences():
    # The first outputs of the reference C programs, as rand_xoshiro 0.7's tests list them.
    x, outs = 1477776061723855037, []
    for _ in range(3):
        x, out = splitmix64(x)
        outs.append(out)
    assert outs == [1985237415132408290, 2979275885539914483, 13511426838097143398]
    state = [1, 2, 3, 4]
    assert [xoshiro256pp(state) for _ in range(4)] == [
        41943041,
        58720359,
        3588806011781223,
        3591011842654386,
    ]


def test_distinct_episodes_and_seeds_get_distinct_seeds():
    """The docstring's "a seed derived from both": 200 episodes of a seed have 200 seeds, and a
    neighbouring seed's episodes share none of them (2**-64 a pair by chance);
    episode 0 is the seed itself, at both ends of the range."""
    for seed in (0, 7, 2**64 - 1):
        seeds = [pf.episode_seed(seed, j) for j in range(200)]
        assert seeds[0] == seed and len(set(seeds)) == 200
        other = {pf.episode_seed((seed + 1) % 2**64, j) for j in range(1, 200)}
        assert not other & set(seeds[1:])
    with pytest.raises(TypeError, match=r"^seed: .*bool"):
        pf.episode_seed(True, 1)
    with pytest.raises(TypeError, match=r"^episode: .*float"):
        pf.episode_seed(1, 1.0)


extreme = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, 1e308, -1e308, 5e-324, 1.5, -1.5]
)


# Every example acts on a valid state and angle (finite, within 10: a finite
# force), on the same with one of the five made non-finite (refused naming
# state or observed_angle), and on unconstrained ones: "acted" and
# "refused" in every passing example; floors nine tenths of the 120.
@reaches(acted=108, refused=108)
@settings(max_examples=120, deadline=None)
@given(
    law=st.sampled_from(["eom", "pf", "lqr", "none"]),
    state=st.lists(extreme, min_size=4, max_size=4),
    angle=extreme,
    good=st.lists(st.floats(-10, 10), min_size=5, max_size=5),
    bad=st.tuples(st.integers(0, 4), st.sampled_from([math.nan, math.inf, -math.inf])),
)
def test_any_state_and_angle_give_a_finite_force_or_an_error_by_name(law, state, angle, good, bad):
    ctrl = pf.Controller(scenario(controller=law))
    assert math.isfinite(ctrl.act(good[:4], good[4]))
    reached("acted")
    i, value = bad
    good[i] = value
    with pytest.raises(ValueError, match=r"^state\[" if i < 4 else r"^observed_angle: "):
        ctrl.act(good[:4], good[4])
    reached("refused")
    ctrl = pf.Controller(scenario(controller=law))
    try:
        force = ctrl.act(state, angle)
    except ValueError as e:
        assert str(e).startswith(("state", "observed_angle", "act:")), e
        return
    assert math.isfinite(force)
    assert all(math.isfinite(v) for v in state) and math.isfinite(angle)


def test_a_force_that_diverges_the_plant_ends_on_the_last_finite_state():
    """1e7 N blows up the analytic plant's integrator in one step: the step
    returns the state it started from, the episode ends as non_finite, and
    nothing returned or recorded is NaN or infinite."""
    sim = pf.Simulator(pf.Scenario(plant="analytic"))
    start = sim.reset(0)
    state = sim.step(1e7)
    assert sim.done and sim.end_reason == "non_finite" and sim.time == 0.0
    assert state.tobytes() == start.tobytes() == sim.state.tobytes()
    with pytest.raises(ValueError, match=r"^step: the episode has ended \(non_finite"):
        sim.step(0.0)
    e = pf.run_episode(pf.Scenario(plant="analytic"), controller=lambda *_: 1e7)
    assert e.end_reason == "non_finite" and len(e) == 1 and e.force[-1] == 1e7
    arrays = [e.cart_position, e.cart_velocity, e.angle, e.angular_velocity, e.observed_angle]
    assert all(np.all(np.isfinite(a)) for a in arrays)
