//! The bootstrap filter over a [`CompiledModel`]: the steps of
//! [`run_batched`](super::run_batched) (resample, predict, weigh, normalise,
//! moments, log-likelihood), fused into two passes a step over fixed blocks
//! of particles, each pass split across threads.
//!
//! # The partition, and why results do not depend on the thread count
//!
//! The particles are cut into blocks of [`BLOCK`] (the last one shorter): a
//! partition that depends on K alone. Each block draws its noise from its own
//! generator, keyed by (seed, step, block) ([`rng::keyed`]); every sum (the
//! weights' total and squares, the moments) is taken within a block in index
//! order and then over the blocks in block order; a cumulative weight is its
//! block's running sum, scaled and offset by the blocks before it. However
//! many threads run the blocks, and in whatever order, every value is
//! computed by the same operations: 1, 2 or N threads give the same bits.
//! With K <= [`BLOCK`] there is one block and no thread is used.
//!
//! # What a step does
//!
//! 1. **Resample** (when the last step's ESS asks for it), per output block:
//!    the weight block that holds its first position (bisection of the
//!    blocks' ends), the walk from that block's start, and the copy of each
//!    ancestor's row. Systematic and stratified resampling run so; multinomial
//!    and residual resampling choose the ancestors in one sequential pass
//!    (their uniforms are sorted over the whole array) before the parallel
//!    copy.
//! 2. **Predict and weigh**, per block: the block's normals and uniforms, the
//!    transition (the initial draw at step 0), the check that every state is
//!    finite, the log-likelihood (not for a missing row, one holding a NaN),
//!    its check (finite or -inf), the log-weights and the block's largest
//!    `max_b`; then `w = exp(lw - max_b)` (the crate's exp), the sums of `w`
//!    and `w^2`, and the first and second moments of the states about a pivot
//!    (the last step's mean).
//!
//! Between the passes, on the calling thread: the blocks' scales
//! `exp(max_b - max)`, the total, the ESS, the log-likelihood increment and
//! the moments (`mean = c + E[x - c]`, `cov = E[(x - c)(x - c)^T] - (mean -
//! c)(mean - c)^T`; taken again about the mean, in a pass of its own, when the
//! mean lies more than 100 standard deviations from the pivot, where that
//! formula would lose the variance's digits).
//!
//! The weights are kept unnormalised with their total: the moments divide by
//! it once, and resampling scales its positions by it. The log-likelihood
//! estimate, the ESS and the moments are those of
//! [`run_batched`](super::run_batched) up to rounding (a variance to some 1e4
//! ulps: see the pivot); the noise differs (the Rust models there draw from
//! one sequential stream).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::ThreadPool;

use super::bootstrap::{BootstrapConfig, BootstrapOutput, StepReport};
use super::exp::{exp_nonpositive, shifted_exp};
use super::resample::{resample, Scheme};
use crate::model::compiled::{CallbackFailure, CompiledError, CompiledModel, Method};
use crate::model::{self, check_observations, FilterOutput};
use crate::{error, rng, Error, Result};

/// Particles a block: the unit of work of a thread, and of the partition
/// that makes results independent of the thread count. About 2048 particles'
/// callbacks take tens of µs, well above a task's cost in rayon.
pub const BLOCK: usize = 2048;

/// The streams of the run's seed: the initial draw's noise, the transitions'
/// noise, the resampling's uniforms.
const INITIAL_STREAM: u32 = 1;
const NOISE_STREAM: u32 = 2;
const RESAMPLE_STREAM: u32 = 3;

/// Where a run's blocks run.
#[derive(Clone)]
pub enum Threads {
    /// On the calling thread.
    One,
    /// On this pool.
    Pool(Arc<ThreadPool>),
}

