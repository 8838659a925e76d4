//! The likelihood-sharing filter of Saito & Kobayashi (WCECS 2013), section IV.
//!
//! Several sets of K scalar particles share one vector of weights. Set 0 is
//! observed (the paper's `x̂`, the pole angle `φ̂`); sets 1.. are hidden (the
//! paper's `ẑ`, the force `f̂`). The paper's steps, and where each one happens:
//!
//! 1. **Initial setting**: every set is drawn uniformly in its range
//!    (eqs 7-8 give `[0, 0.5]` for `φ̂` and `[0, 10]` for `f̂`).      [`SharedLikelihoodFilter::new`]
//! 2. **Prediction**: Gaussian random-walk noise, each set with its own
//!    standard deviation (eq 1 with `F = I`).
//! 3. **Sorting**: every set is sorted ascending, independently of the others.
//!    Afterwards the sets are *rank-aligned*: particle k of each set is that set's
//!    k-th smallest value.
//! 4. **Observation**: `y` observes set 0 only.
//! 5. **Likelihood**: `π_k = p(y | x̂_k) = N(y; x̂_k, σ_y²)`.
//! 6. **Likelihood sharing**: particle k of every hidden set gets the same
//!    weight `π_k`. Here this is literal and free: all sets index one weight vector.
//! 7. **Resampling**: all sets are resampled with one ancestor vector.
//! 8. **Update**: `t → t + 1`, back to step 2.
//!
//! The estimate of each set is its weighted mean after step 6 and before step 7.
//!
//! # What the implementation does to be fast (never skipping a step)
//!
//! * The ancestors of step 7 are drawn at the end of a step, but the gather
//!   `x ← x[a]` is fused with the next step's prediction:
//!   `x'_i = x_{a_i} + σ ε_i` in one pass. Between steps, [`particles`] and
//!   [`weights`] therefore describe the same weighted set: the sorted particles of
//!   the last step and their weights (the filtering distribution at t).
//! * Every resampling scheme returns non-decreasing ancestors, so a sorted set
//!   stays sorted through step 7. The sets are still sorted again in step 3
//!   after the noise of step 2, every step.
//! * Set 0 is sorted, so the largest log-weight (needed for the log-sum-exp
//!   normalisation) sits at the particle nearest `y`: a binary search finds it.
//!   Weights are then `exp(lw_k - max)`, accumulated together with the weighted
//!   sums of every set in one pass, and normalised lazily.
//!
//! [`particles`]: SharedLikelihoodFilter::particles
//! [`weights`]: SharedLikelihoodFilter::weights
//!
//! # Missing and bad observations
//!
//! A NaN observation is missing: the particles are predicted and sorted (steps
//! 2-3), the weights stay uniform, and nothing is resampled. An infinite
//! observation is an error and changes nothing.

use rand_distr::{Distribution, StandardNormal, Uniform};

use super::exp::gaussian_weights;
use super::resample::{resample_with_total, Scheme};
use super::sort::{self, SortScratch};
use crate::check::Check;
use crate::rng::{self, Rng};
use crate::{error, Error, Result};

/// Half-width, in process standard deviations, of the sort's bounds around the
/// gathered values when the first sort pass is fused into the noise loop. The
/// largest of 10^6 normal draws exceeds 5 σ about once in three steps.
const FUSED_BOUND_SIGMAS: f64 = 6.0;

/// The largest magnitude accepted for range bounds and standard deviations
/// (and the inverse of the smallest observation standard deviation). Inside
/// it, particle values stay finite for any practical number of steps (a random
/// walk of step 1e100 needs 1e400 steps to overflow) and `(y - x) / σ_y` is
/// never `inf · 0`, so no output can be NaN.
pub const MAX_MAGNITUDE: f64 = 1e100;

