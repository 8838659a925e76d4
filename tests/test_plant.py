"""The analytic cart-pole from Python: eqs (3)-(4), integrators, bad input."""

import math

import numpy as np
import pytest

import pfpendulum as pf


def test_derivatives_match_eqs_3_and_4_by_hand():
    # The same state as tests/plant_analytic.rs, written out from eqs (3)-(4).
    m, mc, ell, g = 0.3, 3.0, 0.5, 9.8
    p_dot, phi, w, f = 0.5, 0.3, -0.7, 4.0
    total = m + mc
    numerator = g * math.sin(phi) + math.cos(phi) * (-f - m * ell * w**2 * math.sin(phi)) / total
    phi_acc = numerator / (ell * (4 / 3 - m * math.cos(phi) ** 2 / total))
    p_acc = (f + m * ell * (w**2 * math.sin(phi) - phi_acc * math.cos(phi))) / total
    d = pf.CartPole().derivatives([0.0, p_dot, phi, w], f)
    np.testing.assert_allclose(d, [p_dot, p_acc, w, phi_acc], rtol=1e-12)


def test_simulate_shape_and_euler_step():
    cp = pf.CartPole()
    x = cp.simulate([0.0, 0.0, 0.1, 0.0], np.ones(7), 0.02)
    assert x.shape == (8, 4)
    d = cp.derivatives(x[0], 1.0)
    # gymnasium's order: positions from the old velocities.
    np.testing.assert_allclose(x[1], x[0] + 0.02 * d, rtol=0, atol=1e-15)


def test_rk4_keeps_energy_far_better_than_euler():
    cp = pf.CartPole()
    s0 = [0.0, 0.0, 0.2, 0.0]
    e0 = cp.energy(s0)
    drift = {}
    for name in pf.INTEGRATORS:
        xs = cp.simulate(s0, np.zeros(200), 0.01, integrator=name)
        drift[name] = max(abs(cp.energy(s) - e0) for s in xs)
    assert drift["rk4"] * 1000 < drift["euler"]
    assert drift["semi-implicit"] < drift["euler"]


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"pole_half_length": 0.0}, "pole_half_length"),
        ({"pole_mass": -1.0}, "pole_mass"),
        ({"cart_mass": float("nan")}, "cart_mass"),
        ({"gravity": 0.0}, "gravity"),
    ],
)
def test_bad_parameters_are_refused_by_name(kwargs, name):
    with pytest.raises(ValueError, match=r"^" + name):
        pf.CartPole(**kwargs)


@pytest.mark.parametrize(
    "args, name",
    [
        (([0.0, 0.0, 0.1], [1.0], 0.02), "state0"),
        (([[0.0, 0.0, 0.1, 0.0]], [1.0], 0.02), "state0"),
        (([0.0, 0.0, float("nan"), 0.0], [1.0], 0.02), r"state0\[2\]"),
        (([0.0] * 4, [[1.0]], 0.02), "forces"),
        (([0.0] * 4, [float("inf")], 0.02), "forces"),
        (([0.0] * 4, [1.0], 0.0), "dt"),
        (([0.0] * 4, [1.0], float("nan")), "dt"),
    ],
)
def test_bad_simulate_input_is_refused_by_name(args, name):
    with pytest.raises(ValueError, match=r"^" + name):
        pf.CartPole().simulate(*args)


def test_unknown_integrator_lists_the_valid_ones():
    with pytest.raises(ValueError, match=r"^integrator.*rk4"):
        pf.CartPole().simulate([0.0] * 4, [1.0], 0.02, integrator="leapfrog")


def test_cart_pole_pickles_and_reprs_as_python():
    import copy
    import pickle

    cp = pf.CartPole(pole_half_length=0.25, gravity=9.81, cart_damping=1e-5)
    text = repr(cp)
    assert text == (
        "CartPole(pole_half_length=0.25, pole_mass=0.3, cart_mass=3.0, gravity=9.81,"
        " hinge_damping=0.0, cart_damping=1e-05)"
    )
    for other in (pickle.loads(pickle.dumps(cp)), copy.deepcopy(cp), eval(text, vars(pf))):
        assert repr(other) == text
        assert np.array_equal(
            other.derivatives([0, 1, 0.3, -1], 2.0), cp.derivatives([0, 1, 0.3, -1], 2.0)
        )


def test_omitted_or_none_parameters_are_the_cores_defaults():
    assert (
        repr(pf.CartPole())
        == repr(pf.CartPole(gravity=None))
        == repr(pf.CartPole(0.5, 0.3, 3.0, 9.8, 0.0, 0.0))
    )


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: pf.CartPole(gravity=True), "gravity"),
        (lambda: pf.CartPole(pole_mass=np.True_), "pole_mass"),
        (lambda: pf.CartPole().simulate([0.0] * 4, [1.0], True), "dt"),
        (lambda: pf.CartPole().derivatives([0.0] * 4, True), "force"),
        (lambda: pf.CartPole().derivatives([0.0] * 4, np.bool_(False)), "force"),
        (lambda: pf.CartPole().simulate([0.0] * 4, [True], 0.1), "forces"),
        (lambda: pf.CartPole(gravity="9.8"), "gravity"),
        (lambda: pf.CartPole().simulate([0.0] * 4, [1.0], 0.1, integrator=1), "integrator"),
    ],
)
def test_booleans_and_wrong_types_are_type_errors_naming_the_argument(call, name):
    """Regression (issue 9): gravity=True, dt=True and a force of True were
    taken as 1.0, where every other number argument refuses a bool."""
    with pytest.raises(TypeError, match="^" + name):
        call()


def test_numpy_scalars_are_numbers():
    cp = pf.CartPole(gravity=np.float32(9.75), cart_mass=np.int64(3))
    assert cp.gravity == float(np.float32(9.75)) and cp.cart_mass == 3.0
    xs = cp.simulate(np.zeros(4), np.ones(3), np.float64(0.01))
    assert xs.shape == (4, 4)


def test_an_int_beyond_a_float_is_a_value_error_that_says_so():
    with pytest.raises(ValueError, match=r"^gravity: out of a float's range"):
        pf.CartPole(gravity=10**400)
    with pytest.raises(ValueError, match=r"^dt: out of a float's range"):
        pf.CartPole().simulate([0.0] * 4, [1.0], -(10**400))
