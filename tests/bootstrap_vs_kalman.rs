//! The bootstrap filter against the exact Kalman filter on a 2-D
//! linear-Gaussian model (eqs 1-2).

use nalgebra::{DMatrix, DVector};
use pfpendulum::filter::{BootstrapConfig, BootstrapFilter, Scheme};
use pfpendulum::model::{kalman_filter, LinearGaussianModel};
use pfpendulum::rng;

/// A constant-velocity model observed in position only: the velocity is hidden.
fn model() -> LinearGaussianModel {
    LinearGaussianModel::new(
        DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
        DMatrix::identity(2, 2),
        DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
        DMatrix::from_row_slice(2, 2, &[0.01, 0.0, 0.0, 0.04]),
        DMatrix::from_row_slice(1, 1, &[0.25]),
        DVector::from_vec(vec![0.0, 1.0]),
        DMatrix::identity(2, 2),
    )
    .unwrap()
}

/// The filtered means agree with the exact ones within their Monte Carlo error.
///
/// The Monte Carlo error of a particle mean is measured, not assumed: R = 8
/// runs with different seeds give, at each step t and component i, a mean
/// over runs `m` and a spread `sd`, and the statistic
/// `t = (m - exact) / (sd / sqrt(R))` has a Student-t law with R - 1 = 7
/// degrees of freedom if the filter is unbiased (its O(1/K) bias is 0.06 of a
/// standard error here). A t7 variable has mean square 7/5 = 1.4, so we require
/// the mean square over all 2 x 100 statistics to stay below 2.5, and every
/// |t| below 10. A filter with wrong weights or a broken resampling misses by
/// an order of magnitude. Each run must also stay within 6 sd of the exact
/// mean (a consistency check on the spread itself).
#[test]
fn means_agree_with_kalman_within_monte_carlo_error() {
    let m = model();
    let (_, ys) = m.simulate(100, &mut rng::from_seed(21)).unwrap();
    let exact = kalman_filter(&m, &ys).unwrap();
    let runs = 8;
    for scheme in [Scheme::Systematic, Scheme::Residual] {
        let filter = BootstrapFilter::new(
            m.clone(),
            BootstrapConfig {
                n_particles: 2000,
                scheme,
                ess_threshold: 1.0,
            },
        )
        .unwrap();
        let means: Vec<Vec<f64>> = (0..runs)
            .map(|s| {
                filter
                    .run(&ys, &mut rng::from_seed(40 + s))
                    .unwrap()
                    .moments
                    .mean
            })
            .collect();
        let (mut sum_sq, mut worst) = (0.0, 0.0f64);
        for j in 0..200 {
            let values: Vec<f64> = means.iter().map(|m| m[j]).collect();
            let mean = values.iter().sum::<f64>() / runs as f64;
            let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (runs as f64 - 1.0))
                .sqrt();
            let t = (mean - exact.mean[j]) / (sd / (runs as f64).sqrt());
            sum_sq += t * t;
            worst = worst.max(t.abs());
            for v in &values {
                assert!(
                    (v - exact.mean[j]).abs() < 6.0 * sd,
                    "{scheme}: run off at {j}"
                );
            }
        }
        let mean_sq = sum_sq / 200.0;
        assert!(mean_sq < 2.5, "{scheme}: mean square t {mean_sq}");
        assert!(worst < 10.0, "{scheme}: worst |t| {worst}");
    }
}

/// The filtered covariances track the exact ones (within 25 % on the
/// diagonal, averaged over the last 50 steps).
#[test]
fn covariances_agree_with_kalman() {
    let m = model();
    let (_, ys) = m.simulate(100, &mut rng::from_seed(21)).unwrap();
    let exact = kalman_filter(&m, &ys).unwrap();
    let filter = BootstrapFilter::new(
        m,
        BootstrapConfig {
            n_particles: 5000,
            ..BootstrapConfig::default()
        },
    )
    .unwrap();
    let out = filter.run(&ys, &mut rng::from_seed(4)).unwrap();
    for i in 0..2 {
        let ratio: f64 = (50..100)
            .map(|t| out.moments.cov[t * 4 + i * 3] / exact.cov[t * 4 + i * 3])
            .sum::<f64>()
            / 50.0;
        assert!((ratio - 1.0).abs() < 0.25, "var[{i}] ratio {ratio}");
    }
}