/// Settings of a [`SharedLikelihoodFilter`]. [`Default`] gives the paper's setting.
#[derive(Debug, Clone, PartialEq)]
pub struct SharedConfig {
    /// Particles per set, K >= 1. Default 500 (section V-D).
    pub n_particles: usize,
    /// The initial range `[low, high]` of each set; set 0 is observed. At least
    /// two sets. Default `[(0.0, 0.5), (0.0, 10.0)]`: eqs (7)-(8), `φ̂` in rad and
    /// `f̂` in the paper's force units.
    pub ranges: Vec<(f64, f64)>,
    /// The random-walk standard deviation of each set, per step (step 2). Default
    /// `[0.01, 0.2]`: 2 % of each default range's width, enough to follow a pole
    /// angle that moves a few hundredths of a radian per control step. The paper
    /// gives no value.
    pub process_std: Vec<f64>,
    /// The standard deviation of the Gaussian likelihood of step 5, in the
    /// observation's units. Default 0.02 (about 1 degree). The paper gives no value.
    pub observation_std: f64,
    /// The resampling scheme of step 7. Default systematic.
    pub scheme: Scheme,
}

impl Default for SharedConfig {
    fn default() -> Self {
        Self {
            n_particles: 500,
            ranges: vec![(0.0, 0.5), (0.0, 10.0)],
            process_std: vec![0.01, 0.2],
            observation_std: 0.02,
            scheme: Scheme::Systematic,
        }
    }
}

impl SharedConfig {
    /// K's rule: at least one particle, and ancestor indices are 32-bit.
    pub const N_PARTICLES: Check = Check::Count(1, u32::MAX as usize);
    /// Each initial range's rule.
    pub const RANGE: Check = Check::OrderedWithin(MAX_MAGNITUDE);
    /// Each set's process noise's rule.
    pub const PROCESS_STD: Check = Check::Within(0.0, MAX_MAGNITUDE);
    /// σ_y's rule.
    pub const OBSERVATION_STD: Check = Check::Within(1.0 / MAX_MAGNITUDE, MAX_MAGNITUDE);

    /// Validates every field, naming the one at fault.
    pub fn validate(&self) -> Result<()> {
        Self::N_PARTICLES.count("n_particles", self.n_particles)?;
        if self.ranges.len() < 2 {
            return Err(Error::shape(
                "ranges",
                format!(
                    "needs one observed set and at least one hidden set, got {} range(s)",
                    self.ranges.len()
                ),
            ));
        }
        for (i, &range) in self.ranges.iter().enumerate() {
            Self::RANGE.pair(&format!("ranges[{i}]"), range)?;
        }
        if self.process_std.len() != self.ranges.len() {
            return Err(Error::shape(
                "process_std",
                format!(
                    "needs one value per set ({}), got {}",
                    self.ranges.len(),
                    self.process_std.len()
                ),
            ));
        }
        Self::PROCESS_STD.each("process_std", &self.process_std)?;
        Self::OBSERVATION_STD.float("observation_std", self.observation_std)?;
        error::checked_size("n_particles", self.n_particles, self.ranges.len() * 16)?;
        Ok(())
    }

    /// The number of sets (observed plus hidden).
    pub fn n_sets(&self) -> usize {
        self.ranges.len()
    }
}

/// Settings as a user gives them, each `None` to take its default:
/// [`SharedOptions::into_config`] fills them in by one rule.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SharedOptions {
    /// K; default [`SharedConfig::default`]'s.
    pub n_particles: Option<usize>,
    /// The initial ranges; default [`SharedConfig::default`]'s.
    pub ranges: Option<Vec<(f64, f64)>>,
    /// The process noise of each set; see [`SharedOptions::into_config`].
    pub process_std: Option<Vec<f64>>,
    /// σ_y; default [`SharedConfig::default`]'s.
    pub observation_std: Option<f64>,
    /// The resampling scheme; default [`SharedConfig::default`]'s.
    pub scheme: Option<Scheme>,
}

