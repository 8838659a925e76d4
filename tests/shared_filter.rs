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

/// Several hidden sets share the one likelihood.
#[test]
fn more_than_one_hidden_set() {
    let mut f = SharedLikelihoodFilter::new(
        SharedConfig {
            n_particles: 300,
            ranges: vec![(0.0, 1.0), (0.0, 10.0), (-5.0, 5.0), (2.0, 2.0)],
            process_std: vec![0.02, 0.1, 0.1, 0.0],
            ..SharedConfig::default()
        },
        4,
    )
    .unwrap();
    let est = f.step(0.5).unwrap().to_vec();
    assert_eq!(est.len(), 4);
    assert_eq!(est[3], 2.0);
    assert!(f.particles().iter().all(|s| sorted(s)));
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
