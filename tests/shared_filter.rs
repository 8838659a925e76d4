//! The likelihood-sharing filter of section IV.

use nalgebra::{DMatrix, DVector};
use pfpendulum::filter::{Scheme, SharedConfig, SharedLikelihoodFilter, SharedOptions};
use pfpendulum::model::{kalman_filter, LinearGaussianModel};

fn filter(k: usize, seed: u64) -> SharedLikelihoodFilter {
    SharedLikelihoodFilter::new(
        SharedConfig {
            n_particles: k,
            ..SharedConfig::default()
        },
        seed,
    )
    .unwrap()
}

fn sorted(v: &[f64]) -> bool {
    v.windows(2).all(|p| p[0] <= p[1])
}

/// Steps 3, 5 and 6: after every step each set is sorted ascending (so the sets
/// are rank-aligned: particle k of each set is its k-th smallest value), the
/// weights are the Gaussian likelihood of y under the observed set, and each
/// estimate is the weighted mean of its set under those same weights.
#[test]
fn every_step_leaves_sorted_rank_aligned_sets_sharing_one_likelihood() {
    for scheme in [
        Scheme::Systematic,
        Scheme::Stratified,
        Scheme::Multinomial,
        Scheme::Residual,
    ] {
        for &k in &[1usize, 2, 47, 500, 20_000] {
            let mut f = SharedLikelihoodFilter::new(
                SharedConfig {
                    n_particles: k,
                    scheme,
                    ..SharedConfig::default()
                },
                3,
            )
            .unwrap();
            for t in 0..30 {
                let y = 0.25 + 0.1 * (t as f64 * 0.3).sin();
                let est = f.step(y).unwrap().to_vec();
                let sets = f.particles();
                assert!(sets.iter().all(|s| sorted(s)), "{scheme} K={k} t={t}");
                let w = f.weights();
                let sigma = f.config().observation_std;
                let lik: Vec<f64> = sets[0]
                    .iter()
                    .map(|x| (-0.5 * ((y - x) / sigma).powi(2)).exp())
                    .collect();
                let lik_total: f64 = lik.iter().sum();
                for (wk, lk) in w.iter().zip(&lik) {
                    assert!(
                        (wk - lk / lik_total).abs() <= 1e-12 + 1e-9 * wk,
                        "{scheme} K={k}"
                    );
                }
                for (s, set) in sets.iter().enumerate() {
                    let mean: f64 = w.iter().zip(set).map(|(a, b)| a * b).sum();
                    let tol = 1e-12 * (1.0 + mean.abs());
                    assert!((mean - est[s]).abs() <= tol, "{scheme} K={k} set {s}");
                }
            }
        }
    }
}

/// The observed set alone is a bootstrap filter for the random walk
/// `x_t = x_{t-1} + N(0, σ_p²)`, `y_t = x_t + N(0, σ_y²)`: sorting and sharing do
/// not touch its marginal. So after a burn-in that forgets the uniform prior,
/// its estimate must match the Kalman filter of that model, within the Monte
/// Carlo error measured over R = 8 seeds (the Student-t argument of
/// `tests/bootstrap_vs_kalman.rs`: mean square of t7 statistics is 1.4; we
/// allow 2.5).
#[test]
fn observed_estimate_matches_kalman_for_the_random_walk() {
    let config = SharedConfig::default();
    let (sp, sy) = (config.process_std[0], config.observation_std);
    let steps = 200;
    let ys: Vec<f64> = (0..steps)
        .map(|t| 0.25 + 0.1 * (t as f64 * 0.05).sin() + sy * ((t * 7919 % 13) as f64 / 6.0 - 1.0))
        .collect();
    // The filter's first prediction adds σ_p noise to the uniform prior.
    let prior_var = 0.5f64.powi(2) / 12.0 + sp * sp;
    let rw = LinearGaussianModel::new(
        DMatrix::identity(1, 1),
        DMatrix::identity(1, 1),
        DMatrix::identity(1, 1),
        DMatrix::from_element(1, 1, sp * sp),
        DMatrix::from_element(1, 1, sy * sy),
        DVector::from_element(1, 0.25),
        DMatrix::from_element(1, 1, prior_var),
    )
    .unwrap();
    let exact = kalman_filter(&rw, &ys).unwrap();
    let runs = 8;
    let estimates: Vec<Vec<f64>> = (0..runs)
        .map(|s| {
            let mut f = filter(2000, 60 + s);
            let out = f.run(&ys).unwrap();
            out.chunks(2).map(|e| e[0]).collect()
        })
        .collect();
    let burn_in = 50;
    let mut sum_sq = 0.0;
    for t in burn_in..steps {
        let v: Vec<f64> = estimates.iter().map(|e| e[t]).collect();
        let mean = v.iter().sum::<f64>() / runs as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (runs as f64 - 1.0)).sqrt();
        let tstat = (mean - exact.mean[t]) / (sd / (runs as f64).sqrt());
        sum_sq += tstat * tstat;
    }
    let mean_sq = sum_sq / (steps - burn_in) as f64;
    assert!(mean_sq < 2.5, "mean square t {mean_sq}");
}

