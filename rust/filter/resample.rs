//! Resampling (section III, step 4; section IV, step 7): draw K ancestor indices
//! with probabilities proportional to the weights.
//!
//! Four schemes, one signature, all O(K), all returning **non-decreasing**
//! ancestor indices:
//!
//! * [`Scheme::Multinomial`]: K iid draws from the weights. The K sorted uniforms
//!   come from normalised cumulative sums of K+1 exponential variates, so no sort
//!   is needed.
//! * [`Scheme::Stratified`]: one uniform in each stratum `[i/K, (i+1)/K)`.
//! * [`Scheme::Systematic`]: one uniform `u`, positions `(u + i)/K`.
//! * [`Scheme::Residual`]: `floor(K w_k)` copies of particle k, then the
//!   remaining `R` draws multinomially from the residual weights
//!   `K w_k - floor(K w_k)` (Liu & Chen 1998). The expected count is exactly `K w_k`.
//!   The floor is never below the exact one, `K w_k / sum(w)` in exact
//!   arithmetic: a count within rounding of a whole number `n` is taken as `n`
//!   copies and no residual (off from the exact count by at most 6 ε of it),
//!   so equal weights, or weights proportional to whole counts, give exactly
//!   those copies and nothing random.
//!
//! The selection rule, shared by every scheme: for position `s` in `[0, 1)` the
//! chosen index is the first `j` whose cumulative weight exceeds `s · sum(w)`.
//! Weights need not sum to 1: positions are scaled by the sum actually present,
//! and the walk never passes the last particle of positive weight, so no index is
//! ever out of range and a zero-weight particle is never chosen.
//!
//! Because indices are non-decreasing, resampling a sorted set returns a sorted
//! set, which the likelihood-sharing filter relies on for its speed (never to skip
//! its sort, step 3).
//!
//! References: Douc, Cappé & Moulines (2005), "Comparison of resampling schemes
//! for particle filtering"; N. Chopin's `particles.resampling`.

use rand::Rng;
use rand_distr::{Distribution, Exp1};

use crate::named::named_enum;
use crate::{Error, Result};

/// An ancestor index type: `usize`, `u32` where a large filter keeps its
/// ancestors in half the memory, or `i64`, numpy's index type (written
/// straight into the array returned to Python). The resampling functions check
/// once per call that every index of the weights fits ([`Ancestor::MAX`]).
pub trait Ancestor: Copy {
    /// The largest index this type holds.
    const MAX: usize;
    /// Index `j <= MAX` as this type.
    fn from_index(j: usize) -> Self;
}

impl Ancestor for usize {
    const MAX: usize = usize::MAX;
    #[inline(always)]
    fn from_index(j: usize) -> Self {
        j
    }
}

macro_rules! narrow_ancestor {
    ($($t:ty),*) => {$(
        impl Ancestor for $t {
            const MAX: usize = <$t>::MAX as usize;
            #[inline(always)]
            fn from_index(j: usize) -> Self {
                debug_assert!(j <= <Self as Ancestor>::MAX);
                j as $t
            }
        }
    )*};
}

narrow_ancestor!(u32, i64);

/// Panics unless every index of `weights` fits in `A`.
#[inline]
fn check_fits<A: Ancestor>(weights: &[f64]) {
    assert!(
        weights.len() <= A::MAX.saturating_add(1),
        "{} weights have indices beyond this ancestor type's largest, {}",
        weights.len(),
        A::MAX
    );
}

named_enum! {
    /// A resampling scheme. Parse one from its name with [`str::parse`].
    #[derive(Default)]
    pub enum Scheme ("resampling scheme") {
        /// K iid draws (`"multinomial"`).
        Multinomial = "multinomial",
        /// Residual resampling (`"residual"`).
        Residual = "residual",
        /// One uniform per stratum (`"stratified"`).
        Stratified = "stratified",
        /// One uniform for all positions (`"systematic"`), the default: lowest variance
        /// in practice and the cheapest.
        #[default]
        Systematic = "systematic",
    }
}

