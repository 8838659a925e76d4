//! The likelihood weights of step 5, `w_k = exp(lw_k - max)`, computed with an
//! `exp` of our own so that the loop vectorises and gives the same bits on
//! every machine: the shared filter's ([`gaussian_weights`]) and the bootstrap
//! filter's ([`shifted_exp`]).
//!
//! The C library's `exp` is a call per value that LLVM cannot vectorise, and its
//! last bit differs between libm implementations (glibc, musl, macOS), which
//! would make a seeded run differ across platforms. [`exp_nonpositive`] has no
//! branches and no calls: range reduction `x = n ln 2 + r`, `|r| <= ln 2 / 2`,
//! with a two-part `ln 2` (Cody & Waite), a degree-13 Taylor polynomial for `e^r`
//! (truncation error below 1e-17 relative) evaluated by Estrin's scheme, and `2^n` assembled from its bits in
//! two halves so that subnormal results round once. It is within 2 ulp of a
//! correctly rounded `exp` over the whole domain (tested against `f64::exp`).
//!
//! On x86-64 CPUs with AVX2 the weight loop is compiled a second time for
//! AVX2 and chosen at run time; Rust never fuses a multiply and an add on its
//! own, so both versions give identical bits.

/// ln 2 split as in fdlibm: the high part has 32 trailing zero bits, so
/// `n * LN2_HI` is exact for every `n` here.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// Below this, `exp(x)` rounds to 0.
const MIN_ARG: f64 = -745.2;
/// 1.5 · 2^52: adding it rounds to an integer, which then sits in the low
/// mantissa bits.
const SHIFT: f64 = 6_755_399_441_055_744.0;

/// `2^n` for an integer `n` in `[-1022, 1023]`, built from its bits.
#[inline(always)]
fn pow2(n: i64) -> f64 {
    f64::from_bits(((n + 1023) as u64) << 52)
}

/// `exp(x)` for `x <= 0` (NaN gives NaN, `x < -745.2` gives 0). Small positive
/// `x`, up to about 700, are exact too, which covers rounding ties at the maximum.
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    let clamped = if x < MIN_ARG { MIN_ARG } else { x };
    let shifted = clamped * LOG2_E + SHIFT;
    let n = shifted - SHIFT;
    let n_int = shifted.to_bits() as i64 - SHIFT.to_bits() as i64;
    let r = (clamped - n * LN2_HI) - n * LN2_LO;
    // e^r = sum of r^k / k!, k <= 13, by Estrin's scheme: a dependency chain
    // of 4 multiply-adds instead of Horner's 13, so that the vectorised loop is
    // not latency-bound.
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let p01 = 1.0 + r;
    let p23 = 0.5 + r * (1.0 / 6.0);
    let p45 = 1.0 / 24.0 + r * (1.0 / 120.0);
    let p67 = 1.0 / 720.0 + r * (1.0 / 5_040.0);
    let p89 = 1.0 / 40_320.0 + r * (1.0 / 362_880.0);
    let p1011 = 1.0 / 3_628_800.0 + r * (1.0 / 39_916_800.0);
    let p1213 = 1.0 / 479_001_600.0 + r * (1.0 / 6_227_020_800.0);
    let q0 = p01 + r2 * p23;
    let q1 = p45 + r2 * p67;
    let q2 = p89 + r2 * p1011;
    let s0 = q0 + r4 * q1;
    let s1 = q2 + r4 * p1213;
    let p = s0 + r8 * s1;
    // n is in [-1076, 1023]: both halves are normal powers of two.
    let half = n_int >> 1;
    let value = p * pow2(half) * pow2(n_int - half);
    let value = if x < MIN_ARG { 0.0 } else { value };
    // The comparisons above are false for NaN; keep NaN a NaN.
    if x.is_nan() {
        f64::NAN
    } else {
        value
    }
}

