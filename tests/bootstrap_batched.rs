//! The bootstrap filter over a [`BatchedModel`]: the fallible, whole-array path
//! that a model written in Python takes (`rust/python/python_model.rs`). The
//! model here is written in Rust but behaves like a Python one: it draws from a
//! generator of its own, learns nothing of the filter's, and can be told to fail.

use nalgebra::{DMatrix, DVector};
use pfpendulum::filter::{run_batched, BootstrapConfig, BootstrapFilter, Scheme};
use pfpendulum::model::{kalman_filter, BatchedModel, LinearGaussianModel};
use pfpendulum::{rng, Error, Result};
use rand::Rng;
use rand_distr::StandardNormal;

/// x_t = x_{t-1} + N(0, q), y_t = x_t + N(0, r), x_0 ~ N(0, p0): a scalar random
/// walk, with counters of every call and optional faults.
struct RandomWalk {
    q: f64,
    r: f64,
    p0: f64,
    own: rng::Rng,
    calls: [usize; 3],
    /// Fail in the transition of this step.
    fail_at: Option<usize>,
    /// Overwrite the log-likelihood of the particles in `range` at `step`.
    poison: Vec<(usize, std::ops::Range<usize>, f64)>,
    /// The initial draw's row count and state dimension, if not (K, 1).
    initial_shape: Option<(usize, usize)>,
}

impl RandomWalk {
    fn new(seed: u64) -> Self {
        Self {
            q: 0.1,
            r: 0.5,
            p0: 1.0,
            own: rng::from_seed(seed),
            calls: [0; 3],
            fail_at: None,
            poison: Vec::new(),
            initial_shape: None,
        }
    }

    fn linear_gaussian(&self) -> LinearGaussianModel {
        let m = |v: f64| DMatrix::from_element(1, 1, v);
        LinearGaussianModel::new(
            m(1.0),
            m(1.0),
            m(1.0),
            m(self.q),
            m(self.r),
            DVector::zeros(1),
            m(self.p0),
        )
        .unwrap()
    }
}

impl BatchedModel for RandomWalk {
    fn observation_dim(&self) -> usize {
        1
    }

    fn initial<R: Rng + ?Sized>(&mut self, k: usize, _rng: &mut R) -> Result<(Vec<f64>, usize)> {
        self.calls[0] += 1;
        let (rows, n) = self.initial_shape.unwrap_or((k, 1));
        let sd = self.p0.sqrt();
        let x = (0..rows * n)
            .map(|_| sd * self.own.sample::<f64, _>(StandardNormal))
            .collect();
        Ok((x, n))
    }

    fn transition<R: Rng + ?Sized>(
        &mut self,
        t: usize,
        previous: &[f64],
        _rng: &mut R,
        next: &mut [f64],
    ) -> Result<()> {
        self.calls[1] += 1;
        if self.fail_at == Some(t) {
            return Err(Error::invalid("model.transition", format!("failed at {t}")));
        }
        let sd = self.q.sqrt();
        for (n, p) in next.iter_mut().zip(previous) {
            *n = p + sd * self.own.sample::<f64, _>(StandardNormal);
        }
        Ok(())
    }

    fn log_likelihood(
        &mut self,
        t: usize,
        y: &[f64],
        particles: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        self.calls[2] += 1;
        let c = -0.5 * (2.0 * std::f64::consts::PI * self.r).ln();
        for (o, x) in out.iter_mut().zip(particles) {
            *o = c - 0.5 * (y[0] - x).powi(2) / self.r;
        }
        for (step, range, value) in &self.poison {
            if *step == t {
                out[range.clone()].fill(*value);
            }
        }
        Ok(())
    }
}

fn config(k: usize, ess_threshold: f64) -> BootstrapConfig {
    BootstrapConfig {
        n_particles: k,
        scheme: Scheme::Systematic,
        ess_threshold,
    }
}

fn observations(steps: usize) -> Vec<f64> {
    let m = RandomWalk::new(0).linear_gaussian();
    m.simulate(steps, &mut rng::from_seed(5)).unwrap().1
}

