//! Importance weights, kept on the log scale (section III, step 3).
//!
//! A filter stores log-weights and turns them into normalised weights with the
//! log-sum-exp trick: `w_k = exp(lw_k - max) / sum_j exp(lw_j - max)`, which never
//! overflows and loses no precision for the largest weights.
//!
//! Degenerate cases have fixed, tested behaviour, and none produces a NaN:
//!
//! * a NaN log-weight (a likelihood that could not be evaluated) counts as
//!   `-inf`: that particle gets weight 0;
//! * if every log-weight is `-inf` (an observation impossible under every
//!   particle), the weights fall back to uniform, and the log normaliser is
//!   `-inf`, so a log-likelihood estimate says "impossible" rather than NaN;
//! * `+inf` log-weights share the whole mass equally.

/// What [`normalise`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalisation {
    /// `log sum_k exp(lw_k)`: the log of the unnormalised total. `-inf` when every
    /// weight is zero.
    pub log_total: f64,
    /// True when every log-weight was `-inf` or NaN and the weights fell back to uniform.
    pub degenerate: bool,
    /// The effective sample size of the normalised weights, as
    /// [`effective_sample_size`] defines it (computed in the same pass as the
    /// total, from `exp(lw_k - max)`, whose largest is 1). 0 for no weights.
    pub ess: f64,
}

/// The largest log-weight, NaN counting as `-inf`.
#[inline]
fn max_log_weight(log_weights: &[f64]) -> f64 {
    log_weights
        .iter()
        .fold(f64::NEG_INFINITY, |m, &v| if v > m { v } else { m })
}

/// `log sum_k exp(lw_k)`, with NaN counting as `-inf`. Returns `-inf` for an
/// empty slice or when every entry is `-inf`.
pub fn log_sum_exp(log_weights: &[f64]) -> f64 {
    let max = max_log_weight(log_weights);
    if max == f64::NEG_INFINITY {
        return f64::NEG_INFINITY;
    }
    if max == f64::INFINITY {
        return f64::INFINITY;
    }
    let sum: f64 = log_weights
        .iter()
        .map(|&v| if v.is_nan() { 0.0 } else { (v - max).exp() })
        .sum();
    max + sum.ln()
}

/// Writes the normalised weights of `log_weights` into `weights` (same length).
/// Afterwards every weight is finite, non-negative, and they sum to 1 up to rounding.
///
/// # Panics
/// If the two slices differ in length (a programming error inside the crate).
pub fn normalise(log_weights: &[f64], weights: &mut [f64]) -> Normalisation {
    assert_eq!(log_weights.len(), weights.len());
    let n = log_weights.len();
    let max = max_log_weight(log_weights);
    if n == 0 {
        return Normalisation {
            log_total: f64::NEG_INFINITY,
            degenerate: true,
            ess: 0.0,
        };
    }
    if max == f64::NEG_INFINITY {
        weights.fill(1.0 / n as f64);
        return Normalisation {
            log_total: f64::NEG_INFINITY,
            degenerate: true,
            ess: n as f64,
        };
    }
    if max == f64::INFINITY {
        let count = log_weights.iter().filter(|&&v| v == f64::INFINITY).count();
        for (w, &v) in weights.iter_mut().zip(log_weights) {
            *w = if v == f64::INFINITY {
                1.0 / count as f64
            } else {
                0.0
            };
        }
        return Normalisation {
            log_total: f64::INFINITY,
            degenerate: false,
            ess: count as f64,
        };
    }
    // One vectorised pass of exponentials (the crate's own exp: the same bits
    // on every platform), then the sum in index order.
    super::exp::shifted_exp(weights, log_weights, max);
    let (mut sum, mut sum_sq) = (0.0, 0.0);
    for w in weights.iter_mut() {
        // The exp is >= 0 or NaN (from a NaN log-weight): NaN maps to 0.
        if w.is_nan() {
            *w = 0.0;
        }
        sum += *w;
        sum_sq += *w * *w;
    }
    // sum >= 1: the maximal entry contributes exp(0) = 1.
    let inv = 1.0 / sum;
    for w in weights.iter_mut() {
        *w *= inv;
    }
    Normalisation {
        log_total: max + sum.ln(),
        degenerate: false,
        // The ESS is scale-free: that of exp(lw - max) is that of the weights.
        ess: sum * sum / sum_sq,
    }
}