/// Section IV: the hidden set is "estimated from the observable state" through
/// the shared likelihood alone. What that means, exactly: the weights peak at
/// the observed set's particles nearest y, i.e. at the *rank* of y among the
/// φ̂; step 6 puts the same weights on the same ranks of f̂, so the hidden
/// estimate is f̂'s value at that rank. From the uniform start of eqs (7)-(8),
/// y = 0.45 sits at rank 0.9 of φ̂ ~ U[0, 0.5], so f̂'s estimate must be near the
/// 0.9 quantile of U[0, 10], 9; y = 0.05 gives rank 0.1 and an estimate near 1.
/// The spread: the weights cover ranks within about ±2 σ_y / 0.5 = ±0.08 of y's,
/// and the step-2 noise is σ_f = 0.2, so each must fall within ±1 of 9 and 1.
#[test]
fn hidden_estimate_is_the_hidden_quantile_at_the_observed_rank() {
    for seed in 0..5 {
        let hi = filter(5000, seed).step(0.45).unwrap()[1];
        let lo = filter(5000, seed).step(0.05).unwrap()[1];
        assert!((hi - 9.0).abs() < 1.0, "y = 0.45 gave f̂ = {hi}");
        assert!((lo - 1.0).abs() < 1.0, "y = 0.05 gave f̂ = {lo}");
    }
}

/// Missing (NaN) and far-off observations leave every output finite; a
/// missing one skips the update (weights stay uniform, no resampling).
#[test]
fn missing_and_far_off_observations_stay_finite() {
    let mut f = filter(500, 1);
    f.step(0.2).unwrap();
    let est = f.step(f64::NAN).unwrap().to_vec();
    assert!(est.iter().all(|v| v.is_finite()));
    let w = f.weights();
    assert!(w.iter().all(|&x| (x - 1.0 / 500.0).abs() < 1e-15));
    for y in [1e6, -1e6, 1e300, 0.2] {
        let est = f.step(y).unwrap().to_vec();
        assert!(est.iter().all(|v| v.is_finite()), "y = {y}: {est:?}");
        assert!(f.weights().iter().all(|v| v.is_finite() && *v >= 0.0));
        assert!(f.particles().iter().flatten().all(|v| v.is_finite()));
    }
    assert!(f.loglik().is_finite() || f.loglik() == f64::NEG_INFINITY);
}

/// An infinite observation is an error and leaves the filter unchanged.
#[test]
fn infinite_observation_is_an_error_and_changes_nothing() {
    let mut f = filter(100, 2);
    f.step(0.3).unwrap();
    let before = (f.particles().to_vec(), f.weights(), f.steps());
    assert!(f
        .step(f64::INFINITY)
        .unwrap_err()
        .to_string()
        .starts_with("y"));
    assert!(f
        .run(&[0.1, f64::NEG_INFINITY])
        .unwrap_err()
        .to_string()
        .starts_with("ys"));
    assert_eq!((f.particles().to_vec(), f.weights(), f.steps()), before);
}

/// The same seed gives bit-identical runs; `run` equals a loop of `step`; another
/// seed gives another run.
#[test]
fn determinism() {
    let ys: Vec<f64> = (0..100).map(|t| 0.2 + 0.001 * t as f64).collect();
    let a = filter(500, 9).run(&ys).unwrap();
    let b = filter(500, 9).run(&ys).unwrap();
    assert_eq!(a, b);
    let mut f = filter(500, 9);
    let stepped: Vec<f64> = ys
        .iter()
        .flat_map(|&y| f.step(y).unwrap().to_vec())
        .collect();
    assert_eq!(a, stepped);
    let c = filter(500, 10).run(&ys).unwrap();
    assert_ne!(a, c);
}

