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
