//! One numeric parameter: its kernels sorted by centre, and per point only those in a window
//! around it, whose width follows from a bound on the terms, are visited.

use std::ops::Range;

use super::cell::{Cell, cell_bound, threshold};
use super::{Density, Scratch, log_sum_exp};

/// Sorted kernels are visited in blocks of this many; a block whose widest kernel cannot reach
/// the point is passed over whole.
pub(super) const BLOCK: usize = 16;

/// Bounds on the terms of a single numeric parameter's kernels (the prior's aside): a kernel at
/// z bandwidths from the point (or its cell) has a term at most `top` − z²/2 (for a cell, at
/// z ≥ 1), and z is at least the distance over the kernel's block's largest bandwidth.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Window {
    /// The largest bandwidth.
    pub(super) sigma_max: f64,
    /// Per block of [`BLOCK`] sorted kernels, the largest bandwidth.
    pub(super) block_sigma: Vec<f64>,
    /// The largest ln w + c (continuous) or ln w − ln mass − ln √(2π) (stepped).
    pub(super) top: f64,
}

impl Window {
    /// Into `ranges`, the ranges of sorted kernels (centres `mu`) that may reach [l, r]: the
    /// kernels of blocks with a centre within `z_cut` times the block's largest bandwidth of
    /// it. Any other kernel is more than `z_cut` of its bandwidths away.
    fn ranges(&self, mu: &[f64], l: f64, r: f64, z_cut: f64, ranges: &mut Vec<Range<usize>>) {
        ranges.clear();
        let n = mu.len();
        let half = self.sigma_max * z_cut;
        if !half.is_finite() {
            ranges.push(0..n);
            return;
        }
        let lo = mu.partition_point(|&m| m < l - half);
        let hi = lo + mu[lo..].partition_point(|&m| m <= r + half);
        let mut start = lo;
        while start < hi {
            let block = start / BLOCK;
            let end = ((block + 1) * BLOCK).min(hi);
            let dist = (mu[start] - r).max(l - mu[end - 1]).max(0.0);
            if dist <= self.block_sigma[block] * z_cut {
                match ranges.last_mut() {
                    Some(last) if last.end == start => last.end = end,
                    _ => ranges.push(start..end),
                }
            }
            start = end;
        }
    }
}

impl Density {
    /// One continuous parameter at t. A kernel z bandwidths from t has a term at most
    /// top − z²/2: with θ the [`threshold`] of the largest term among t's two neighbours and
    /// the prior, kernels more than √(2(top − θ)) bandwidths away are left out.
    pub(super) fn continuous_window(
        &self,
        w: &Window,
        t: f64,
        mu: &[f64],
        inv: &[f64],
        c: &[f64],
        scratch: &mut Scratch,
    ) -> f64 {
        let lw = &self.log_weights;
        let term = |k: usize| {
            let z = (t - mu[k]) * inv[k];
            lw[k] + (c[k] - 0.5 * z * z)
        };
        let n = self.n_obs();
        let near = mu[..n].partition_point(|&m| m < t);
        let theta = threshold(self.floor(near, n, term));
        let z_cut = (2.0 * (w.top - theta)).max(0.0).sqrt();
        w.ranges(&mu[..n], t, t, z_cut, &mut scratch.ranges);
        let terms = &mut scratch.terms;
        terms.clear();
        for range in scratch.ranges.iter().cloned() {
            terms.extend(range.map(term));
        }
        if self.has_prior {
            terms.push(term(n));
        }
        log_sum_exp(terms)
    }

    /// One stepped parameter at a cell [l, r]. A kernel z ≥ 1 bandwidths from the cell has a
    /// term at most top − z²/2 (see [`cell_bound`]): with θ the [`threshold`] of the largest
    /// term among the cell's two neighbours and the prior, kernels more than
    /// max(1, √(2(top − θ))) bandwidths away are left out, and of the others those whose
    /// [`cell_bound`] is below θ, before their masses are computed.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn stepped_window(
        &self,
        w: &Window,
        cell: &mut Cell,
        mu: &[f64],
        inv: &[f64],
        ln_sigma: &[f64],
        kinds: &[(f64, f64, f64)],
        kind_of: &[usize],
        scratch: &mut Scratch,
    ) -> f64 {
        let lw = &self.log_weights;
        let has_prior = self.has_prior;
        let n = self.n_obs();
        let (l, r, ln_width) = (cell.l, cell.r, cell.ln_width);
        let near = mu[..n].partition_point(|&m| m < 0.5 * (l + r));
        let masses = &mut scratch.masses;
        let mut term = |k: usize| lw[k] + cell.term(kinds, kind_of[k], has_prior, masses);
        let theta = threshold(self.floor(near, n, &mut term));
        let z_cut = (2.0 * (w.top - theta)).sqrt().max(1.0);
        w.ranges(&mu[..n], l, r, z_cut, &mut scratch.ranges);
        let terms = &mut scratch.terms;
        terms.clear();
        for range in scratch.ranges.iter().cloned() {
            for k in range {
                let (a, b) = ((l - mu[k]) * inv[k], (r - mu[k]) * inv[k]);
                if self.base_bound[k] + cell_bound(a, b, ln_width - ln_sigma[k]) >= theta {
                    terms.push(term(k));
                }
            }
        }
        if has_prior {
            terms.push(term(n));
        }
        log_sum_exp(terms)
    }

    /// The largest of the terms of the sorted kernels either side of position `near` (of `n`)
    /// and of the prior: the largest term is at least this.
    fn floor(&self, near: usize, n: usize, mut term: impl FnMut(usize) -> f64) -> f64 {
        let mut floor = f64::NEG_INFINITY;
        for k in [near.wrapping_sub(1), near] {
            if k < n {
                floor = floor.max(term(k));
            }
        }
        if self.has_prior {
            floor = floor.max(term(n));
        }
        floor
    }
}
