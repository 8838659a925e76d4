//! The bootstrap particle filter (section III, steps 1-5; Gordon, Salmond & Smith 1993).
//!
//! Step 1: draw K particles from the initial law. Then, at each time t:
//! step 2, predict every particle through the transition (eq 1); step 3, weight
//! it by the observation density (eq 2), on the log scale; step 4, resample
//! (every step, or only when the ESS falls below `ess_threshold · K`); step 5,
//! move on to t + 1.
//!
//! Conventions (as in `particles`): the weighted moments at step t are taken
//! *after* weighting and before any resampling, and resampling happens lazily at
//! the start of the next step. The log-likelihood estimate is
//! `sum_t log sum_k W_{t-1}^k p(y_t | x_t^k)`, with `W` the normalised weights
//! carried from the previous step (uniform after a resampling).
//! A row of observations containing a NaN is missing: the particles are predicted
//! and keep their weights.
//!
//! The loop runs over a [`BatchedModel`] ([`run_batched`]): a Rust
//! [`StateSpaceModel`] (through [`BootstrapFilter`]) or a model written in Python
//! (`rust/python/python_model.rs`), with the same weights, ESS, resampling,
//! moments and log-likelihood code for both.

use rand::Rng;

use super::resample::{resample, Scheme};
use super::weights::normalise;
use crate::model::{check_observations, BatchedModel, FilterOutput, StateSpaceModel};
use crate::{error, Error, Result};

/// Settings of a [`BootstrapFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootstrapConfig {
    /// Number of particles K, at least 1. Default 1000.
    pub n_particles: usize,
    /// The resampling scheme. Default systematic.
    pub scheme: Scheme,
    /// Resample when `ESS < ess_threshold · K`, in `[0, 1]`. `1.0` (the default)
    /// resamples at every step, `0.0` never.
    pub ess_threshold: f64,
}

impl Default for BootstrapConfig {
    fn default() -> Self {
        Self {
            n_particles: 1000,
            scheme: Scheme::Systematic,
            ess_threshold: 1.0,
        }
    }
}

/// What a bootstrap run records beyond the moments.
#[derive(Debug, Clone, PartialEq)]
pub struct BootstrapOutput {
    /// Filtered means and covariances, and the log-likelihood estimate.
    pub moments: FilterOutput,
    /// The ESS after weighting, at each step.
    pub ess: Vec<f64>,
    /// Whether the particles were resampled before step t's prediction.
    pub resampled: Vec<bool>,
}

/// A bootstrap filter over a [`StateSpaceModel`].
#[derive(Debug, Clone)]
pub struct BootstrapFilter<M> {
    model: M,
    config: BootstrapConfig,
}

impl BootstrapConfig {
    /// Checks the settings: `n_particles >= 1`, `ess_threshold` in `[0, 1]`.
    ///
    /// # Errors
    /// Naming the setting at fault.
    pub fn check(&self) -> Result<()> {
        if self.n_particles == 0 {
            return Err(Error::invalid("n_particles", "must be at least 1, got 0"));
        }
        if !(0.0..=1.0).contains(&self.ess_threshold) {
            return Err(Error::invalid(
                "ess_threshold",
                format!("must lie in [0, 1], got {}", self.ess_threshold),
            ));
        }
        Ok(())
    }

    /// Whether a step that follows one with effective sample size `ess`
    /// resamples first: always when `ess_threshold >= 1`, else when
    /// `ess < ess_threshold · K`.
    pub(crate) fn resamples_after(&self, ess: f64) -> bool {
        self.ess_threshold >= 1.0 || ess < self.ess_threshold * self.n_particles as f64
    }
}