/// The log-likelihood estimate is close to the exact one.
///
/// The particle estimate of the likelihood is unbiased, so its log has a
/// negative bias of about `var/2`. Over R = 12 seeds we check that the mean
/// estimate is within `4 sd / sqrt(R) + sd^2 / 2` of the exact value, with `sd`
/// the spread measured over the same seeds.
#[test]
fn loglik_is_close_to_exact() {
    let m = model();
    let (_, ys) = m.simulate(100, &mut rng::from_seed(22)).unwrap();
    let exact = kalman_filter(&m, &ys).unwrap().loglik;
    let filter = BootstrapFilter::new(
        m,
        BootstrapConfig {
            n_particles: 2000,
            ..BootstrapConfig::default()
        },
    )
    .unwrap();
    let estimates: Vec<f64> = (0..12)
        .map(|s| {
            filter
                .run(&ys, &mut rng::from_seed(100 + s))
                .unwrap()
                .moments
                .loglik
        })
        .collect();
    let r = estimates.len() as f64;
    let mean = estimates.iter().sum::<f64>() / r;
    let sd = (estimates.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (r - 1.0)).sqrt();
    let tol = 4.0 * sd / r.sqrt() + sd * sd / 2.0;
    assert!(sd > 0.0 && sd < 1.0, "sd {sd}");
    assert!(
        (mean - exact).abs() < tol,
        "mean {mean}, exact {exact}, tol {tol}"
    );
}

/// Adaptive resampling (ESS < 0.5 K) resamples on some steps only, and still
/// tracks the exact filter.
#[test]
fn adaptive_resampling_resamples_only_when_needed() {
    let m = model();
    let (_, ys) = m.simulate(60, &mut rng::from_seed(23)).unwrap();
    let exact = kalman_filter(&m, &ys).unwrap();
    let filter = BootstrapFilter::new(
        m,
        BootstrapConfig {
            n_particles: 4000,
            scheme: Scheme::Systematic,
            ess_threshold: 0.5,
        },
    )
    .unwrap();
    let out = filter.run(&ys, &mut rng::from_seed(9)).unwrap();
    let count = out.resampled.iter().filter(|&&r| r).count();
    assert!(count > 0 && count < 59, "resampled {count} times");
    for t in 1..60 {
        if out.resampled[t] {
            assert!(out.ess[t - 1] < 0.5 * 4000.0);
        } else {
            assert!(out.ess[t - 1] >= 0.5 * 4000.0);
        }
    }
    let err = (out.moments.mean[59 * 2] - exact.mean[59 * 2]).abs();
    assert!(
        err < 5.0 * (exact.cov[59 * 4] / out.ess[59]).sqrt() * 2.0,
        "err {err}"
    );
}

/// Missing observations (NaN rows) skip the update in both filters, which
/// then agree; an infinite observation is an error.
#[test]
fn missing_observations_and_bad_input() {
    let m = model();
    let (_, mut ys) = m.simulate(30, &mut rng::from_seed(24)).unwrap();
    ys[10] = f64::NAN;
    ys[11] = f64::NAN;
    let exact = kalman_filter(&m, &ys).unwrap();
    assert!(exact.loglik.is_finite());
    let filter = BootstrapFilter::new(m.clone(), BootstrapConfig::default()).unwrap();
    let out = filter.run(&ys, &mut rng::from_seed(1)).unwrap();
    assert!(out.moments.mean.iter().all(|v| v.is_finite()));
    assert!(out.moments.loglik.is_finite());
    // During the gap the predicted position variance grows in both.
    assert!(exact.cov[11 * 4] > exact.cov[9 * 4]);
    assert!(out.moments.cov[11 * 4] > out.moments.cov[9 * 4]);
    ys[3] = f64::INFINITY;
    assert!(kalman_filter(&m, &ys)
        .unwrap_err()
        .to_string()
        .starts_with("ys"));
    assert!(filter.run(&ys, &mut rng::from_seed(1)).is_err());
}

/// Bad model matrices are errors that name the matrix.
#[test]
fn bad_models_name_the_matrix() {
    let i2 = DMatrix::<f64>::identity(2, 2);
    let h = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    let r = DMatrix::from_row_slice(1, 1, &[1.0]);
    let m0 = DVector::zeros(2);
    let err = |f: DMatrix<f64>,
               g: DMatrix<f64>,
               hh: DMatrix<f64>,
               q: DMatrix<f64>,
               rr: DMatrix<f64>,
               p0: DMatrix<f64>| {
        LinearGaussianModel::new(f, g, hh, q, rr, m0.clone(), p0)
            .unwrap_err()
            .to_string()
    };
    assert!(err(
        DMatrix::identity(2, 3),
        i2.clone(),
        h.clone(),
        i2.clone(),
        r.clone(),
        i2.clone()
    )
    .starts_with("F"));
    assert!(err(
        i2.clone(),
        i2.clone(),
        DMatrix::identity(1, 3),
        i2.clone(),
        r.clone(),
        i2.clone()
    )
    .starts_with("H"));
    assert!(err(
        i2.clone(),
        i2.clone(),
        h.clone(),
        -i2.clone(),
        r.clone(),
        i2.clone()
    )
    .starts_with("Q"));
    assert!(err(
        i2.clone(),
        i2.clone(),
        h.clone(),
        i2.clone(),
        DMatrix::zeros(1, 1),
        i2.clone()
    )
    .starts_with("R"));
    let asym = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]);
    assert!(err(
        i2.clone(),
        i2.clone(),
        h.clone(),
        i2.clone(),
        r.clone(),
        asym
    )
    .starts_with("P0"));
    let mut nan = i2.clone();
    nan[(0, 1)] = f64::NAN;
    assert!(err(nan, i2.clone(), h, i2.clone(), r, i2).starts_with("F"));
}