/// The batched path filters right: its means agree with the Kalman filter's
/// within their Monte Carlo error, measured over R = 8 seeds as in
/// `bootstrap_vs_kalman.rs`: `(mean over runs - exact) / (sd / sqrt(R))` is
/// Student-t with 7 degrees of freedom (mean square 1.4), so the mean square of
/// the 60 statistics must stay below 2.5 and each |t| below 10. The
/// log-likelihood estimate is unbiased on the natural scale; on the log scale
/// its mean over the runs lies below the exact value by about half its
/// variance, so it must lie within 4 standard errors plus that bias.
#[test]
fn batched_random_walk_agrees_with_kalman() {
    let ys = observations(60);
    let exact = kalman_filter(&RandomWalk::new(0).linear_gaussian(), &ys).unwrap();
    let runs = 8u64;
    let outs: Vec<_> = (0..runs)
        .map(|s| {
            run_batched(
                &config(2000, 0.5),
                &mut RandomWalk::new(100 + s),
                &ys,
                &mut rng::from_seed(s),
            )
            .unwrap()
        })
        .collect();
    let r = runs as f64;
    let (mut sum_sq, mut worst) = (0.0, 0.0f64);
    for t in 0..ys.len() {
        let m: Vec<f64> = outs.iter().map(|o| o.moments.mean[t]).collect();
        let mean = m.iter().sum::<f64>() / r;
        let sd = (m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (r - 1.0)).sqrt();
        let stat = (mean - exact.mean[t]) / (sd / r.sqrt());
        sum_sq += stat * stat;
        worst = worst.max(stat.abs());
    }
    let ms = sum_sq / ys.len() as f64;
    assert!(ms < 2.5 && worst < 10.0, "mean square {ms}, worst {worst}");
    let ll: Vec<f64> = outs.iter().map(|o| o.moments.loglik).collect();
    let mean = ll.iter().sum::<f64>() / r;
    let var = ll.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (r - 1.0);
    let gap = mean - exact.loglik;
    assert!(
        (gap + 0.5 * var).abs() < 4.0 * (var / r).sqrt() + 1e-9,
        "loglik {mean} against exact {}, variance {var}",
        exact.loglik
    );
}

/// Python is called O(T) times: the initial draw once, the transition once a
/// step after the first, the likelihood once a step that is observed.
#[test]
fn the_model_is_called_once_a_step_never_once_a_particle() {
    let mut ys = observations(20);
    ys[4] = f64::NAN;
    ys[5] = f64::NAN;
    let mut m = RandomWalk::new(1);
    run_batched(&config(300, 1.0), &mut m, &ys, &mut rng::from_seed(1)).unwrap();
    assert_eq!(m.calls, [1, 19, 18]);
    // An empty ys still draws x_0 once (that is how the state dimension is
    // learnt) and gives empty outputs of that dimension.
    let mut m = RandomWalk::new(1);
    let out = run_batched(&config(300, 1.0), &mut m, &[], &mut rng::from_seed(1)).unwrap();
    assert_eq!(m.calls, [1, 0, 0]);
    assert_eq!((out.moments.steps, out.moments.state_dim), (0, 1));
}

