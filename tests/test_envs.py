"""The gymnasium environments: check_env without a warning, the vector env
against single envs bit for bit, autoreset, rendering, and bad actions."""

import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from _reach import reached, reaches
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pfpendulum as pf
import pfpendulum.envs
from pfpendulum.envs import DebrisCartPole, DebrisCartPoleVector

IDS = list(pfpendulum.envs.IDS)
QUICK = {"duration": 0.4, "plant": "analytic", "sensor_noise": 0.01}


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"plant": "analytic", "fall_angle": math.radians(12)},
        {"observation": "angle", "sensor_noise": 0.02, "debris_layout": "endless"},
        {"render_mode": "rgb_array", "world_preset": "physx3"},
    ],
    ids=["default", "analytic-12deg", "angle-endless", "render-physx3"],
)
def test_check_env_passes_without_a_single_warning(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_the_ids_and_their_spaces():
    cont = gym.make(IDS[0]).unwrapped
    disc = gym.make(IDS[1]).unwrapped
    assert isinstance(cont, DebrisCartPole)
    assert cont.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert disc.action_space == gym.spaces.Discrete(2)
    assert cont.observation_space.shape == (4,)
    assert gym.make(IDS[0], observation="angle").observation_space.shape == (1,)
    assert gym.make(IDS[0], observation="measurement").observation_space.shape == (2,)
    with pytest.raises(ValueError, match=r"^observation: .*'measurement'"):
        gym.make(IDS[0], observation="estimate")
    # The module prefix imports the registering module itself (in a fresh
    # interpreter, where nothing imported it before).
    code = (
        "import gymnasium as gym; "
        f"print(type(gym.make('pfpendulum.envs:{IDS[1]}').unwrapped).__name__)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.stdout.strip() == "DebrisCartPole", r.stderr


def run_single(seed, actions, **kwargs):
    """A single env seeded `seed`, reset without a seed at each end (what
    the vector env's autoreset does), returning every step's results."""
    env = DebrisCartPole(**kwargs)
    obs, _ = env.reset(seed=seed)
    out, done = [], False
    for a in actions:
        if done:
            obs, _ = env.reset()
            out.append((obs, 0.0, False, False))
            done = False
            continue
        obs, r, term, trunc, _ = env.step(a)
        out.append((obs, r, term, trunc))
        done = term or trunc
    return out


@pytest.mark.parametrize("plant", ["analytic", "world"])
@pytest.mark.parametrize("observation", ["state", "angle", "measurement"])
def test_sub_env_i_seeded_seed_plus_i_is_a_single_env_bit_for_bit(plant, observation):
    kwargs = {
        **QUICK,
        "plant": plant,
        "observation": observation,
        "action_type": "discrete",
        "sensor_noise": 0.01,
        "position_noise": 0.01,
    }
    n, steps = 3, 45
    actions = np.random.default_rng(0).integers(0, 2, size=(steps, n))
    vec = DebrisCartPoleVector(n, **kwargs)
    obs0, _ = vec.reset(seed=100)
    log = [vec.step(a)[:4] for a in actions]
    for i in range(n):
        single = run_single(100 + i, actions[:, i], **kwargs)
        assert np.array_equal(obs0[i], DebrisCartPole(**kwargs).reset(seed=100 + i)[0])
        for t, (o, r, term, trunc) in enumerate(single):
            assert o.tobytes() == log[t][0][i].tobytes(), (i, t)
            assert (r, term, trunc) == (log[t][1][i], log[t][2][i], log[t][3][i]), (i, t)


def test_the_measurement_observation_is_the_simulators_measurement():
    kwargs = {**QUICK, "observation": "measurement", "sensor_noise": 0.01, "position_noise": 0.002}
    env = DebrisCartPole(**kwargs)
    obs, _ = env.reset(seed=4)
    # The env's scenario: the fields given, and the env's start (spaces.ENV_START).
    sim = pf.Simulator(env.scenario.replace(seed=4))
    assert obs.shape == (2,) and np.array_equal(obs, sim.measure())
    # A continuous action a pushes with a * max_force newtons.
    obs, *_ = env.step(np.array([0.5], np.float32))
    sim.step(0.5 * env.options.max_force)
    assert np.array_equal(obs, sim.measure())


def test_make_vec_reaches_the_rust_batch_and_declares_next_step_autoreset():
    vec = gym.make_vec(IDS[1], num_envs=4, vectorization_mode="vector_entry_point", **QUICK)
    assert isinstance(vec.unwrapped, DebrisCartPoleVector)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (4, 4) and obs.dtype == np.float64
    assert vec.action_space.shape == (4,)


def test_autoreset_starts_the_next_episode_on_the_step_after_the_end():
    # 0.4 s of 0.02 s steps: the 20th step truncates, the 21st resets.
    vec = DebrisCartPoleVector(2, **QUICK, action_type="discrete")
    first, _ = vec.reset(seed=5)
    for k in range(20):
        obs, rew, term, trunc, _ = vec.step(np.array([1, 0]))
        assert np.all(rew == 1.0)
        assert not np.any(term)
        assert np.all(trunc) == (k == 19)
    obs, rew, term, trunc, _ = vec.step(np.array([1, 1]))
    assert np.all(rew == 0.0) and not np.any(term | trunc)
    # The next episode starts where its own seed (the next of each sequence)
    # draws it: not where the first did.
    for i in range(2):
        again = vec.options.scenario.replace(seed=pf.episode_seed(5 + i, 1))
        assert np.array_equal(obs[i], pf.Simulator(again).reset())
        assert not np.array_equal(obs[i], first[i])
    # Its sensor's seed is the next of the sequence, and it runs on.
    obs, rew, *_ = vec.step(np.array([1, 1]))
    assert np.all(rew == 1.0)


def test_a_fallen_pole_terminates_and_the_threshold_option_applies():
    env = DebrisCartPole(plant="analytic", fall_angle=math.radians(12), action_type="discrete")
    env.reset(seed=0)
    steps, term = 0, False
    while not term:
        obs, _, term, trunc, info = env.step(1)
        steps += 1
        assert not trunc
    assert abs(obs[2]) > math.radians(12) and info["end_reason"] == "fallen"
    assert steps < 100
    with pytest.raises(ValueError, match=r"^step: the episode has ended"):
        env.step(1)


def test_unseeded_resets_walk_the_seed_sequence():
    env = DebrisCartPole(**QUICK)
    env.reset(seed=3)
    assert env.reset()[1]["seed"] == pf.episode_seed(3, 1)
    assert env.reset()[1]["seed"] == pf.episode_seed(3, 2)
    assert env.reset(seed=3)[1]["seed"] == 3


def test_rgb_frames_have_the_documented_shape_and_dtype():
    env = gym.make(IDS[0], render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (320, 640, 3) and frame.dtype == np.uint8
    for _ in range(10):
        env.step(np.array([1.0], dtype=np.float32))
    # The picture follows the pole (compared below the time label, which
    # changes anyway).
    assert not np.array_equal(env.render()[40:], frame[40:])
    vec = DebrisCartPoleVector(2, render_mode="rgb_array", **QUICK)
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 2 and all(f.shape == (320, 640, 3) for f in frames)
    assert gym.make(IDS[0]).unwrapped.render() is None


# (An action beyond [-1, 1] is clipped, and a scalar is the (1,) action:
# test_an_action_beyond_the_bounds_is_the_push_at_the_bound.)
BAD_CONTINUOUS = [
    (np.array([0.5, 0.5]), ValueError),
    (np.array([[0.5]]), ValueError),
    (np.array([np.nan]), ValueError),
    (np.array([np.inf]), ValueError),
    (np.array([-np.inf]), ValueError),
    ("left", TypeError),
    (None, TypeError),
]


@pytest.mark.parametrize(("action", "error"), BAD_CONTINUOUS)
def test_a_bad_continuous_action_is_refused_and_changes_nothing(action, error):
    env = DebrisCartPole(**QUICK)
    env.reset(seed=1)
    with pytest.raises(error, match=r"^action: "):
        env.step(action)
    obs2, *_ = env.step(np.array([0.0]))
    ref = DebrisCartPole(**QUICK)
    ref.reset(seed=1)
    assert obs2.tobytes() == ref.step(np.array([0.0]))[0].tobytes()


@pytest.mark.parametrize("action", [2, -1, 0.5, True, "1", np.array([0, 1])])
def test_a_bad_discrete_action_is_refused(action):
    env = DebrisCartPole(**QUICK, action_type="discrete")
    env.reset(seed=1)
    with pytest.raises((ValueError, TypeError), match=r"^action: "):
        env.step(action)


def test_bad_vector_actions_are_refused_naming_actions():
    vec = DebrisCartPoleVector(3, **QUICK)
    vec.reset(seed=0)
    for bad in (np.zeros((2, 1)), np.zeros((3, 2)), np.full((3, 1), np.nan), np.full(3, np.inf)):
        with pytest.raises(ValueError, match=r"^actions(\[\d+\])?: "):
            vec.step(bad)
    obs, *_ = vec.step(np.zeros((3, 1)))
    assert np.all(np.isfinite(obs))


def test_bad_options_are_refused_by_name():
    with pytest.raises(ValueError, match=r"^observation: "):
        DebrisCartPole(observation="pixels")
    with pytest.raises(ValueError, match=r"^action_type: "):
        DebrisCartPole(action_type="multi")
    with pytest.raises(ValueError, match=r"^max_force: "):
        DebrisCartPole(max_force=-1.0)
    with pytest.raises(TypeError, match=r"^max_force: "):
        DebrisCartPole(max_force="5")
    assert DebrisCartPole(max_force=np.float32(5.0)).options.max_force == 5.0
    with pytest.raises(ValueError, match=r"^fall_angle: "):
        DebrisCartPole(fall_angle=3.0)
    with pytest.raises(TypeError, match="unknown field 'bogus'"):
        DebrisCartPole(bogus=1)
    with pytest.raises(ValueError, match=r"^scenario: the episode ends at t = 0"):
        DebrisCartPole(initial_angle=0.3, fall_angle=0.2)
    with pytest.raises(ValueError, match=r"^num_envs: "):
        DebrisCartPoleVector(0)
    with pytest.raises(ValueError, match=r"^render_mode: "):
        DebrisCartPole(render_mode="human")


def test_every_scenario_field_is_a_make_keyword():
    defaults = {f["name"]: f["default"] for f in pf.Scenario.field_info()}
    env = gym.make(IDS[0], **defaults).unwrapped
    assert env.scenario == pf.Scenario(**defaults)


def step_through(actions):
    """Steps a fresh environment through ``actions`` (resetting it whenever
    an episode ends): a finite action steps to a finite observation (clipped
    to [-1, 1]), a NaN or infinite one is refused, naming action. Returns the
    branches reached."""
    env = DebrisCartPole(**QUICK, observation="angle")
    obs, _ = env.reset(seed=2)
    done, branches = False, set()
    for a in actions:
        if done:
            obs, _ = env.reset()
            done = False
        try:
            obs, _, term, trunc, _ = env.step(np.array([a], dtype=np.float32))
        except ValueError as e:
            assert not math.isfinite(a)
            assert str(e).startswith("action: "), e
            branches.add("refused")
            continue
        done = term or trunc
        assert np.all(np.isfinite(obs))
        branches.add("stepped")
    return branches


# Every example steps through finite actions, in [-1, 1] and beyond it (each
# must step), then the same with one made NaN or infinite (it alone refused),
# besides the unconstrained sequence: both branches in each passing example;
# the floors are nine tenths of the 40.
@reaches(stepped=36, refused=36)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    good=st.lists(
        st.floats(-1, 1, width=32) | st.sampled_from([1.0000001, -1.0000001, 2.0, -3e38]),
        min_size=1,
        max_size=30,
    ),
    bad=st.tuples(st.integers(0, 29), st.sampled_from([np.nan, np.inf, -np.inf])),
    actions=st.lists(
        st.floats(allow_nan=True, allow_infinity=True, width=32)
        | st.sampled_from([-1.0, 1.0, 0.0, 1.0000001]),
        min_size=1,
        max_size=30,
    ),
)
def test_no_action_sequence_yields_a_nan_observation(good, bad, actions):
    assert step_through(good) == {"stepped"}
    reached("stepped")
    i, value = bad
    i %= len(good)
    assert step_through([*good[:i], value, *good[i + 1 :]]) >= {"refused"}
    reached("refused")
    step_through(actions)


def test_an_action_beyond_the_bounds_is_the_push_at_the_bound():
    """Clipped, as ClipAction would: 1.0000001 and 5 step exactly as 1, and a
    Gaussian policy runs without a wrapper."""
    runs = []
    for a in (1.0, np.float32(1.0000001), 5.0):
        env = DebrisCartPole(**QUICK)
        env.reset(seed=3)
        runs.append([env.step(np.array([a]))[0].tobytes() for _ in range(20)])
    assert runs[0] == runs[1] == runs[2]
    env = DebrisCartPole(**QUICK)
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(200):
        obs, _, term, trunc, _ = env.step(rng.normal(0.0, 2.0, size=1).astype(np.float32))
        assert np.all(np.isfinite(obs))
        if term or trunc:
            env.reset()


def test_a_vector_env_takes_flat_continuous_actions():
    """(N,) for an action space of shape (N, 1); a single env, a scalar for (1,)."""
    flat, column = DebrisCartPoleVector(3, **QUICK), DebrisCartPoleVector(3, **QUICK)
    flat.reset(seed=4)
    column.reset(seed=4)
    a = np.array([0.3, -0.7, 1.5])
    for _ in range(10):
        assert flat.step(a)[0].tobytes() == column.step(a[:, None])[0].tobytes()
    with pytest.raises(ValueError, match=r"^actions: expected shape \[3, 1\]"):
        flat.step(np.zeros(2))
    single = DebrisCartPole(**QUICK)
    single.reset(seed=4)
    assert np.all(np.isfinite(single.step(0.5)[0]))
    with pytest.raises(ValueError, match=r"^action: "):
        single.step(np.nan)


def test_a_vector_reset_takes_one_seed_per_sub_env():
    vec = DebrisCartPoleVector(2, **QUICK, observation="angle")
    a, _ = vec.reset(seed=[9, 4])
    b, _ = vec.reset(seed=4)  # sub-env 0 seeded 4
    assert a[1].tobytes() == b[0].tobytes()
    with pytest.raises(ValueError, match=r"^seeds: "):
        vec.reset(seed=[1, 2, 3])


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_gymnasiums_own_vector_envs_carry_seeds_beyond_int64(mode):
    """info["seed"] is a uint64: gymnasium's sync and async vector envs stack
    infos into arrays, and half of all episode seeds exceed int64."""
    vec = gym.make_vec("pfpendulum/DebrisCartPole-v0", num_envs=2, vectorization_mode=mode, **QUICK)
    try:
        _, info = vec.reset(seed=2**63 + 7)
        assert info["seed"].dtype == np.uint64
        assert info["seed"].tolist() == [2**63 + 7, 2**63 + 8]
        seen = set()
        for _ in range(3 * int(QUICK["duration"] / 0.02)):
            _, _, _, _, info = vec.step(np.zeros((2, 1)))
            seen.update(info["seed"].tolist())
        # Autoresets went on to the next seeds of each sequence.
        assert pf.episode_seed(2**63 + 7, 1) in seen
    finally:
        vec.close()


def test_the_seed_keyword_seeds_the_first_reset_without_a_seed():
    a, info = DebrisCartPole(**QUICK, seed=5).reset()
    b, _ = DebrisCartPole(**QUICK).reset(seed=5)
    assert info["seed"] == 5 and a.tobytes() == b.tobytes()
    va, _ = DebrisCartPoleVector(2, **QUICK, seed=5).reset()
    vb, _ = DebrisCartPoleVector(2, **QUICK).reset(seed=5)
    assert va.tobytes() == vb.tobytes()
    # Without it, the first seed is drawn: two environments differ.
    assert DebrisCartPole(**QUICK).reset()[1]["seed"] != DebrisCartPole(**QUICK).reset()[1]["seed"]


def test_reset_seeds_are_checked_before_anything_is_reseeded():
    env = DebrisCartPole(**QUICK)
    env.reset(seed=1)
    for bad, error in [(2**64, ValueError), (-1, ValueError), (True, TypeError), (1.0, TypeError)]:
        with pytest.raises(error, match=r"^seed: "):
            env.reset(seed=bad)
        assert env.np_random_seed == 1
    assert env.reset(seed=np.uint64(2**64 - 1))[1]["seed"] == 2**64 - 1
    vec = DebrisCartPoleVector(2, **QUICK)
    obs, _ = vec.reset(seed=np.int64(5))
    assert obs.tobytes() == vec.reset(seed=5)[0].tobytes()
    # seed + i wraps as the core's sub-environment seeds do.
    last, _ = vec.reset(seed=2**64 - 1)
    assert last[1].tobytes() == vec.reset(seed=[2**64 - 1, 0])[0][1].tobytes()
    for bad, error, name in [
        (2**64, ValueError, "seed"),
        (True, TypeError, "seed"),
        ("5", TypeError, "seed"),
        ([1, -1], ValueError, r"seed\[1\]"),
    ]:
        with pytest.raises(error, match=rf"^{name}: "):
            vec.reset(seed=bad)


def test_the_spec_gives_the_steps_and_the_threshold_of_the_duration_in_force():
    """max_episode_steps is duration / dt for the duration in force, and no
    TimeLimit cuts a longer episode short; reward_threshold is 95 % of it."""
    env = gym.make(IDS[0])
    assert (env.spec.max_episode_steps, env.spec.reward_threshold) == (1000, 950.0)
    env.close()
    for fields, steps in (({"duration": 40.0}, 2000), ({"dt": 0.01}, 2000)):
        # Upright at rest on the analytic plant, unpushed: the pole stays up,
        # so the episode runs to its duration, not to a TimeLimit at 1000.
        env = gym.make(
            IDS[0], plant="analytic", initial_angle=0.0, initial_spread=(0, 0, 0, 0), **fields
        )
        assert env.spec.max_episode_steps == steps
        assert env.spec.reward_threshold == 0.95 * steps
        env.reset(seed=0)
        n, term, trunc = 0, False, False
        while not (term or trunc):
            _, _, term, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
            n += 1
        assert (n, term, trunc) == (steps, False, True)
        env.close()
    assert DebrisCartPole(**QUICK).spec is None  # built directly, as CartPole


@pytest.mark.parametrize(
    "make", [lambda: DebrisCartPole(**QUICK), lambda: DebrisCartPoleVector(2, **QUICK)]
)
def test_step_before_reset_and_anything_after_close_raise(make):
    env = make()
    action = env.action_space.sample()
    with pytest.raises(gym.error.ResetNeeded, match=r"^step: call reset"):
        env.step(action)
    env.reset(seed=0)
    env.step(action)
    env.close()
    env.close()  # closing again does nothing
    for call in (lambda: env.reset(seed=0), lambda: env.step(action), env.render):
        with pytest.raises(gym.error.ClosedEnvironmentError, match="the environment is closed"):
            call()


def test_human_rendering_is_refused_with_the_way_to_get_it():
    for make in (DebrisCartPole, lambda **k: DebrisCartPoleVector(2, **k)):
        with pytest.raises(ValueError, match=r"^render_mode: 'human' .*HumanRendering"):
            make(render_mode="human")


def test_a_seeded_reset_draws_the_start_from_the_seed():
    """As CartPole: each component within ±0.05 of upright at rest, the same
    for the same seed, another for another; the world's too."""
    for plant in ("analytic", "world"):
        env = DebrisCartPole(**{**QUICK, "plant": plant})
        starts = {s: env.reset(seed=s)[0] for s in (0, 1, 12345)}
        assert all(np.all(np.abs(x) <= 0.05) for x in starts.values()), starts
        assert len({x.tobytes() for x in starts.values()}) == 3
        assert env.reset(seed=1)[0].tobytes() == starts[1].tobytes()
        # The same actions from different starts give different trajectories.
        runs = []
        for s in (0, 1):
            env.reset(seed=s)
            runs.append([env.step(np.array([0.2]))[0].tobytes() for _ in range(5)])
        assert runs[0] != runs[1]
    # A fixed start, asked for: every seed starts there.
    fixed = DebrisCartPole(**QUICK, initial_spread=(0, 0, 0, 0))
    assert np.array_equal(fixed.reset(seed=0)[0], fixed.reset(seed=9)[0])
    assert fixed.reset(seed=9)[0].tolist() == [0.0, 0.0, 0.0, 0.0]
    # Scenario's own default is still the paper's fixed start.
    assert pf.Scenario().initial_spread == (0.0, 0.0, 0.0, 0.0)
    paper = pf.Scenario(plant="analytic", seed=5)
    assert pf.Simulator(paper).reset().tolist() == [0.0, 0.0, 0.1, 0.0]


def test_reset_options_start_an_episode_exactly_there():
    env = DebrisCartPole(**QUICK)
    env.reset(seed=3)
    x = [0.1, -0.2, 0.03, 0.4]
    obs, _ = env.reset(options={"initial_state": x})
    assert obs.tolist() == x
    # The next episode of the sequence, without options, is drawn again.
    again, _ = env.reset()
    assert np.all(np.abs(again) <= 0.05)
    # A vector env takes one start for all, or one a sub-environment.
    vec = DebrisCartPoleVector(3, **QUICK)
    obs, _ = vec.reset(seed=0, options={"initial_state": x})
    assert obs.tolist() == [x] * 3
    each = np.arange(12.0).reshape(3, 4) * 0.01
    obs, _ = vec.reset(options={"initial_state": each})
    assert np.array_equal(obs, each)


def test_bad_reset_options_are_refused_by_name_and_change_nothing():
    env = DebrisCartPole(**QUICK)
    first, _ = env.reset(seed=2)
    step, *_ = env.step(np.array([0.3]))
    for options, error, pattern in [
        ({"initial_angle": 0.1}, ValueError, r"^options: unknown key\(s\) 'initial_angle'"),
        ("state", TypeError, r"^options: must be a dict"),
        ({"initial_state": [0.0, 0.0]}, ValueError, r"^options\['initial_state'\]: expected shape"),
        ({"initial_state": [0, 0, np.nan, 0]}, ValueError, r"^options\['initial_state'\]: must be"),
        ({"initial_state": "up"}, TypeError, r"^options\['initial_state'\]: "),
        # Past the fall angle, or off the track: the episode would end at t = 0.
        ({"initial_state": [0, 0, 1.6, 0]}, ValueError, r"^options\['initial_state'\]: "),
        ({"initial_state": [9.0, 0, 0, 0]}, ValueError, r"^options\['initial_state'\]: "),
    ]:
        with pytest.raises(error, match=pattern):
            env.reset(options=options)
    # The episode under way went on untouched.
    env2 = DebrisCartPole(**QUICK)
    env2.reset(seed=2)
    env2.step(np.array([0.3]))
    assert env.step(np.array([0.1]))[0].tobytes() == env2.step(np.array([0.1]))[0].tobytes()
    assert step.tobytes() != first.tobytes()


def same_tree(a, b) -> bool:
    """Bit-identical results: arrays by dtype, shape and bytes, object arrays
    and dicts (infos) element by element."""
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(same_tree, a, b))
    if isinstance(a, dict):
        keys = sorted(a) == sorted(b) if isinstance(b, dict) else False
        return keys and all(same_tree(a[k], b[k]) for k in a)
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype == object or b.dtype == object:
        return a.shape == b.shape and all(
            y is None if x is None else same_tree(x, y) for x, y in zip(a, b, strict=True)
        )
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("plant", ["analytic", "world"])
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_the_vector_entry_point_gives_what_sync_and_async_give(plant, mode):
    """Observations, rewards, terminations, truncations and infos (with the
    final observation and info in the same-step mode), bit for bit, over 500
    steps across autoresets (0.2 s episodes: 10 steps each)."""
    kwargs = {"duration": 0.2, "sensor_noise": 0.01, "plant": plant}
    envs = {
        m: gym.make_vec(
            IDS[0],
            num_envs=3,
            vectorization_mode=m,
            **(
                {"autoreset_mode": mode}
                if m == "vector_entry_point"
                else {"vector_kwargs": {"autoreset_mode": mode}}
            ),
            **kwargs,
        )
        for m in ("vector_entry_point", "sync", "async")
    }
    try:
        assert envs["vector_entry_point"].metadata["autoreset_mode"] == mode
        first = {m: e.reset(seed=7) for m, e in envs.items()}
        assert same_tree(first["vector_entry_point"], first["sync"])
        assert same_tree(first["vector_entry_point"], first["async"])
        rng = np.random.default_rng(1)
        finals = ends = 0
        for _ in range(500):
            a = rng.normal(0.0, 1.5, size=(3, 1)).astype(np.float32)
            out = {m: e.step(a) for m, e in envs.items()}
            assert same_tree(out["vector_entry_point"], out["sync"])
            assert same_tree(out["vector_entry_point"], out["async"])
            info = out["vector_entry_point"][4]
            finals += "final_obs" in info
            ends += int(np.sum(out["sync"][2] | out["sync"][3]))
        # Episodes ended all along, and in the same-step mode each brought its
        # final observation.
        assert ends >= 100
        assert (finals > 0) == (mode is AutoresetMode.SAME_STEP)
    finally:
        for e in envs.values():
            e.close()


def test_the_vector_info_has_the_single_infos_keys_and_masks():
    vec = DebrisCartPoleVector(2, **QUICK)
    _, info = vec.reset(seed=[3, 2**63 + 1])
    assert info["seed"].dtype == np.uint64 and info["seed"].tolist() == [3, 2**63 + 1]
    assert info["time"].tolist() == [0.0, 0.0] and info["_time"].all()
    assert "end_reason" not in info
    for _ in range(round(QUICK["duration"] / 0.02)):
        _, _, term, trunc, info = vec.step(np.zeros((2, 1)))
    assert (term | trunc).all()
    assert info["end_reason"].tolist() == ["duration", "duration"] and info["_end_reason"].all()
    with pytest.raises(ValueError, match=r"^autoreset_mode: "):
        DebrisCartPoleVector(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match=r"^autoreset_mode: "):
        DebrisCartPoleVector(2, autoreset_mode=AutoresetMode.DISABLED)


def _stepped(env, actions, vector=False):
    """The results of ``actions`` from where ``env`` is (resetting a single env
    at each end), as bytes and infos."""
    out = []
    for a in actions:
        obs, rew, term, trunc, info = env.step(a)
        out.append((obs, np.asarray(rew), np.asarray(term), np.asarray(trunc), info))
        if not vector and (term or trunc):
            out.append(env.reset())
    return out


@pytest.mark.parametrize("plant", ["analytic", "world"])
def test_a_pickled_or_copied_env_resumes_bit_for_bit(plant):
    import copy
    import pickle

    rng = np.random.default_rng(0)
    kwargs = {"plant": plant, "duration": 0.3, "sensor_noise": 0.01, "debris_layout": "endless"}
    env = DebrisCartPole(**kwargs)
    env.reset(seed=5)
    _stepped(env, rng.uniform(-1, 1, (7, 1)))
    env.reset(options={"initial_state": [0.1, 0.0, 0.02, 0.0]})
    _stepped(env, rng.uniform(-1, 1, (4, 1)))
    copies = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    actions = rng.uniform(-1, 1, (40, 1))
    want = _stepped(env, actions)
    for c in copies:
        assert c.scenario == env.scenario and c.spec == env.spec
        assert same_tree(tuple(map(tuple, _stepped(c, actions))), tuple(map(tuple, want)))
    # Unseeded resets draw from the copied generator as from the original's.
    assert copies[0].np_random.integers(10**9) == env.np_random.integers(10**9)
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        vec = DebrisCartPoleVector(3, autoreset_mode=mode, **kwargs)
        vec.reset(seed=1)
        _stepped(vec, rng.uniform(-1, 1, (17, 3, 1)), vector=True)
        twin = pickle.loads(pickle.dumps(vec))
        actions = rng.uniform(-1, 1, (40, 3, 1))
        a, b = _stepped(vec, actions, True), _stepped(twin, actions, True)
        assert same_tree(tuple(map(tuple, a)), tuple(map(tuple, b)))
        assert any("final_obs" in r[4] for r in a) == (mode is AutoresetMode.SAME_STEP)


def test_a_bad_snapshot_is_refused_and_changes_nothing():
    vec = DebrisCartPoleVector(2, **QUICK)
    vec.reset(seed=0)
    vec.step(np.zeros((2, 1)))
    good = vec._batch.snapshot()
    before = vec._batch.observations.tobytes()
    # (An episode past the core's replay cap, 100 000 steps, is refused by
    # snapshot itself: rust/episode/vector.rs tests it.)
    for bad, pattern in [
        (good[:1], r"^states: "),
        ([good[0], (*good[1][:3], [np.nan], *good[1][4:])], r"^states\[1\]: force"),
        ([good[0], (*good[1][:2], [0.0, 0.0, 2.0, 0.0], *good[1][3:])], r"^states\[1\]: "),
    ]:
        with pytest.raises(ValueError, match=pattern):
            vec._batch.restore(bad)
        assert vec._batch.observations.tobytes() == before