/// The effective sample size `(sum w)^2 / sum w^2` of non-negative weights, which
/// need not be normalised. It lies in `[1, K]` for weights with positive sum, and
/// is 0 when every weight is 0.
pub fn effective_sample_size(weights: &[f64]) -> f64 {
    // Scaled by the largest weight first: (sum w)^2 and sum w^2 of raw weights
    // overflow from w ~ 1e154 and underflow below 1e-162. The ESS is
    // scale-free, so this changes nothing else.
    let max = weights
        .iter()
        .fold(0.0f64, |m, &w| if w > m { w } else { m });
    if max <= 0.0 || !max.is_finite() {
        return 0.0;
    }
    // Divide rather than multiply by 1/max, which overflows for subnormal max.
    let (s, s2) = weights.iter().fold((0.0, 0.0), |(s, s2), &w| {
        let v = w / max;
        (s + v, s2 + v * v)
    });
    s * s / s2
}

/// Checks user-supplied weights: non-empty, finite, non-negative, positive sum.
/// Returns their sum.
pub fn check_weights(argument: &str, weights: &[f64]) -> crate::Result<f64> {
    use crate::Error;
    if weights.is_empty() {
        return Err(Error::invalid(argument, "must not be empty"));
    }
    // One pass of four partial sums and minima, which vectorises; the bad
    // value is looked for only if the pass shows there is one: a NaN or an
    // infinity makes the sum non-finite (the values cannot cancel), a negative
    // value makes the minimum negative. (One chain of dependent additions cost
    // more, at 10^6 weights, than the resampling walk.)
    let mut sums = [0.0; 4];
    let mut mins = [f64::INFINITY; 4];
    let chunks = weights.chunks_exact(4);
    let rest = chunks.remainder();
    for chunk in chunks {
        for ((s, m), &w) in sums.iter_mut().zip(&mut mins).zip(chunk) {
            *s += w;
            *m = if w < *m { w } else { *m };
        }
    }
    for &w in rest {
        sums[0] += w;
        mins[0] = if w < mins[0] { w } else { mins[0] };
    }
    let sum = (sums[0] + sums[1]) + (sums[2] + sums[3]);
    let min = mins.iter().fold(f64::INFINITY, |m, &w| m.min(w));
    if !(sum.is_finite() && min >= 0.0) {
        let bad = weights
            .iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0));
        if let Some((i, w)) = bad {
            return Err(Error::invalid(
                argument,
                format!("must be finite and >= 0, got {w} at index {i}"),
            ));
        }
        // Otherwise the finite values' sum overflowed: reported below.
    }
    if !(sum > 0.0 && sum.is_finite()) {
        return Err(Error::invalid(
            argument,
            format!("must have a positive, finite sum, got {sum}"),
        ));
    }
    Ok(sum)
}

/// The sums of weights that resampling takes as they are. Below this range,
/// positions scaled by the sum, `s · sum(w)` with `s >= 1/K`, could fall below
/// the smallest normal float (about 2.2e-308) for K up to 10^18 and be rounded
/// to a few bits; above it, the resampling walk's running sum (taken in another
/// order than [`check_weights`]'s) could overflow.
pub const UNSCALED_SUMS: std::ops::RangeInclusive<f64> = 1e-290..=1e290;