/// The sum of the weights and the index of the last positive one. The caller
/// guarantees finite, non-negative weights with a positive sum.
#[inline]
fn total_and_last_positive(weights: &[f64]) -> (f64, usize) {
    let mut total = 0.0;
    let mut last = 0;
    for (j, &w) in weights.iter().enumerate() {
        total += w;
        if w > 0.0 {
            last = j;
        }
    }
    (total, last)
}

/// The inverse-CDF walk shared by every scheme. `position(i)` is called once per
/// `i`, in order; it must be non-decreasing in `i` and lie in `[0, 1)`. Writes
/// `out.len()` indices.
#[inline(always)]
fn inverse_cdf<A: Ancestor>(weights: &[f64], position: impl FnMut(usize) -> f64, out: &mut [A]) {
    let (total, last_positive) = total_and_last_positive(weights);
    inverse_cdf_with(weights, total, last_positive, position, out);
}

/// [`inverse_cdf`] for a caller that already knows the sum of the weights, as
/// summed in index order, and the index of the last positive weight.
#[inline(always)]
fn inverse_cdf_with<A: Ancestor>(
    weights: &[f64],
    total: f64,
    last_positive: usize,
    mut position: impl FnMut(usize) -> f64,
    out: &mut [A],
) {
    check_fits::<A>(weights);
    let mut j = 0;
    let mut cumulative = weights[0];
    // The targets a block at a time, ahead of the walk: computed inside it,
    // each target's division would restart after every mispredicted exit of
    // the inner loop, on the walk's critical path.
    let mut targets = [0.0; TARGET_BLOCK];
    for (b, block) in out.chunks_mut(TARGET_BLOCK).enumerate() {
        let targets = &mut targets[..block.len()];
        for (t, target) in targets.iter_mut().enumerate() {
            *target = position(b * TARGET_BLOCK + t) * total;
        }
        for (a, &target) in block.iter_mut().zip(targets.iter()) {
            // Invariant: cumulative = w_0 + ... + w_j, and j <= last_positive.
            while cumulative <= target && j < last_positive {
                j += 1;
                cumulative += weights[j];
            }
            *a = A::from_index(j);
        }
    }
}

/// Resampling targets computed at a time (2 KiB).
const TARGET_BLOCK: usize = 256;

/// Systematic resampling with a given `u` in `[0, 1)`: positions `(u + i)/K`.
pub fn systematic_from_uniform<A: Ancestor>(weights: &[f64], u: f64, out: &mut [A]) {
    let k = out.len() as f64;
    inverse_cdf(weights, |i| (u + i as f64) / k, out);
}

/// Stratified resampling with given `uniforms[i]` in `[0, 1)`: positions `(u_i + i)/K`.
/// `uniforms` and `out` have the same length.
pub fn stratified_from_uniforms<A: Ancestor>(weights: &[f64], uniforms: &[f64], out: &mut [A]) {
    let k = out.len() as f64;
    inverse_cdf(weights, |i| (uniforms[i] + i as f64) / k, out);
}

/// Multinomial selection at the given **sorted** positions in `[0, 1)`.
pub fn multinomial_from_sorted_uniforms<A: Ancestor>(
    weights: &[f64],
    sorted_uniforms: &[f64],
    out: &mut [A],
) {
    inverse_cdf(weights, |i| sorted_uniforms[i], out);
}

/// Writes `n` sorted iid uniforms on `[0, 1)` into `out` in O(n): cumulative sums
/// of `n + 1` standard exponentials, divided by their total.
fn sorted_uniforms<R: Rng + ?Sized>(rng: &mut R, out: &mut [f64]) {
    let mut acc = 0.0;
    for v in out.iter_mut() {
        let e: f64 = Exp1.sample(rng);
        acc += e;
        *v = acc;
    }
    let last: f64 = Exp1.sample(rng);
    let total = acc + last;
    for v in out.iter_mut() {
        // acc_i < total, so v < 1 up to rounding; keep the bound strict.
        *v = (*v / total).min(1.0 - f64::EPSILON / 2.0);
    }
}

/// A buffer of `n` copies of `value`, or an error naming `weights` when the
/// memory cannot be had: every buffer here grows with K, and an infallible
/// allocation would abort the process under a memory limit.
fn buffer<T: Clone>(n: usize, value: T) -> Result<Vec<T>> {
    crate::error::try_vec("weights", n, value)
}