/// A NaN row means predict only, for every model: no weighting, so with no
/// resampling the weights, and hence the ESS, carry over, and the
/// log-likelihood gains nothing (log of the sum of normalised weights, 0 up to
/// rounding). A row with one NaN among finite values is missing as a whole.
#[test]
fn missing_rows_predict_only() {
    let mut ys = observations(12);
    ys[6] = f64::NAN;
    let (k, never) = (500, 0.0);
    let with_gap = run_batched(
        &config(k, never),
        &mut RandomWalk::new(2),
        &ys,
        &mut rng::from_seed(2),
    )
    .unwrap();
    let e = &with_gap.ess;
    assert!(
        (e[6] - e[5]).abs() < 1e-9 * e[5],
        "ess {} then {}",
        e[5],
        e[6]
    );
    assert!(
        (e[7] - e[6]).abs() > 1e-6 * e[6],
        "an observed step reweighs: {} then {}",
        e[6],
        e[7]
    );
    // The same run up to step 5, then step 6 alone: its log-likelihood adds 0.
    let head = run_batched(
        &config(k, never),
        &mut RandomWalk::new(2),
        &ys[..7],
        &mut rng::from_seed(2),
    )
    .unwrap();
    let upto5 = run_batched(
        &config(k, never),
        &mut RandomWalk::new(2),
        &ys[..6],
        &mut rng::from_seed(2),
    )
    .unwrap();
    assert!((head.moments.loglik - upto5.moments.loglik).abs() < 1e-12);
    // Every row missing: the likelihood is never called, the weights stay
    // uniform (ESS = K) and the estimate is 0.
    let mut m = RandomWalk::new(3);
    let out = run_batched(
        &config(k, 1.0),
        &mut m,
        &[f64::NAN; 8],
        &mut rng::from_seed(3),
    )
    .unwrap();
    assert_eq!(m.calls[2], 0);
    assert!(out.moments.loglik.abs() < 1e-12, "{}", out.moments.loglik);
    assert!(out
        .ess
        .iter()
        .all(|&e| (e - k as f64).abs() < 1e-9 * k as f64));
    // The linear-Gaussian path: a row [NaN, y] in a 2-D observation is missing
    // entirely, so it gives the bits of [NaN, NaN].
    let lg = LinearGaussianModel::new(
        DMatrix::identity(1, 1),
        DMatrix::identity(1, 1),
        DMatrix::from_row_slice(2, 1, &[1.0, 1.0]),
        DMatrix::from_element(1, 1, 0.1),
        DMatrix::identity(2, 2),
        DVector::zeros(1),
        DMatrix::identity(1, 1),
    )
    .unwrap();
    let filter = BootstrapFilter::new(lg, config(k, 0.5)).unwrap();
    let mut ys2 = vec![0.3, 0.1, f64::NAN, 2.0, 0.5, 0.4];
    let a = filter.run(&ys2, &mut rng::from_seed(4)).unwrap();
    ys2[3] = f64::NAN;
    let b = filter.run(&ys2, &mut rng::from_seed(4)).unwrap();
    assert_eq!(a, b);
    ys2[2] = 2.0;
    ys2[3] = 2.0;
    let c = filter.run(&ys2, &mut rng::from_seed(4)).unwrap();
    assert_ne!(a, c);
}

/// A model's error stops the run at once and comes back as it was raised.
#[test]
fn model_errors_stop_the_run_and_come_back_unchanged() {
    let ys = observations(10);
    let mut m = RandomWalk::new(4);
    m.fail_at = Some(3);
    let err = run_batched(&config(100, 1.0), &mut m, &ys, &mut rng::from_seed(4)).unwrap_err();
    assert_eq!(err, Error::invalid("model.transition", "failed at 3"));
    assert_eq!(m.calls, [1, 3, 3]);
}

/// An initial draw of the wrong size, or of dimension 0, is a shape error
/// naming the model, never a panic in the gather.
#[test]
fn bad_initial_draws_are_shape_errors() {
    let ys = observations(5);
    for shape in [(99, 1), (100, 0), (50, 3)] {
        let mut m = RandomWalk::new(5);
        m.initial_shape = Some(shape);
        let err = run_batched(&config(100, 1.0), &mut m, &ys, &mut rng::from_seed(5)).unwrap_err();
        assert!(
            matches!(&err, Error::Shape { argument, .. } if argument == "model"),
            "{shape:?}: {err}"
        );
    }
    // (50, 2) is 100 values, but rows of 2 for 100 particles need 200.
    let mut m = RandomWalk::new(5);
    m.initial_shape = Some((50, 2));
    assert!(run_batched(&config(100, 1.0), &mut m, &ys, &mut rng::from_seed(5)).is_err());
}

