//! The log-sum-exp that ends every Parzen log-density, ln Σ eᵛ over the kernels' terms, with an
//! exp written for it: Cody–Waite range reduction and a polynomial, free of branches and calls,
//! so that LLVM vectorises the loop over the terms (libm's `exp` is one call per term).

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
/// terms or all −∞. `scratch` is working memory, reused between calls.
pub fn log_sum_exp(terms: &[f64], scratch: &mut Vec<f64>) -> f64 {
    let m = max(terms);
    if m == f64::NEG_INFINITY {
        return m;
    }
    // Differences to the largest that are kept, packed without branches.
    scratch.clear();
    scratch.resize(terms.len(), 0.0);
    let mut n = 0;
    for &v in terms {
        let d = v - m;
        scratch[n] = d;
        n += usize::from(d > -CUTOFF);
    }
    let kept = &scratch[..n];
    let mut lanes = [0.0; LANES];
    let chunks = kept.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for (l, &d) in lanes.iter_mut().zip(c) {
            *l += exp(d);
        }
    }
    let mut sum = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
    for &d in rest {
        sum += exp(d);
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
        let mut scratch = Vec::new();
        for n in [1, 2, 3, 5, 8, 30, 1000, 5000] {
            for scale in [1.0, 30.0, 1e6] {
                let mut terms: Vec<f64> = (0..n)
                    .map(|_| -scale * rng.random::<f64>() - 1e3 * scale)
                    .collect();
                if n > 3 {
                    terms[1] = f64::NEG_INFINITY;
                }
                let (got, want) = (log_sum_exp(&terms, &mut scratch), plain(&terms));
                assert!(
                    (got - want).abs() <= 1e-15 * want.abs().max(1.0),
                    "{n} terms at scale {scale}: {got} vs {want}"
                );
            }
        }
        assert_eq!(log_sum_exp(&[], &mut scratch), f64::NEG_INFINITY);
        let none = [f64::NEG_INFINITY; 3];
        assert_eq!(log_sum_exp(&none, &mut scratch), f64::NEG_INFINITY);
        assert_eq!(max(&[1.0, f64::NAN, 3.0, 2.0, -1.0]), 3.0);
    }
}