/// Several hidden sets share the one likelihood, each through its own ranks
/// (the loop for more than one hidden set, apart from the two-set one).
///
/// What section IV makes of it: after the first step every set is its own
/// sorted sample, the weights `N(y; x̂_k, σ_y²)` peak at the rank r of y among
/// the observed set, and the same weights on the same ranks of set s give set
/// s's quantile at r. Here set 0 is uniform on [0, 1] (noise 0.02: its
/// density is flat 10 σ inside the ends), so r = y; hidden set s, uniform on
/// [a_s, b_s] with noise σ_s (every quantile used lies 6.7 σ_s or more inside
/// the ends), is expected at `a_s + r (b_s - a_s)`, whatever its noise; the
/// constant set stays 2 exactly. The weights' window (ranks within a few
/// σ_y = 0.02 of r, 10 σ_y from either end) averages a linear quantile
/// function, so it adds no bias.
///
/// The error: the rank at which set 0 meets y, and set s's value at a rank,
/// each fluctuate by the order statistics' sd `sqrt(r (1 - r) / K)` (in
/// units of the range), independently (the sets are independent samples); so
/// the estimate's sd is at most `(b_s - a_s) sqrt(2 r (1 - r) / K)` (the
/// window's averaging only lowers it). Each of 8 seeds must lie within 5 of
/// those, and their mean within 5 / sqrt(8).
#[test]
fn more_than_one_hidden_set() {
    let k = 4000;
    let ranges = vec![
        (0.0, 1.0),
        (0.0, 10.0),
        (-5.0, 5.0),
        (2.0, 2.0),
        (100.0, 300.0),
    ];
    let config = SharedConfig {
        n_particles: k,
        ranges: ranges.clone(),
        process_std: vec![0.02, 0.1, 0.3, 0.0, 2.0],
        ..SharedConfig::default()
    };
    let seeds = 8;
    for y in [0.2, 0.7] {
        let mut z_sums = vec![0.0; ranges.len()];
        for seed in 0..seeds {
            let mut f = SharedLikelihoodFilter::new(config.clone(), 4 + seed).unwrap();
            let est = f.step(y).unwrap().to_vec();
            assert_eq!(est.len(), 5);
            assert!(f.particles().iter().all(|s| sorted(s)));
            // Step 6 literally: each estimate is the shared weights on its set.
            let w = f.weights();
            for (s, set) in f.particles().iter().enumerate() {
                let mean: f64 = w.iter().zip(set).map(|(a, b)| a * b).sum();
                assert!(
                    (mean - est[s]).abs() <= 1e-12 * (1.0 + mean.abs()),
                    "set {s}"
                );
            }
            assert_eq!(est[3], 2.0);
            for s in [1, 2, 4] {
                let (a, b) = ranges[s];
                let expected = a + y * (b - a);
                let sd = (b - a) * (2.0 * y * (1.0 - y) / k as f64).sqrt();
                let z = (est[s] - expected) / sd;
                assert!(
                    z.abs() < 5.0,
                    "y={y} seed={seed} set {s}: {} vs {expected}",
                    est[s]
                );
                z_sums[s] += z;
            }
        }
        for s in [1, 2, 4] {
            let mean_z = z_sums[s] / seeds as f64;
            assert!(
                mean_z.abs() < 5.0 / (seeds as f64).sqrt(),
                "y={y} set {s}: mean z {mean_z}"
            );
        }
    }
}

