//! The controllers against their equations, on hand-picked inputs.

use pfpendulum::control::eom::{eq6, f1};
use pfpendulum::control::lqr::{dare, discretise, linearise, LqrConfig};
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
    let (ad, bd) = discretise(&a, &b, 0.02).unwrap();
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

/// The Riccati residual `‖AᵀPA − P − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q‖` relative to
/// `‖P‖` (max norms).
fn riccati_residual(
    ad: &nalgebra::Matrix4<f64>,
    bd: &nalgebra::Vector4<f64>,
    config: &LqrConfig,
    p: &nalgebra::Matrix4<f64>,
) -> f64 {
    let q = nalgebra::Matrix4::from_diagonal(&nalgebra::Vector4::from(config.q));
    let pb = p * bd;
    let s = config.r + (bd.transpose() * pb)[0];
    let apb = ad.transpose() * pb;
    let residual = ad.transpose() * p * ad - p - apb * apb.transpose() / s + q;
    residual.abs().max() / p.abs().max()
}

/// The DARE solution is checked by what it must satisfy, not by pinned digits:
/// its residual, symmetry and positive definiteness, over plants, periods and
/// weights. The iteration stops when a step changes P by at most 1e-12 of
/// its size; the residual is that step (the Joseph form equals the Riccati map
/// at the optimal gain), plus rounding of order 1e-16 times the condition of
/// the sums (about 1e3 here), so 1e-9 leaves a thousandfold margin while a
/// wrong term (a missing Q, a transposed A) gives a residual of order 1.
#[test]
fn dare_solution_satisfies_the_riccati_equation() {
    let damped = CartPoleParams {
        hinge_damping: 0.02,
        cart_damping: 0.3,
        ..CartPoleParams::default()
    };
    for params in [CartPoleParams::default(), damped] {
        for dt in [0.01, 0.02, 0.05] {
            for config in [
                LqrConfig::default(),
                LqrConfig {
                    q: [10.0, 0.0, 100.0, 0.0],
                    r: 1.0,
                },
            ] {
                let (a, b) = linearise(&params);
                let (ad, bd) = discretise(&a, &b, dt).unwrap();
                let p = dare(&ad, &bd, &config).unwrap();
                let rel = riccati_residual(&ad, &bd, &config, &p);
                assert!(rel < 1e-9, "dt {dt} {config:?}: residual {rel:e}");
                assert!((p - p.transpose()).abs().max() <= 1e-12 * p.abs().max());
                let eig = p.symmetric_eigen().eigenvalues;
                assert!(eig.min() > 0.0, "P not positive definite: {eig:?}");
            }
        }
    }
}

/// An independent value: for `A_d = diag(a, ½, ½, ½)`, `B_d = e₁` and
/// `Q = diag(q, 1, 1, 1)` the DARE decouples. The first state's scalar
/// equation `p = q + a² p − a² p² / (r + p)` is the quadratic
/// `p² + (r − a² r − q) p − q r = 0`, whose positive root is P₀₀; the other
/// states are uncontrolled and stable, so `p = 1 + p/4`, `p = 4/3`.
#[test]
fn dare_matches_the_scalar_riccati_root_on_a_decoupled_system() {
    let (a, q, r) = (1.2_f64, 2.0, 0.5);
    let ad = nalgebra::Matrix4::from_diagonal(&nalgebra::Vector4::new(a, 0.5, 0.5, 0.5));
    let bd = nalgebra::Vector4::new(1.0, 0.0, 0.0, 0.0);
    let config = LqrConfig {
        q: [q, 1.0, 1.0, 1.0],
        r,
    };
    let p = dare(&ad, &bd, &config).unwrap();
    let c = r - a * a * r - q;
    let root = (-c + (c * c + 4.0 * q * r).sqrt()) / 2.0;
    let expected = nalgebra::Matrix4::from_diagonal(&nalgebra::Vector4::new(
        root,
        4.0 / 3.0,
        4.0 / 3.0,
        4.0 / 3.0,
    ));
    assert!((p - expected).abs().max() < 1e-10, "{p} vs {expected}");
}

/// nalgebra's `exp` in `discretise`, against closed forms: a diagonal `A`
/// gives `A_d = diag(e^{λ dt})` and `B_d = (e^{λ dt} − 1)/λ · b`, and `A = 0`
/// gives `A_d = I`, `B_d = b dt`. Rounding only: 1e-14 relative.
#[test]
fn discretise_matches_the_closed_form_exponential() {
    let lambdas = [-3.0, 0.5, 2.0, -0.1];
    let a = nalgebra::Matrix4::from_diagonal(&nalgebra::Vector4::from(lambdas));
    let b = nalgebra::Vector4::new(1.0, -2.0, 0.5, 3.0);
    let dt = 0.3;
    let (ad, bd) = discretise(&a, &b, dt).unwrap();
    for i in 0..4 {
        let e = (lambdas[i] * dt).exp();
        assert!((ad[(i, i)] - e).abs() < 1e-14 * e, "A_d[{i},{i}]");
        let expected = (e - 1.0) / lambdas[i] * b[i];
        assert!(
            (bd[i] - expected).abs() < 1e-14 * expected.abs(),
            "B_d[{i}]"
        );
    }
    assert!(
        (ad - nalgebra::Matrix4::from_diagonal(&ad.diagonal()))
            .abs()
            .max()
            < 1e-15
    );
    let (ad, bd) = discretise(&nalgebra::Matrix4::zeros(), &b, dt).unwrap();
    assert_eq!(ad, nalgebra::Matrix4::identity());
    assert!((bd - b * dt).abs().max() < 1e-15);
}

/// Regression (found by fuzzing): LQR with dt = 1e308 spent about 96 s in the
/// hand-written matrix exponential, uninterruptibly: the exponent's norm was
/// infinite, so the number of squarings went to i32::MAX. So did
/// hinge_damping = 1e308, and cart_damping = 1e308 with cart_mass = 1e-300.
/// nalgebra's `exp` has the same flaw (its squarings go to u64::MAX once the
/// norms of the exponent's powers overflow), so `new` refuses these inputs
/// before `exp` runs, naming the argument. The test returns at once; before
/// the fix it took minutes.
#[test]
fn lqr_refuses_inputs_whose_discretisation_cannot_be_computed() {
    let ok = CartPoleParams::default();
    let config = LqrConfig::default();
    let message = |params: &CartPoleParams, dt: f64| {
        LqrController::new(params, dt, &config, f64::INFINITY)
            .unwrap_err()
            .to_string()
    };
    for dt in [1e308, 1e31, 1e20] {
        let e = message(&ok, dt);
        assert!(e.starts_with("dt:"), "dt = {dt}: {e}");
    }
    let e = message(
        &CartPoleParams {
            hinge_damping: 1e308,
            ..ok
        },
        0.02,
    );
    assert!(e.starts_with("hinge_damping:"), "{e}");
    let e = message(
        &CartPoleParams {
            cart_damping: 1e308,
            cart_mass: 1e-300,
            ..ok
        },
        0.02,
    );
    assert!(e.starts_with("cart_damping:"), "{e}");
    // A long but computable period is fine for exp; whether the Riccati
    // iteration then converges is a separate, named error.
    let (a, b) = linearise(&ok);
    assert!(discretise(&a, &b, 10.0).is_ok());
}
