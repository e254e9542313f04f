//! exp and ln for the loops over a Parzen estimator's kernels, and the log-sum-exp that ends
//! every log-density (ln Σ eᵛ over the kernels' terms). Both functions reduce the argument by
//! powers of two and evaluate a series, free of branches and calls, so that LLVM vectorises the
//! loops they sit in (libm's are one call per element).

use std::f64::consts::LOG2_E;

/// Terms more than this below the largest are left out of a log-sum-exp: e⁻³⁷ ≈ 1e-16 of the
/// largest is below the rounding error of the sum.
pub const CUTOFF: f64 = 37.0;

/// ln 2 in two parts: the high part has 32 significant bits, so k · `LN2_HI` is exact for
/// |k| < 2²¹; `LN2_LO` is the rest (fdlibm's split).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// 1.5 · 2⁵²: adding it rounds a number of magnitude below 2⁵¹ to an integer, which then sits
/// in the low bits of the sum's representation.
const SHIFT: f64 = 6_755_399_441_055_744.0;

/// 1/n! for n = 2 … 13: the Taylor series of eʳ to r¹³ has a truncation error below 5e-18
/// (relative) for |r| ≤ ln 2 / 2.
const INV_FACT: [f64; 12] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// eˣ within two ulp of the correctly rounded value, subnormal results included; 0 below
/// about −745.1, ∞ above about 709.8, NaN for NaN.
///
/// x = k ln 2 + r with k the integer nearest x / ln 2 and |r| ≤ ln 2 / 2 (Cody–Waite: r is
/// exact up to one rounding), eˣ = 2ᵏ eʳ. The scaling by 2ᵏ is done by two exact powers of two
/// so that k may reach the subnormal range, where the second product rounds once.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    // Outside this range e^x rounds to 0 or ∞ anyway; inside it k stays within ±1076.
    let x = x.clamp(-746.0, 710.0);
    let t = x * LOG2_E + SHIFT;
    let k = t - SHIFT;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut q = INV_FACT[11];
    for &c in INV_FACT[..11].iter().rev() {
        q = q * r + c;
    }
    let p = 1.0 + (r + (r * r) * q);
    // k + 2 · 1023 from the low bits of t, split into two biased exponents of normal numbers.
    let e = t
        .to_bits()
        .wrapping_sub(SHIFT.to_bits())
        .wrapping_add(2 * 1023);
    let e1 = e >> 1;
    let e2 = e - e1;
    p * f64::from_bits(e1 << 52) * f64::from_bits(e2 << 52)
}

/// √2: the upper end of the mantissa's range in [`ln`].
const SQRT_2: f64 = std::f64::consts::SQRT_2;

/// 2/(2k + 1) for k = 1 … 11: ln(1 + f) = 2 atanh(s), s = f/(2 + f), is 2s + s R(s²) with R(z)
/// = Σ 2zᵏ/(2k + 1); for |s| ≤ 0.1716 (f between √½ − 1 and √2 − 1) the terms left out are
/// below 1e-18 of the result.
const ATANH: [f64; 11] = [
    2.0 / 3.0,
    2.0 / 5.0,
    2.0 / 7.0,
    2.0 / 9.0,
    2.0 / 11.0,
    2.0 / 13.0,
    2.0 / 15.0,
    2.0 / 17.0,
    2.0 / 19.0,
    2.0 / 21.0,
    2.0 / 23.0,
];

