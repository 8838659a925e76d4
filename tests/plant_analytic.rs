//! The analytic cart-pole against eqs (3)-(4) and its integrators.

use pfpendulum::plant::analytic::{advance, derivatives};
use pfpendulum::plant::{CartPole, CartPoleParams, Integrator, Plant};

/// Eqs (3)-(4) at states where they reduce to numbers by hand, for the
/// paper's parameters (m = 0.3 kg, m_c = 3 kg, M = 3.3 kg, l = 0.5 m, g = 9.8).
/// These are exact rationals; the tolerance, 1e-14, is a few roundings of
/// values of order 10 (eps = 2.2e-16), far below any wrong term's effect.
///
/// * Upright at rest, f = 4.1 N: sin φ = 0, so φ̈ = −f / (l (4M/3 − m)) =
///   −4.1 / (0.5 · 4.1) = −2 rad/s², and p̈ = (f − m l φ̈)/M = 4.4/3.3 = 4/3.
/// * Horizontal (φ = π/2), φ̇ = 2 rad/s, f = 0: cos φ = 0, so φ̈ = g/(4l/3) =
///   14.7 and p̈ = m l φ̇² / M = 0.6/3.3 = 2/11 (cos(π/2) = 6e-17 in floats,
///   which moves these by about 1e-16).
/// * A cart of 1e12 kg does not move: the pole is a rod on a fixed pivot,
///   I = m (2l)²/3, so φ̈ = 3 g sin φ / (4 l) (to m/M = 3e-13, relative).
#[test]
fn derivatives_match_hand_values_at_simple_states() {
    let p = CartPoleParams::default();
    let d = derivatives(&p, &[0.7, 0.5, 0.0, 0.0], 4.1);
    assert_eq!((d[0], d[2]), (0.5, 0.0));
    assert!((d[3] - -2.0).abs() < 1e-14, "{d:?}");
    assert!((d[1] - 4.0 / 3.0).abs() < 1e-14, "{d:?}");
    let d = derivatives(&p, &[0.0, 0.0, std::f64::consts::FRAC_PI_2, 2.0], 0.0);
    assert!((d[3] - 14.7).abs() < 1e-14, "{d:?}");
    assert!((d[1] - 2.0 / 11.0).abs() < 1e-14, "{d:?}");
    let heavy = CartPoleParams {
        cart_mass: 1e12,
        ..p
    };
    for phi in [0.3, -1.2, 2.5] {
        let d = derivatives(&heavy, &[0.0, 0.0, phi, 0.0], 0.0);
        let pendulum = 3.0 * 9.8 * f64::sin(phi) / (4.0 * 0.5);
        assert!(
            (d[3] - pendulum).abs() < 1e-11 * pendulum.abs(),
            "φ = {phi}: {d:?}"
        );
        assert!(d[1].abs() < 1e-11, "φ = {phi}: {d:?}");
    }
}

/// Mirroring the plant (p, ṗ, φ, φ̇, f → their negatives) mirrors its motion:
/// sin is odd and cos even, exactly so in floats, so the derivatives are
/// negated bit for bit. A term with the wrong parity (φ̇ for φ̇², cos for sin)
/// breaks this.
#[test]
fn derivatives_are_odd_under_reflection() {
    let p = CartPoleParams {
        hinge_damping: 0.05,
        cart_damping: 0.4,
        ..CartPoleParams::default()
    };
    for (s, f) in [
        ([0.3, -0.8, 0.4, 1.7], 3.0),
        ([-2.0, 0.1, -2.9, -0.3], -7.5),
        ([0.0, 1.0, 1.0, 0.0], 0.0),
    ] {
        let d = derivatives(&p, &s, f);
        let m = derivatives(&p, &s.map(|v| -v), -f);
        assert_eq!(m, d.map(|v| -v), "{s:?}, f = {f}");
    }
}

/// Power balance, the check that the equations come from the cart-pole's
/// Lagrangian: along the motion, dE/dt = F ṗ − b_c ṗ² − b_h φ̇² (the applied
/// force's work less both dampers'), with E the mechanical energy of
/// `CartPoleParams::energy`, computed independently of eqs (3)-(4). dE/dt is
/// taken by a central difference of E along the derivative, step h = 1e-5:
/// truncation h²/6 times the third derivative, about 1e-9 for states of order
/// 1, and rounding eps·|E|/h, about 1e-10, so 1e-7 is the tolerance; a wrong
/// coefficient (4/3, the centripetal term, a damping sign) is off by 0.01 to 10.
#[test]
fn derivatives_balance_power() {
    let p = CartPoleParams {
        hinge_damping: 0.05,
        cart_damping: 0.4,
        ..CartPoleParams::default()
    };
    let h = 1e-5;
    for (s, f) in [
        ([0.0, 0.5, 0.3, -0.7], 4.0),
        ([1.0, 0.0, -1.2, 2.0], -10.0),
        ([0.2, -1.5, 2.8, 0.9], 1.5),
        ([0.0, 0.0, 0.0, 0.0], 2.0),
    ] {
        let d = derivatives(&p, &s, f);
        let along = |a: f64| -> [f64; 4] { std::array::from_fn(|i| s[i] + a * d[i]) };
        let de_dt = (p.energy(&along(h)) - p.energy(&along(-h))) / (2.0 * h);
        let power = f * s[1] - p.cart_damping * s[1] * s[1] - p.hinge_damping * s[3] * s[3];
        assert!(
            (de_dt - power).abs() < 1e-7,
            "{s:?}: dE/dt {de_dt} vs {power}"
        );
    }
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