/// A 1-D model `x_t = f x_{t-1} + v`, `y = x + w`, unit noises.
fn scalar(f: f64, q: f64) -> LinearGaussianModel {
    let m = |v: f64| DMatrix::from_row_slice(1, 1, &[v]);
    LinearGaussianModel::new(
        m(f),
        m(1.0),
        m(1.0),
        m(q),
        m(1.0),
        DVector::zeros(1),
        m(1.0),
    )
    .unwrap()
}

/// Regression (found by fuzzing): overflow gave NaN or inf outputs instead of
/// an error. The Kalman filter returned a NaN mean and log-likelihood for
/// observations of ±1.8e308, the largest floats (the innovation overflows), and for F = [[1e154]]
/// with observations of ±1e300 (the gain times the innovation does); with
/// F = [[1e200]] the Kalman filter, the bootstrap filter's covariance and
/// `simulate` returned inf. Each is now an error naming `ys` or `model`.
#[test]
fn overflow_is_an_error_never_nan_or_inf() {
    let alternating = |v: f64, n: usize| -> Vec<f64> {
        (0..n).map(|t| if t % 2 == 0 { v } else { -v }).collect()
    };
    let unit = scalar(1.0, 1.0);
    let err = kalman_filter(&unit, &alternating(f64::MAX, 4)).unwrap_err();
    assert!(err.to_string().starts_with("ys"), "{err}");
    let err = kalman_filter(&scalar(1e154, 1.0), &alternating(1e300, 4)).unwrap_err();
    assert!(
        err.to_string().starts_with("ys") || err.to_string().starts_with("model"),
        "{err}"
    );
    let explosive = scalar(1e200, 1.0);
    let err = kalman_filter(&explosive, &[0.0; 4]).unwrap_err();
    assert!(err.to_string().starts_with("model"), "{err}");
    let err = explosive.simulate(4, &mut rng::from_seed(1)).unwrap_err();
    assert!(err.to_string().starts_with("model"), "{err}");
    let filter = BootstrapFilter::new(
        explosive,
        BootstrapConfig {
            n_particles: 100,
            ..BootstrapConfig::default()
        },
    )
    .unwrap();
    let err = filter.run(&[0.0; 4], &mut rng::from_seed(1)).unwrap_err();
    assert!(err.to_string().starts_with("model"), "{err}");
    // An observation beyond every particle: every likelihood underflows.
    let filter = BootstrapFilter::new(
        unit.clone(),
        BootstrapConfig {
            n_particles: 100,
            ..BootstrapConfig::default()
        },
    )
    .unwrap();
    let err = filter
        .run(&alternating(f64::MAX, 4), &mut rng::from_seed(1))
        .unwrap_err();
    assert!(err.to_string().starts_with("ys"), "{err}");
    // Large but representable inputs still give finite answers.
    let out = kalman_filter(&unit, &alternating(1e100, 4)).unwrap();
    assert!(out.mean.iter().chain(&out.cov).all(|v| v.is_finite()) && out.loglik.is_finite());
}

/// Regression: the constructor accepted a Q whose square root overflows (all
/// entries 1e308: its eigenvalue 2e308 is inf), and `simulate` then returned
/// NaN. The factor is now checked at construction.
#[test]
fn a_noise_factor_that_overflows_is_refused_at_construction() {
    let big = DMatrix::from_element(2, 2, 1e308);
    let i2 = DMatrix::<f64>::identity(2, 2);
    let h = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    let r = DMatrix::from_row_slice(1, 1, &[1.0]);
    let build = |g: &DMatrix<f64>, q: &DMatrix<f64>, p0: &DMatrix<f64>| {
        LinearGaussianModel::new(
            i2.clone(),
            g.clone(),
            h.clone(),
            q.clone(),
            r.clone(),
            DVector::zeros(2),
            p0.clone(),
        )
    };
    let err = build(&i2, &big, &i2).unwrap_err();
    assert!(err.to_string().starts_with("Q"), "{err}");
    let err = build(&i2, &i2, &big).unwrap_err();
    assert!(err.to_string().starts_with("P0"), "{err}");
    // A finite root that G scales past the largest float.
    let g = DMatrix::from_element(2, 2, 1e300);
    let q = DMatrix::from_element(2, 2, 0.0) + DMatrix::identity(2, 2) * 1e100;
    let err = build(&g, &q, &i2).unwrap_err();
    assert!(err.to_string().starts_with("G"), "{err}");
}
