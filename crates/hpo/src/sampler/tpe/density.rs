//! The log-density of a [`super::ParzenEstimator`] at many points: per point, the log-sum-exp
//! over kernels k of their terms ln w_k + Σ_p ln kernel_kp(x_p), as Optuna computes it.
//!
//! Each parameter's kernels are laid out as contiguous slices (centres, inverse bandwidths,
//! constants), so that the loops over kernels vectorise. Most kernels of a large mixture are far
//! from a given point, and their terms fall more than [`CUTOFF`] below the largest, where the
//! log-sum-exp leaves them out. They are found without computing their terms, in a way that
//! leaves every result as if all terms had been computed (the proofs sit beside the code):
//! - with one numeric parameter, the kernels are kept sorted by centre, and only those in a
//!   window around the point, whose width follows from a bound on the terms, are visited;
//! - with several, the exact terms of the continuous and categorical parameters (cheap) plus an
//!   upper bound for the stepped ones (whose exact terms need error functions) rule out most
//!   kernels; only the rest get exact terms, a grid cell's per kind of kernel once.
//!
//! A grid cell's probability under a kernel comes from a short series where the cell is narrow
//! against the bandwidth ([`truncnorm::log_short_mass`]), else from error functions, once per
//! distinct pair of ends in bandwidths ([`Masses`]).

use std::collections::HashMap;
use std::ops::Range;

use super::fastmath::{CUTOFF, ln, log_sum_exp, max};
use super::parzen::{ByCentre, Kernels};
use super::truncnorm::{self, LN_SQRT_2PI};
use crate::distributions::NumericSpace;

/// Per kernel, what the log-density needs of one parameter. Kernels are in the estimator's
/// order, except with a single numeric parameter, where they are sorted by centre (the prior
/// last), which changes nothing but the order of the final sum.
#[derive(Debug, Clone, PartialEq)]
enum Terms {
    /// A continuous parameter: term c − z²/2 with z = (t − μ)/σ at the point t.
    Continuous {
        /// Whether the sampling space is logarithmic.
        log: bool,
        /// Kernel centres μ.
        mu: Vec<f64>,
        /// 1/σ.
        inv: Vec<f64>,
        /// −ln √(2π) − ln σ − ln mass.
        c: Vec<f64>,
    },
    /// A stepped parameter: term ln P(cell) − ln mass, the probability of the point's grid cell.
    Stepped {
        /// Whether the sampling space is logarithmic.
        log: bool,
        /// The grid spacing.
        step: f64,
        /// Kernel centres μ.
        mu: Vec<f64>,
        /// 1/σ.
        inv: Vec<f64>,
        /// ln σ, for bounds on the terms.
        ln_sigma: Vec<f64>,
        /// The distinct (centre, bandwidth, ln mass) of the kernels.
        kinds: Vec<(f64, f64, f64)>,
        /// Per kernel, the index of its kind.
        kind_of: Vec<usize>,
    },
    /// A categorical parameter: term ln weight of the point's choice.
    Categorical {
        /// `by_choice[c][k]`: ln of kernel k's probability of choice c.
        by_choice: Vec<Vec<f64>>,
    },
}

/// The log-density of a Parzen estimator, ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Density {
    /// ln of the kernels' mixture weights.
    log_weights: Vec<f64>,
    /// Per parameter, its kernels.
    params: Vec<Terms>,
    /// Whether the last kernel is the prior.
    has_prior: bool,
    /// Per kernel, ln w − Σ over stepped parameters of ln mass: its term's bound before the
    /// continuous and categorical terms are added (a cell's probability is at most 1). Empty for
    /// a single continuous parameter, which needs none.
    base_bound: Vec<f64>,
    /// With a single numeric parameter, what bounds its sorted kernels' terms.
    window: Option<Window>,
}

/// Sorted kernels are visited in blocks of this many; a block whose widest kernel cannot reach
/// the point is passed over whole.
const BLOCK: usize = 16;