impl<M: StateSpaceModel> BootstrapFilter<M> {
    /// Validates the settings.
    pub fn new(model: M, config: BootstrapConfig) -> Result<Self> {
        config.check()?;
        config
            .n_particles
            .checked_mul(model.state_dim().max(1))
            .ok_or_else(|| Error::invalid("n_particles", "is too large"))?;
        Ok(Self { model, config })
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The settings.
    pub fn config(&self) -> &BootstrapConfig {
        &self.config
    }

    /// Filters `ys`, row-major `(T, d)`, drawing from `rng`: [`run_batched`]
    /// over the model.
    ///
    /// # Errors
    /// As [`run_batched`].
    pub fn run<R: Rng + ?Sized>(&self, ys: &[f64], rng: &mut R) -> Result<BootstrapOutput> {
        run_batched(&self.config, &mut &self.model, ys, rng)
    }
}

/// The bootstrap filter of `config` over any [`BatchedModel`]: filters `ys`,
/// row-major `(T, d)`, drawing the resampling's uniforms (and whatever the
/// model draws from it) from `rng`. The model is called once to draw `x_0`
/// (even when `ys` is empty), then once a step to predict and once a step to
/// weigh (not for a missing row): never once a particle.
///
/// # Errors
/// If the settings are invalid, or `ys` has the wrong row length or holds an
/// infinite value (nothing runs before these checks). The model's own errors,
/// as they are. If the model draws no state or the wrong number of values
/// (named `model`). If the particles, their mean or covariance overflow (named
/// `model`), or the log-likelihood estimate does (named `ys`): no output is
/// ever NaN or infinite.
pub fn run_batched<B: BatchedModel + ?Sized, R: Rng + ?Sized>(
    config: &BootstrapConfig,
    model: &mut B,
    ys: &[f64],
    rng: &mut R,
) -> Result<BootstrapOutput> {
    config.check()?;
    let d = model.observation_dim();
    let steps = check_observations("ys", ys, d)?;
    let mut particles = BootstrapState::start(config, model, rng)?;
    let n = particles.state_dim();
    let cov_len = error::checked_size("ys", steps, n * n)?;
    let mut out = BootstrapOutput {
        moments: FilterOutput {
            steps,
            state_dim: n,
            mean: Vec::with_capacity(steps * n),
            cov: error::try_vec("ys", cov_len, 0.0)?,
            loglik: 0.0,
        },
        ess: Vec::with_capacity(steps),
        resampled: Vec::with_capacity(steps),
    };
    out.moments.cov.clear();
    for t in 0..steps {
        let y = &ys[t * d..(t + 1) * d];
        let step = particles.step(config, model, y, rng)?;
        out.ess.push(step.ess);
        out.resampled.push(step.resampled);
        push_moments(&particles.x, &particles.w, n, &mut out.moments);
        // Finite particles can still overflow their moments: a covariance
        // of states near 1e200 is near 1e400. And an observation far
        // beyond every particle (±1e308) underflows every likelihood, so
        // the log-likelihood estimate is -inf. Neither is an answer.
        let (mean, cov) = (&out.moments.mean, &out.moments.cov);
        if !mean[mean.len() - n..]
            .iter()
            .chain(&cov[cov.len() - n * n..])
            .all(|v| v.is_finite())
        {
            return Err(Error::invalid(
                "model",
                format!(
                    "the particles' mean or covariance overflowed at step {t}: \
                     the model's states are too large for a float"
                ),
            ));
        }
        step.check(t, y)?;
    }
    out.moments.loglik = particles.loglik;
    Ok(out)
}

/// What one step of a [`BootstrapState`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// The ESS after weighting.
    pub ess: f64,
    /// Whether the particles were resampled before the prediction.
    pub resampled: bool,
    /// No weight is left: every particle carrying weight was given -inf (or
    /// a density that underflows).
    pub degenerate: bool,
    /// The log-likelihood estimate so far (`sum_t log sum_k W_{t-1}^k p(y_t|x_t^k)`).
    pub loglik: f64,
}

impl StepReport {
    /// The step's failures as errors: no weight left, or a log-likelihood
    /// estimate that overflowed (both named `ys`; `t` is the step, `y` its
    /// observation).
    ///
    /// # Errors
    /// As said.
    pub fn check(&self, t: usize, y: &[f64]) -> Result<()> {
        if self.degenerate {
            // Every particle still carrying weight was given -inf (those
            // given a finite value had weight 0 already), or a density that
            // underflows: no weight is left.
            return Err(Error::invalid(
                "ys",
                format!(
                    "the log-likelihood is -inf at step {t} for every particle that carries \
                     weight: observation {y:?} is impossible under all of them, or too far \
                     from them for a float"
                ),
            ));
        }
        if !self.loglik.is_finite() {
            return Err(Error::invalid(
                "ys",
                format!(
                    "the log-likelihood estimate overflowed at step {t}: observation \
                     {y:?} is too far from every particle"
                ),
            ));
        }
        Ok(())
    }
}

