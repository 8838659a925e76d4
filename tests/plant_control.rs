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
    Observation {
        angle,
        position: state[0],
        state,
    }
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
/// Its first step starts from the uniform ranges of eqs (7)-(8). An angle of
/// 0.45 rad sits at rank r = 0.9 of φ̂ ~ U[0, 0.5], so the shared weights give
/// f̂ the 0.9 quantile of U[0, 10]: 9 (without the sharing, f̂ would be the
/// plain mean, 5; in mid-range, 0.25 rad, the two coincide and cannot be told
/// apart). The error: the rank where φ̂ meets y and f̂'s value at a rank each
/// fluctuate by the order statistics' sd sqrt(r (1 - r) / K), independently,
/// so f̂'s sd is at most 10 sqrt(2 · 0.9 · 0.1 / 500) = 0.19 at K = 500
/// (measured over 2000 seeds: 0.155). Each of 20 seeds must lie within 5 of
/// those of 9, and their mean within 5 / sqrt(20). The weights' window (σ_y =
/// 0.02, 2.5 σ_y from the end of φ̂'s range) is cut by that end, which moves
/// f̂ by -0.02 (measured), well inside.
///
/// The angle estimate, the weighted mean of the φ̂ set, is the posterior mean
/// of the angle: y, less σ_y φ(2.5)/Φ(2.5) = 0.0004 for the cut window, with
/// Monte Carlo sd σ_y / sqrt(ESS) (0.0024 at the ESS of about 70); within 5
/// of those.
#[test]
fn pf_controller_outputs_r_times_its_force_estimate() {
    let params = CartPoleParams::default();
    let k = PfConfig::default().filter.n_particles as f64;
    let (r, y) = (0.9, 0.45);
    let sd = 10.0 * (2.0 * r * (1.0 - r) / k).sqrt();
    let seeds = 20;
    let mut sum = 0.0;
    for seed in 0..seeds {
        let mut c =
            PfController::new(params, LawOptions::default(), PfConfig::default(), seed).unwrap();
        // p = l sin(0.45) > 0, so f = −r f̂.
        let f = c.force(&obs(y, [0.0, 0.0, y, 0.0]));
        let f_hat = c.force_estimate();
        assert_eq!(f, -5.0 * f_hat);
        assert!((f_hat - 9.0).abs() < 5.0 * sd, "seed {seed}: f̂ = {f_hat}");
        sum += f_hat;
        let w = c.filter().weights();
        let ess = 1.0 / w.iter().map(|v| v * v).sum::<f64>();
        let angle_sd = PfConfig::default().filter.observation_std / ess.sqrt();
        assert!(
            (c.angle_estimate() - y).abs() < 5.0 * angle_sd,
            "seed {seed}: φ̂ = {} (ESS {ess})",
            c.angle_estimate()
        );
        // The same seed gives the same estimate.
        let mut d =
            PfController::new(params, LawOptions::default(), PfConfig::default(), seed).unwrap();
        assert_eq!(d.force(&obs(y, [0.0, 0.0, y, 0.0])), f);
    }
    let mean = sum / seeds as f64;
    assert!(
        (mean - 9.0).abs() < 5.0 * sd / (seeds as f64).sqrt(),
        "mean f̂ {mean}"
    );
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
/// its residual, symmetry and positive definiteness, over plants, periods from
/// 1e-5 s to 1 s and weights. The doubling stops when a step changes P by at
/// most 1e-12 of its size, and its convergence is quadratic, so what is left is
/// rounding: of order 1e-16 times `‖A_d‖²` and the condition of the sums (below
/// 1e-11 up to dt = 1 here), so 1e-9 leaves a hundredfold margin. A wrong term
/// gives at least `‖Q‖/‖P‖`, which is smallest at dt = 1e-5 (P grows like
/// 1/dt) and still about 1e-6 there.
#[test]
fn dare_solution_satisfies_the_riccati_equation() {
    let damped = CartPoleParams {
        hinge_damping: 0.02,
        cart_damping: 0.3,
        ..CartPoleParams::default()
    };
    for params in [CartPoleParams::default(), damped] {
        for dt in [1e-5, 1e-4, 1e-3, 0.01, 0.02, 0.05, 0.3, 1.0] {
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
                let q_share = config.q.iter().fold(0.0f64, |m, &q| m.max(q)) / p.abs().max();
                assert!(
                    rel < 1e-3 * q_share,
                    "dt {dt}: {rel:e} vs ‖Q‖/‖P‖ {q_share:e}"
                );
                assert!((p - p.transpose()).abs().max() <= 1e-12 * p.abs().max());
                let eig = p.symmetric_eigen().eigenvalues;
                assert!(eig.min() > 0.0, "P not positive definite: {eig:?}");
            }
        }
    }
}

