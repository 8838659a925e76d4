//! The analytic cart-pole against eqs (3)-(4) and its integrators.

use pfpendulum::plant::analytic::{advance, derivatives};
use pfpendulum::plant::{CartPole, CartPoleParams, Integrator, Plant};

/// Values of eqs (3)-(4) worked by hand (and re-checked in Python) for the
/// paper's parameters: φ̈ and p̈ at two states and forces.
#[test]
fn derivatives_match_hand_computed_eqs_3_and_4() {
    let p = CartPoleParams::default();
    // sin 0.3 = 0.29552, cos 0.3 = 0.95534: numerator 2.89609 − 1.16427,
    // denominator 0.5 (4/3 − 0.08297) = 0.62518, so φ̈ = 2.77012.
    let d = derivatives(&p, &[0.0, 0.5, 0.3, -0.7], 4.0);
    assert_eq!(d[0], 0.5);
    assert_eq!(d[2], -0.7);
    assert!((d[3] - 2.7701165188529178).abs() < 1e-12, "{d:?}");
    assert!((d[1] - 1.0984126444700424).abs() < 1e-12, "{d:?}");
    let d = derivatives(&p, &[1.0, 0.0, -1.2, 2.0], -10.0);
    assert!((d[3] - -12.069840334347282).abs() < 1e-12, "{d:?}");
    assert!((d[1] - -3.000964671367705).abs() < 1e-12, "{d:?}");
}

/// The sign convention of DESIGN.md: a positive force accelerates the cart
/// toward +x and tips the upright pole toward −x; gravity tips a +x lean further.
#[test]
fn sign_convention() {
    let p = CartPoleParams::default();
    let d = derivatives(&p, &[0.0; 4], 1.0);
    assert!(d[1] > 0.0 && d[3] < 0.0);
    let d = derivatives(&p, &[0.0, 0.0, 0.1, 0.0], 0.0);
    assert!(d[3] > 0.0 && d[1] < 0.0);
}

/// Euler in gymnasium's order takes positions from the old velocities.
#[test]
fn euler_and_semi_implicit_orders() {
    let p = CartPoleParams::default();
    let s = [0.0, 1.0, 0.1, 0.5];
    let d = derivatives(&p, &s, 2.0);
    let h = 0.02;
    let e = advance(&p, Integrator::Euler, &s, 2.0, h);
    assert_eq!(e, [h * 1.0, 1.0 + h * d[1], 0.1 + h * 0.5, 0.5 + h * d[3]]);
    let si = advance(&p, Integrator::SemiImplicit, &s, 2.0, h);
    assert_eq!(si[1], e[1]);
    assert_eq!(si[0], h * si[1]);
    assert_eq!(si[2], 0.1 + h * si[3]);
}

/// The frictionless, unforced cart-pole conserves energy. Over 2 s from a 0.2
/// rad lean (the pole swings down and past horizontal; eqs (3)-(4) hold at any
/// angle) at dt = 10 ms, Euler's error is first order and grows with the
/// swing's speed, RK4's is fourth order: RK4 must do at least 1000 times better.
#[test]
fn rk4_conserves_energy_far_better_than_euler() {
    let p = CartPoleParams::default();
    let s0 = [0.0, 0.0, 0.2, 0.0];
    let e0 = p.energy(&s0);
    let drift = |integrator| {
        let mut plant = CartPole::new(p, integrator, 1, s0).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            plant.step(0.0, 0.01);
            worst = worst.max((p.energy(&plant.state()) - e0).abs());
        }
        worst
    };
    let (euler, semi, rk4) = (
        drift(Integrator::Euler),
        drift(Integrator::SemiImplicit),
        drift(Integrator::Rk4),
    );
    println!("energy drift over 2 s: euler {euler:e} J, semi-implicit {semi:e} J, rk4 {rk4:e} J");
    assert!(euler > 1e-3, "euler {euler}");
    assert!(rk4 * 1000.0 < euler, "rk4 {rk4} euler {euler}");
    assert!(semi < euler, "semi {semi} euler {euler}");
}

/// Viscous damping only removes energy.
#[test]
fn damping_dissipates_energy() {
    let p = CartPoleParams {
        hinge_damping: 0.05,
        cart_damping: 0.5,
        ..CartPoleParams::default()
    };
    let mut plant = CartPole::new(p, Integrator::Rk4, 10, [0.0, 0.3, 0.2, 0.0]).unwrap();
    let mut last = p.energy(&plant.state());
    for _ in 0..100 {
        plant.step(0.0, 0.01);
        let e = p.energy(&plant.state());
        assert!(e <= last + 1e-9, "{e} > {last}");
        last = e;
    }
}

#[test]
fn simulate_returns_t_plus_one_rows_and_rejects_bad_input() {
    let p = CartPoleParams::default();
    let out =
        CartPole::simulate(p, Integrator::Euler, [0.0, 0.0, 0.1, 0.0], &[1.0; 5], 0.02).unwrap();
    assert_eq!(out.len(), 6 * 4);
    assert_eq!(&out[..4], &[0.0, 0.0, 0.1, 0.0]);
    let e = CartPole::simulate(p, Integrator::Euler, [0.0; 4], &[1.0], 0.0).unwrap_err();
    assert!(e.to_string().starts_with("dt"), "{e}");
    let e = CartPole::simulate(p, Integrator::Euler, [0.0, f64::NAN, 0.0, 0.0], &[1.0], 0.1)
        .unwrap_err();
    assert!(e.to_string().starts_with("state0[1]"), "{e}");
    let e = CartPole::simulate(p, Integrator::Rk4, [0.0; 4], &[1.0, f64::NAN], 0.1).unwrap_err();
    assert!(e.to_string().starts_with("forces"), "{e}");
    let bad = CartPoleParams {
        pole_mass: -1.0,
        ..p
    };
    let e = CartPole::simulate(bad, Integrator::Rk4, [0.0; 4], &[], 0.1).unwrap_err();
    assert!(e.to_string().starts_with("pole_mass"), "{e}");
}