/// A bootstrap filter's particles and weights between steps: what
/// [`run_batched`] loops over, and what an online estimator steps one
/// observation at a time (the observation of step t known only once step
/// t - 1 is done). [`Self::start`] draws `x_0`; each [`Self::step`] runs the
/// module's steps 2-4 for one observation, with the same code, draws and bits
/// as [`run_batched`].
#[derive(Debug, Clone)]
pub struct BootstrapState {
    n: usize,
    x: Vec<f64>,
    x_prev: Vec<f64>,
    log_w: Vec<f64>,
    w: Vec<f64>,
    loglik_t: Vec<f64>,
    ancestors: Vec<usize>,
    /// The step the next [`Self::step`] runs.
    t: usize,
    /// The ESS after the last step's weighting (NaN before the first).
    ess: f64,
    loglik: f64,
}

impl BootstrapState {
    /// Draws `x_0` for `config.n_particles` particles from `model`.
    ///
    /// # Errors
    /// If the settings are invalid, the model fails, or it draws no state or
    /// the wrong number of values (named `model`).
    pub fn start<B: BatchedModel + ?Sized, R: Rng + ?Sized>(
        config: &BootstrapConfig,
        model: &mut B,
        rng: &mut R,
    ) -> Result<Self> {
        config.check()?;
        let k = config.n_particles;
        let (x, n) = model.initial(k, rng)?;
        if n == 0 || Some(x.len()) != k.checked_mul(n) {
            return Err(Error::shape(
                "model",
                format!(
                    "the initial draw must be {k} particles of n >= 1 values, got {} values with n = {n}",
                    x.len()
                ),
            ));
        }
        let kn = x.len();
        Ok(Self {
            n,
            x,
            x_prev: error::try_vec("n_particles", kn, 0.0)?,
            log_w: error::try_vec("n_particles", k, 0.0)?,
            w: error::try_vec("n_particles", k, 1.0 / k as f64)?,
            loglik_t: error::try_vec("n_particles", k, 0.0)?,
            ancestors: error::try_vec("n_particles", k, 0usize)?,
            t: 0,
            ess: f64::NAN,
            loglik: 0.0,
        })
    }

    /// The state dimension n.
    pub fn state_dim(&self) -> usize {
        self.n
    }

    /// The particles, row-major `(K, n)`.
    pub fn particles(&self) -> &[f64] {
        &self.x
    }

    /// The normalised weights after the last step (uniform before the first).
    pub fn weights(&self) -> &[f64] {
        &self.w
    }

    /// The step the next [`Self::step`] runs (the steps run so far).
    pub fn steps(&self) -> usize {
        self.t
    }

    /// The log-likelihood estimate so far.
    pub fn loglik(&self) -> f64 {
        self.loglik
    }

    /// The weighted mean of the particles into `out` (length n).
    pub fn mean_into(&self, out: &mut [f64]) {
        let n = self.n;
        out.fill(0.0);
        for (row, &wk) in self.x.chunks_exact(n).zip(&self.w) {
            for (m, v) in out.iter_mut().zip(row) {
                *m += wk * v;
            }
        }
    }

    /// The weighted covariance of the particles, row-major `(n, n)`: the
    /// moments' code of [`run_batched`].
    pub fn covariance(&self) -> Vec<f64> {
        let mut out = FilterOutput {
            steps: 1,
            state_dim: self.n,
            mean: Vec::with_capacity(self.n),
            cov: Vec::with_capacity(self.n * self.n),
            loglik: 0.0,
        };
        push_moments(&self.x, &self.w, self.n, &mut out);
        out.cov
    }

