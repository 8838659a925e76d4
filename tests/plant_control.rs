//! The controllers against their equations, on hand-picked inputs.

use pfpendulum::control::eom::{eq6, f1};
use pfpendulum::control::lqr::{discretise, linearise, LqrConfig};
use pfpendulum::control::pf::{eq9, PfConfig};
use pfpendulum::control::*;
use pfpendulum::plant::analytic::derivatives;
use pfpendulum::plant::CartPoleParams;

#[test]
fn f1_is_eq_5() {
    assert_eq!(f1(0.0), 0.0);
    // −0.806314 · 0.01 + 5.06622 · 0.1
    assert!((f1(0.1) - 0.49855886).abs() < 1e-12);
    assert!((f1(-0.2) - (-0.806314 * 0.04 - 1.013244)).abs() < 1e-12);
    // Zero again at 2π to six digits: 0.806314 · 2π = 5.06622.
    assert!(f1(2.0 * std::f64::consts::PI).abs() < 1e-4);
}

#[test]
fn eq6_takes_its_four_cases() {
    let phi = 0.1;
    assert_eq!(eq6(phi, 1.0, 1.0), -f1(phi));
    assert_eq!(eq6(phi, 1.0, -1.0), f1(-phi));
    assert_eq!(eq6(phi, 0.0, 1.0), f1(phi));
    assert_eq!(eq6(phi, -1.0, -1.0), -f1(-phi));
    assert_eq!(eq6(phi, -1.0, 0.0), 0.0);
}

fn obs(angle: f64, state: [f64; 4]) -> Observation {
    Observation { angle, state }
}

#[test]
fn eom_controller_applies_its_options() {
    let params = CartPoleParams::default();
    let literal = LawOptions {
        position: PositionSignal::Cart,
        angle_input: AngleInput::Signed,
        ..LawOptions::default()
    };
    let mut c = EomController::new(params, literal).unwrap();
    // p = 0.3 > 0, φ̇ > 0: −f1(φ) with the signed sensed angle −0.1.
    let f = c.force(&obs(-0.1, [0.3, 0.0, -0.12, 0.4]));
    assert_eq!(f, -f1(-0.1));
    // Default reading: |φ|, p = l sin φ (< 0 here), as written.
    let mut c = EomController::new(params, LawOptions::default()).unwrap();
    assert_eq!(c.force(&obs(-0.1, [0.3, 0.0, -0.12, 0.4])), f1(0.1));
    // Flipped, scaled by 10 and clipped at 3 N.
    let opts = LawOptions {
        force_sign: ForceSign::Flipped,
        force_scale: 10.0,
        force_limit: 3.0,
        ..LawOptions::default()
    };
    let mut c = EomController::new(params, opts).unwrap();
    assert_eq!(c.force(&obs(-0.1, [0.3, 0.0, -0.12, 0.4])), -3.0);
    assert!(c.angle_estimate().is_nan() && c.force_estimate().is_nan());
}

#[test]
fn eq9_switches_on_the_sign_of_p() {
    assert_eq!(eq9(2.0, -0.1, 5.0), 10.0);
    assert_eq!(eq9(2.0, 0.0, 5.0), -10.0);
    assert_eq!(eq9(2.0, 0.1, 5.0), -10.0);
}

/// The pf law: force = ±r f̂ with f̂ the filter's estimate of the hidden set.
/// Its first step starts from the uniform ranges of eqs (7)-(8), so with an
/// observation in mid-range (0.25 rad) f̂ lies near the middle of [0, 10]: with
/// K = 500 the rank-matched quantile has a standard error of about
/// 10·sqrt(0.25/500) ≈ 0.22 plus the weighting spread; we allow ±1.5.
#[test]
fn pf_controller_outputs_r_times_its_force_estimate() {
    let params = CartPoleParams::default();
    let mut c = PfController::new(params, LawOptions::default(), PfConfig::default(), 11).unwrap();
    // p = l sin(0.25) > 0, so f = −r f̂.
    let f = c.force(&obs(0.25, [0.0, 0.0, 0.25, 0.0]));
    let f_hat = c.force_estimate();
    assert_eq!(f, -5.0 * f_hat);
    assert!((f_hat - 5.0).abs() < 1.5, "{f_hat}");
    assert!((c.angle_estimate() - 0.25).abs() < 0.05);
    // The same seed gives the same estimate.
    let mut d = PfController::new(params, LawOptions::default(), PfConfig::default(), 11).unwrap();
    assert_eq!(d.force(&obs(0.25, [0.0, 0.0, 0.25, 0.0])), f);
}

/// The linearisation is the Jacobian of eqs (3)-(4) at upright (central
/// differences, step 1e-6: error O(1e-12)), damping included.
#[test]
fn lqr_linearisation_is_the_jacobian_of_the_model() {
    let params = CartPoleParams {
        hinge_damping: 0.02,
        cart_damping: 0.3,
        ..CartPoleParams::default()
    };
    let (a, b) = linearise(&params);
    let h = 1e-6;
    for j in 0..4 {
        let mut up = [0.0; 4];
        let mut down = [0.0; 4];
        up[j] = h;
        down[j] = -h;
        let (du, dd) = (
            derivatives(&params, &up, 0.0),
            derivatives(&params, &down, 0.0),
        );
        for i in 0..4 {
            assert!(
                (a[(i, j)] - (du[i] - dd[i]) / (2.0 * h)).abs() < 1e-6,
                "A[{i},{j}]"
            );
        }
    }
    let (du, dd) = (
        derivatives(&params, &[0.0; 4], h),
        derivatives(&params, &[0.0; 4], -h),
    );
    for i in 0..4 {
        assert!((b[i] - (du[i] - dd[i]) / (2.0 * h)).abs() < 1e-6, "B[{i}]");
    }
}

/// The closed loop `A_d − B_d K` of the LQR is stable (spectral radius < 1), and
/// the gain has the signs that push the cart under a lean.
#[test]
fn lqr_gain_stabilises_the_discretised_plant() {
    let params = CartPoleParams::default();
    let c = LqrController::new(&params, 0.02, &LqrConfig::default(), f64::INFINITY).unwrap();
    let k = c.gain();
    assert!(k[2] < -32.3, "{k:?}");
    let (a, b) = linearise(&params);
    let (ad, bd) = discretise(&a, &b, 0.02);
    let closed = ad - bd * nalgebra::RowVector4::from(k);
    let radius = closed
        .complex_eigenvalues()
        .iter()
        .fold(0.0f64, |r, e| r.max(e.norm()));
    assert!(radius < 1.0, "{radius}");
    let mut c = c;
    // f = −K x: a +x lean asks for a push to +x.
    assert!(c.force(&obs(0.1, [0.0, 0.0, 0.1, 0.0])) > 0.0);
}