/// The largest relative error of residual resampling's expected counts
/// `K w_k / sum(w)` as computed: the sum's (compensated: 2u), `K / sum`'s
/// rounding (u) and the product's (u), with u = 2^-53 and the second-order
/// terms (n u², below 2^-74 for n <= 2^32) well inside the margin of 2
/// allowed here: 8u = 4 ε.
const COUNT_ROUNDING: f64 = 4.0 * f64::EPSILON;

/// The sum of the non-negative `weights`, compensated (Neumaier's variant of
/// Kahan summation): within 2u (u = 2^-53) of the exact sum, relative, for any
/// number of terms, where the plain sum's error grows with their number. A sum
/// that overflows is the plain one (inf).
fn compensated_sum(weights: &[f64]) -> f64 {
    let (mut sum, mut compensation) = (0.0f64, 0.0f64);
    for &w in weights {
        let t = sum + w;
        compensation += if sum >= w {
            (sum - t) + w
        } else {
            (w - t) + sum
        };
        sum = t;
    }
    let total = sum + compensation;
    if total.is_finite() {
        total
    } else {
        sum
    }
}

/// Residual resampling. `residual_positions(r, buf)` fills `buf` (length `r`) with
/// sorted positions in `[0, 1)` for the `r` multinomial draws of the remainder.
fn residual<A: Ancestor>(
    weights: &[f64],
    out: &mut [A],
    residual_positions: impl FnOnce(usize, &mut [f64]),
) -> Result<()> {
    check_fits::<A>(weights);
    let k = out.len();
    let total = compensated_sum(weights);
    let scale = k as f64 / total;
    // K / total overflows for a sum of weights below about K · 1e-308; then
    // each weight is divided by the sum first (w / total <= 1, so K w / total
    // stays finite and each count at most K).
    let finite_scale = scale.is_finite();
    let mut counts = buffer(weights.len(), 0usize)?;
    let mut residuals = buffer(weights.len(), 0.0)?;
    let mut assigned = 0usize;
    for ((c, r), &w) in counts.iter_mut().zip(residuals.iter_mut()).zip(weights) {
        let expected = if finite_scale {
            w * scale
        } else {
            w / total * k as f64
        };
        // The computed count is within 4u of the exact K w / sum(w), relative
        // (u = 2^-53; see `COUNT_ROUNDING`). One that close to a whole number
        // n may lie on either side of it in exact arithmetic, so its floor is
        // not to be trusted: it is taken as n copies and no residual. (Floored,
        // 49 equal weights of 49.0 gave 49 · fl(1/49) = 1 - 2^-53, no
        // deterministic copy at all, and all K draws went to the multinomial.)
        // Any other count's floor is the exact one.
        let nearest = expected.round();
        let (whole, rest) = if (expected - nearest).abs() <= COUNT_ROUNDING * expected {
            (nearest, 0.0)
        } else {
            let whole = expected.floor();
            (whole, expected - whole)
        };
        *c = whole as usize;
        *r = rest;
        assigned += *c;
    }
    // Each count is at most the exact K w / sum(w) times 1 + 6 ε (4 ε to the
    // computed count, which is within 2 ε of it), so together they exceed K
    // by at most 6 ε K, less than one copy for any K below 2^49: as whole
    // numbers, not at all. A safety net all the same: trim from the largest
    // counts down to K.
    while assigned > k {
        let (j, _) = counts
            .iter()
            .enumerate()
            .max_by_key(|(_, &c)| c)
            .unwrap_or((0, &0));
        counts[j] -= 1;
        assigned -= 1;
    }
    let remainder = k - assigned;
    if remainder > 0 {
        if residuals.iter().all(|&r| r <= 0.0) {
            // Only reachable through rounding: give the remainder to the heaviest particle.
            let (j, _) = weights
                .iter()
                .enumerate()
                .fold(
                    (0, f64::NEG_INFINITY),
                    |b, (j, &w)| if w > b.1 { (j, w) } else { b },
                );
            counts[j] += remainder;
        } else {
            let mut positions = buffer(remainder, 0.0)?;
            residual_positions(remainder, &mut positions);
            let mut extra: Vec<usize> = buffer(remainder, 0)?;
            multinomial_from_sorted_uniforms(&residuals, &positions, &mut extra);
            for j in extra {
                counts[j] += 1;
            }
        }
    }
    let mut i = 0;
    for (j, &c) in counts.iter().enumerate() {
        out[i..i + c].fill(A::from_index(j));
        i += c;
    }
    Ok(())
}

