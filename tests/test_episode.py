"""Closed-loop episodes from Python: scenarios, determinism, bad input."""

import math
import pickle

import numpy as np
import pytest

import pfpendulum as pf
from pfpendulum._laws import LAWS

ARRAYS = [
    "time",
    "cart_position",
    "cart_velocity",
    "angle",
    "angular_velocity",
    "observed_angle",
    "force",
    "angle_estimate",
    "force_estimate",
    "debris_penetration",
    "debris_contacts",
    "debris_crossings",
    "debris_tunnelled",
]


def test_defaults_are_the_papers_setting():
    s = pf.Scenario()
    # Section V as the paper states it: V-A's l = 0.5 m, m = 0.3 kg, m_c = 3.0 kg,
    # g = 9.8 m/s²; V-D's K = 500, eqs (7)-(8) and r = 5.0 in eq (9); experiment 1's
    # 22 pieces of 5.0 mm, in a physics engine; no force limit is stated.
    assert (s.plant, s.controller, s.n_particles) == ("world", "pf", 500)
    assert (s.debris_count, s.debris_size) == (22, 0.005)
    assert (s.pf_angle_range, s.pf_force_range, s.pf_gain) == ((0.0, 0.5), (0.0, 10.0), 5.0)
    assert (s.pole_half_length, s.pole_mass, s.cart_mass, s.gravity) == (0.5, 0.3, 3.0, 9.8)
    assert s.force_limit is None
    # Where the paper says nothing, docs/interpretation.md's "Decisions" tables:
    # the literal law (p = l sin φ, |φ| into f1 and the filter, the paper's sign,
    # f1 in N), the filter's noise, dt 0.02 s, 20 s episodes from 0.1 rad at rest
    # on a 5 m half-track, an exact sensor, rapier's defaults, an undamped hinge,
    # the pieces spread over (-1, 1) m (11 a metre when the field is endless: the
    # patch's 22 over 2 m) and RK4 for the analytic plant.
    assert (s.position_signal, s.angle_input, s.force_sign, s.force_scale) == (
        "pole_offset",
        "abs",
        "as_written",
        1.0,
    )
    assert (s.pf_process_std, s.pf_observation_std) == ((0.01, 0.2), 0.02)
    assert (s.dt, s.duration, s.initial_angle, s.initial_angular_velocity) == (0.02, 20.0, 0.1, 0)
    assert (s.track_half_length, s.sensor_noise, s.world_preset) == (5.0, 0.0, "rapier")
    assert (s.hinge_damping, s.cart_damping) == (0.0, 0.0)
    assert (s.debris_layout, s.debris_spread, s.debris_per_metre) == ("patch", (-1.0, 1.0), 11)
    # "None": the plant's own, 4 RK4 steps (analytic) or 4 rapier steps of 8 solver
    # iterations (world) a control step; an episode at those values is the default's.
    assert (s.integrator, s.substeps, s.solver_iterations) == ("rk4", None, None)
    for plant, steps in [
        ("analytic", {"substeps": 4}),
        ("world", {"substeps": 4, "solver_iterations": 8}),
    ]:
        default = pf.run_episode(pf.Scenario(plant=plant, duration=1.0))
        stated = pf.run_episode(pf.Scenario(plant=plant, duration=1.0, **steps))
        other = pf.run_episode(pf.Scenario(plant=plant, duration=1.0, substeps=5))
        assert np.array_equal(default.angle, stated.angle), plant
        assert not np.array_equal(default.angle, other.angle), plant
    # "Decisions about the world": a frictionless cart, debris of 1000 kg/m² (25 g at 5 mm).
    assert (s.cart_friction, s.debris_density) == (0.0, 1000.0)
    # "The LQR baseline": Q = diag(1, 1, 10, 1), R = 0.1.
    assert (s.lqr_q, s.lqr_r) == ((1.0, 1.0, 10.0, 1.0), 0.1)
    # to_dict holds the values read above, not only the names fields() lists;
    # each field reads back as an attribute, and the dict rebuilds the Scenario.
    d = s.to_dict()
    assert {
        "plant": "world",
        "controller": "pf",
        "n_particles": 500,
        "debris_count": 22,
        "debris_size": 0.005,
        "pf_gain": 5.0,
        "pole_half_length": 0.5,
        "gravity": 9.8,
        "force_limit": None,
        "seed": 0,
    }.items() <= d.items()
    assert all(getattr(s, name) == value for name, value in d.items())
    assert pf.Scenario(**d) == s
    assert list(d) == list(pf.Scenario.fields())
    assert s.replace(seed=3).seed == 3 and s.seed == 0
    assert s.replace(seed=3) == pf.Scenario(seed=3)
    t = pf.Scenario(debris_count=7, force_limit=20.0, lqr_q=(1, 2, 3, 4), pf_resampling="residual")
    assert pickle.loads(pickle.dumps(t)) == t
    assert pf.Scenario.from_dict(t.to_dict()) == t