/// -inf is an impossible particle: weight 0, so the ESS is at most the number
/// of the others. NaN or +inf is no density: an error naming the model. -inf
/// for every particle that carries weight is an observation impossible under
/// all of them: an error (named `ys`), never a NaN estimate.
#[test]
fn log_likelihood_values_minus_inf_is_weight_zero_nan_is_an_error() {
    let ys = observations(6);
    let k = 400;
    let mut m = RandomWalk::new(6);
    m.poison = vec![(2, 0..300, f64::NEG_INFINITY)];
    let out = run_batched(&config(k, 1.0), &mut m, &ys, &mut rng::from_seed(6)).unwrap();
    assert!(out.ess[2] <= 100.0 + 1e-9, "ess {}", out.ess[2]);
    assert!(out.moments.loglik.is_finite());
    for (value, name) in [(f64::NAN, "model"), (f64::INFINITY, "model")] {
        let mut m = RandomWalk::new(6);
        m.poison = vec![(2, 0..1, value)];
        let err = run_batched(&config(k, 1.0), &mut m, &ys, &mut rng::from_seed(6)).unwrap_err();
        assert_eq!(err.argument(), Some(name), "{value}: {err}");
    }
    let mut m = RandomWalk::new(6);
    m.poison = vec![(2, 0..k, f64::NEG_INFINITY)];
    let err = run_batched(&config(k, 1.0), &mut m, &ys, &mut rng::from_seed(6)).unwrap_err();
    assert_eq!(err.argument(), Some("ys"), "{err}");
    assert!(err.to_string().contains("impossible under all"), "{err}");
    // Without resampling, -inf for the one particle still carrying weight
    // leaves none, though the others are given finite values: the same
    // error, not an "overflow".
    let mut m = RandomWalk::new(6);
    m.poison = vec![(0, 1..k, f64::NEG_INFINITY), (1, 0..1, f64::NEG_INFINITY)];
    let err = run_batched(&config(k, 0.0), &mut m, &ys, &mut rng::from_seed(6)).unwrap_err();
    assert_eq!(err.argument(), Some("ys"), "{err}");
    assert!(
        err.to_string()
            .contains("at step 1 for every particle that carries weight"),
        "{err}"
    );
}

/// `resampled[t]` says whether step t began with a resampling: never at t = 0,
/// and afterwards exactly when the previous step's ESS fell below
/// `ess_threshold · K` (always at 1, never at 0). The same rule on both paths.
#[test]
fn resampled_flags_follow_the_ess_rule() {
    let ys = observations(40);
    let k = 200;
    let lg = RandomWalk::new(0).linear_gaussian();
    for threshold in [0.0, 0.3, 0.6, 0.9, 1.0] {
        let batched = run_batched(
            &config(k, threshold),
            &mut RandomWalk::new(7),
            &ys,
            &mut rng::from_seed(7),
        )
        .unwrap();
        let linear = BootstrapFilter::new(lg.clone(), config(k, threshold))
            .unwrap()
            .run(&ys, &mut rng::from_seed(7))
            .unwrap();
        for out in [batched, linear] {
            assert!(!out.resampled[0]);
            for t in 1..ys.len() {
                let expected = threshold >= 1.0 || out.ess[t - 1] < threshold * k as f64;
                assert_eq!(out.resampled[t], expected, "threshold {threshold}, t {t}");
            }
        }
    }
}

/// Bad settings are refused before the model is called.
#[test]
fn bad_settings_are_refused_before_any_call() {
    let ys = observations(3);
    for (c, name) in [
        (config(0, 1.0), "n_particles"),
        (config(10, 1.5), "ess_threshold"),
    ] {
        let mut m = RandomWalk::new(8);
        let err = run_batched(&c, &mut m, &ys, &mut rng::from_seed(8)).unwrap_err();
        assert_eq!(err.argument(), Some(name));
        assert_eq!(m.calls, [0, 0, 0]);
    }
    let mut m = RandomWalk::new(8);
    let err = run_batched(
        &config(10, 1.0),
        &mut m,
        &[f64::INFINITY],
        &mut rng::from_seed(8),
    );
    assert_eq!(err.unwrap_err().argument(), Some("ys"));
    assert_eq!(m.calls, [0, 0, 0]);
}