/// ln x within two ulp of the correctly rounded value for positive x (subnormal included); −∞
/// at 0, ∞ at ∞, NaN below 0 and for NaN.
///
/// x = 2ᵉ m with m in [√½, √2), f = m − 1 (exact), ln x = e ln 2 + ln(1 + f), and ln(1 + f)
/// = f − (f²/2 − s (f²/2 + R)) so that the leading f carries no rounding (fdlibm's
/// arrangement), with s and R as for [`ATANH`].
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    // Subnormals are scaled into the normal range first.
    let tiny = x < f64::MIN_POSITIVE;
    let y = if tiny { x * TWO_52 } else { x };
    let bits = y.to_bits();
    // The biased exponent as a float, through the same low-bits trick as in `exp`.
    let biased = f64::from_bits((bits >> 52) | TWO_52.to_bits()) - TWO_52;
    let m = f64::from_bits((bits & MANTISSA) | 1f64.to_bits());
    let big = m > SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let e = biased - 1023.0 + if big { 1.0 } else { 0.0 } - if tiny { 52.0 } else { 0.0 };
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let mut q = ATANH[10];
    for &c in ATANH[..10].iter().rev() {
        q = q * z + c;
    }
    let r = z * q;
    let hfsq = 0.5 * f * f;
    let v = e * LN2_HI + ((f - (hfsq - s * (hfsq + r))) + e * LN2_LO);
    let v = if x == 0.0 { f64::NEG_INFINITY } else { v };
    let v = if x == f64::INFINITY { x } else { v };
    if x >= 0.0 { v } else { f64::NAN }
}

/// 2⁵².
const TWO_52: f64 = 4_503_599_627_370_496.0;

/// The mantissa bits of an f64.
const MANTISSA: u64 = (1 << 52) - 1;

/// Number of independent accumulators: lanes the vectoriser maps onto SIMD registers, and a
/// fixed summation order (so the result is the same on every machine).
const LANES: usize = 4;

/// The largest element (−∞ for none), NaNs ignored as `f64::max` does.
pub fn max(values: &[f64]) -> f64 {
    let mut lanes = [f64::NEG_INFINITY; LANES];
    let chunks = values.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for (l, &v) in lanes.iter_mut().zip(c) {
            *l = l.max(v);
        }
    }
    let mut m = lanes[0].max(lanes[1]).max(lanes[2].max(lanes[3]));
    for &v in rest {
        m = m.max(v);
    }
    m
}