impl Threads {
    /// `threads` threads (None: one a core). The pools are the crate's, kept
    /// across runs and rebuilt in a forked child (rayon's global pool is
    /// not: its threads do not survive a fork).
    ///
    /// # Errors
    /// If `threads` is outside `[1, MAX_THREADS]` or the pool cannot start.
    pub fn new(threads: Option<usize>) -> Result<Self> {
        let n = threads.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map_or(1, std::num::NonZeroUsize::get)
                .min(crate::pool::MAX_THREADS)
        });
        Ok(match n {
            1 => Threads::One,
            n => Threads::Pool(crate::pool::pool_of(n)?),
        })
    }

    /// How many threads run the blocks.
    pub fn count(&self) -> usize {
        match self {
            Threads::One => 1,
            Threads::Pool(pool) => pool.current_num_threads(),
        }
    }

    /// `f` on these threads: the blocks of every [`Self::map`] inside it run
    /// on this pool, whose threads stay awake between the passes of a step
    /// (a pass begun from outside the pool would wake them each time).
    fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match self {
            Threads::One => f(),
            Threads::Pool(pool) => pool.install(f),
        }
    }

    /// `f(b, item)` for each block's item, in order: on the calling thread
    /// for one block or one thread, else on every thread of the pool at once
    /// (rayon's broadcast, which reaches each thread directly rather than
    /// through work stealing). Thread i owns the i-th of as many contiguous
    /// runs of blocks and takes them first, in order, so that a block's
    /// particles stay in the same core's cache from pass to pass; a thread
    /// that finishes its run then takes blocks left in the others' runs, so
    /// that a thread slowed by the machine's other load holds the rest up
    /// for one block at most. Which thread takes a block changes nothing in
    /// its result.
    fn map<T: Send, R: Send>(&self, items: Vec<T>, f: impl Fn(usize, T) -> R + Sync) -> Vec<R> {
        let pool = match self {
            Threads::Pool(pool) if items.len() > 1 => pool,
            _ => {
                return items
                    .into_iter()
                    .enumerate()
                    .map(|(b, i)| f(b, i))
                    .collect()
            }
        };
        let (nb, n) = (items.len(), pool.current_num_threads());
        let slots: Vec<Mutex<(Option<T>, Option<R>)>> = items
            .into_iter()
            .map(|item| Mutex::new((Some(item), None)))
            .collect();
        // Run i: blocks [i nb / n, (i + 1) nb / n); next[i] its next block.
        let ends: Vec<usize> = (1..=n).map(|i| i * nb / n).collect();
        let next: Vec<AtomicUsize> = (0..n).map(|i| AtomicUsize::new(i * nb / n)).collect();
        pool.broadcast(|ctx| {
            let me = ctx.index();
            for run in (me..n).chain(0..me) {
                loop {
                    let b = next[run].fetch_add(1, Ordering::Relaxed);
                    if b >= ends[run] {
                        break;
                    }
                    let mut slot = slots[b].lock().unwrap_or_else(|e| e.into_inner());
                    if let Some(item) = slot.0.take() {
                        slot.1 = Some(f(b, item));
                    }
                }
            }
        });
        slots
            .into_iter()
            .map(|slot| {
                let (_, done) = slot.into_inner().unwrap_or_else(|e| e.into_inner());
                done.expect("every block is taken once")
            })
            .collect()
    }
}

/// What went wrong in a block, at its particle (row) or value index.
#[derive(Debug, Clone, Copy)]
enum Fault {
    /// The callback returned this status.
    Status(i64),
    /// The state value at this index of the block is not finite (this one).
    State(usize, f64),
    /// The log-likelihood of this row is NaN or +inf (this one).
    LogLikelihood(usize, f64),
}

/// Pass 2's result for a block.
#[derive(Default)]
struct Weighed {
    /// The block's largest log-weight.
    max: f64,
    /// The sums of `w = exp(lw - max)` and of `w^2` over the block.
    sum: f64,
    sum_sq: f64,
    /// The sums of `w (x - c)` and `w (x - c)(x - c)^T` over the block,
    /// about the step's pivot `c` (the lower triangle of the second).
    first: Vec<f64>,
    second: Vec<f64>,
    /// Whether some particle's log-likelihood is not -inf.
    any_possible: bool,
    fault: Option<(Method, Fault)>,
}

/// `$f::<D>(args)` for the state dimension `d`: loops of fixed length for
/// d <= 4 (unrolled into registers), `$f::<0>` (any length) beyond.
macro_rules! by_dimension {
    ($d:expr, $f:ident($($arg:expr),*)) => {
        match $d {
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            _ => $f::<0>($($arg),*),
        }
    };
}

/// The length of a row: `D`, or the slice's own when `D` is 0 (any length).
#[inline(always)]
fn row_len<const D: usize>(weighted: usize) -> usize {
    if D == 0 {
        weighted
    } else {
        D
    }
}

/// A block's sums in one pass: of `w` and `w^2` (returned), of `w (x - c)`
/// into `first` and of `w (x - c)(x - c)^T` into `second` (its lower
/// triangle), `c` the pivot.
// Triangular index loops read more plainly than iterator chains here.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn sum_block<const D: usize>(
    w: &[f64],
    x: &[f64],
    pivot: &[f64],
    first: &mut [f64],
    second: &mut [f64],
) -> (f64, f64) {
    let d = row_len::<D>(pivot.len());
    let (pivot, first, second) = (&pivot[..d], &mut first[..d], &mut second[..d * d]);
    let (mut sum, mut sum_sq) = (0.0, 0.0);
    let mut dev = [0.0; 4];
    let mut dev_any = vec![0.0; if D == 0 { d } else { 0 }];
    let dev: &mut [f64] = if D == 0 { &mut dev_any } else { &mut dev[..d] };
    for (wk, row) in w.iter().zip(x.chunks_exact(d)) {
        let wk = *wk;
        sum += wk;
        sum_sq += wk * wk;
        for i in 0..d {
            dev[i] = row[i] - pivot[i];
            first[i] += wk * dev[i];
        }
        for i in 0..d {
            let wi = wk * dev[i];
            for j in 0..=i {
                second[i * d + j] += wi * dev[j];
            }
        }
    }
    (sum, sum_sq)
}

