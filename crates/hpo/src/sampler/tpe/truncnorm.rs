//! The standard normal's log-CDF, its inverse and the truncated normal's log-density and
//! quantiles, in log space where the tails need it (kernels may sit 100 bandwidths from a bound).

use std::f64::consts::{FRAC_1_SQRT_2, LN_2, PI};

/// ln √(2π).
pub const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;

/// ln φ(z), the log-density of the standard normal.
pub fn ln_pdf(z: f64) -> f64 {
    -0.5 * z * z - LN_SQRT_2PI
}

/// ln Φ(z), accurate in both tails.
pub fn log_ndtr(z: f64) -> f64 {
    if z > 6.0 {
        // Φ(z) = 1 − Φ(−z) with Φ(−z) tiny.
        (-0.5 * libm::erfc(z * FRAC_1_SQRT_2)).ln_1p()
    } else if z > -20.0 {
        (0.5 * libm::erfc(-z * FRAC_1_SQRT_2)).ln()
    } else {
        // Asymptotic series of the Mills ratio: Φ(z) ≈ φ(z)/(−z) · (1 − 1/z² + 3/z⁴ − 15/z⁶).
        let w = 1.0 / (z * z);
        let series = 1.0 - w * (1.0 - w * (3.0 - w * (15.0 - 105.0 * w)));
        ln_pdf(z) - (-z).ln() + series.ln()
    }
}

/// ln(1 − eˣ) for x ≤ 0.
fn log1mexp(x: f64) -> f64 {
    if x > -LN_2 {
        (-x.exp_m1()).ln()
    } else {
        (-x.exp()).ln_1p()
    }
}

/// ln(eᵃ + eᵇ).
fn logaddexp(a: f64, b: f64) -> f64 {
    let m = a.max(b);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + ((a - m).exp() + (b - m).exp()).ln()
}

/// ln(Φ(b) − Φ(a)) for a ≤ b: the log-probability of the standard normal on [a, b].
pub fn log_gauss_mass(a: f64, b: f64) -> f64 {
    if b <= 0.0 {
        let lb = log_ndtr(b);
        lb + log1mexp(log_ndtr(a) - lb)
    } else if a > 0.0 {
        log_gauss_mass(-b, -a)
    } else {
        // Both tails outside [a, b] are at most one half each; beyond 8.5 standard deviations
        // a tail is below 1e-17 and leaves ln(1 − tail) = 0 at double precision (this spares
        // most kernels' normalisers the error function).
        let tail = |z: f64| {
            if z > 8.5 {
                0.0
            } else {
                0.5 * libm::erfc(z * FRAC_1_SQRT_2)
            }
        };
        let (left, right) = (tail(-a), tail(b));
        if left == 0.0 && right == 0.0 {
            // ln(1 − 0 − 0) is −0, as ln_1p(−0) gives, without calling it: most kernels lie
            // well inside their interval.
            -0.0
        } else {
            (-left - right).ln_1p()
        }
    }
}

/// ln(Φ(b) − Φ(a)) for a short interval, from the Taylor series of φ about its midpoint c, with
/// h the half-width: Φ(b) − Φ(a) = 2h φ(c) Σₖ He₂ₖ(c) h²ᵏ/(2k + 1)!, He the (probabilists')
/// Hermite polynomials (φ⁽ⁿ⁾ = (−1)ⁿ Heₙ φ). For h ≤ ½ and h|c| ≤ 2 the terms after the
/// twelfth sum to less than 1e-20 of the whole, and the sum stops earlier where the terms have
/// become negligible (4 to 7 terms for a cell a tenth of a bandwidth wide), with the same
/// result to the last bit over that range (both checked numerically on a fine grid); there is
/// no cancellation. Cheaper than two error functions, and accurate far into the tails, where
/// the difference of two tail probabilities loses digits. `None` outside that range.
pub fn log_short_mass(a: f64, b: f64) -> Option<f64> {
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    if !(h > 0.0 && h <= 0.5 && h * c.abs() <= 2.0) {
        return None;
    }
    let h2 = h * h;
    // He₂ₖ and He₂ₖ₊₁ by the recurrence Heₙ₊₁ = c Heₙ − n Heₙ₋₁; p = h²ᵏ/(2k + 1)!.
    let (mut even, mut odd) = (1.0, c);
    let (mut p, mut sum) = (1.0, 1.0);
    for k in 1..=12 {
        let n = f64::from(2 * k);
        even = c * odd - (n - 1.0) * even;
        odd = c * even - n * odd;
        p *= h2 / (n * (n + 1.0));
        sum += even * p;
        // Done when this term and the next odd polynomial's are negligible: He₂ₖ and He₂ₖ₊₁
        // have no common root, so a term that is small by accident does not stop the sum.
        if (even.abs() + h * odd.abs()) * p <= 1e-17 * sum {
            break;
        }
    }
    Some(-0.5 * c * c - LN_SQRT_2PI + (2.0 * h * sum).ln())
}

/// Φ⁻¹(eʸ) for y ≤ ln ½: Acklam's rational approximation (or the tail asymptote where eʸ
/// underflows), polished by Newton steps on ln Φ.
pub fn ndtri_exp(y: f64) -> f64 {
    if y == f64::NEG_INFINITY {
        return f64::NEG_INFINITY;
    }
    let mut x = if y > -700.0 {
        acklam(y.exp())
    } else {
        // −ln Φ(x) ≈ x²/2 + ln(−x√(2π)) for very negative x.
        let t = -2.0 * y;
        -(t - t.ln() - (2.0 * PI).ln()).sqrt()
    };
    for _ in 0..3 {
        let l = log_ndtr(x);
        // d ln Φ / dx = φ(x)/Φ(x).
        let step = (l - y) * (l - ln_pdf(x)).exp();
        if !step.is_finite() {
            break;
        }
        x -= step;
        if step.abs() < 1e-15 * x.abs().max(1.0) {
            break;
        }
    }
    x
}