def test_lqr_episode_holds_the_pole_and_records_every_array():
    s = pf.Scenario(plant="analytic", controller="lqr", duration=5.0)
    e = pf.run_episode(s)
    assert e.end_reason == "duration" and not e.fallen and e.fall_time is None
    assert len(e) == 251
    for name in ARRAYS:
        assert getattr(e, name).shape == (251,), name
    for name in ("debris_contacts", "debris_crossings", "debris_tunnelled"):
        assert getattr(e, name).dtype == np.int64
        assert not getattr(e, name).any(), "the analytic plant has no debris"
    assert not e.debris_penetration.any()
    np.testing.assert_allclose(e.time, np.arange(251) * 0.02, atol=1e-12)
    assert np.isnan(e.force[-1]) and np.all(np.isfinite(e.force[:-1]))
    assert np.all(np.isnan(e.angle_estimate)) and np.all(np.isnan(e.force_estimate))
    assert np.max(np.abs(e.angle)) <= 0.1 + 1e-12
    assert e.scenario == s


def test_uncontrolled_pole_falls():
    e = pf.run_episode(pf.Scenario(plant="analytic", controller="none"))
    assert e.fallen and e.end_reason == "fallen"
    # Linearised fall from 0.1 rad reaches pi/2 at 0.86 s; the full model is slower.
    assert 0.86 <= e.fall_time < 1.0
    assert abs(e.angle[-1]) > math.pi / 2


def test_pf_episode_is_bit_identical_for_a_seed():
    s = pf.Scenario(duration=2.0, sensor_noise=0.01, force_sign="flipped", seed=9)
    a, b = pf.run_episode(s), pf.run_episode(s)
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.tobytes() == y.tobytes(), name
    assert np.all(np.isfinite(a.angle_estimate[:-1]))
    c = pf.run_episode(s.replace(seed=10))
    assert a.observed_angle.tobytes() != c.observed_angle.tobytes()


def test_run_episodes_equals_run_episode_in_order():
    scenarios = [pf.Scenario(duration=1.0, seed=i, force_sign="flipped") for i in range(3)]
    batch = pf.run_episodes(scenarios, threads=1)
    assert [e.scenario for e in batch] == scenarios
    for s, e in zip(scenarios, batch, strict=True):
        single = pf.run_episode(s)
        assert e.angle.tobytes() == single.angle.tobytes()
    with pytest.raises(TypeError, match=r"^scenarios\[1\]"):
        pf.run_episodes([scenarios[0], "nope"])


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"duration": -1.0}, "duration"),
        ({"cart_mass": 0.0}, "cart_mass"),
        ({"pole_mass": -0.3}, "pole_mass"),
        ({"pole_half_length": float("nan")}, "pole_half_length"),
        ({"debris_size": 0.0}, "debris_size"),
        ({"debris_count": pf.MAX_DEBRIS + 1}, "debris_count"),
        ({"debris_count": -1}, "debris_count"),
        ({"debris_count": 100, "debris_size": 0.01}, "debris_count"),
        ({"n_particles": 0}, "n_particles"),
        ({"initial_angle": 2.0}, "initial_angle"),
        ({"initial_angle": float("nan")}, "initial_angle"),
        ({"sensor_noise": float("nan")}, "sensor_noise"),
        ({"plant": "physx"}, "plant"),
        ({"controller": "pid"}, "controller"),
        ({"integrator": "leapfrog"}, "integrator"),
        ({"force_sign": "up"}, "force_sign"),
        ({"position_signal": "x"}, "position_signal"),
        ({"force_limit": 0.0}, "force_limit"),
        ({"lqr_q": [1.0, 1.0]}, "lqr_q"),
        ({"pf_angle_range": (1.0, 0.0)}, "pf_angle_range"),
        ({"pf_force_range": (0.0, float("inf"))}, "pf_force_range"),
        ({"pf_process_std": (0.01, -1.0)}, r"pf_process_std\[1\]"),
        ({"pf_observation_std": 0.0}, "pf_observation_std"),
        ({"debris_spread": (0.0, float("nan"))}, r"debris_spread\[1\]"),
    ],
)
def test_bad_scenarios_raise_value_error_naming_the_field(kwargs, name):
    with pytest.raises(ValueError, match=r"^" + name):
        pf.Scenario(**kwargs)


def test_unknown_field_and_wrong_types_are_type_errors():
    with pytest.raises(TypeError, match="unknown field"):
        pf.Scenario(debris=3)
    with pytest.raises(TypeError, match=r"^duration"):
        pf.Scenario(duration=True)
    with pytest.raises(TypeError, match=r"^debris_count"):
        pf.Scenario(debris_count=2.5)
    with pytest.raises(TypeError, match=r"^plant"):
        pf.Scenario(plant=3)