    /// One step for observation `y` (a NaN in it: missing, predict only):
    /// resample if the last step's ESS asks for it, predict through the
    /// model's transition (not at step 0), weigh by the observation density,
    /// normalise. A step whose report is degenerate or whose log-likelihood
    /// overflowed is reported, not refused ([`StepReport::check`]).
    ///
    /// # Errors
    /// The model's own errors; a particle that became non-finite, or a
    /// log-density that is NaN or +inf (named `model`); a resampling that
    /// cannot allocate (named `n_particles`).
    pub fn step<B: BatchedModel + ?Sized, R: Rng + ?Sized>(
        &mut self,
        config: &BootstrapConfig,
        model: &mut B,
        y: &[f64],
        rng: &mut R,
    ) -> Result<StepReport> {
        let (t, n) = (self.t, self.n);
        let ln_k = (config.n_particles as f64).ln();
        let mut did_resample = false;
        if t == 0 {
            self.log_w.fill(-ln_k);
        } else {
            if config.resamples_after(self.ess) {
                resample(config.scheme, &self.w, rng, &mut self.ancestors)
                    .map_err(|e| e.renamed("n_particles"))?;
                gather_rows(&self.x, &self.ancestors, n, &mut self.x_prev);
                self.log_w.fill(-ln_k);
                did_resample = true;
            } else {
                self.x_prev.copy_from_slice(&self.x);
                // The last step's normalised weights, as log W_{t-1}.
                for (lw, &wk) in self.log_w.iter_mut().zip(&self.w) {
                    *lw = wk.ln();
                }
            }
            model.transition(t, &self.x_prev, rng, &mut self.x)?;
        }
        if let Some(bad) = first_non_finite(&self.x) {
            // An explosive model (|F| ~ 1e308) overflows its particles; say so
            // rather than return NaN moments.
            return Err(Error::invalid(
                "model",
                format!(
                    "particle {} became non-finite at step {t}: the model's states overflow",
                    bad / n
                ),
            ));
        }
        if !y.iter().any(|v| v.is_nan()) {
            model.log_likelihood(t, y, &self.x, &mut self.loglik_t)?;
            // -inf is an impossible particle (weight 0); NaN or +inf is no
            // density, and normalise would quietly read NaN as weight 0.
            if let Some(bad) = first_nan_or_plus_inf(&self.loglik_t) {
                return Err(Error::invalid(
                    "model",
                    format!(
                        "the log-likelihood of particle {bad} is {} at step {t}; \
                         it must be finite or -inf",
                        self.loglik_t[bad]
                    ),
                ));
            }
            for (lw, ll) in self.log_w.iter_mut().zip(&self.loglik_t) {
                *lw += ll;
            }
        }
        let norm = normalise(&self.log_w, &mut self.w);
        // log_w was normalised, so log_total is log sum_k W_{t-1}^k p(y_t|x_t^k).
        self.loglik += norm.log_total;
        self.ess = norm.ess;
        self.t += 1;
        Ok(StepReport {
            ess: norm.ess,
            resampled: did_resample,
            degenerate: norm.degenerate,
            loglik: self.loglik,
        })
    }
}

/// The index of the first non-finite value. The test is a branch-free pass
/// (which vectorises) and the search runs only when it fails: a scan that
/// exits early takes a branch per value.
fn first_non_finite(values: &[f64]) -> Option<usize> {
    if values.iter().fold(true, |ok, v| ok & v.is_finite()) {
        None
    } else {
        values.iter().position(|v| !v.is_finite())
    }
}

/// The index of the first NaN or +inf, tested as [`first_non_finite`] is.
fn first_nan_or_plus_inf(values: &[f64]) -> Option<usize> {
    let bad = |v: &f64| v.is_nan() | (*v == f64::INFINITY);
    if values.iter().fold(false, |any, v| any | bad(v)) {
        values.iter().position(bad)
    } else {
        None
    }
}

/// `dst` row i = `src` row `ancestors[i]`, rows of `n` values.
fn gather_rows(src: &[f64], ancestors: &[usize], n: usize, dst: &mut [f64]) {
    fn fixed<const N: usize>(src: &[f64], ancestors: &[usize], dst: &mut [f64]) {
        for (d, &a) in dst.chunks_exact_mut(N).zip(ancestors) {
            let row: &[f64; N] = src[a * N..(a + 1) * N].try_into().expect("N values");
            d.copy_from_slice(row);
        }
    }
    // Small rows: a copy of fixed length, not a call to memmove per particle.
    match n {
        1 => fixed::<1>(src, ancestors, dst),
        2 => fixed::<2>(src, ancestors, dst),
        3 => fixed::<3>(src, ancestors, dst),
        4 => fixed::<4>(src, ancestors, dst),
        _ => {
            for (d, &a) in dst.chunks_exact_mut(n).zip(ancestors) {
                d.copy_from_slice(&src[a * n..(a + 1) * n]);
            }
        }
    }
}

