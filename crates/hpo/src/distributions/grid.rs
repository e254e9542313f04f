//! A stepped float's upper bound on its grid, as Optuna computes it.

/// `high` lowered onto the grid low + k·step as Optuna does it: in decimal arithmetic on the
/// numbers' shortest representations (Python's `Decimal(str(x))`), so that a grid point such
/// as 0.9 stays 0.9 and Optuna, re-snapping on load, lands on the same point. Numbers whose
/// representations need more than 30 decimals fall back to binary arithmetic.
pub(super) fn snap_high(low: f64, high: f64, step: f64) -> f64 {
    /// Digits and decimal places of a shortest representation, e.g. "0.25" → (25, 2).
    fn parts(x: f64) -> Option<(i128, u32)> {
        let text = format!("{x}");
        let (int, frac) = text.split_once('.').unwrap_or((&text, ""));
        let digits: i128 = format!("{int}{frac}").parse().ok()?;
        Some((digits, u32::try_from(frac.len()).ok()?))
    }
    let decimal = || -> Option<f64> {
        let [(l, pl), (h, ph), (s, ps)] = [parts(low)?, parts(high)?, parts(step)?];
        let places = pl.max(ph).max(ps);
        if places > 30 {
            return None;
        }
        let scale = |v: i128, p: u32| v.checked_mul(10i128.checked_pow(places - p)?);
        let (l, h, s) = (scale(l, pl)?, scale(h, ph)?, scale(s, ps)?);
        let r = h.checked_sub(l)?;
        if s <= 0 || r % s == 0 {
            return Some(high);
        }
        let snapped = (r / s).checked_mul(s)?.checked_add(l)?;
        let text = format!("{snapped}e-{places}");
        text.parse().ok()
    };
    decimal().unwrap_or_else(|| {
        let k = ((high - low) / step + 1e-9).floor();
        let on_grid = low + k * step;
        if (on_grid - high).abs() > 1e-9 * high.abs().max(step) {
            on_grid
        } else {
            high
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distributions::FloatDistribution;

    #[test]
    fn a_stepped_high_is_snapped_in_decimal_as_optuna_does() {
        assert_eq!(snap_high(0.1, 0.95, 0.2), 0.9);
        assert_eq!(snap_high(0.0, 1.0, 0.1), 1.0);
        assert_eq!(snap_high(-0.05, 0.3, 0.1), 0.25);
        let d = FloatDistribution::new("x", 0.1, 0.95, false, Some(0.2)).unwrap();
        assert_eq!(d.high, 0.9);
    }
}