def test_physics_blow_up_ends_the_episode_with_the_reason_its_last_state_shows():
    for plant in pf.PLANTS:
        s = pf.Scenario(plant=plant, controller="eom", force_scale=1e300)
        e = pf.run_episode(s)
        assert len(e) < 50
        states = np.column_stack([e.cart_position, e.cart_velocity, e.angle, e.angular_velocity])
        # No state is non-finite (a diverging plant ends the episode on its
        # last finite state); every state before the last passed the loop's
        # checks, and so did its force...
        assert np.all(np.isfinite(states)) and np.all(np.isfinite(e.force[:-1]))
        assert np.all(np.abs(e.angle[:-1]) <= math.pi / 2)
        assert np.all(np.abs(e.cart_position[:-1]) <= s.track_half_length)
        # ...and the last one shows why the episode ended (not a panic, not the duration).
        p, _, phi, _ = states[-1]
        if abs(phi) > math.pi / 2:
            shown = "fallen"
        elif abs(p) > s.track_half_length:
            shown = "off_track"
        else:
            shown = "non_finite"  # its force was not finite, or diverged the plant
        assert e.end_reason == shown, plant


def test_frames_for_drawing():
    e = pf.run_episode(pf.Scenario(controller="lqr", duration=1.0, pose_every=5))
    assert e.pose_time.shape == (11,)
    assert e.poses.shape == (11, 24, 5)
    assert e.body_kinds[:3] == ["cart", "pole", "debris"]
    k = np.rint(e.pose_time / 0.02).astype(int)
    np.testing.assert_allclose(e.poses[:, 0, 0], e.cart_position[k], atol=1e-12)
    np.testing.assert_allclose(e.poses[:, 1, 2], -e.angle[k], atol=1e-12)
    # Debris rests on the ground: centre at half its side (5 mm pieces).
    assert np.all(np.abs(e.poses[0, 2:, 1] - 0.0025) < 5e-4)
    assert pf.run_episode(pf.Scenario(duration=0.1)).poses is None
    assert repr(pf.run_episode(pf.Scenario(duration=0.1, controller="lqr"))).endswith(
        "fall_time=None)"
    )


def test_episode_arrays_are_read_only():
    """Regression (review): the arrays were the stored result itself, so writing
    into one changed the episode."""
    ep = pf.run_episode(pf.Scenario(plant="analytic", duration=0.1))
    with pytest.raises(ValueError):
        ep.angle[:] = 0.0
    assert not ep.time.flags.writeable


def test_scenarios_hash_by_value():
    a, b, c = pf.Scenario(seed=1), pf.Scenario(seed=1), pf.Scenario(seed=2)
    assert a == b and hash(a) == hash(b)
    assert len({a, b, c}) == 2


def test_a_world_episode_records_what_the_cart_did_to_the_debris():
    """debris_penetration (m), debris_crossings and debris_tunnelled are rows
    like every array, survive pickling, and obey their definitions: a
    penetration is finite and at least 0, and a tunnelled crossing is a
    crossing. The pf variant over the endless field at 1 substep drives the
    cart at up to ~20 m/s, 0.4 m a rapier step against a 2 cm contact
    prediction: some pieces pass through the skids (docs/convergence.md), and
    the counter must see them; at the default step it crosses pieces too."""
    law = LAWS["pf-variant"].fields
    s = pf.Scenario(**{**law, "debris_layout": "endless", "duration": 5.0, "substeps": 1})
    e = pf.run_episode(s)
    assert np.all(np.isfinite(e.debris_penetration)) and np.all(e.debris_penetration >= 0)
    assert np.all(e.debris_tunnelled <= e.debris_crossings)
    assert e.debris_tunnelled.sum() > 0 and e.debris_penetration.max() > 0
    back = pickle.loads(pickle.dumps(e))
    assert back == e
    for name in ("debris_penetration", "debris_crossings", "debris_tunnelled"):
        np.testing.assert_array_equal(getattr(back, name), getattr(e, name))
        assert not getattr(e, name).flags.writeable
    fine = pf.run_episode(s.replace(substeps=16))
    assert fine.debris_crossings.sum() > 0 and fine.debris_tunnelled.sum() == 0


@pytest.mark.parametrize("name", ["debris_penetration", "debris_crossings", "debris_tunnelled"])
def test_an_unpickled_episode_with_a_short_touch_array_is_refused_by_name(name):
    d = pf.run_episode(pf.Scenario(plant="analytic", duration=0.2)).to_dict()
    d[name] = d[name][:-1]
    with pytest.raises(ValueError, match=f"^{name}: expected"):
        pf.Episode._from_dict(d)