/// Appends the weighted mean and covariance of the row-major particles `x`.
fn push_moments(x: &[f64], w: &[f64], n: usize, out: &mut FilterOutput) {
    // Small dimensions: loops of fixed length, unrolled into registers, with
    // the arithmetic (and so every bit) of `push_moments_general`.
    match n {
        1 => return push_moments_fixed::<1>(x, w, out),
        2 => return push_moments_fixed::<2>(x, w, out),
        3 => return push_moments_fixed::<3>(x, w, out),
        4 => return push_moments_fixed::<4>(x, w, out),
        _ => {}
    }
    push_moments_general(x, w, n, out);
}

/// [`push_moments`] for any dimension.
fn push_moments_general(x: &[f64], w: &[f64], n: usize, out: &mut FilterOutput) {
    let mut mean = vec![0.0; n];
    for (row, &wk) in x.chunks_exact(n).zip(w) {
        for (m, v) in mean.iter_mut().zip(row) {
            *m += wk * v;
        }
    }
    let mut cov = vec![0.0; n * n];
    for (row, &wk) in x.chunks_exact(n).zip(w) {
        for i in 0..n {
            let di = row[i] - mean[i];
            for j in 0..=i {
                cov[i * n + j] += wk * di * (row[j] - mean[j]);
            }
        }
    }
    for i in 0..n {
        for j in 0..i {
            cov[j * n + i] = cov[i * n + j];
        }
    }
    out.mean.extend_from_slice(&mean);
    out.cov.extend_from_slice(&cov);
}

/// [`push_moments`] for `N` states.
// Triangular index loops, as in the general version (which they must match
// bit for bit), read more plainly than iterator chains here.
#[allow(clippy::needless_range_loop)]
fn push_moments_fixed<const N: usize>(x: &[f64], w: &[f64], out: &mut FilterOutput) {
    let mut mean = [0.0; N];
    for (row, &wk) in x.chunks_exact(N).zip(w) {
        for (m, v) in mean.iter_mut().zip(row) {
            *m += wk * v;
        }
    }
    let mut cov = [[0.0; N]; N];
    for (row, &wk) in x.chunks_exact(N).zip(w) {
        for i in 0..N {
            let di = row[i] - mean[i];
            for j in 0..=i {
                cov[i][j] += wk * di * (row[j] - mean[j]);
            }
        }
    }
    for i in 0..N {
        for j in 0..i {
            cov[j][i] = cov[i][j];
        }
    }
    out.mean.extend_from_slice(&mean);
    for row in &cov {
        out.cov.extend_from_slice(row);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    fn empty(n: usize) -> FilterOutput {
        FilterOutput {
            steps: 0,
            state_dim: n,
            mean: vec![],
            cov: vec![],
            loglik: 0.0,
        }
    }

    /// The fixed-size moments and gather for small dimensions must give the
    /// general loops' bits.
    #[test]
    fn fixed_dimension_loops_match_the_general_ones_bit_for_bit() {
        let mut r = rng::from_seed(3);
        for n in 1..=6 {
            let k = 41;
            let x: Vec<f64> = (0..k * n).map(|_| r.random::<f64>() * 10.0 - 5.0).collect();
            let w: Vec<f64> = (0..k).map(|_| r.random::<f64>() / k as f64).collect();
            let (mut a, mut b) = (empty(n), empty(n));
            push_moments(&x, &w, n, &mut a);
            push_moments_general(&x, &w, n, &mut b);
            assert_eq!((a.mean, a.cov), (b.mean, b.cov), "n = {n}");
            let ancestors: Vec<usize> = (0..k).map(|_| r.random_range(0..k)).collect();
            let mut dst = vec![0.0; k * n];
            gather_rows(&x, &ancestors, n, &mut dst);
            for (i, &a) in ancestors.iter().enumerate() {
                assert_eq!(dst[i * n..(i + 1) * n], x[a * n..(a + 1) * n]);
            }
        }
    }
}