/// Bounds on the terms of a single numeric parameter's kernels (the prior's aside): a kernel at
/// z bandwidths from the point (or its cell) has a term at most `top` − z²/2 (for a cell, at
/// z ≥ 1), and z is at least the distance over the kernel's block's largest bandwidth.
#[derive(Debug, Clone, PartialEq)]
struct Window {
    /// The largest bandwidth.
    sigma_max: f64,
    /// Per block of [`BLOCK`] sorted kernels, the largest bandwidth.
    block_sigma: Vec<f64>,
    /// The largest ln w + c (continuous) or ln w − ln mass − ln √(2π) (stepped).
    top: f64,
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

/// A grid cell of a stepped parameter at which terms are needed, with the terms of the kinds of
/// kernels computed so far.
struct Cell {
    /// The point's internal value.
    value: f64,
    /// The cell's ends in the sampling space.
    l: f64,
    r: f64,
    /// ln(r − l).
    ln_width: f64,
    /// Per kind, its term at the cell; NaN until computed.
    by_kind: Vec<f64>,
}

impl Cell {
    fn new(value: f64, log: bool, step: f64, n_kinds: usize) -> Self {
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
    fn term(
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
struct Masses(HashMap<(u64, u64), f64>);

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
fn threshold(floor: f64) -> f64 {
    floor - CUTOFF - (1e-3 + 1e-9 * floor.abs())
}

/// An upper bound of ln(Φ(b) − Φ(a)) for the cell [a, b] (in bandwidths from the centre) of
/// width e^`ln_width`: with z the distance from the centre to the cell, the mass is at most the
/// width times φ(z), at most 1, and for z ≥ 1 at most φ(z)/z ≤ φ(z) (Mills' ratio).
#[inline(always)]
fn cell_bound(a: f64, b: f64, ln_width: f64) -> f64 {
    let z = a.max(-b).max(0.0);
    let width = if z >= 1.0 {
        ln_width.min(0.0)
    } else {
        ln_width
    };
    (width - 0.5 * z * z - LN_SQRT_2PI).min(0.0)
}

/// The largest of `values` (−∞ for none, NaNs ignored).
fn fold_max(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(f64::NEG_INFINITY, f64::max)
}

/// Groups kernels with equal centre and bandwidth, given the observations' kernels in the order
/// of their centres (`order`, `n_obs` of them); the prior kernel, if any, is the last one and
/// not in `order`. Equal pairs have equal masses, so which member's is kept does not matter.
fn kernel_kinds(
    mu: &[f64],
    sigma: &[f64],
    log_mass: &[f64],
    order: impl Iterator<Item = usize>,
    n_obs: usize,
) -> (Vec<(f64, f64, f64)>, Vec<usize>) {
    let mut kinds: Vec<(f64, f64, f64)> = Vec::new();
    let mut kind_of = vec![0; mu.len()];
    // The kinds of the current run of equal centres start here.
    let mut run = 0;
    for k in order {
        if kinds.get(run).is_some_and(|&(m, _, _)| m != mu[k]) {
            run = kinds.len();
        }
        kind_of[k] = match kinds[run..].iter().position(|&(_, s, _)| s == sigma[k]) {
            Some(j) => run + j,
            None => {
                kinds.push((mu[k], sigma[k], log_mass[k]));
                kinds.len() - 1
            }
        };
    }
    if mu.len() > n_obs {
        let prior = mu.len() - 1;
        kinds.push((mu[prior], sigma[prior], log_mass[prior]));
        kind_of[prior] = kinds.len() - 1;
    }
    (kinds, kind_of)
}

impl Density {
    /// Lays out the kernels of an estimator: its mixture `weights`, its `kernels` per parameter
    /// and, for numeric parameters, the same kernels by centre.
    pub(super) fn new(
        weights: &[f64],
        kernels: &[Kernels],
        by_centre: Vec<Option<ByCentre>>,
        has_prior: bool,
    ) -> Self {
        let log_weights: Vec<f64> = weights.iter().map(|&w| ln(w)).collect();
        match (kernels, <[_; 1]>::try_from(by_centre)) {
            ([Kernels::Numeric { space, .. }], Ok([Some(sorted)])) => {
                Self::by_centre(*space, &log_weights, &kernels[0], sorted, has_prior)
            }
            (_, by_centre) => {
                let orders: Vec<Option<Vec<usize>>> = match by_centre {
                    Ok([b]) => vec![b.map(|b| b.order)],
                    Err(v) => v.into_iter().map(|b| b.map(|b| b.order)).collect(),
                };
                Self::in_order(log_weights, kernels, &orders, has_prior)
            }
        }
    }

    /// One numeric parameter: its kernels sorted by centre, the prior last, with the bounds of
    /// the window.
    fn by_centre(
        space: NumericSpace,
        log_weights: &[f64],
        kernels: &Kernels,
        sorted: ByCentre,
        has_prior: bool,
    ) -> Self {
        let ByCentre {
            order,
            mut mu,
            mut sigma,
            mut log_mass,
        } = sorted;
        let n_obs = order.len();
        let mut lw = Vec::with_capacity(n_obs + 1);
        lw.extend(order.iter().map(|&k| log_weights[k]));
        if has_prior {
            let Kernels::Numeric {
                mu: m,
                sigma: s,
                log_mass: l,
                ..
            } = kernels
            else {
                unreachable!("numeric kernels")
            };
            lw.push(log_weights[n_obs]);
            mu.push(m[n_obs]);
            sigma.push(s[n_obs]);
            log_mass.push(l[n_obs]);
        }
        let block_sigma: Vec<f64> = sigma[..n_obs]
            .chunks(BLOCK)
            .map(|b| b.iter().copied().fold(0.0, f64::max))
            .collect();
        let sigma_max = block_sigma.iter().copied().fold(0.0, f64::max);
        // The arrays are turned into what the terms need in place: few allocations here keep
        // the allocator from handing memory back to the system and faulting it in again.
        let (terms, base_bound, top) = match space.step {
            None => {
                // log_mass becomes c = −ln √(2π) − ln σ − ln mass, sigma becomes 1/σ.
                for (m, s) in log_mass.iter_mut().zip(&mut sigma) {
                    *m = -LN_SQRT_2PI - ln(*s) - *m;
                    *s = 1.0 / *s;
                }
                let top = fold_max(lw[..n_obs].iter().zip(&log_mass).map(|(w, c)| w + c));
                let terms = Terms::Continuous {
                    log: space.log,
                    mu,
                    inv: sigma,
                    c: log_mass,
                };
                (terms, Vec::new(), top)
            }
            Some(step) => {
                let (kinds, kind_of) = kernel_kinds(&mu, &sigma, &log_mass, 0..n_obs, n_obs);
                // log_mass becomes ln w − ln mass, sigma becomes 1/σ.
                let mut ln_sigma = Vec::with_capacity(sigma.len());
                for ((m, s), w) in log_mass.iter_mut().zip(&mut sigma).zip(&lw) {
                    ln_sigma.push(ln(*s));
                    *m = w - *m;
                    *s = 1.0 / *s;
                }
                let top = fold_max(log_mass[..n_obs].iter().copied()) - LN_SQRT_2PI;
                let terms = Terms::Stepped {
                    log: space.log,
                    step,
                    mu,
                    inv: sigma,
                    ln_sigma,
                    kinds,
                    kind_of,
                };
                (terms, log_mass, top)
            }
        };
        Self {
            log_weights: lw,
            params: vec![terms],
            has_prior,
            base_bound,
            window: Some(Window {
                sigma_max,
                block_sigma,
                top,
            }),
        }
    }

    /// Any parameters, kernels in the estimator's order; `orders`: for numeric parameters, the
    /// order of the observations' centres.
    fn in_order(
        log_weights: Vec<f64>,
        kernels: &[Kernels],
        orders: &[Option<Vec<usize>>],
        has_prior: bool,
    ) -> Self {
        let mut base_bound = log_weights.clone();
        let params = kernels
            .iter()
            .zip(orders)
            .map(|(kern, order)| match kern {
                Kernels::Numeric {
                    space,
                    mu,
                    sigma,
                    log_mass,
                } => {
                    let inv: Vec<f64> = sigma.iter().map(|s| 1.0 / s).collect();
                    let ln_sigma: Vec<f64> = sigma.iter().map(|&s| ln(s)).collect();
                    match space.step {
                        None => Terms::Continuous {
                            log: space.log,
                            mu: mu.clone(),
                            inv,
                            c: ln_sigma
                                .iter()
                                .zip(log_mass)
                                .map(|(s, m)| -LN_SQRT_2PI - s - m)
                                .collect(),
                        },
                        Some(step) => {
                            let order = order.as_deref().unwrap_or(&[]);
                            let (kinds, kind_of) = kernel_kinds(
                                mu,
                                sigma,
                                log_mass,
                                order.iter().copied(),
                                order.len(),
                            );
                            for (b, m) in base_bound.iter_mut().zip(log_mass) {
                                *b -= m;
                            }
                            Terms::Stepped {
                                log: space.log,
                                step,
                                mu: mu.clone(),
                                inv,
                                ln_sigma,
                                kinds,
                                kind_of,
                            }
                        }
                    }
                }
                Kernels::Categorical { weights } => {
                    let n_choices = weights.first().map_or(0, Vec::len);
                    Terms::Categorical {
                        by_choice: (0..n_choices)
                            .map(|c| weights.iter().map(|row| ln(row[c])).collect())
                            .collect(),
                    }
                }
            })
            .collect();
        Self {
            log_weights,
            params,
            has_prior,
            base_bound,
            window: None,
        }
    }

    /// ln of the mixture density at each point (rows of internal values).
    pub(super) fn log_pdf(&self, points: &[Vec<f64>]) -> Vec<f64> {
        let mut scratch = Scratch::default();
        if self.params.len() != 1 {
            let mut cells = self.cells(points);
            return points
                .iter()
                .enumerate()
                .map(|(i, x)| self.joint(x, i, &mut cells, &mut scratch))
                .collect();
        }
        // One parameter: points repeat values (grid values, choices), each computed once.
        let mut done: Vec<(f64, f64)> = Vec::new();
        points
            .iter()
            .map(|x| {
                let v = x[0];
                if let Some(&(_, d)) = done.iter().find(|(u, _)| *u == v) {
                    return d;
                }
                let d = match (&self.window, &self.params[0]) {
                    (Some(w), Terms::Continuous { log, mu, inv, c }) => {
                        let t = if *log { v.ln() } else { v };
                        self.continuous_window(w, t, mu, inv, c, &mut scratch)
                    }
                    (
                        Some(w),
                        Terms::Stepped {
                            log,
                            step,
                            mu,
                            inv,
                            ln_sigma,
                            kinds,
                            kind_of,
                        },
                    ) => {
                        let mut cell = Cell::new(v, *log, *step, kinds.len());
                        self.stepped_window(
                            w,
                            &mut cell,
                            mu,
                            inv,
                            ln_sigma,
                            kinds,
                            kind_of,
                            &mut scratch,
                        )
                    }
                    _ => {
                        let mut cells = self.cells(std::slice::from_ref(x));
                        self.joint(x, 0, &mut cells, &mut scratch)
                    }
                };
                done.push((v, d));
                d
            })
            .collect()
    }

    /// The number of kernels of observations (the prior, if any, comes after them).
    fn n_obs(&self) -> usize {
        self.log_weights.len() - usize::from(self.has_prior)
    }

    /// One continuous parameter at t. A kernel z bandwidths from t has a term at most
    /// top − z²/2: with θ the [`threshold`] of the largest term among t's two neighbours and
    /// the prior, kernels more than √(2(top − θ)) bandwidths away are left out.
    fn continuous_window(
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
    fn stepped_window(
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

    /// The cells of each stepped parameter's points: per parameter (`None` for others), the
    /// distinct cells and each point's index among them.
    fn cells(&self, points: &[Vec<f64>]) -> Vec<Option<(Vec<Cell>, Vec<usize>)>> {
        self.params
            .iter()
            .enumerate()
            .map(|(p, terms)| {
                let Terms::Stepped {
                    log, step, kinds, ..
                } = terms
                else {
                    return None;
                };
                let mut cells: Vec<Cell> = Vec::new();
                let index = points
                    .iter()
                    .map(|x| match cells.iter().position(|c| c.value == x[p]) {
                        Some(j) => j,
                        None => {
                            cells.push(Cell::new(x[p], *log, *step, kinds.len()));
                            cells.len() - 1
                        }
                    })
                    .collect();
                Some((cells, index))
            })
            .collect()
    }

    /// The term of kernel k at point `x` (number i among the points of `cells`), parameter by
    /// parameter as the plain evaluation adds them.
    fn exact(
        &self,
        x: &[f64],
        i: usize,
        k: usize,
        cells: &mut [Option<(Vec<Cell>, Vec<usize>)>],
        masses: &mut Masses,
    ) -> f64 {
        let mut acc = self.log_weights[k];
        for (p, (terms, cell)) in self.params.iter().zip(cells.iter_mut()).enumerate() {
            acc += match terms {
                Terms::Continuous { log, mu, inv, c } => {
                    let t = if *log { x[p].ln() } else { x[p] };
                    let z = (t - mu[k]) * inv[k];
                    c[k] - 0.5 * z * z
                }
                Terms::Categorical { by_choice } => {
                    by_choice[(x[p] as usize).min(by_choice.len() - 1)][k]
                }
                Terms::Stepped { kinds, kind_of, .. } => {
                    let (cells, index) = cell.as_mut().expect("stepped parameters have cells");
                    cells[index[i]].term(kinds, kind_of[k], self.has_prior, masses)
                }
            };
        }
        acc
    }

    /// The log-density at point `x` (number i among the points of `cells`), any parameters.
    ///
    /// Per kernel, `row` gathers the exact continuous and categorical terms and, for stepped
    /// parameters, −ln mass (a cell's probability is at most 1): with no stepped parameter these
    /// are the terms. Otherwise the exact term of the kernel with the largest bound gives a
    /// [`threshold`]; kernels whose bound is below it, then those whose bound tightened by
    /// [`cell_bound`] is, are left out as the log-sum-exp would leave them; the rest get
    /// exact terms.
    fn joint(
        &self,
        x: &[f64],
        i: usize,
        cells: &mut [Option<(Vec<Cell>, Vec<usize>)>],
        scratch: &mut Scratch,
    ) -> f64 {
        let row = &mut scratch.row;
        row.clear();
        row.extend_from_slice(&self.base_bound);
        let mut any_stepped = false;
        for (p, terms) in self.params.iter().enumerate() {
            match terms {
                Terms::Continuous { log, mu, inv, c } => {
                    let t = if *log { x[p].ln() } else { x[p] };
                    for (((a, &m), &v), &c) in row.iter_mut().zip(mu).zip(inv).zip(c) {
                        let z = (t - m) * v;
                        *a += c - 0.5 * z * z;
                    }
                }
                Terms::Categorical { by_choice } => {
                    let column = &by_choice[(x[p] as usize).min(by_choice.len() - 1)];
                    for (a, b) in row.iter_mut().zip(column) {
                        *a += b;
                    }
                }
                Terms::Stepped { .. } => any_stepped = true,
            }
        }
        if !any_stepped {
            return log_sum_exp(row);
        }
        let top = max(row);
        let best = row.iter().position(|&v| v == top).unwrap_or(0);
        let theta = threshold(self.exact(x, i, best, cells, &mut scratch.masses));
        let kept = &mut scratch.kept;
        kept.clear();
        kept.extend((0..row.len()).filter(|&k| row[k] >= theta));
        for (terms, cell) in self.params.iter().zip(cells.iter()) {
            let (
                Terms::Stepped {
                    mu, inv, ln_sigma, ..
                },
                Some((cells, index)),
            ) = (terms, cell)
            else {
                continue;
            };
            let cell = &cells[index[i]];
            for &k in kept.iter() {
                let (a, b) = ((cell.l - mu[k]) * inv[k], (cell.r - mu[k]) * inv[k]);
                row[k] += cell_bound(a, b, cell.ln_width - ln_sigma[k]);
            }
        }
        kept.retain(|&k| row[k] >= theta);
        let mut terms = std::mem::take(&mut scratch.terms);
        terms.clear();
        let masses = &mut scratch.masses;
        terms.extend(kept.iter().map(|&k| self.exact(x, i, k, cells, masses)));
        let d = log_sum_exp(&terms);
        scratch.terms = terms;
        d
    }
}

/// Working memory of [`Density::log_pdf`], reused across points.
#[derive(Default)]
struct Scratch {
    /// Per kernel, its term or a bound on it.
    row: Vec<f64>,
    /// Kernels not yet ruled out.
    kept: Vec<usize>,
    /// Exact terms of the kernels that matter.
    terms: Vec<f64>,
    /// Ranges of sorted kernels near a point.
    ranges: Vec<Range<usize>>,
    /// Cell masses computed so far.
    masses: Masses,
}