/// ln Σ eᵛ over `terms`, leaving out those more than [`CUTOFF`] below the largest; −∞ for no
/// terms or all −∞. Two vectorised passes: the largest, then the sum of the exps, each term
/// kept or dropped by a mask rather than a branch.
pub fn log_sum_exp(terms: &[f64]) -> f64 {
    let m = max(terms);
    if m == f64::NEG_INFINITY {
        return m;
    }
    let term = |v: f64| {
        let d = v - m;
        let keep = 0u64.wrapping_sub(u64::from(d > -CUTOFF));
        f64::from_bits(exp(d).to_bits() & keep)
    };
    let mut lanes = [0.0; LANES];
    let chunks = terms.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for (l, &v) in lanes.iter_mut().zip(c) {
            *l += term(v);
        }
    }
    let mut sum = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
    for &v in rest {
        sum += term(v);
    }
    m + sum.ln()
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    use super::*;

    /// Distance in units in the last place between two non-negative finite numbers (their
    /// representations are ordered as the numbers are).
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    /// Within two ulp of libm's exp everywhere from deep underflow to overflow: on a fine grid,
    /// at random points, around the ends of the normal and subnormal ranges and at the edges
    /// of the range reduction (half-integer multiples of ln 2).
    #[test]
    fn exp_is_within_two_ulp_of_libm() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let mut xs: Vec<f64> = (0..=600_000)
            .map(|i| -760.0 + 1480.0 * f64::from(i) / 600_000.0)
            .collect();
        xs.extend((0..400_000).map(|_| rng.random_range(-40.0..1.0)));
        xs.extend((0..100_000).map(|_| rng.random_range(-1e-6..1e-6)));
        for edge in [
            -745.133_219_101_941_1,
            -708.396_418_532_264_1,
            709.782_712_893_384,
        ] {
            xs.extend((-1000..=1000).map(|i| edge + f64::from(i) * 1e-13));
        }
        xs.extend((-2200..=2200).map(|i| (f64::from(i) + 0.5) * std::f64::consts::LN_2));
        let mut worst = (0, 0.0);
        for &x in &xs {
            let (got, want) = (exp(x), x.exp());
            let d = ulps(got, want);
            if d > worst.0 {
                worst = (d, x);
            }
        }
        assert!(worst.0 <= 2, "{} ulp at x = {:e}", worst.0, worst.1);
    }

    /// Within two ulp of libm's ln across all exponents (normal and subnormal), near 1, at
    /// powers of two and around the switch at √2.
    #[test]
    fn ln_is_within_two_ulp_of_libm() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(13);
        // Random bit patterns of positive finite numbers: every exponent equally often.
        let mut xs: Vec<f64> = (0..500_000)
            .map(|_| f64::from_bits(rng.random_range(1..0x7ff0_0000_0000_0000u64)))
            .collect();
        xs.extend((0..300_000).map(|_| rng.random_range(1e-3..1e3)));
        xs.extend((0..100_000).map(|_| 1.0 + rng.random_range(-1e-6..1e-6)));
        xs.extend((-1074..1024).map(|e| 2f64.powi(e)));
        for edge in [
            std::f64::consts::SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2,
            1.0,
        ] {
            xs.extend((-1000..=1000).map(|i| edge + f64::from(i) * 1e-15));
        }
        let mut worst = (0, 0.0);
        for &x in &xs {
            let (got, want) = (ln(x), x.ln());
            // Results of either sign: representations of one sign are ordered as the numbers
            // are; across zero the distances to it add up.
            let d = if got.is_sign_negative() == want.is_sign_negative() {
                ulps(got.abs(), want.abs())
            } else {
                got.abs().to_bits() + want.abs().to_bits()
            };
            if d > worst.0 {
                worst = (d, x);
            }
        }
        assert!(worst.0 <= 2, "{} ulp at x = {:e}", worst.0, worst.1);
    }

    #[test]
    fn ln_handles_the_ends_of_the_range() {
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert_eq!(ln(f64::INFINITY), f64::INFINITY);
        assert!(ln(-1.0).is_nan() && ln(f64::NAN).is_nan() && ln(f64::NEG_INFINITY).is_nan());
        assert_eq!(ln(f64::MAX), f64::MAX.ln());
        assert!((ln(5e-324) - (5e-324f64).ln()).abs() < 1e-12);
    }

    #[test]
    fn exp_handles_the_ends_of_the_range() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(-1e300), 0.0);
        assert_eq!(exp(-746.0), 0.0);
        assert_eq!(exp(-745.0), (-745.0f64).exp());
        assert!(exp(-745.0) > 0.0, "the smallest subnormal survives");
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert!(exp(f64::NAN).is_nan());
    }

    /// The log-sum-exp agrees with a plain one (libm exp, sequential sum, the same cut-off)
    /// to 1e-15, for sums of a few to thousands of terms, with −∞ terms and huge magnitudes.
    #[test]
    fn log_sum_exp_matches_the_plain_sum() {
        let plain = |terms: &[f64]| {
            let m = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if m == f64::NEG_INFINITY {
                return m;
            }
            let s: f64 = terms
                .iter()
                .map(|v| v - m)
                .filter(|d| *d > -CUTOFF)
                .map(f64::exp)
                .sum();
            m + s.ln()
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for n in [1, 2, 3, 5, 8, 30, 1000, 5000] {
            for scale in [1.0, 30.0, 1e6] {
                let mut terms: Vec<f64> = (0..n)
                    .map(|_| -scale * rng.random::<f64>() - 1e3 * scale)
                    .collect();
                if n > 3 {
                    terms[1] = f64::NEG_INFINITY;
                }
                let (got, want) = (log_sum_exp(&terms), plain(&terms));
                assert!(
                    (got - want).abs() <= 1e-15 * want.abs().max(1.0),
                    "{n} terms at scale {scale}: {got} vs {want}"
                );
            }
        }
        assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
        let none = [f64::NEG_INFINITY; 3];
        assert_eq!(log_sum_exp(&none), f64::NEG_INFINITY);
        assert_eq!(max(&[1.0, f64::NAN, 3.0, 2.0, -1.0]), 3.0);
    }
}