/// Missing observations (NaN) only predict: no weighting, no resampling. So
/// each set is a random walk of its own noise from its uniform start, and
/// after n steps its K particles have variance `w²/12 + n σ²` (w its range's
/// width) and mean the range's middle. Nothing bounds the walk (the ranges
/// are only where it starts), so that holds exactly, not only away from the
/// ends. Tolerance: the sample variance of K iid values has variance
/// `(μ4 - σ⁴ (K - 3)/(K - 1)) / K`, with the fourth central moment of
/// uniform plus normal `μ4 = w⁴/80 + 6 (w²/12)(n σ²) + 3 (n σ²)²`; each of
/// the 40 steps and every set must be within 5 of its sd (the mean within 5
/// of sqrt(σ_tot² / K)). With K = 10^5 the 40 σ² = 1.6 that the default
/// hidden noise (0.2) adds is resolved to 2 % (one sd).
#[test]
fn hidden_sets_spread_by_their_own_noise_under_missing_observations() {
    let k = 100_000;
    let ranges = vec![(0.0, 0.5), (0.0, 10.0), (-5.0, 5.0), (1.0, 1.0)];
    let stds = vec![0.01, 0.2, 0.5, 0.3];
    let mut f = SharedLikelihoodFilter::new(
        SharedConfig {
            n_particles: k,
            ranges: ranges.clone(),
            process_std: stds.clone(),
            ..SharedConfig::default()
        },
        12,
    )
    .unwrap();
    let kf = k as f64;
    for n in 1..=40 {
        let est = f.step(f64::NAN).unwrap().to_vec();
        assert!(f.weights().iter().all(|&w| w == 1.0 / kf));
        for (s, set) in f.particles().iter().enumerate() {
            let (a, b) = ranges[s];
            let (w, walk) = (b - a, n as f64 * stds[s].powi(2));
            let mean = set.iter().sum::<f64>() / kf;
            let var = set.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (kf - 1.0);
            assert!((est[s] - mean).abs() <= 1e-12 * (1.0 + mean.abs()));
            let sigma2 = w * w / 12.0 + walk;
            let mu4 = w.powi(4) / 80.0 + 6.0 * (w * w / 12.0) * walk + 3.0 * walk * walk;
            let var_sd = ((mu4 - sigma2 * sigma2 * (kf - 3.0) / (kf - 1.0)) / kf).sqrt();
            assert!(
                (var - sigma2).abs() < 5.0 * var_sd,
                "step {n}, set {s}: variance {var}, expected {sigma2} ± {}",
                5.0 * var_sd
            );
            assert!((mean - (a + b) / 2.0).abs() < 5.0 * (sigma2 / kf).sqrt());
        }
    }
}

/// The log-likelihood estimate, `sum_t log (1/K) sum_k N(y_t; x̂_t^k, σ_y²)`
/// over the observed steps, against the exact one. The observed set alone is
/// a bootstrap filter (sorting permutes it, sharing does not touch it) for
/// `u ~ U[a, b]`, `x_0 = u + σ_p ε_0` (the first step predicts too),
/// `x_t = x_{t-1} + σ_p ε_t`, `y_t = x_t + σ_y η_t`; a NaN row skips the
/// update and adds no term, as in the Kalman filter.
///
/// The exact reference: given u the model is linear-Gaussian, `y ~ N(u 1, Σ)`,
/// so `p(y) = (1/(b - a)) ∫_a^b N(y; u 1, Σ) du`. The Kalman filter from a
/// Gaussian prior `u ~ N(c, V)` (so `x_0 ~ N(c, V + σ_p²)`) gives
/// `p_V(y) = ∫ N(u; c, V) N(y; u 1, Σ) du`; with the likelihood in u a
/// Gaussian of precision λ = 1ᵀΣ⁻¹1 about û, the two differ by
///
/// ```text
/// log p(y) = log p_V(y) + ½ log(2π (V + 1/λ)) + (û - c)² / (2 (V + 1/λ))
///            + log[Φ(√λ (b - û)) - Φ(√λ (a - û))] - log(b - a).
/// ```
///
/// Here 1/λ <= σ_p² + σ_y² = 0.02 (y_0 alone pins u that well) and the data
/// stay inside [-3, 3] (asserted), so û does too: with [a, b] = [-5, 5] the Φ
/// terms are 1 within Φ(-2/√0.02) = 1e-45, and at V = 1e8, c = 0 the rest is
/// `½ log(2π V)` within 1e-7: far inside the Monte Carlo error below.
///
/// The estimate of the likelihood (not of its log) is unbiased, so with
/// `L_r` approximately normal the mean of R = 16 runs sits `var/2` below the
/// exact log-likelihood; `mean + var/2 - exact` has a standard error of
/// `sqrt(var/R + var²/(2 (R - 1)))` and must lie within 5 of them.
#[test]
fn loglik_matches_the_kalman_log_likelihood_of_the_random_walk() {
    use rand::Rng;
    use rand_distr::StandardNormal;
    let (a, b, sp, sy) = (-5.0, 5.0, 0.1, 0.1);
    let steps = 50;
    let mut r = pfpendulum::rng::from_seed(99);
    let mut x: f64 = r.random_range(-1.0..1.0);
    let ys: Vec<f64> = (0..steps)
        .map(|t| {
            x += sp * r.sample::<f64, _>(StandardNormal);
            if t == 20 {
                f64::NAN
            } else {
                x + sy * r.sample::<f64, _>(StandardNormal)
            }
        })
        .collect();
    assert!(ys.iter().all(|y| y.is_nan() || y.abs() < 3.0));
    let v = 1e8;
    let diffuse = LinearGaussianModel::new(
        DMatrix::identity(1, 1),
        DMatrix::identity(1, 1),
        DMatrix::identity(1, 1),
        DMatrix::from_element(1, 1, sp * sp),
        DMatrix::from_element(1, 1, sy * sy),
        DVector::from_element(1, (a + b) / 2.0),
        DMatrix::from_element(1, 1, v + sp * sp),
    )
    .unwrap();
    let exact = kalman_filter(&diffuse, &ys).unwrap().loglik
        + 0.5 * (2.0 * std::f64::consts::PI * v).ln()
        - (b - a).ln();
    let runs = 16;
    let lls: Vec<f64> = (0..runs)
        .map(|seed| {
            let mut f = SharedLikelihoodFilter::new(
                SharedConfig {
                    n_particles: 2000,
                    ranges: vec![(a, b), (0.0, 10.0)],
                    process_std: vec![sp, 0.2],
                    observation_std: sy,
                    scheme: Scheme::Systematic,
                },
                200 + seed,
            )
            .unwrap();
            f.run(&ys).unwrap();
            f.loglik()
        })
        .collect();
    let rf = runs as f64;
    let mean = lls.iter().sum::<f64>() / rf;
    let var = lls.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (rf - 1.0);
    let se = (var / rf + var * var / (2.0 * (rf - 1.0))).sqrt();
    let gap = mean + var / 2.0 - exact;
    assert!(
        gap.abs() < 5.0 * se,
        "loglik {mean} (var {var}) against exact {exact}: gap {gap}, se {se}"
    );
}