/// `cov += sum w (x - mean)(x - mean)^T` over a block, the lower triangle.
// Triangular index loops read more plainly than iterator chains here.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn cov_block<const D: usize>(x: &[f64], w: &[f64], mean: &[f64], cov: &mut [f64]) {
    let d = row_len::<D>(mean.len());
    let mean = &mean[..d];
    let cov = &mut cov[..d * d];
    for (row, &wk) in x.chunks_exact(d).zip(w) {
        let row = &row[..d];
        for i in 0..d {
            let di = wk * (row[i] - mean[i]);
            for j in 0..=i {
                cov[i * d + j] += di * (row[j] - mean[j]);
            }
        }
    }
}

/// `dst` row `i` = `src` row `a`, rows of `D` values (of `d` when `D` is 0).
#[inline(always)]
fn copy_row<const D: usize>(src: &[f64], a: usize, dst: &mut [f64], i: usize, d: usize) {
    let d = row_len::<D>(d);
    dst[i * d..i * d + d].copy_from_slice(&src[a * d..a * d + d]);
}

/// The cumulative weights as the walk reads them: at j in block b,
/// `offsets[b] + scales[b] * (w[start of b] + ... + w[j])`, the running sum
/// taken from the block's start in index order (as `sum_block` sums it, so
/// that a block's last cumulative weight is the next block's offset, bit for
/// bit).
struct Walk<'a> {
    w: &'a [f64],
    offsets: &'a [f64],
    scales: &'a [f64],
    sums: &'a [f64],
    /// The last positive weight's index, which the walk never passes.
    last: usize,
}

/// Systematic or stratified resampling of one output block: for each of its
/// `rows` rows i, the first j whose cumulative weight exceeds `target(i)`
/// (non-decreasing in i; the last positive weight's index at most), its row
/// copied from `x` into row i of `dst`. The walk starts at the beginning of
/// the weight block that holds the first target (found by bisection of the
/// blocks' ends), so that its running sums are the block's own.
#[inline(always)]
fn walk_block<const D: usize>(
    walk: &Walk<'_>,
    x: &[f64],
    dst: &mut [f64],
    rows: usize,
    d: usize,
    mut target: impl FnMut(usize) -> f64,
) {
    let first = target(0);
    let end = |b: usize| walk.offsets[b] + walk.scales[b] * walk.sums[b];
    let (mut lo, mut hi) = (0, walk.offsets.len());
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if end(mid) <= first {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    let last = walk.last;
    let mut block = lo.min(last / BLOCK);
    let mut j = block * BLOCK;
    let (mut offset, mut scale) = (walk.offsets[block], walk.scales[block]);
    let mut running = walk.w[j];
    let mut cumulative = offset + scale * running;
    for i in 0..rows {
        let t = if i == 0 { first } else { target(i) };
        // Invariant: j is the first index whose cumulative weight exceeds
        // the previous target (or the last positive one).
        while j < last && cumulative <= t {
            j += 1;
            if j % BLOCK == 0 {
                block += 1;
                (offset, scale) = (walk.offsets[block], walk.scales[block]);
                running = 0.0;
            }
            running += walk.w[j];
            cumulative = offset + scale * running;
        }
        copy_row::<D>(x, j, dst, i, d);
    }
}

/// The largest of `values` (none NaN), in four lanes: the maximum is exact
/// in any order, and four lanes let the loop vectorise.
fn lane_max(values: &[f64]) -> f64 {
    let mut lanes = [f64::NEG_INFINITY; 4];
    let mut chunks = values.chunks_exact(4);
    for c in &mut chunks {
        for (m, &v) in lanes.iter_mut().zip(c) {
            *m = if v > *m { v } else { *m };
        }
    }
    let tail = chunks
        .remainder()
        .iter()
        .fold(f64::NEG_INFINITY, |m, &v| if v > m { v } else { m });
    lanes.iter().fold(tail, |m, &v| if v > m { v } else { m })
}

/// The generator of block `block` at step `step` in `stream`.
fn block_rng(seed: u64, stream: u32, step: usize, block: usize) -> rng::Rng {
    rng::keyed(seed, stream, ((step as u64) << 32) | block as u64)
}

/// A bootstrap run over a compiled model, a chunk of steps at a time (so that
/// a caller can check for an interrupt between chunks).
pub struct CompiledRun<'a> {
    model: &'a CompiledModel,
    config: BootstrapConfig,
    seed: u64,
    ys: &'a [f64],
    dy: usize,
    steps: usize,
    threads: Threads,
    k: usize,
    d: usize,
    x: Vec<f64>,
    x_prev: Vec<f64>,
    lw: Vec<f64>,
    /// `exp(lw - max_b)`, `max_b` the largest log-weight of the particle's
    /// block b; the particle's weight is `scales[b] * w`, with
    /// `scales[b] = exp(max_b - max)`.
    w: Vec<f64>,
    scales: Vec<f64>,
    /// The cumulative weight before each block, and each block's sum of `w`.
    offsets: Vec<f64>,
    sums: Vec<f64>,
    ancestors: Vec<usize>,
    /// `max + ln(total)` of the last step: log-weights minus it are normalised.
    shift: f64,
    /// The total of `w` and the mean of the last step, whose covariance is
    /// still to be taken (in the next step's first pass, or at the end).
    total: f64,
    mean: Vec<f64>,
    last_positive: usize,
    resample_next: bool,
    t: usize,
    out: BootstrapOutput,
}