/// Resamples with `scheme`, drawing from `rng`. Writes `out.len()` non-decreasing
/// ancestor indices into `out`.
///
/// The caller guarantees non-empty, finite, non-negative `weights` with a positive
/// sum (see [`crate::filter::weights::check_weights`]); they need not be normalised.
/// But the positions are scaled by the sum: below a sum of about 1e-290 they
/// fall among the subnormal floats and lose precision, so normalise such
/// weights first (the Python binding does).
///
/// # Errors
/// If the buffers that multinomial and residual resampling need (O(K) values)
/// cannot be allocated; systematic and stratified resampling allocate nothing.
///
/// # Panics
/// If `A` cannot hold every index of `weights` (more than 2^32 weights into
/// `u32` ancestors); the other resampling functions alike.
pub fn resample<A: Ancestor, R: Rng + ?Sized>(
    scheme: Scheme,
    weights: &[f64],
    rng: &mut R,
    out: &mut [A],
) -> Result<()> {
    if out.is_empty() {
        return Ok(());
    }
    match scheme {
        Scheme::Systematic => {
            let u: f64 = rng.random();
            systematic_from_uniform(weights, u, out);
        }
        Scheme::Stratified => {
            let k = out.len() as f64;
            inverse_cdf(weights, |i| (i as f64 + rng.random::<f64>()) / k, out);
        }
        Scheme::Multinomial => {
            let mut positions = buffer(out.len(), 0.0)?;
            sorted_uniforms(rng, &mut positions);
            multinomial_from_sorted_uniforms(weights, &positions, out);
        }
        Scheme::Residual => residual(weights, out, |_, buf| sorted_uniforms(rng, buf))?,
    }
    Ok(())
}

/// [`resample`] for a caller that already has `total`, the sum of the weights
/// accumulated in index order (`w_0 + w_1 + ...`, so that it equals the walk's
/// own running sum bit for bit), and `last_positive`, the index of the last
/// positive weight. Saves one pass over the weights; the result is identical.
///
/// # Errors
/// As [`resample`].
pub fn resample_with_total<A: Ancestor, R: Rng + ?Sized>(
    scheme: Scheme,
    weights: &[f64],
    total: f64,
    last_positive: usize,
    rng: &mut R,
    out: &mut [A],
) -> Result<()> {
    let k = out.len() as f64;
    match scheme {
        Scheme::Systematic if !out.is_empty() => {
            let u: f64 = rng.random();
            inverse_cdf_with(weights, total, last_positive, |i| (u + i as f64) / k, out);
        }
        Scheme::Stratified if !out.is_empty() => {
            inverse_cdf_with(
                weights,
                total,
                last_positive,
                |i| (i as f64 + rng.random::<f64>()) / k,
                out,
            );
        }
        _ => return resample(scheme, weights, rng, out),
    }
    Ok(())
}