/// Bad settings are errors that name the field.
#[test]
fn bad_settings_name_the_field() {
    let base = SharedConfig::default();
    let cases: Vec<(&str, SharedConfig)> = vec![
        (
            "n_particles",
            SharedConfig {
                n_particles: 0,
                ..base.clone()
            },
        ),
        (
            "ranges",
            SharedConfig {
                ranges: vec![(0.0, 1.0)],
                process_std: vec![0.1],
                ..base.clone()
            },
        ),
        (
            "ranges[1]",
            SharedConfig {
                ranges: vec![(0.0, 1.0), (2.0, 1.0)],
                ..base.clone()
            },
        ),
        (
            "ranges[0][0]",
            SharedConfig {
                ranges: vec![(f64::NAN, 1.0), (0.0, 1.0)],
                ..base.clone()
            },
        ),
        (
            "ranges[0][1]",
            SharedConfig {
                ranges: vec![(0.0, f64::INFINITY), (0.0, 1.0)],
                ..base.clone()
            },
        ),
        (
            "process_std",
            SharedConfig {
                process_std: vec![0.1],
                ..base.clone()
            },
        ),
        (
            "process_std[0]",
            SharedConfig {
                process_std: vec![-0.1, 0.1],
                ..base.clone()
            },
        ),
        (
            "process_std[1]",
            SharedConfig {
                process_std: vec![0.1, f64::NAN],
                ..base.clone()
            },
        ),
        (
            "observation_std",
            SharedConfig {
                observation_std: 0.0,
                ..base.clone()
            },
        ),
        (
            "observation_std",
            SharedConfig {
                observation_std: f64::NAN,
                ..base.clone()
            },
        ),
    ];
    for (name, config) in cases {
        let err = SharedLikelihoodFilter::new(config, 0)
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(&format!("{name}:")),
            "expected {name}, got {err}"
        );
    }
}