impl SharedOptions {
    /// The validated settings: each `None` takes [`SharedConfig::default`]'s
    /// value, except that the default process noise exists only for as many
    /// sets as the default has. Other sets need noise levels of their own, so
    /// for them `process_std` must be given.
    ///
    /// # Errors
    /// As [`SharedConfig::validate`], and if `process_std` is missing for a
    /// number of sets the default does not have.
    pub fn into_config(self) -> Result<SharedConfig> {
        let defaults = SharedConfig::default();
        let ranges = self.ranges.unwrap_or(defaults.ranges);
        let process_std = match self.process_std {
            Some(p) => p,
            // Fewer than two ranges are the ranges' fault: `validate` says so.
            None if ranges.len() == defaults.process_std.len() || ranges.len() < 2 => {
                defaults.process_std
            }
            None => {
                return Err(Error::invalid(
                    "process_std",
                    format!(
                        "must be given for {} ranges (the default has {})",
                        ranges.len(),
                        defaults.process_std.len()
                    ),
                ))
            }
        };
        let config = SharedConfig {
            n_particles: self.n_particles.unwrap_or(defaults.n_particles),
            ranges,
            process_std,
            observation_std: self.observation_std.unwrap_or(defaults.observation_std),
            scheme: self.scheme.unwrap_or(defaults.scheme),
        };
        config.validate()?;
        Ok(config)
    }
}

/// What a [`SharedLikelihoodFilter`] carries from one step to the next beyond
/// its settings. A filter saved with [`SharedLikelihoodFilter::state`] and
/// rebuilt by [`SharedLikelihoodFilter::from_state`] continues bit for bit.
#[derive(Debug, Clone, PartialEq)]
pub struct SharedState {
    /// `sets[s][k]`: particle k of set s, as [`SharedLikelihoodFilter::particles`].
    pub sets: Vec<Vec<f64>>,
    /// The particles' unnormalised weights (their sum, in index order, is the
    /// normaliser of [`SharedLikelihoodFilter::weights`]).
    pub weights: Vec<f64>,
    /// Step 7's ancestors when they are drawn but not yet applied (the gather
    /// is fused into the next prediction), else `None`.
    pub ancestors: Option<Vec<u32>>,
    /// The estimate of each set at the last step.
    pub estimate: Vec<f64>,
    /// The log-likelihood estimate so far.
    pub loglik: f64,
    /// Steps taken.
    pub steps: u64,
    /// The generator's state.
    pub rng: rng::State,
}

/// The filter of section IV. See the module documentation for the steps.
#[derive(Debug, Clone)]
pub struct SharedLikelihoodFilter {
    config: SharedConfig,
    /// `sets[s][k]`: particle k of set s. Sorted ascending after every step.
    sets: Vec<Vec<f64>>,
    /// Unnormalised weights of the current particles; they sum to `weight_total`.
    /// Dead from the start of a step until step 5 recomputes them, so in between
    /// this buffer receives the predicted values and is each sort's second buffer.
    weights: Vec<f64>,
    weight_total: f64,
    /// Index of the last positive weight.
    last_positive: usize,
    /// Step 7's ancestors, applied at the next prediction when `pending` is set.
    /// 32-bit (K <= u32::MAX is checked): at K = 10^6 that keeps 4 MB out of
    /// the step's working set.
    ancestors: Vec<u32>,
    pending: bool,
    sort_scratch: SortScratch,
    estimate: Vec<f64>,
    loglik: f64,
    steps: u64,
    rng: Rng,
}

impl SharedLikelihoodFilter {
    /// Validates `config` and performs step 1, drawing from the stream of `seed`.
    pub fn new(config: SharedConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let k = config.n_particles;
        let mut rng = rng::from_seed(seed);
        let mut sets = Vec::with_capacity(config.n_sets());
        for &(low, high) in &config.ranges {
            let mut set = error::try_vec("n_particles", k, low)?;
            if low < high {
                // Validated: low < high, both finite and within MAX_MAGNITUDE, so
                // the width is finite and the distribution exists.
                let u = Uniform::new_inclusive(low, high).map_err(|e| {
                    Error::invalid("ranges", format!("cannot sample [{low}, {high}]: {e}"))
                })?;
                set.iter_mut().for_each(|v| *v = u.sample(&mut rng));
            }
            sets.push(set);
        }
        let estimate = sets.iter().map(|s| mean(s)).collect();
        let mut sort_scratch = SortScratch::default();
        sort_scratch
            .reserve(k)
            .map_err(|e| e.renamed("n_particles"))?;
        Ok(Self {
            sets,
            weights: error::try_vec("n_particles", k, 1.0)?,
            weight_total: k as f64,
            last_positive: k - 1,
            ancestors: error::try_vec("n_particles", k, 0)?,
            pending: false,
            sort_scratch,
            estimate,
            loglik: 0.0,
            steps: 0,
            rng,
            config,
        })
    }