impl<'a> CompiledRun<'a> {
    /// A run of `config` over `model` for `ys` (row-major, rows of `dy`;
    /// a row holding a NaN is missing), from `seed`.
    ///
    /// # Errors
    /// If the settings are invalid, `ys` has the wrong row length, holds an
    /// infinite value or has more than 2^32 rows, or the buffers cannot be
    /// allocated. Nothing runs before these checks.
    pub fn new(
        config: BootstrapConfig,
        model: &'a CompiledModel,
        ys: &'a [f64],
        dy: usize,
        seed: u64,
        threads: Threads,
    ) -> Result<Self> {
        config.check()?;
        let steps = check_observations("ys", ys, dy)?;
        if steps as u64 > u64::from(u32::MAX) {
            return Err(Error::invalid(
                "ys",
                format!("at most 2^32 - 1 steps, got {steps}"),
            ));
        }
        let cb = model.callbacks();
        let (k, d) = (config.n_particles, cb.state_dim());
        let kd = error::checked_size("n_particles", k, d)?;
        if let Some(want) = cb.observation_dim() {
            if want != dy {
                return Err(Error::shape(
                    "ys",
                    format!("the model observes rows of {want} values, got rows of {dy}"),
                ));
            }
        }
        // What the blocks hold at once besides the particles: each block's
        // partial second moments (d x d) until they are summed in block
        // order, and a block's noise a thread. Refused up front past 2 GiB.
        let blocks = k.div_ceil(BLOCK);
        let moments = blocks.saturating_mul(d.saturating_mul(d));
        let noise = [cb.initial_noise(), cb.noise()]
            .iter()
            .map(|n| n.normals + n.uniforms)
            .max()
            .unwrap_or(0)
            .saturating_mul(k.min(BLOCK))
            .saturating_mul(threads.count());
        let bytes = moments.saturating_add(noise).saturating_mul(8);
        if bytes > 1 << 31 {
            return Err(Error::invalid(
                "n_particles",
                format!(
                    "{k} particles of {d} values need {bytes} bytes of partial moments and \
                     noise besides the particles (blocks of {BLOCK} particles hold d x d \
                     values each), more than the 2 GiB allowed: fewer particles or a \
                     smaller state"
                ),
            ));
        }
        let cov_len = error::checked_size("ys", steps, d * d)?;
        let mut out = BootstrapOutput {
            moments: FilterOutput {
                steps,
                state_dim: d,
                mean: error::try_vec("ys", error::checked_size("ys", steps, d)?, 0.0)?,
                cov: error::try_vec("ys", cov_len, 0.0)?,
                loglik: 0.0,
            },
            ess: error::try_vec("ys", steps, 0.0)?,
            resampled: error::try_vec("ys", steps, false)?,
        };
        out.moments.mean.clear();
        out.moments.cov.clear();
        out.ess.clear();
        out.resampled.clear();
        Ok(Self {
            model,
            config,
            seed,
            ys,
            dy,
            steps,
            threads,
            k,
            d,
            x: error::try_vec("n_particles", kd, 0.0)?,
            x_prev: error::try_vec("n_particles", kd, 0.0)?,
            lw: error::try_vec("n_particles", k, 0.0)?,
            w: error::try_vec("n_particles", k, 0.0)?,
            scales: Vec::new(),
            sums: Vec::new(),
            offsets: Vec::new(),
            ancestors: Vec::new(),
            shift: 0.0,
            total: 0.0,
            mean: vec![0.0; d],
            last_positive: 0,
            resample_next: false,
            t: 0,
            out,
        })
    }

    /// Whether every step has run.
    pub fn done(&self) -> bool {
        self.t >= self.steps
    }

    /// Runs up to `max_steps` more steps (at least one when any is left).
    /// A run that returned an error is spent: its buffers are part-way
    /// through a step.
    ///
    /// # Errors
    /// A callback's failure, with its inputs; a state that is not finite or
    /// a log-likelihood that is NaN or +inf (named `model.transition` and so
    /// on); no weight left, or an overflow of the log-likelihood estimate
    /// (named `ys`) or of the moments (named `model`).
    pub fn advance(&mut self, max_steps: usize) -> std::result::Result<(), CompiledError> {
        let end = self.t.saturating_add(max_steps.max(1)).min(self.steps);
        let threads = self.threads.clone();
        threads.install(|| {
            while self.t < end {
                self.step()?;
            }
            Ok(())
        })
    }

    /// The output, once [`Self::done`].
    pub fn finish(self) -> BootstrapOutput {
        self.out
    }