/// A filter rebuilt from its state between steps continues bit for bit, for
/// every scheme, on both sort paths (K above and below the fused path's
/// threshold), with ancestors pending and (after a missing observation) not.
#[test]
fn a_filter_rebuilt_from_its_state_continues_bit_for_bit() {
    let ys: Vec<f64> = (0..30)
        .map(|t| 0.25 + 0.1 * (t as f64 * 0.4).sin())
        .collect();
    for scheme in [
        Scheme::Systematic,
        Scheme::Stratified,
        Scheme::Multinomial,
        Scheme::Residual,
    ] {
        for &k in &[1usize, 300, 20_000] {
            for missing_at_cut in [false, true] {
                let config = SharedConfig {
                    n_particles: k,
                    scheme,
                    ..SharedConfig::default()
                };
                let mut ys = ys.clone();
                if missing_at_cut {
                    ys[11] = f64::NAN;
                }
                let mut whole = SharedLikelihoodFilter::new(config.clone(), 8).unwrap();
                let expected = whole.run(&ys).unwrap();
                let mut first = SharedLikelihoodFilter::new(config.clone(), 8).unwrap();
                let mut got = first.run(&ys[..12]).unwrap();
                let state = first.state().unwrap();
                assert_eq!(state.ancestors.is_none(), missing_at_cut);
                let mut rebuilt = SharedLikelihoodFilter::from_state(config, state).unwrap();
                assert_eq!(rebuilt.weights(), first.weights());
                assert_eq!(rebuilt.particles(), first.particles());
                got.extend(rebuilt.run(&ys[12..]).unwrap());
                assert_eq!(got, expected, "{scheme} K={k} missing={missing_at_cut}");
                assert_eq!(rebuilt.loglik(), whole.loglik());
                assert_eq!(rebuilt.steps(), whole.steps());
            }
        }
    }
}

/// The state is checked: one that does not fit the settings, or breaks an
/// invariant the steps rely on, is refused by name.
#[test]
fn a_state_that_does_not_fit_is_refused_by_name() {
    let config = SharedConfig {
        n_particles: 50,
        ..SharedConfig::default()
    };
    let mut f = SharedLikelihoodFilter::new(config.clone(), 1).unwrap();
    f.step(0.2).unwrap();
    let good = f.state().unwrap();
    let refused = |change: &dyn Fn(&mut pfpendulum::filter::SharedState), name: &str| {
        let mut s = good.clone();
        change(&mut s);
        let e = SharedLikelihoodFilter::from_state(config.clone(), s).unwrap_err();
        assert!(e.to_string().starts_with(name), "{name}: {e}");
    };
    refused(&|s| s.sets.pop().map(|_| ()).unwrap(), "state.sets");
    refused(&|s| s.sets[1].push(0.0), "state.sets");
    refused(&|s| s.sets[1][3] = f64::INFINITY, "state.sets[1]");
    refused(&|s| s.weights[0] = -1.0, "state.weights");
    refused(&|s| s.weights.fill(0.0), "state.weights");
    refused(
        &|s| s.ancestors.as_mut().unwrap()[49] = 50,
        "state.ancestors",
    );
    refused(
        &|s| s.ancestors.as_mut().unwrap()[0] = 49,
        "state.ancestors",
    );
    refused(
        &|s| s.ancestors.as_mut().unwrap().pop().map(|_| ()).unwrap(),
        "state.ancestors",
    );
    refused(&|s| s.estimate[0] = f64::NAN, "state.estimate");
    refused(&|s| s.loglik = f64::INFINITY, "state.loglik");
    refused(&|s| s.rng = [0; 4], "state.rng");
    assert!(SharedLikelihoodFilter::from_state(config, good).is_ok());
}

/// The one default rule for the process noise: the default's for as many sets
/// as the default has, none otherwise; fewer than two ranges are the ranges'
/// fault.
#[test]
fn process_std_defaults_only_for_the_default_number_of_sets() {
    let with_ranges = |ranges: Vec<(f64, f64)>| SharedOptions {
        ranges: Some(ranges),
        ..SharedOptions::default()
    };
    let two = with_ranges(vec![(0.0, 1.0), (-1.0, 1.0)])
        .into_config()
        .unwrap();
    assert_eq!(two.process_std, SharedConfig::default().process_std);
    assert_eq!(
        SharedOptions::default().into_config().unwrap(),
        SharedConfig::default()
    );
    let e = with_ranges(vec![(0.0, 1.0); 3]).into_config().unwrap_err();
    assert!(
        e.to_string()
            .starts_with("process_std: must be given for 3 ranges"),
        "{e}"
    );
    let e = with_ranges(vec![(0.0, 1.0)]).into_config().unwrap_err();
    assert!(e.to_string().starts_with("ranges"), "{e}");
    let three = SharedOptions {
        process_std: Some(vec![0.1; 3]),
        ..with_ranges(vec![(0.0, 1.0); 3])
    };
    assert_eq!(three.into_config().unwrap().n_sets(), 3);
}
