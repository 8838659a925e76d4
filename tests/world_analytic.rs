//! Without debris, friction or damping, the rapier world must follow eqs (3)-(4).
//!
//! The reference is the analytic model under RK4 at 1 ms (its own error is below
//! 1e-9 rad here). The world integrates with rapier's symplectic Euler at
//! h = dt / substeps, a first-order method: its error over 1 s is about
//! C·h. Measured at the default h = 5 ms, max |Δφ| is 1.1e-3 rad (free fall
//! from 0.05 rad to 1.25 rad) and 1.2e-3 rad (a 5 N, 1 Hz sine from 0.02 rad).
//! The tolerance, 3e-3 rad on φ and 1e-3 m on p, is 2.5 times that. A modelling
//! error (a wrong inertia, pivot or sign) would not shrink with h: the second
//! test checks that the error falls at least 2× when h falls 2.5× (first order
//! predicts 2.5×).

use pfpendulum::plant::{CartPole, CartPoleParams, Integrator, Plant, WorldBuilder};

const DT: f64 = 0.02;

fn max_errors(phi0: f64, amplitude: f64, substeps: usize) -> [f64; 4] {
    max_errors_with(CartPoleParams::default(), phi0, amplitude, substeps)
}

fn max_errors_with(params: CartPoleParams, phi0: f64, amplitude: f64, substeps: usize) -> [f64; 4] {
    let s0 = [0.0, 0.0, phi0, 0.0];
    let mut world = WorldBuilder::new()
        .params(params)
        .initial_state(s0)
        .substeps(substeps)
        .build()
        .unwrap();
    let mut analytic = CartPole::new(params, Integrator::Rk4, 20, s0).unwrap();
    let mut worst = [0.0f64; 4];
    for k in 0..50 {
        let f = amplitude * (2.0 * std::f64::consts::PI * k as f64 * DT).sin();
        world.step(f, DT);
        analytic.step(f, DT);
        let (w, a) = (world.state(), analytic.state());
        for i in 0..4 {
            worst[i] = worst[i].max((w[i] - a[i]).abs());
        }
    }
    worst
}

#[test]
fn world_follows_the_analytic_model_for_one_second() {
    for (phi0, amplitude) in [(0.05, 0.0), (0.02, 5.0)] {
        let e = max_errors(phi0, amplitude, 4);
        println!("phi0 {phi0}, {amplitude} N sine: max |error| [p, ṗ, φ, φ̇] = {e:?}");
        assert!(e[0] < 1e-3, "p error {e:?}");
        assert!(e[2] < 3e-3, "φ error {e:?}");
        assert!(e[3] < 1e-2, "φ̇ error {e:?}");
    }
}

#[test]
fn world_error_is_discretisation_error() {
    let coarse = max_errors(0.05, 0.0, 4)[2];
    let fine = max_errors(0.05, 0.0, 10)[2];
    println!("φ error: {coarse:e} at h = 5 ms, {fine:e} at h = 2 ms");
    assert!(fine * 2.0 < coarse, "{fine} vs {coarse}");
}

/// Sign convention in the world: a push toward +x moves the cart to +x and
/// tips the upright pole toward −x (φ < 0).
#[test]
fn world_sign_convention() {
    let mut world = WorldBuilder::new().build().unwrap();
    for _ in 0..10 {
        world.step(5.0, DT);
    }
    let s = world.state();
    assert!(
        s[0] > 0.0 && s[1] > 0.0 && s[2] < 0.0 && s[3] < 0.0,
        "{s:?}"
    );
}

/// The world's damping (a force-based joint motor at the hinge, a force on the
/// cart) is the analytic model's viscous damping: with b_h = 0.05 N·m·s/rad and
/// b_c = 0.5 N·s/m the world follows the damped eqs (3)-(4) as closely as the
/// undamped ones (same tolerance), and measurably leaves the undamped model.
#[test]
fn world_damping_matches_the_analytic_damping() {
    let damped = CartPoleParams {
        hinge_damping: 0.05,
        cart_damping: 0.5,
        ..CartPoleParams::default()
    };
    let e = max_errors_with(damped, 0.05, 0.0, 4);
    println!("damped: max |error| [p, ṗ, φ, φ̇] = {e:?}");
    assert!(e[0] < 1e-3 && e[2] < 3e-3, "{e:?}");
    let mut world = WorldBuilder::new()
        .params(damped)
        .initial_state([0.0, 0.0, 0.05, 0.0])
        .build()
        .unwrap();
    let mut undamped = CartPole::new(
        CartPoleParams::default(),
        Integrator::Rk4,
        20,
        [0.0, 0.0, 0.05, 0.0],
    )
    .unwrap();
    for _ in 0..50 {
        world.step(0.0, DT);
        undamped.step(0.0, DT);
    }
    let gap = (world.state()[2] - undamped.state()[2]).abs();
    assert!(gap > 10.0 * 3e-3, "damping changed φ by only {gap}");
}