/// Resamples with `scheme` from caller-given uniforms, each in `[0, 1)`:
///
/// * systematic: exactly one value `u`; positions `(u + i)/K`;
/// * stratified: K values `u_i`; positions `(u_i + i)/K`;
/// * multinomial: K values, used as the positions after sorting;
/// * residual: K values; the first `R` (the remainder's size), sorted, are the
///   positions of the remainder's draws.
///
/// The caller guarantees valid weights, as for [`resample`].
///
/// # Errors
/// If `uniforms` has the wrong length or a value outside `[0, 1)`, or as
/// [`resample`] when a buffer cannot be allocated.
pub fn resample_from_uniforms<A: Ancestor>(
    scheme: Scheme,
    weights: &[f64],
    uniforms: &[f64],
    out: &mut [A],
) -> Result<()> {
    let k = out.len();
    let expected = if scheme == Scheme::Systematic { 1 } else { k };
    if uniforms.len() != expected {
        return Err(Error::shape(
            "uniforms",
            format!(
                "{scheme} resampling of {k} particles takes {expected} uniform(s), got {}",
                uniforms.len()
            ),
        ));
    }
    if let Some((i, &u)) = uniforms
        .iter()
        .enumerate()
        .find(|(_, &u)| !(0.0..1.0).contains(&u))
    {
        return Err(Error::invalid(
            "uniforms",
            format!("each value must lie in [0, 1), got {u} at index {i}"),
        ));
    }
    if k == 0 {
        return Ok(());
    }
    match scheme {
        Scheme::Systematic => systematic_from_uniform(weights, uniforms[0], out),
        Scheme::Stratified => stratified_from_uniforms(weights, uniforms, out),
        Scheme::Multinomial => {
            let mut sorted = crate::error::try_vec("uniforms", k, 0.0)?;
            sorted.copy_from_slice(uniforms);
            sorted.sort_unstable_by(f64::total_cmp);
            multinomial_from_sorted_uniforms(weights, &sorted, out);
        }
        Scheme::Residual => residual(weights, out, |r, buf| {
            buf.copy_from_slice(&uniforms[..r]);
            buf.sort_unstable_by(f64::total_cmp);
        })?,
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn u32_ancestors_match_usize_ones() {
        let w = [0.1, 0.0, 0.5, 0.25, 0.15];
        for scheme in [
            Scheme::Systematic,
            Scheme::Stratified,
            Scheme::Multinomial,
            Scheme::Residual,
        ] {
            let (mut a, mut b) = ([0usize; 7], [0u32; 7]);
            resample(scheme, &w, &mut rng::from_seed(8), &mut a).unwrap();
            resample(scheme, &w, &mut rng::from_seed(8), &mut b).unwrap();
            assert!(a.iter().zip(&b).all(|(&x, &y)| x == y as usize), "{scheme}");
        }
    }
    use crate::rng;

    const ALL: [Scheme; 4] = [
        Scheme::Multinomial,
        Scheme::Residual,
        Scheme::Stratified,
        Scheme::Systematic,
    ];

    #[test]
    fn names_round_trip_and_unknown_lists_valid_names() {
        for s in ALL {
            assert_eq!(s.name().parse::<Scheme>(), Ok(s));
        }
        let err = "bogus".parse::<Scheme>().unwrap_err().to_string();
        for name in Scheme::NAMES {
            assert!(err.contains(name), "{err}");
        }
    }

    #[test]
    fn systematic_follows_the_rule_index_for_index() {
        let w = [0.1, 0.0, 0.4, 0.2, 0.3];
        let cdf = [0.1, 0.1, 0.5, 0.7, 1.0];
        let u = 0.37;
        let mut out = [0usize; 5];
        systematic_from_uniform(&w, u, &mut out);
        for (i, &a) in out.iter().enumerate() {
            let s = (u + i as f64) / 5.0;
            let expected = cdf.iter().position(|&c| c > s).unwrap();
            assert_eq!(a, expected, "position {s}");
        }
    }

    #[test]
    fn zero_weight_particles_are_never_chosen() {
        let w = [0.0, 0.5, 0.0, 0.5, 0.0];
        for s in ALL {
            let mut r = rng::from_seed(3);
            for _ in 0..200 {
                let mut out = [0usize; 5];
                resample(s, &w, &mut r, &mut out).unwrap();
                assert!(out.iter().all(|&a| a == 1 || a == 3), "{s}: {out:?}");
            }
        }
    }

    #[test]
    fn indices_in_range_when_weights_do_not_sum_to_one() {
        for s in ALL {
            for total in [1.0 - 1e-6, 1.0 + 1e-6] {
                let w: Vec<f64> = (0..7).map(|_| total / 7.0).collect();
                let mut out = [0usize; 7];
                resample_from_uniforms(
                    s,
                    &w,
                    &vec![1.0 - 1e-12; if s == Scheme::Systematic { 1 } else { 7 }],
                    &mut out,
                )
                .unwrap();
                assert!(out.iter().all(|&a| a < 7), "{s}: {out:?}");
                assert!(out.windows(2).all(|p| p[0] <= p[1]));
            }
        }
    }
}