/// The gain is that of the textbook fixed-point iteration `P ← Ricc(P)` from
/// `P = Q` (the solver this module used before the doubling algorithm, kept
/// here as an independent reference), at dt = 0.02 where that iteration
/// converges. It stops at a relative change of 1e-14; its error is then that
/// change over `1 − ρ²` with ρ ≈ 0.984 the closed loop's spectral radius,
/// about 5e-13, and the doubling's is rounding, so 1e-9 relative is a wide
/// margin that a wrong solution (a different P, off by orders more) cannot meet.
#[test]
fn dare_gain_matches_the_fixed_point_iteration() {
    let params = CartPoleParams::default();
    let (a, b) = linearise(&params);
    let (ad, bd) = discretise(&a, &b, 0.02).unwrap();
    for config in [
        LqrConfig::default(),
        LqrConfig {
            q: [10.0, 0.0, 100.0, 0.0],
            r: 1.0,
        },
    ] {
        let gain = |p: &nalgebra::Matrix4<f64>| {
            let pb = p * bd;
            (pb.transpose() * ad) / (config.r + (bd.transpose() * pb)[0])
        };
        let q = nalgebra::Matrix4::from_diagonal(&nalgebra::Vector4::from(config.q));
        let mut p = q;
        let mut converged = false;
        for _ in 0..100_000 {
            let k = gain(&p);
            // Joseph form: a sum of positive semi-definite terms.
            let closed = ad - bd * k;
            let next = q + k.transpose() * k * config.r + closed.transpose() * p * closed;
            let next = (next + next.transpose()) * 0.5;
            let change = (next - p).abs().max();
            p = next;
            if change <= 1e-14 * p.abs().max() {
                converged = true;
                break;
            }
        }
        assert!(converged);
        let reference = gain(&p);
        let k = gain(&dare(&ad, &bd, &config).unwrap());
        let rel = (k - reference).abs().max() / reference.abs().max();
        assert!(rel < 1e-9, "{config:?}: {k} vs {reference}: {rel:e}");
    }
}

/// Regression (issue 9): at dt = 1e-4 the default weights were refused. The
/// fixed-point Riccati iteration's error falls like ρ^(2k), with ρ ≈ 1 − 8e-5
/// there, so it needs millions of steps and hit its cap of 100 000 (after about
/// 40 ms) and `new` returned "did not converge" for a valid input. The doubling
/// algorithm's cost does not grow as dt shrinks.
///
/// The gain is checked against two independent facts. The cart's position does
/// not enter the dynamics (the first column of A_d is e₁), so the DARE's (0, 0)
/// entry reduces to `K₀² = q₀ / (R + B_dᵀ P B_d)`: exact at every dt, checked
/// to rounding (1e-9). And as dt → 0 the discrete LQR tends to the continuous
/// one, whose K₀ is `−√(q₀/R)` by the same argument, with an error of first
/// order in dt: `(√(q₀/R) − |K₀|)/dt` must settle to a constant (within 5 %
/// from dt = 1e-3 to 1e-5, where the second-order term is about 0.1 %).
#[test]
fn lqr_accepts_small_periods() {
    let params = CartPoleParams::default();
    let config = LqrConfig::default();
    let (a, b) = linearise(&params);
    let limit = (config.q[0] / config.r).sqrt();
    let mut slopes = Vec::new();
    for dt in [1e-3, 1e-4, 1e-5] {
        let c = LqrController::new(&params, dt, &config, f64::INFINITY)
            .unwrap_or_else(|e| panic!("dt = {dt}: {e}"));
        let k = c.gain();
        let (ad, bd) = discretise(&a, &b, dt).unwrap();
        let p = dare(&ad, &bd, &config).unwrap();
        let s = config.r + (bd.transpose() * p * bd)[0];
        let k0 = -(config.q[0] / s).sqrt();
        assert!(
            (k[0] - k0).abs() < 1e-9 * k0.abs(),
            "dt {dt}: {k:?} vs {k0}"
        );
        let closed = ad - bd * nalgebra::RowVector4::from(k);
        let radius = closed
            .complex_eigenvalues()
            .iter()
            .fold(0.0f64, |r, e| r.max(e.norm()));
        assert!(radius < 1.0, "dt {dt}: {radius}");
        slopes.push((limit - k[0].abs()) / dt);
    }
    for w in slopes.windows(2) {
        assert!(
            w[0] > 0.0 && (w[1] / w[0] - 1.0).abs() < 0.05,
            "K₀ does not approach −√(q₀/R) at first order in dt: {slopes:?}"
        );
    }
}

/// Regression (issue 9): lqr_q all zero returned Ok with K = 0, a "regulator"
/// that lets the pole fall. Weights that leave an unstable or marginal mode
/// unpenalised (the fall, or the cart's drift with p and ṗ unweighted) cannot
/// give a stabilising gain, so `new` refuses them, naming lqr_q; weights that
/// do detect every such mode, even with zeros (position only), are accepted.
#[test]
fn lqr_refuses_weights_that_do_not_stabilise() {
    let params = CartPoleParams::default();
    for q in [[0.0; 4], [0.0, 0.0, 10.0, 1.0], [0.0, 1.0, 10.0, 1.0]] {
        for dt in [1e-4, 0.02, 0.5] {
            let config = LqrConfig { q, r: 0.1 };
            let e = LqrController::new(&params, dt, &config, f64::INFINITY)
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("lqr_q:") && e.contains("not detectable"),
                "{q:?} dt {dt}: {e}"
            );
        }
    }
    let position_only = LqrConfig {
        q: [1.0, 0.0, 0.0, 0.0],
        r: 0.1,
    };
    assert!(LqrController::new(&params, 0.02, &position_only, f64::INFINITY).is_ok());
}

/// A design that fails is reported against the input whose default value
/// would make it succeed: an `lqr_r` so small that `B_d R⁻¹ B_dᵀ` overflows,
/// and a period (10 s) over which the fall grows by e^50, too much for the
/// Riccati solution to be computed.
#[test]
fn lqr_design_failures_name_their_cause() {
    let params = CartPoleParams::default();
    let tiny_r = LqrConfig {
        r: 1e-310,
        ..LqrConfig::default()
    };
    let e = LqrController::new(&params, 0.02, &tiny_r, f64::INFINITY)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("lqr_r:"), "{e}");
    let e = LqrController::new(&params, 10.0, &LqrConfig::default(), f64::INFINITY)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("dt:"), "{e}");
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
    // equation can then be solved is a separate, named error (see
    // lqr_design_failures_name_their_cause).
    let (a, b) = linearise(&ok);
    assert!(discretise(&a, &b, 10.0).is_ok());
}