    /// The settings.
    pub fn config(&self) -> &SharedConfig {
        &self.config
    }

    /// Particles per set.
    pub fn n_particles(&self) -> usize {
        self.config.n_particles
    }

    /// Number of sets.
    pub fn n_sets(&self) -> usize {
        self.sets.len()
    }

    /// The current particles, `sets[s][k]`. After a step, every set is sorted
    /// ascending and [`Self::weights`] gives their weights.
    pub fn particles(&self) -> &[Vec<f64>] {
        &self.sets
    }

    /// The normalised weights of [`Self::particles`] (uniform before the first
    /// step and after a missing observation).
    pub fn weights(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.n_particles()];
        self.weights_into(&mut out);
        out
    }

    /// Writes [`Self::weights`] into `out`, of length K: for callers that
    /// allocate the output themselves (fallibly, or as a numpy array).
    ///
    /// # Panics
    /// If `out` does not have K values (a programming error).
    pub fn weights_into(&self, out: &mut [f64]) {
        assert_eq!(out.len(), self.weights.len());
        let inv = 1.0 / self.weight_total;
        for (o, w) in out.iter_mut().zip(&self.weights) {
            *o = w * inv;
        }
    }

    /// The filter's state between steps (see [`SharedState`]).
    ///
    /// # Errors
    /// If the copy cannot be allocated.
    pub fn state(&self) -> Result<SharedState> {
        let ancestors = if self.pending {
            Some(try_copy(&self.ancestors)?)
        } else {
            None
        };
        Ok(SharedState {
            sets: self
                .sets
                .iter()
                .map(|s| try_copy(s))
                .collect::<Result<_>>()?,
            weights: try_copy(&self.weights)?,
            ancestors,
            estimate: self.estimate.clone(),
            loglik: self.loglik,
            steps: self.steps,
            rng: rng::state(&self.rng),
        })
    }

    /// The filter with settings `config` in state `state`: the inverse of
    /// [`Self::state`]. Whatever `state` holds is checked (it may come from a
    /// file), so that a restored filter has every invariant a running one has.
    ///
    /// # Errors
    /// If `config` is invalid, or `state` does not fit it: a set or the weights
    /// of another length than K, a non-finite particle or estimate, weights
    /// that are negative or sum to zero, an ancestor outside `0..K` or out of
    /// order, a NaN or `+inf` log-likelihood, or the all-zero generator state.
    pub fn from_state(config: SharedConfig, state: SharedState) -> Result<Self> {
        config.validate()?;
        let k = config.n_particles;
        let n_sets = config.n_sets();
        if state.sets.len() != n_sets || state.sets.iter().any(|s| s.len() != k) {
            return Err(Error::shape(
                "state.sets",
                format!(
                    "expected {n_sets} sets of {k} particles, got {} sets of lengths {:?}",
                    state.sets.len(),
                    state.sets.iter().map(Vec::len).collect::<Vec<_>>()
                ),
            ));
        }
        for (i, set) in state.sets.iter().enumerate() {
            if let Some(j) = set.iter().position(|v| !v.is_finite()) {
                return Err(Error::invalid(
                    format!("state.sets[{i}]"),
                    format!("particles must be finite, got {} at index {j}", set[j]),
                ));
            }
        }
        if state.weights.len() != k {
            return Err(Error::shape(
                "state.weights",
                format!("expected {k} weights, got {}", state.weights.len()),
            ));
        }
        super::weights::check_weights("state.weights", &state.weights)?;
        // The normaliser as `weigh` sums it, in index order, so that the
        // restored weights are the saved ones bit for bit.
        let weight_total = state.weights.iter().fold(0.0, |t, &w| t + w);
        let last_positive = state.weights.iter().rposition(|&w| w > 0.0).unwrap_or(0);
        let pending = state.ancestors.is_some();
        let ancestors = match state.ancestors {
            Some(a) => {
                if a.len() != k {
                    return Err(Error::shape(
                        "state.ancestors",
                        format!("expected {k} ancestors, got {}", a.len()),
                    ));
                }
                // Every scheme draws non-decreasing indices; the gather relies
                // on them lying in 0..K.
                if let Some(i) = (0..k).find(|&i| a[i] as usize >= k || (i > 0 && a[i] < a[i - 1]))
                {
                    return Err(Error::invalid(
                        "state.ancestors",
                        format!(
                            "must be non-decreasing indices in [0, {k}), got {} at index {i}",
                            a[i]
                        ),
                    ));
                }
                a
            }
            None => error::try_vec("n_particles", k, 0)?,
        };
        if state.estimate.len() != n_sets {
            return Err(Error::shape(
                "state.estimate",
                format!("expected {n_sets} values, got {}", state.estimate.len()),
            ));
        }
        if let Some(v) = state.estimate.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "state.estimate",
                format!("must be finite, got {v}"),
            ));
        }
        // -inf records an observation impossible under every particle.
        if state.loglik.is_nan() || state.loglik == f64::INFINITY {
            return Err(Error::invalid(
                "state.loglik",
                format!("must be finite or -inf, got {}", state.loglik),
            ));
        }
        let rng = rng::from_state(state.rng).map_err(|e| e.renamed("state.rng"))?;
        let mut sort_scratch = SortScratch::default();
        sort_scratch
            .reserve(k)
            .map_err(|e| e.renamed("n_particles"))?;
        Ok(Self {
            sets: state.sets,
            weights: state.weights,
            weight_total,
            last_positive,
            ancestors,
            pending,
            sort_scratch,
            estimate: state.estimate,
            loglik: state.loglik,
            steps: state.steps,
            rng,
            config,
        })
    }

    /// The estimate of each set at the last step: its weighted mean before resampling.
    pub fn estimate(&self) -> &[f64] {
        &self.estimate
    }

    /// The log-likelihood estimate `sum_t log (1/K) sum_k N(y_t; x̂_t^k, σ_y²)`
    /// of the observations so far.
    pub fn loglik(&self) -> f64 {
        self.loglik
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// One pass of steps 2-7 for observation `y` (NaN: missing). Returns the
    /// estimate of every set.
    ///
    /// # Errors
    /// If `y` is infinite; the filter is then unchanged. If multinomial or
    /// residual resampling cannot allocate its O(K) buffers; the filter is then
    /// left mid-step and should be dropped.
    pub fn step(&mut self, y: f64) -> Result<&[f64]> {
        if y.is_infinite() {
            return Err(Error::invalid(
                "y",
                format!("observation must be finite or NaN (missing), got {y}"),
            ));
        }
        self.step_unchecked(y)?;
        Ok(&self.estimate)
    }

    /// Runs [`Self::step`] over every observation of `ys`, writing the estimates
    /// row-major `(T, n_sets)` into a new vector. Identical, bit for bit, to calling
    /// `step` in a loop.
    ///
    /// # Errors
    /// If any observation is infinite; nothing runs then.
    pub fn run(&mut self, ys: &[f64]) -> Result<Vec<f64>> {
        check_observations(ys)?;
        let len = error::checked_size("ys", ys.len(), self.n_sets())?;
        let mut out = error::try_vec("ys", 0, 0.0)?;
        out.try_reserve_exact(len).map_err(|_| {
            Error::invalid(
                "ys",
                format!("the estimates need {len} values, more memory than can be allocated"),
            )
        })?;
        for &y in ys {
            self.step_unchecked(y)?;
            out.extend_from_slice(&self.estimate);
        }
        Ok(out)
    }

    fn step_unchecked(&mut self, y: f64) -> Result<()> {
        self.predict_and_sort();
        if y.is_nan() {
            self.weights.fill(1.0);
            self.weight_total = self.n_particles() as f64;
            self.last_positive = self.n_particles() - 1;
            for (e, set) in self.estimate.iter_mut().zip(&self.sets) {
                *e = mean(set);
            }
        } else {
            self.weigh(y);
            // Step 7: draw the ancestors; the gather happens in the next predict.
            resample_with_total(
                self.config.scheme,
                &self.weights,
                self.weight_total,
                self.last_positive,
                &mut self.rng,
                &mut self.ancestors,
            )?;
            self.pending = true;
        }
        self.steps += 1;
        Ok(())
    }

    /// Steps 2 and 3: the random walk, fused with the gather of the previous
    /// step's step 7, then the sort. (Bucketing inside the sampling loop, on
    /// bounds known in advance, was measured slower for small sets: it keeps the
    /// sampler's loop from being scheduled well. See `benches/README.md`.)
    ///
    /// Memory: the weights are dead until step 5 recomputes them, so their buffer
    /// receives each set's predicted values (the gather cannot be done in place)
    /// and then serves as its sort's second buffer. A step works in n_sets + 1
    /// arrays of K values plus the ancestors: at K = 10^6 that keeps the working
    /// set near 30 MB, where 52 MB spilled out of this machine's share of cache.
    fn predict_and_sort(&mut self) {
        let normal = StandardNormal;
        let k = self.n_particles();
        let free = &mut self.weights;
        // The generator's state in a local for the loops: through `self` the
        // compiler must assume each store of a value may overwrite it, and
        // writes it back and reloads it for every draw (profiled at K = 500).
        let mut rng = self.rng.clone();
        for (set, &std) in self.sets.iter_mut().zip(&self.config.process_std) {
            if self.pending && k > sort::LEVEL2 {
                // Large sets: the sort's first pass runs inside the noise loop,
                // on bounds known before the draws (the gathered values are
                // sorted, so they span [set[a_0], set[a_{K-1}]], and the noise
                // adds a few σ; a value beyond is clamped into an end bucket,
                // which costs speed, never order). That saves two passes over
                // memory; for sets that fit in cache it is slower (it crowds the
                // sampler's loop), so small sets take the path below.
                let lo = set[self.ancestors[0] as usize] - FUSED_BOUND_SIGMAS * std;
                let hi = set[self.ancestors[k - 1] as usize] + FUSED_BOUND_SIGMAS * std;
                let plan = self.sort_scratch.begin(k, lo, hi);
                let gathered = free.iter_mut().zip(&self.ancestors);
                if let Some((ids, counts)) = self.sort_scratch.tallies(&plan) {
                    for ((dst, &a), id) in gathered.zip(ids) {
                        let e: f64 = normal.sample(&mut rng);
                        let v = set[a as usize] + std * e;
                        *dst = v;
                        plan.tally(id, counts, v);
                    }
                } else {
                    for (dst, &a) in gathered {
                        let e: f64 = normal.sample(&mut rng);
                        *dst = set[a as usize] + std * e;
                    }
                }
                std::mem::swap(set, free);
                self.sort_scratch.finish(&plan, set, free);
                continue;
            }
            if self.pending {
                for (dst, &a) in free.iter_mut().zip(&self.ancestors) {
                    let e: f64 = normal.sample(&mut rng);
                    *dst = set[a as usize] + std * e;
                }
                std::mem::swap(set, free);
            } else {
                for v in set.iter_mut() {
                    let e: f64 = normal.sample(&mut rng);
                    *v += std * e;
                }
            }
            sort::sort_ascending(set, &mut self.sort_scratch, free);
        }
        self.rng = rng;
        self.pending = false;
    }

    /// Steps 4-6: the Gaussian likelihood of `y` under set 0, shared by index
    /// with every hidden set, and the weighted means.
    fn weigh(&mut self, y: f64) {
        let observed = &self.sets[0];
        // σ_y lies in [1e-100, 1e100], so 1/σ_y is finite and non-zero, and
        // z = (y - x)/σ_y is finite or ±inf, never NaN.
        let inv_sigma = 1.0 / self.config.observation_std;
        // Set 0 is sorted: the nearest particle to y has the largest log-weight.
        let nearest = nearest_sorted(observed, y);
        let z = (y - nearest) * inv_sigma;
        let max_lw = -0.5 * z * z;
        if max_lw == f64::NEG_INFINITY {
            // Even the nearest particle's log-likelihood overflows (|y - x| beyond
            // about 1e154 σ): every log-weight is -inf. As `weights::normalise`
            // does, fall back to uniform weights and record an impossible
            // observation in the log-likelihood, rather than exp(-inf + inf) = NaN.
            self.weights.fill(1.0);
            self.weight_total = self.n_particles() as f64;
            self.last_positive = self.n_particles() - 1;
            for (e, set) in self.estimate.iter_mut().zip(&self.sets) {
                *e = mean(set);
            }
            self.loglik = f64::NEG_INFINITY;
            return;
        }
        // Step 5: w_k = exp(lw_k - max), in a loop of its own that vectorises.
        gaussian_weights(&mut self.weights, observed, y, inv_sigma, max_lw);
        // Their sum in index order (the resampling walk relies on that order),
        // and step 6: every set's weighted sum, the k-th particle of each set
        // carrying w_k; one pass for the usual two sets.
        let mut total = 0.0;
        let mut last = 0;
        if self.sets.len() == 2 {
            let (mut s0, mut s1) = (0.0, 0.0);
            let zipped = self.weights.iter().zip(observed).zip(&self.sets[1]);
            for (k, ((&w, &x), &z)) in zipped.enumerate() {
                total += w;
                s0 += w * x;
                s1 += w * z;
                last = if w > 0.0 { k } else { last };
            }
            self.estimate[0] = s0 / total;
            self.estimate[1] = s1 / total;
        } else {
            for (k, &w) in self.weights.iter().enumerate() {
                total += w;
                last = if w > 0.0 { k } else { last };
            }
            for (est, set) in self.estimate.iter_mut().zip(&self.sets) {
                let s: f64 = self.weights.iter().zip(set).map(|(w, v)| w * v).sum();
                *est = s / total;
            }
        }
        // total >= 1: the nearest particle contributes exp(0).
        self.weight_total = total;
        self.last_positive = last;
        let k = self.n_particles() as f64;
        let log_norm = -0.5 * (2.0 * std::f64::consts::PI).ln() - self.config.observation_std.ln();
        self.loglik += max_lw + total.ln() - k.ln() + log_norm;
    }
}