/// Acklam's approximation of Φ⁻¹(p) (relative error below 1.2e-9).
fn acklam(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const P_LOW: f64 = 0.02425;
    if p < P_LOW {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - P_LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -acklam(1.0 - p)
    }
}

/// The quantile `u` ∈ (0, 1) of the standard normal truncated to [a, b].
pub fn ppf(u: f64, a: f64, b: f64) -> f64 {
    if a >= 0.0 {
        // Work on the mirrored interval, where the mass sits at the left end.
        return -ppf(1.0 - u, -b, -a);
    }
    let mass = log_gauss_mass(a, b);
    let below = logaddexp(log_ndtr(a), u.ln() + mass);
    let x = if below < -LN_2 {
        ndtri_exp(below)
    } else {
        let above = logaddexp(log_ndtr(-b), (1.0 - u).ln() + mass);
        -ndtri_exp(above)
    };
    x.clamp(a, b)
}

/// The log-density at `x` of the normal (`mu`, `sigma`) truncated to [low, high].
pub fn log_pdf(x: f64, mu: f64, sigma: f64, low: f64, high: f64) -> f64 {
    let z = (x - mu) / sigma;
    ln_pdf(z) - sigma.ln() - log_gauss_mass((low - mu) / sigma, (high - mu) / sigma)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ndtr_matches_known_values() {
        // Φ(0) = ½, Φ(−1.959963984540054) = 0.025, ln Φ(−40) from the Mills-ratio series.
        assert!((log_ndtr(0.0) - 0.5f64.ln()).abs() < 1e-15);
        assert!((log_ndtr(-1.959_963_984_540_054) - 0.025f64.ln()).abs() < 1e-12);
        assert!((log_ndtr(-40.0) - -804.608_442_013_753_8).abs() < 1e-9);
        assert!((log_ndtr(8.0) - -6.220_960_574_271_778e-16).abs() < 1e-25);
        // Continuity where the formula switches.
        assert!((log_ndtr(-20.0 + 1e-9) - log_ndtr(-20.0 - 1e-9)).abs() < 1e-6);
    }

    #[test]
    fn ndtri_inverts_log_ndtr_across_the_range() {
        for &x in &[-60.0, -37.0, -20.0, -5.0, -1.0, -0.1, 0.0] {
            let back = ndtri_exp(log_ndtr(x));
            assert!(
                (back - x).abs() < 1e-9 * x.abs().max(1.0),
                "x {x} came back as {back}"
            );
        }
    }

    #[test]
    fn truncated_quantiles_stay_inside_and_invert_the_cdf() {
        for &(a, b) in &[
            (-1.0, 1.0),
            (-100.0, -99.0),
            (50.0, 80.0),
            (-3.0, 0.5),
            (0.2, 0.3),
        ] {
            let mass = log_gauss_mass(a, b);
            for &u in &[1e-9, 0.1, 0.5, 0.9, 1.0 - 1e-9] {
                let x = ppf(u, a, b);
                assert!((a..=b).contains(&x), "ppf({u}, {a}, {b}) = {x}");
                // CDF of the truncated normal at x is the mass on [a, x] over the mass on [a, b].
                let cdf = (log_gauss_mass(a, x) - mass).exp();
                assert!((cdf - u).abs() < 1e-7, "u {u} on [{a}, {b}]: cdf {cdf}");
            }
        }
    }

    /// The short-interval series agrees with the error-function difference where that is
    /// accurate, and is additive (the halves' masses sum to the whole's) deep in the tails,
    /// where it is not.
    #[test]
    fn short_interval_series_matches_the_error_functions() {
        for i in -80..=80 {
            let c = f64::from(i) * 0.1;
            for h in [0.49, 0.3, 0.1, 0.01, 1e-3] {
                if h * c.abs() > 1.99 {
                    continue;
                }
                let (a, b) = (c - h, c + h);
                let got = log_short_mass(a, b).expect("in range");
                let want = log_gauss_mass(a, b);
                assert!(
                    (got - want).abs() <= 1e-13 * want.abs().max(1.0),
                    "[{a}, {b}]: {got} vs {want}"
                );
            }
        }
        for c in [-37.0f64, -20.0, -9.5, 12.0, 30.0] {
            let h = 1.0 / (2.0 * c.abs());
            let whole = log_short_mass(c - h, c + h).unwrap();
            let left = log_short_mass(c - h, c).unwrap();
            let right = log_short_mass(c, c + h).unwrap();
            let sum = left.max(right) + (-(left - right).abs()).exp().ln_1p();
            assert!(
                (whole - sum).abs() < 1e-13 * whole.abs(),
                "c {c}: {whole} vs {sum}"
            );
        }
        assert!(log_short_mass(0.0, 1.5).is_none());
        assert!(log_short_mass(10.0, 10.5).is_none());
        assert!(log_short_mass(1.0, 1.0).is_none());
    }

    #[test]
    fn truncated_density_integrates_to_one() {
        let (mu, sigma, lo, hi) = (0.9, 0.05, 0.0, 1.0);
        let n = 20_000;
        let h = (hi - lo) / n as f64;
        let total: f64 = (0..n)
            .map(|i| log_pdf(lo + (i as f64 + 0.5) * h, mu, sigma, lo, hi).exp() * h)
            .sum();
        assert!((total - 1.0).abs() < 1e-6, "integral {total}");
    }
}
