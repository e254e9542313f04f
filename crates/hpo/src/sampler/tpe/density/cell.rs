//! A stepped parameter's grid cells: a cell's term under a kind of kernel (its probability,
//! computed at most once, by a short series where the cell is narrow), and the bounds that let
//! the evaluation leave kernels out before computing their terms.

use std::collections::HashMap;

use super::CUTOFF;
use crate::sampler::tpe::truncnorm::{self, LN_SQRT_2PI};

/// A grid cell of a stepped parameter at which terms are needed, with the terms of the kinds of
/// kernels computed so far.
pub(super) struct Cell {
    /// The point's internal value.
    pub(super) value: f64,
    /// The cell's ends in the sampling space.
    pub(super) l: f64,
    pub(super) r: f64,
    /// ln(r − l).
    pub(super) ln_width: f64,
    /// Per kind, its term at the cell; NaN until computed.
    by_kind: Vec<f64>,
}

impl Cell {
    pub(super) fn new(value: f64, log: bool, step: f64, n_kinds: usize) -> Self {
        let (l, r) = if log {
            ((value - step / 2.0).ln(), (value + step / 2.0).ln())
        } else {
            (value - step / 2.0, value + step / 2.0)
        };
        Self {
            value,
            l,
            r,
            ln_width: (r - l).ln(),
            by_kind: vec![f64::NAN; n_kinds],
        }
    }

    /// The term of a kind at this cell: ln(Φ(b) − Φ(a)) − ln mass, by the series for short
    /// intervals where it applies (most cells of fine grids, log-scaled ones among them), else
    /// from `masses`. Beside the prior, a cell 40 bandwidths out (mass below e⁻⁸⁰⁰) counts as
    /// nothing.
    pub(super) fn term(
        &mut self,
        kinds: &[(f64, f64, f64)],
        kind: usize,
        has_prior: bool,
        masses: &mut Masses,
    ) -> f64 {
        let known = self.by_kind[kind];
        if !known.is_nan() {
            return known;
        }
        let (m, s, lm) = kinds[kind];
        let (a, b) = ((self.l - m) / s, (self.r - m) / s);
        let t = if has_prior && (a > 40.0 || b < -40.0) {
            f64::NEG_INFINITY
        } else {
            truncnorm::log_short_mass(a, b).unwrap_or_else(|| masses.get(a, b)) - lm
        };
        self.by_kind[kind] = t;
        t
    }
}

/// Masses ln(Φ(b) − Φ(a)) by the exact bits of (a, b), each computed once: on a grid, cells
/// and kernel centres repeat their offsets, and with them the bits of (a, b) (for a float step
/// of 0.001 over 100 values, one of two pairs of cells and kernels at a given offset shares
/// them with the rest; for integers all do).
#[derive(Default)]
pub(super) struct Masses(HashMap<(u64, u64), f64>);

impl Masses {
    fn get(&mut self, a: f64, b: f64) -> f64 {
        *self
            .0
            .entry((a.to_bits(), b.to_bits()))
            .or_insert_with(|| truncnorm::log_gauss_mass(a, b))
    }
}

/// The terms at or below which a log-sum-exp whose largest term is at least `floor` surely
/// leaves a term out: [`CUTOFF`] below, with a margin far above the rounding errors of the
/// terms and of bounds on them.
pub(super) fn threshold(floor: f64) -> f64 {
    floor - CUTOFF - (1e-3 + 1e-9 * floor.abs())
}

/// An upper bound of ln(Φ(b) − Φ(a)) for the cell [a, b] (in bandwidths from the centre) of
/// width e^`ln_width`: with z the distance from the centre to the cell, the mass is at most the
/// width times φ(z), at most 1, and for z ≥ 1 at most φ(z)/z ≤ φ(z) (Mills' ratio).
#[inline(always)]
pub(super) fn cell_bound(a: f64, b: f64, ln_width: f64) -> f64 {
    let z = a.max(-b).max(0.0);
    let width = if z >= 1.0 {
        ln_width.min(0.0)
    } else {
        ln_width
    };
    (width - 0.5 * z * z - LN_SQRT_2PI).min(0.0)
}