/// Checks a run's observations: each finite, or NaN for a missing one.
pub fn check_observations(ys: &[f64]) -> Result<()> {
    match ys.iter().position(|v| v.is_infinite()) {
        None => Ok(()),
        Some(t) => Err(Error::invalid(
            "ys",
            format!(
                "observation must be finite or NaN (missing), got {} at index {t}",
                ys[t]
            ),
        )),
    }
}

/// The element of the sorted, non-empty `sorted` nearest to `y`.
fn nearest_sorted(sorted: &[f64], y: f64) -> f64 {
    let i = sorted.partition_point(|&v| v < y);
    match (i.checked_sub(1).map(|j| sorted[j]), sorted.get(i)) {
        (Some(lo), Some(&hi)) => {
            if y - lo <= hi - y {
                lo
            } else {
                hi
            }
        }
        (Some(lo), None) => lo,
        (None, Some(&hi)) => hi,
        (None, None) => y,
    }
}

/// A copy of `v`, or an error when its memory cannot be had (an infallible
/// allocation would abort the process).
fn try_copy<T: Copy>(v: &[T]) -> Result<Vec<T>> {
    let mut out = Vec::new();
    out.try_reserve_exact(v.len()).map_err(|_| {
        Error::invalid(
            "n_particles",
            format!("a copy of {} values cannot be allocated", v.len()),
        )
    })?;
    out.extend_from_slice(v);
    Ok(out)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_sorted_finds_the_closest() {
        let s = [0.0, 1.0, 2.0, 4.0];
        assert_eq!(nearest_sorted(&s, -3.0), 0.0);
        assert_eq!(nearest_sorted(&s, 2.9), 2.0);
        assert_eq!(nearest_sorted(&s, 3.1), 4.0);
        assert_eq!(nearest_sorted(&s, 9.0), 4.0);
        assert_eq!(nearest_sorted(&s, 1.0), 1.0);
    }
}