    fn step(&mut self) -> std::result::Result<(), CompiledError> {
        let t = self.t;
        let resampled = t > 0 && self.resample_next;
        if t > 0 {
            if resampled {
                self.resample()?;
            } else {
                std::mem::swap(&mut self.x, &mut self.x_prev);
            }
        }
        let y = &self.ys[t * self.dy..(t + 1) * self.dy];
        let observed = !y.iter().any(|v| v.is_nan());
        let blocks = self.weigh(t, y, observed, resampled)?;
        let max = blocks.iter().fold(f64::NEG_INFINITY, |m, b| m.max(b.max));
        self.offsets.clear();
        self.scales.clear();
        self.sums.clear();
        let d = self.d;
        let (mut total, mut total_sq) = (0.0, 0.0);
        let (mut first, mut second) = (vec![0.0; d], vec![0.0; d * d]);
        for b in &blocks {
            // A block with no weight left has max -inf, and scale 0.
            let scale = if b.max == f64::NEG_INFINITY {
                0.0
            } else {
                exp_nonpositive(b.max - max)
            };
            self.offsets.push(total);
            self.scales.push(scale);
            self.sums.push(b.sum);
            if scale == 0.0 {
                // No weight: its moments (possibly infinite) add nothing.
                continue;
            }
            total += scale * b.sum;
            total_sq += scale * scale * b.sum_sq;
            for (m, v) in first.iter_mut().zip(&b.first) {
                *m += scale * v;
            }
            for (m, v) in second.iter_mut().zip(&b.second) {
                *m += scale * v;
            }
        }
        // mean = c + E[x - c], cov = E[(x - c)(x - c)^T] - (mean - c)(mean - c)^T.
        let delta: Vec<f64> = first.iter().map(|v| v / total).collect();
        let mut cov = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..=i {
                let v = second[i * d + j] / total - delta[i] * delta[j];
                cov[i * d + j] = v;
                cov[j * d + i] = v;
            }
        }
        // The one-pass formula loses about (|mean - c| / sd)^2 ulps of a
        // variance: when the mean moved more than 100 sd from the pivot (the
        // first step, a jump), the covariance is taken again about the mean,
        // so that no variance is off by more than some 1e4 ulps (2e-12
        // relative). (A NaN compares false: it is far too.)
        let near = |i: usize| delta[i] * delta[i] <= 1e4 * cov[i * d + i];
        let far = (0..d).any(|i| !near(i));
        for (m, dv) in self.mean.iter_mut().zip(&delta) {
            *m += dv;
        }
        self.total = total;
        if far && total.is_finite() && total > 0.0 {
            cov = self.covariance_about_mean();
        }
        if !self.mean.iter().chain(&cov).all(|v| v.is_finite()) {
            return Err(Error::invalid(
                "model",
                format!(
                    "the particles' mean or covariance overflowed at step {t}: \
                     the model's states are too large for a float"
                ),
            )
            .into());
        }
        self.out.moments.mean.extend_from_slice(&self.mean);
        self.out.moments.cov.extend_from_slice(&cov);
        self.total = total;
        // The walk never passes the last positive weight (there is one: the
        // largest weight is exp(0) = 1).
        let scales = &self.scales;
        self.last_positive = (0..self.k)
            .rev()
            .find(|&j| scales[j / BLOCK] * self.w[j] > 0.0)
            .unwrap_or(0);
        let ess = total * total / total_sq;
        self.shift = max + total.ln();
        self.out.moments.loglik += self.shift;
        self.resample_next = t + 1 < self.steps && self.config.resamples_after(ess);
        self.out.ess.push(ess);
        self.out.resampled.push(resampled);
        let report = StepReport {
            ess,
            resampled,
            degenerate: false,
            loglik: self.out.moments.loglik,
        };
        report.check(t, y)?;
        self.t += 1;
        Ok(())
    }

    /// The covariance of the particles about their mean, a pass of its own
    /// (see `step`: the fallback of the one-pass moments).
    fn covariance_about_mean(&self) -> Vec<f64> {
        let d = self.d;
        let (mean, scales) = (&self.mean, &self.scales);
        let items: Vec<_> = self.x.chunks(BLOCK * d).zip(self.w.chunks(BLOCK)).collect();
        let partials = self.threads.map(items, |b, (xb, wb)| {
            let mut cov = vec![0.0; d * d];
            if scales[b] == 0.0 {
                return cov;
            }
            by_dimension!(d, cov_block(xb, wb, mean, &mut cov));
            for c in &mut cov {
                *c *= scales[b];
            }
            cov
        });
        let mut cov = vec![0.0; d * d];
        for p in &partials {
            for (c, v) in cov.iter_mut().zip(p) {
                *c += v;
            }
        }
        for i in 0..d {
            for j in 0..=i {
                let v = cov[i * d + j] / self.total;
                cov[i * d + j] = v;
                cov[j * d + i] = v;
            }
        }
        cov
    }

    /// Pass 1: the ancestors, and their rows into `x_prev`.
    fn resample(&mut self) -> Result<()> {
        let (k, d, t) = (self.k, self.d, self.t);
        let kf = k as f64;
        let scheme = self.config.scheme;
        let walked = matches!(scheme, Scheme::Systematic | Scheme::Stratified);
        if !walked {
            if self.ancestors.len() != k {
                self.ancestors = error::try_vec("n_particles", k, 0usize)?;
            }
            let mut r = block_rng(self.seed, RESAMPLE_STREAM, t, 0);
            let scales = &self.scales;
            let mut weights = error::try_vec("n_particles", k, 0.0)?;
            for (j, (v, &wk)) in weights.iter_mut().zip(&self.w).enumerate() {
                *v = scales[j / BLOCK] * wk;
            }
            resample(scheme, &weights, &mut r, &mut self.ancestors)
                .map_err(|e| e.renamed("n_particles"))?;
        }
        let systematic_u: f64 = block_rng(self.seed, RESAMPLE_STREAM, t, 0).random();
        let (x, offsets, ancestors) = (&self.x, &self.offsets, &self.ancestors);
        let (seed, last, scales) = (self.seed, self.last_positive, &self.scales);
        // The total: the last block's end (its offset plus its scaled sum).
        let nb = offsets.len();
        let spacing = (offsets[nb - 1] + scales[nb - 1] * self.sums[nb - 1]) / kf;
        let items: Vec<_> = self.x_prev.chunks_mut(BLOCK * d).collect();
        let walk = Walk {
            w: &self.w,
            offsets,
            scales,
            sums: &self.sums,
            last,
        };
        self.threads.map(items, |b, dst| {
            let start = b * BLOCK;
            let rows = dst.len() / d;
            if !walked {
                for i in 0..rows {
                    by_dimension!(d, copy_row(x, ancestors[start + i], dst, i, d));
                }
                return;
            }
            // Positions (u + i) / K of the total, as (u + i) * (total / K): a
            // division a position would sit on the walk's critical path.
            if scheme == Scheme::Systematic {
                let target = |i: usize| (systematic_u + (start + i) as f64) * spacing;
                by_dimension!(d, walk_block(&walk, x, dst, rows, d, target));
            } else {
                let mut r = block_rng(seed, RESAMPLE_STREAM, t, b + 1);
                let target = |i: usize| (r.random::<f64>() + (start + i) as f64) * spacing;
                by_dimension!(d, walk_block(&walk, x, dst, rows, d, target));
            }
        });
        Ok(())
    }

    /// Pass 2: the new states and their log-weights; the largest of these.
    fn weigh(
        &mut self,
        t: usize,
        y: &[f64],
        observed: bool,
        resampled: bool,
    ) -> std::result::Result<Vec<Weighed>, CompiledError> {
        let (k, d) = (self.k, self.d);
        let model = self.model;
        let cb = model.callbacks();
        let params = model.params();
        let uniform = t == 0 || resampled;
        let (ln_k, shift, seed) = ((k as f64).ln(), self.shift, self.seed);
        // The moments' pivot: the last step's mean (0 at the first step).
        let pivot = &self.mean;
        let items: Vec<_> = self
            .x
            .chunks_mut(BLOCK * d)
            .zip(self.x_prev.chunks(BLOCK * d))
            .zip(self.lw.chunks_mut(BLOCK))
            .zip(self.w.chunks_mut(BLOCK))
            .collect();
        let results = self.threads.map(items, |b, (((x, x_prev), lw), w)| {
            let rows = lw.len();
            let (z, u) = block_noise(cb, seed, t, b, rows);
            // A component the callback leaves unwritten stays NaN, and the
            // finiteness check below reports it.
            x.fill(f64::NAN);
            let (status, method) = if t == 0 {
                (cb.initial(x, params, &z, &u), Method::Initial)
            } else {
                (
                    cb.transition(t, x_prev, x, params, &z, &u),
                    Method::Transition,
                )
            };
            let fail = |fault| Weighed {
                fault: Some(fault),
                ..Weighed::default()
            };
            if status != 0 {
                return fail((method, Fault::Status(status)));
            }
            if !x.iter().fold(true, |ok, v| ok & v.is_finite()) {
                let i = x.iter().position(|v| !v.is_finite()).expect("one is not");
                return fail((method, Fault::State(i, x[i])));
            }
            let prior = |v: f64| if uniform { -ln_k } else { v - shift };
            let mut any_possible = !observed;
            if observed {
                // The log-likelihoods go into `w` until they join the
                // log-weights (w is written from these below).
                let ll = &mut *w;
                let status = cb.log_likelihood(t, x, y, params, ll);
                if status != 0 {
                    return fail((Method::LogLikelihood, Fault::Status(status)));
                }
                let bad = |v: &f64| v.is_nan() | (*v == f64::INFINITY);
                if ll.iter().fold(false, |any, v| any | bad(v)) {
                    let i = ll.iter().position(bad).expect("one is");
                    return fail((Method::LogLikelihood, Fault::LogLikelihood(i, ll[i])));
                }
                for (v, &l) in lw.iter_mut().zip(ll.iter()) {
                    any_possible |= l > f64::NEG_INFINITY;
                    *v = prior(*v) + l;
                }
            } else {
                for v in lw.iter_mut() {
                    *v = prior(*v);
                }
            }
            let max = lane_max(lw);
            let (mut first, mut second) = (vec![0.0; d], vec![0.0; d * d]);
            if max == f64::NEG_INFINITY {
                w.fill(0.0);
                return Weighed {
                    max,
                    first,
                    second,
                    any_possible,
                    ..Weighed::default()
                };
            }
            shifted_exp(w, lw, max);
            let (sum, sum_sq) = by_dimension!(d, sum_block(w, x, pivot, &mut first, &mut second));
            Weighed {
                max,
                sum,
                sum_sq,
                first,
                second,
                any_possible,
                fault: None,
            }
        });
        let mut max = f64::NEG_INFINITY;
        let mut any_possible = false;
        for (b, r) in results.iter().enumerate() {
            if let Some((method, fault)) = r.fault {
                return Err(self.fault(t, y, b, method, fault));
            }
            max = max.max(r.max);
            any_possible |= r.any_possible;
        }
        if !any_possible {
            return Err(model::impossible_observation(y, t).into());
        }
        if max == f64::NEG_INFINITY {
            let report = StepReport {
                ess: 0.0,
                resampled,
                degenerate: true,
                loglik: f64::NEG_INFINITY,
            };
            report.check(t, y)?;
        }
        Ok(results)
    }

    /// The error of `fault` in block `b` at step `t`.
    fn fault(&self, t: usize, y: &[f64], b: usize, method: Method, fault: Fault) -> CompiledError {
        let (d, start) = (self.d, b * BLOCK);
        let name = method.name();
        let rows = (self.k - start).min(BLOCK);
        match fault {
            Fault::Status(status) => {
                let index = status.checked_sub(1).and_then(|i| usize::try_from(i).ok());
                let Some(i) = index.filter(|&i| i < rows) else {
                    return Error::invalid(
                        format!("model.{name}"),
                        format!(
                            "the compiled callback returned status {status} at step {t}; \
                             its signature allows 0 or a particle's index + 1 (1 to {rows})"
                        ),
                    )
                    .into();
                };
                let p = start + i;
                let cb = self.model.callbacks();
                let row = |v: &[f64], n: usize| v[p * n..(p + 1) * n].to_vec();
                let (state, y, normals, uniforms) = match method {
                    Method::Initial | Method::Transition => {
                        // The block's noise, drawn again from its generator.
                        let (z, u) = block_noise(cb, self.seed, t, b, rows);
                        let noise = if t == 0 {
                            cb.initial_noise()
                        } else {
                            cb.noise()
                        };
                        let pick = |v: &[f64], n: usize| v[i * n..(i + 1) * n].to_vec();
                        let state = if t == 0 {
                            Vec::new()
                        } else {
                            row(&self.x_prev, d)
                        };
                        (
                            state,
                            Vec::new(),
                            pick(&z, noise.normals),
                            pick(&u, noise.uniforms),
                        )
                    }
                    Method::LogLikelihood => (row(&self.x, d), y.to_vec(), Vec::new(), Vec::new()),
                };
                CompiledError::Callback(Box::new(CallbackFailure {
                    method,
                    step: t,
                    particle: p,
                    state,
                    y,
                    normals,
                    uniforms,
                }))
            }
            Fault::State(i, v) => {
                let hint = if v.is_nan() {
                    " (out holds NaN until the function writes it: is every component written?)"
                } else {
                    ""
                };
                model::non_finite_state(name, v, start + i / d, i % d, t, hint).into()
            }
            Fault::LogLikelihood(i, v) => model::bad_log_likelihood(v, start + i, t).into(),
        }
    }
}