/// Checks user-supplied weights ([`check_weights`]) and returns what to
/// resample from: the weights themselves when their sum lies in
/// [`UNSCALED_SUMS`] (resampling scales its positions by the sum, so the
/// weights need no normalising), otherwise a normalised copy.
///
/// # Errors
/// If the weights are invalid, or the copy cannot be allocated.
pub fn checked_for_resampling<'a>(
    argument: &str,
    weights: &'a [f64],
) -> crate::Result<std::borrow::Cow<'a, [f64]>> {
    let total = check_weights(argument, weights)?;
    if UNSCALED_SUMS.contains(&total) {
        return Ok(std::borrow::Cow::Borrowed(weights));
    }
    let mut normalised = crate::error::try_vec(argument, weights.len(), 0.0)?;
    for (n, &w) in normalised.iter_mut().zip(weights) {
        *n = w / total;
    }
    Ok(std::borrow::Cow::Owned(normalised))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalise_matches_direct_computation() {
        let lw = [0.0_f64, 1.0, -2.0, 0.5];
        let mut w = [0.0; 4];
        let norm = normalise(&lw, &mut w);
        let direct: Vec<f64> = lw.iter().map(|v| v.exp()).collect();
        let total: f64 = direct.iter().sum();
        for (a, b) in w.iter().zip(&direct) {
            assert!((a - b / total).abs() < 1e-15);
        }
        assert!((norm.log_total - total.ln()).abs() < 1e-14);
        assert!(!norm.degenerate);
    }

    #[test]
    fn huge_log_weights_do_not_overflow() {
        let lw = [1000.0, 1000.0 + 2f64.ln()];
        let mut w = [0.0; 2];
        let norm = normalise(&lw, &mut w);
        // 1000 + ln 2 is only representable to the ulp of 1000 (1.1e-13).
        assert!((w[0] - 1.0 / 3.0).abs() < 1e-12 && (w[1] - 2.0 / 3.0).abs() < 1e-12);
        assert!((norm.log_total - (1000.0 + 3f64.ln())).abs() < 1e-12);
    }

    #[test]
    fn all_minus_infinity_falls_back_to_uniform() {
        let lw = [f64::NEG_INFINITY; 4];
        let mut w = [9.0; 4];
        let norm = normalise(&lw, &mut w);
        assert_eq!(w, [0.25; 4]);
        assert!(norm.degenerate);
        assert_eq!(norm.log_total, f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&lw), f64::NEG_INFINITY);
    }

    #[test]
    fn nan_log_weight_gets_zero_weight() {
        let lw = [0.0, f64::NAN, 0.0];
        let mut w = [0.0; 3];
        let norm = normalise(&lw, &mut w);
        assert_eq!(w, [0.5, 0.0, 0.5]);
        assert!((norm.log_total - 2f64.ln()).abs() < 1e-15);
        assert!((log_sum_exp(&lw) - 2f64.ln()).abs() < 1e-15);
        let all_nan = [f64::NAN; 2];
        let norm = normalise(&all_nan, &mut w[..2]);
        assert_eq!(&w[..2], &[0.5, 0.5]);
        assert!(norm.degenerate);
    }

    #[test]
    fn plus_infinity_takes_all_mass() {
        let lw = [0.0, f64::INFINITY, 3.0, f64::INFINITY];
        let mut w = [0.0; 4];
        normalise(&lw, &mut w);
        assert_eq!(w, [0.0, 0.5, 0.0, 0.5]);
    }

    #[test]
    fn ess_bounds() {
        assert_eq!(effective_sample_size(&[1.0; 10]), 10.0);
        assert_eq!(effective_sample_size(&[0.0, 0.0, 3.0]), 1.0);
        assert_eq!(effective_sample_size(&[0.0, 0.0]), 0.0);
        let e = effective_sample_size(&[0.5, 0.25, 0.25]);
        assert!((e - 1.0 / (0.25 + 0.0625 + 0.0625)).abs() < 1e-12);
        // Scale-free, at any magnitude (raw sums overflow or underflow here).
        assert!((effective_sample_size(&[1e200, 1e200]) - 2.0).abs() < 1e-12);
        assert!((effective_sample_size(&[1e-200, 1e-200]) - 2.0).abs() < 1e-12);
        assert_eq!(effective_sample_size(&[5e-324, 0.0]), 1.0);
        assert!((effective_sample_size(&[1e300, 1.0]) - 1.0).abs() < 1e-12);
    }

    /// The ESS that normalise computes on the way is that of the weights it
    /// returns, in every case it distinguishes.
    #[test]
    fn normalise_reports_the_ess_of_its_weights() {
        let cases: [&[f64]; 6] = [
            &[0.0, -1.0, -2.5, 3.0, -700.0, -800.0],
            &[1e300, 1e300 - 1e285, f64::NEG_INFINITY, f64::NAN],
            &[-5.0; 7],
            &[f64::NEG_INFINITY; 4],
            &[f64::INFINITY, 0.0, f64::INFINITY],
            &[],
        ];
        for lw in cases {
            let mut w = vec![0.0; lw.len()];
            let norm = normalise(lw, &mut w);
            let direct = effective_sample_size(&w);
            let expected = if lw.is_empty() { 0.0 } else { direct };
            assert!(
                (norm.ess - expected).abs() <= 1e-12 * expected,
                "{lw:?}: {} against {expected}",
                norm.ess
            );
        }
    }

    #[test]
    fn check_weights_rejects_bad_input() {
        assert!(check_weights("w", &[]).is_err());
        assert!(check_weights("w", &[1.0, f64::NAN]).is_err());
        assert!(check_weights("w", &[1.0, -0.1]).is_err());
        assert!(check_weights("w", &[0.0, 0.0]).is_err());
        assert!(check_weights("w", &[f64::INFINITY]).is_err());
        assert_eq!(check_weights("w", &[0.0, 2.0]), Ok(2.0));
    }

    /// The pass runs in four lanes plus a remainder: a bad value is found and
    /// named wherever it sits, and an overflowing sum of valid values is
    /// reported as such.
    #[test]
    fn check_weights_names_the_bad_value_in_any_lane() {
        let reason = |w: &[f64]| match check_weights("w", w) {
            Err(crate::Error::InvalidValue { reason, .. }) => reason,
            other => panic!("{other:?}"),
        };
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0] {
            for at in 0..9 {
                let mut w = vec![0.5; 9];
                w[at] = bad;
                assert_eq!(
                    reason(&w),
                    format!("must be finite and >= 0, got {bad} at index {at}")
                );
            }
        }
        let mut w = vec![0.5; 9];
        w[2] = f64::INFINITY;
        w[7] = f64::NEG_INFINITY;
        assert!(reason(&w).ends_with("at index 2"));
        assert_eq!(
            reason(&[1e308, 1e308, 1.0]),
            "must have a positive, finite sum, got inf"
        );
        assert_eq!(check_weights("w", &[1.0; 9]), Ok(9.0));
    }

    /// Weights with an ordinary sum are used in place; a sum outside
    /// UNSCALED_SUMS gives a copy that sums to 1 (and keeps the ratios).
    #[test]
    fn extreme_sums_are_normalised_for_resampling() {
        use std::borrow::Cow;
        let w = [1.0, 3.0];
        assert!(matches!(
            checked_for_resampling("w", &w),
            Ok(Cow::Borrowed(_))
        ));
        for scale in [1e-300, 5e-324, 1e300, 4e307] {
            let w = [scale, 3.0 * scale];
            let Ok(Cow::Owned(n)) = checked_for_resampling("w", &w) else {
                panic!("{scale}: expected a normalised copy");
            };
            let sum: f64 = n.iter().sum();
            assert!((sum - 1.0).abs() < 1e-15, "{scale}: {n:?}");
            assert!((n[1] / n[0] - 3.0).abs() < 1e-12, "{scale}: {n:?}");
        }
        assert!(checked_for_resampling("w", &[1.0, f64::NAN]).is_err());
    }
}
