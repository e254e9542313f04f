//! The log-density of a [`super::ParzenEstimator`] at many points: per point, the log-sum-exp
//! over kernels k of their terms ln w_k + Σ_p ln kernel_kp(x_p), as Optuna computes it.
//!
//! Each parameter's kernels are laid out as contiguous slices (centres, inverse bandwidths,
//! constants), so that the loops over kernels vectorise. Most kernels of a large mixture are far
//! from a given point, and their terms fall more than [`CUTOFF`] below the largest, where the
//! log-sum-exp leaves them out. They are found without computing their terms, in a way that
//! leaves every result as if all terms had been computed (the proofs sit beside the code):
//! - `window`: with one numeric parameter, the kernels are kept sorted by centre, and only those
//!   in a window around the point, whose width follows from a bound on the terms, are visited;
//! - `joint`: with several, the exact terms of the continuous and categorical parameters (cheap)
//!   plus an upper bound for the stepped ones (whose exact terms need error functions) rule out
//!   most kernels; only the rest get exact terms, a grid cell's per kind of kernel once.
//!
//! `cell`: a grid cell's probability under a kernel comes from a short series where the cell is
//! narrow against the bandwidth ([`super::truncnorm::log_short_mass`]), else from error
//! functions, once per distinct pair of ends in bandwidths ([`Masses`]).
//!
//! Without the two ways of leaving kernels out a suggestion of 10 parameters at 1000 trials took
//! two to three times as long (`benches/tpe_suggest.rs`), over the millisecond it is to stay
//! within.

mod cell;
mod joint;
mod window;

use std::ops::Range;

use super::parzen::{ByCentre, Kernels};
use super::truncnorm::LN_SQRT_2PI;
use crate::distributions::NumericSpace;
use cell::{Cell, Masses};
use window::{BLOCK, Window};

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
        let log_weights: Vec<f64> = weights.iter().map(|&w| w.ln()).collect();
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
                    *m = -LN_SQRT_2PI - s.ln() - *m;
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
                    ln_sigma.push(s.ln());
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
                    let ln_sigma: Vec<f64> = sigma.iter().map(|&s| s.ln()).collect();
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
                            .map(|c| weights.iter().map(|row| row[c].ln()).collect())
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

/// Terms more than this below the largest are left out of a log-sum-exp: e⁻³⁷ ≈ 1e-16 of the
/// largest is below the rounding error of the sum.
const CUTOFF: f64 = 37.0;

/// The largest of `values` (−∞ for none), NaNs ignored as `f64::max` does.
fn max(values: &[f64]) -> f64 {
    fold_max(values.iter().copied())
}

/// ln Σ eᵛ over `terms`, leaving out those more than [`CUTOFF`] below the largest; −∞ for no
/// terms or all −∞.
fn log_sum_exp(terms: &[f64]) -> f64 {
    let m = max(terms);
    if m == f64::NEG_INFINITY {
        return m;
    }
    let sum: f64 = terms
        .iter()
        .map(|v| v - m)
        .filter(|d| *d > -CUTOFF)
        .map(f64::exp)
        .sum();
    m + sum.ln()
}