/// `weights[k] = exp(-((y - x_k) · inv_sigma)^2 / 2 - max_lw)` for every particle
/// `x_k` of `observed`.
pub fn gaussian_weights(
    weights: &mut [f64],
    observed: &[f64],
    y: f64,
    inv_sigma: f64,
    max_lw: f64,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { gaussian_weights_avx2(weights, observed, y, inv_sigma, max_lw) };
            return;
        }
    }
    gaussian_weights_portable(weights, observed, y, inv_sigma, max_lw);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gaussian_weights_avx2(
    weights: &mut [f64],
    observed: &[f64],
    y: f64,
    inv_sigma: f64,
    max_lw: f64,
) {
    gaussian_weights_portable(weights, observed, y, inv_sigma, max_lw);
}

#[inline(always)]
fn gaussian_weights_portable(
    weights: &mut [f64],
    observed: &[f64],
    y: f64,
    inv_sigma: f64,
    max_lw: f64,
) {
    for (w, &x) in weights.iter_mut().zip(observed) {
        let z = (y - x) * inv_sigma;
        *w = exp_nonpositive(-0.5 * z * z - max_lw);
    }
}

/// `weights[k] = exp(log_weights[k] - max)` for log-weights whose largest is
/// `max` (so every argument is `<= 0`; NaN gives NaN, -inf gives 0): the
/// bootstrap filter's normalisation (`weights::normalise`), vectorised as
/// [`gaussian_weights`] is.
pub fn shifted_exp(weights: &mut [f64], log_weights: &[f64], max: f64) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { shifted_exp_avx2(weights, log_weights, max) };
            return;
        }
    }
    shifted_exp_portable(weights, log_weights, max);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn shifted_exp_avx2(weights: &mut [f64], log_weights: &[f64], max: f64) {
    shifted_exp_portable(weights, log_weights, max);
}

#[inline(always)]
fn shifted_exp_portable(weights: &mut [f64], log_weights: &[f64], max: f64) {
    for (w, &v) in weights.iter_mut().zip(log_weights) {
        *w = exp_nonpositive(v - max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn matches_std_exp_within_two_ulp() {
        let mut worst = 0;
        let mut x = 0.0f64;
        // Dense near 0, then over the whole domain down to underflow.
        while x > -746.0 {
            let (ours, std) = (exp_nonpositive(x), x.exp());
            if std >= f64::MIN_POSITIVE {
                worst = worst.max(ulps(ours, std));
            } else {
                // Subnormal results: a few subnormal steps of absolute error.
                assert!(
                    (ours - std).abs() <= 4.0 * 4.9e-324,
                    "x = {x}: {ours} vs {std}"
                );
            }
            x -= if x > -1.0 { 1e-4 } else { 7.3e-3 };
        }
        assert!(worst <= 2, "worst error {worst} ulp");
    }

    /// The vectorised loop gives `exp_nonpositive`'s bits, value for value.
    #[test]
    fn shifted_exp_is_exp_nonpositive_of_each_value() {
        let lw: Vec<f64> = (0..1003)
            .map(|i| match i % 7 {
                0 => f64::NEG_INFINITY,
                1 => f64::NAN,
                _ => -(i as f64) * 0.37 + 3.0,
            })
            .collect();
        let mut w = vec![0.0; lw.len()];
        shifted_exp(&mut w, &lw, 3.0);
        for (&wk, &v) in w.iter().zip(&lw) {
            assert_eq!(wk.to_bits(), exp_nonpositive(v - 3.0).to_bits(), "{v}");
        }
    }

    #[test]
    fn edge_cases() {
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-0.0), 1.0);
        assert_eq!(exp_nonpositive(-800.0), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
        assert!(exp_nonpositive(f64::NAN).is_nan());
        assert!(exp_nonpositive(-745.0) > 0.0);
        assert!((exp_nonpositive(1e-12) - 1.0).abs() < 1e-11);
    }

    #[test]
    fn dispatched_and_portable_loops_agree_bit_for_bit() {
        let xs: Vec<f64> = (0..1001).map(|i| i as f64 * 1e-3).collect();
        let (mut a, mut b) = (vec![0.0; 1001], vec![0.0; 1001]);
        gaussian_weights(&mut a, &xs, 0.3, 1.0 / 0.02, 0.0);
        gaussian_weights_portable(&mut b, &xs, 0.3, 1.0 / 0.02, 0.0);
        assert_eq!(a, b);
    }
}