/// The normals and uniforms of block `b` at step `t` (`rows` particles), from
/// the block's own generator: the normals first, then the uniforms.
fn block_noise(
    cb: &crate::model::compiled::Callbacks,
    seed: u64,
    t: usize,
    b: usize,
    rows: usize,
) -> (Vec<f64>, Vec<f64>) {
    let (noise, stream) = if t == 0 {
        (cb.initial_noise(), INITIAL_STREAM)
    } else {
        (cb.noise(), NOISE_STREAM)
    };
    let mut r = block_rng(seed, stream, t, b);
    let mut z = Vec::with_capacity(rows * noise.normals);
    z.extend((0..rows * noise.normals).map(|_| -> f64 { StandardNormal.sample(&mut r) }));
    let u = (0..rows * noise.uniforms).map(|_| r.random()).collect();
    (z, u)
}

/// The bootstrap filter of `config` over `model` for `ys` (row-major rows of
/// `dy`), from `seed`, on `threads`: a [`CompiledRun`] run to its end.
///
/// # Errors
/// As [`CompiledRun::new`] and [`CompiledRun::advance`].
pub fn run_compiled(
    config: BootstrapConfig,
    model: &CompiledModel,
    ys: &[f64],
    dy: usize,
    seed: u64,
    threads: Threads,
) -> std::result::Result<BootstrapOutput, CompiledError> {
    let mut run = CompiledRun::new(config, model, ys, dy, seed, threads)?;
    run.advance(usize::MAX)?;
    Ok(run.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::compiled::{Callbacks, Noise};

    // A 1-D AR(1) model, x_t = 0.9 x_{t-1} + 0.5 z, y_t ~ N(x_t, 1), as C
    // callbacks written in Rust (their signatures are the ABI's, as in
    // benches/support/stochvol.rs).
    unsafe extern "C" fn initial(
        n: i64,
        x: *mut f64,
        _d: i64,
        _p: *const f64,
        _np: i64,
        z: *const f64,
        _nz: i64,
        _u: *const f64,
        _nu: i64,
    ) -> i64 {
        for i in 0..n as usize {
            *x.add(i) = *z.add(i);
        }
        0
    }

    unsafe extern "C" fn transition(
        _t: i64,
        n: i64,
        xp: *const f64,
        x: *mut f64,
        _d: i64,
        p: *const f64,
        _np: i64,
        z: *const f64,
        _nz: i64,
        _u: *const f64,
        _nu: i64,
    ) -> i64 {
        for i in 0..n as usize {
            *x.add(i) = *p * *xp.add(i) + *p.add(1) * *z.add(i);
        }
        0
    }

    unsafe extern "C" fn log_likelihood(
        _t: i64,
        n: i64,
        x: *const f64,
        _d: i64,
        y: *const f64,
        _dy: i64,
        _p: *const f64,
        _np: i64,
        out: *mut f64,
    ) -> i64 {
        for i in 0..n as usize {
            let e = *y - *x.add(i);
            *out.add(i) = -0.5 * e * e;
        }
        0
    }

    fn model() -> CompiledModel {
        let noise = Noise {
            normals: 1,
            uniforms: 0,
        };
        // SAFETY: the functions above keep to the ABI and are pure.
        let cb = unsafe { Callbacks::new(initial, transition, log_likelihood, 1, noise, noise) }
            .unwrap();
        CompiledModel::new(cb, vec![0.9, 0.5]).unwrap()
    }

    fn run(k: usize, scheme: Scheme, threads: Option<usize>) -> BootstrapOutput {
        let ys: Vec<f64> = (0..40).map(|t| (t as f64 * 0.3).sin()).collect();
        let config = BootstrapConfig {
            n_particles: k,
            scheme,
            ess_threshold: 0.7,
        };
        let m = model();
        run_compiled(config, &m, &ys, 1, 7, Threads::new(threads).unwrap()).unwrap()
    }

    #[test]
    fn the_bits_do_not_depend_on_the_thread_count() {
        for scheme in [
            Scheme::Systematic,
            Scheme::Stratified,
            Scheme::Multinomial,
            Scheme::Residual,
        ] {
            // Several blocks, the last one short.
            let k = 3 * BLOCK + 77;
            let one = run(k, scheme, Some(1));
            assert!(one.resampled.iter().any(|&r| r), "{scheme:?}");
            for threads in [Some(2), Some(3), None] {
                assert_eq!(run(k, scheme, threads), one, "{scheme:?} {threads:?}");
            }
        }
    }

    #[test]
    fn the_walk_in_blocks_matches_the_rule_of_the_sequential_one() {
        // The blocked walks (systematic and stratified) must pick, for each
        // position, the first index whose cumulative weight exceeds it (the
        // last positive one at most): the rule of `resample`, checked by
        // bisection on the same cumulative sums, over three blocks.
        for scheme in [Scheme::Systematic, Scheme::Stratified] {
            let k = 2 * BLOCK + 5;
            let m = model();
            let ys = [0.3, 0.1];
            let config = BootstrapConfig {
                n_particles: k,
                scheme,
                ..BootstrapConfig::default()
            };
            let mut run = CompiledRun::new(config, &m, &ys, 1, 3, Threads::One).unwrap();
            run.step().unwrap();
            run.resample().unwrap();
            // The cumulative weights: each block's running sum, scaled and
            // offset.
            let mut cum = vec![0.0; k];
            for (b, block) in cum.chunks_mut(BLOCK).enumerate() {
                let mut running = 0.0;
                for (i, c) in block.iter_mut().enumerate() {
                    running += run.w[b * BLOCK + i];
                    *c = run.offsets[b] + run.scales[b] * running;
                }
            }
            let spacing = cum[k - 1] / k as f64;
            let u: f64 = block_rng(3, RESAMPLE_STREAM, 1, 0).random();
            let mut block_r = None;
            for i in 0..k {
                let position = match scheme {
                    Scheme::Systematic => u,
                    _ => {
                        if i % BLOCK == 0 {
                            block_r = Some(block_rng(3, RESAMPLE_STREAM, 1, i / BLOCK + 1));
                        }
                        block_r.as_mut().unwrap().random()
                    }
                };
                let target = (position + i as f64) * spacing;
                let j = cum.partition_point(|&c| c <= target).min(run.last_positive);
                assert_eq!(run.x_prev[i], run.x[j], "{scheme:?}, position {i}");
            }
        }
    }
}
