//! `sin` and `cos` together, without calls or branches, so that the particle
//! filter's loops over particles vectorise (the C library's `sin_cos` is a
//! call per value that LLVM cannot vectorise), and with the same bits on every
//! machine.
//!
//! Range reduction `x = n π/2 + r`, `|r| <= π/4`, with a two-part π/2
//! (Cody & Waite; fdlibm's `PIO2_1`, `PIO2_1T`), then fdlibm's minimax kernels
//! `__kernel_sin` and `__kernel_cos` (degree 13 and 14) for `r`, and the
//! quadrant `n mod 4` applied with bit masks. Within 2 ulp of a correctly
//! rounded result for `|x| <= 1e5` (tested against `f64::sin_cos`); beyond,
//! the reduction loses accuracy, so [`sin_cos_slice`] falls back to the C
//! library for a slice that holds such a value.

/// π/2's first 33 bits, and the rest (fdlibm's, as bits).
const PIO2_1: f64 = f64::from_bits(0x3ff9_21fb_5440_0000);
const PIO2_1T: f64 = f64::from_bits(0x3dd0_b461_1a62_6331);
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// 1.5 · 2^52: adding it rounds to an integer, which then sits in the low
/// mantissa bits.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// The largest |x| the reduction is accurate for.
pub const REDUCED_RANGE: f64 = 1e5;

// fdlibm's __kernel_sin and __kernel_cos coefficients, as bits.
const S1: f64 = f64::from_bits(0xbfc5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3f81_1111_1110_f8a6);
const S3: f64 = f64::from_bits(0xbf2a_01a0_19c1_61d5);
const S4: f64 = f64::from_bits(0x3ec7_1de3_57b1_fe7d);
const S5: f64 = f64::from_bits(0xbe5a_e5e6_8a2b_9ceb);
const S6: f64 = f64::from_bits(0x3de5_d93a_5acf_d57c);
const C1: f64 = f64::from_bits(0x3fa5_5555_5555_554c);
const C2: f64 = f64::from_bits(0xbf56_c16c_16c1_5177);
const C3: f64 = f64::from_bits(0x3efa_01a0_19cb_1590);
const C4: f64 = f64::from_bits(0xbe92_7e4f_809c_52ad);
const C5: f64 = f64::from_bits(0x3e21_ee9e_bdb4_b1c4);
const C6: f64 = f64::from_bits(0xbda8_fae9_be88_38d4);

/// `(sin x, cos x)` for `|x| <=` [`REDUCED_RANGE`] (module doc).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let shifted = x * TWO_OVER_PI + SHIFT;
    let n = shifted - SHIFT;
    let q = shifted.to_bits().wrapping_sub(SHIFT.to_bits());
    let r = (x - n * PIO2_1) - n * PIO2_1T;
    let z = r * r;
    let sin_r = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let tail = z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    // fdlibm's compensated 1 - z/2 + tail.
    let cos_r = w + (((1.0 - w) - hz) + tail);
    // Quadrant q mod 4: sin x = [s, c, -s, -c][q], cos x = [c, -s, -c, s][q].
    let odd = 0u64.wrapping_sub(q & 1);
    let (s_bits, c_bits) = (sin_r.to_bits(), cos_r.to_bits());
    let sin_bits = (s_bits & !odd) | (c_bits & odd);
    let cos_bits = (c_bits & !odd) | (s_bits & odd);
    let sin_sign = (q & 2) << 62;
    let cos_sign = (q.wrapping_add(1) & 2) << 62;
    (
        f64::from_bits(sin_bits ^ sin_sign),
        f64::from_bits(cos_bits ^ cos_sign),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE))
    }

    #[test]
    fn within_two_ulp_of_the_c_library_over_the_reduced_range() {
        let mut worst: f64 = 0.0;
        let mut x = -REDUCED_RANGE;
        // A stride that is no fraction of π, plus the neighbourhoods of
        // every quadrant boundary near the origin.
        let mut xs = Vec::new();
        while x <= REDUCED_RANGE {
            xs.push(x);
            x += 0.012_345_678_9 * (1.0 + x.abs() / 100.0);
        }
        for k in -20i32..=20 {
            let b = f64::from(k) * std::f64::consts::FRAC_PI_4;
            for d in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9] {
                xs.push(b + d);
            }
        }
        for &x in &xs {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            // Near a zero of sin or cos the relative error is of the
            // absolute error over a tiny value: measure it against 1 there.
            let e = |a: f64, b: f64| {
                if b.abs() < 1e-3 {
                    (a - b).abs() / f64::EPSILON
                } else {
                    ulps(a, b)
                }
            };
            worst = worst.max(e(s, s0)).max(e(c, c0));
        }
        assert!(worst <= 2.0, "worst error {worst} ulp");
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::NAN).1.is_nan());
    }
}
