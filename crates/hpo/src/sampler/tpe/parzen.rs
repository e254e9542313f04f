//! The Parzen estimator of TPE: a mixture with one kernel per observation plus a prior kernel,
//! each kernel a product over parameters of a truncated normal (numbers, in the sampling space of
//! [`NumericSpace`]) or a smoothed one-hot distribution (categoricals), as Optuna builds it.

use super::density::Density;
use super::truncnorm;
use crate::distributions::{Distribution, NumericSpace};
use crate::sampler::stream::Uniform;

/// How kernels are shaped (Optuna's `_ParzenEstimatorParameters`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParzenOptions {
    /// Add a prior kernel (wide normal at the interval's centre; uniform for categoricals).
    pub consider_prior: bool,
    /// The prior kernel's weight relative to an observation's (before normalisation).
    pub prior_weight: f64,
    /// Bound bandwidths below by the range over min(100, 1 + number of kernels).
    pub consider_magic_clip: bool,
    /// Let the outermost kernels' bandwidths reach to the interval's ends.
    pub consider_endpoints: bool,
}

impl Default for ParzenOptions {
    fn default() -> Self {
        Self {
            consider_prior: true,
            prior_weight: 1.0,
            consider_magic_clip: true,
            consider_endpoints: false,
        }
    }
}

/// The kernels of one parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Kernels {
    /// Truncated normals in the sampling space (log applied; stepped values widened by half a
    /// step at each end and integrated over their cell).
    Numeric {
        /// The parameter's space.
        space: NumericSpace,
        /// Kernel centres.
        mu: Vec<f64>,
        /// Kernel bandwidths.
        sigma: Vec<f64>,
        /// ln of each kernel's mass on the sampling interval (its normaliser).
        log_mass: Vec<f64>,
    },
    /// One probability vector over the choices per kernel.
    Categorical {
        /// `weights[k][c]`: kernel k's probability of choice c.
        weights: Vec<Vec<f64>>,
    },
}

/// A TPE density l(x) or g(x) over a search space.
#[derive(Debug, Clone, PartialEq)]
pub struct ParzenEstimator {
    /// Mixture weights of the kernels (observations in the given order, then the prior).
    pub weights: Vec<f64>,
    /// Per parameter, in the search space's order, its kernels.
    pub kernels: Vec<Kernels>,
    /// The kernels laid out for [`ParzenEstimator::log_pdf`].
    density: Density,
}

impl ParzenEstimator {
    /// Builds the estimator. `observations[p]` holds parameter p's internal values, one per
    /// observation; `obs_weights` (one per observation) come from the weights function.
    pub fn new(
        observations: &[Vec<f64>],
        space: &[&Distribution],
        obs_weights: &[f64],
        opts: &ParzenOptions,
    ) -> Self {
        let n = obs_weights.len();
        // Without observations only the prior is left, whatever the options say.
        let prior = opts.consider_prior || n == 0;
        let mut weights: Vec<f64> = obs_weights.to_vec();
        if n == 0 {
            weights = vec![1.0];
        } else if prior {
            weights.push(opts.prior_weight);
        }
        let total: f64 = weights.iter().sum();
        for w in &mut weights {
            *w /= total;
        }
        let (kernels, by_centre): (Vec<Kernels>, Vec<Option<ByCentre>>) = space
            .iter()
            .zip(observations)
            .map(|(d, obs)| match d.numeric_space() {
                Some(s) => {
                    let (kernels, by_centre) = numeric_kernels(s, obs, prior, opts);
                    (kernels, Some(by_centre))
                }
                None => {
                    let Distribution::Categorical(c) = d else {
                        unreachable!("only categoricals lack a numeric space")
                    };
                    (categorical_kernels(c.choices.len(), obs, prior, opts), None)
                }
            })
            .unzip();
        let density = Density::new(&weights, &kernels, by_centre, prior);
        Self {
            weights,
            kernels,
            density,
        }
    }

    /// Draws `n` points (internal values, one row per point) as Optuna's
    /// `_MixtureOfProductDistribution.sample` does, in its order of draws: the `n` kernels
    /// first (NumPy's `choice`: the cumulative weights over their total, the first above the
    /// draw), then `n` draws for each categorical parameter, then `n` quantiles for each
    /// numerical one, parameters in the search space's order. Grid values are rounded half to
    /// even, as NumPy rounds.
    pub(crate) fn sample(&self, rng: &mut impl Uniform, n: usize) -> Vec<Vec<f64>> {
        let mut cumulative: Vec<f64> = self
            .weights
            .iter()
            .scan(0.0, |acc, w| {
                *acc += w;
                Some(*acc)
            })
            .collect();
        let total = cumulative[cumulative.len() - 1];
        for c in &mut cumulative {
            *c /= total;
        }
        let last = cumulative.len() - 1;
        let active: Vec<usize> = (0..n)
            .map(|_| {
                let u = rng.next_f64();
                cumulative.partition_point(|&c| c <= u).min(last)
            })
            .collect();
        let mut points = vec![vec![0.0; self.kernels.len()]; n];
        for (p, kern) in self.kernels.iter().enumerate() {
            let Kernels::Categorical { weights } = kern else {
                continue;
            };
            for (point, &k) in points.iter_mut().zip(&active) {
                let u = rng.next_f64();
                // The number of cumulative probabilities below the draw, the last one taken
                // as 1.
                let row = &weights[k];
                let mut acc = 0.0;
                let mut choice = row.len() - 1;
                for (c, w) in row.iter().enumerate().take(row.len() - 1) {
                    acc += w;
                    if acc >= u {
                        choice = c;
                        break;
                    }
                }
                point[p] = choice as f64;
            }
        }
        for (p, kern) in self.kernels.iter().enumerate() {
            let Kernels::Numeric {
                space, mu, sigma, ..
            } = kern
            else {
                continue;
            };
            let (lo, hi) = (space.adapted_low(), space.adapted_high());
            for (point, &k) in points.iter_mut().zip(&active) {
                let u = rng.next_f64();
                let (m, s) = (mu[k], sigma[k]);
                let z = truncnorm::ppf(u.max(f64::MIN_POSITIVE), (lo - m) / s, (hi - m) / s);
                point[p] = space.round(z * s + m);
            }
        }
        points
    }

    /// ln of the mixture density at each point (rows of internal values). As in Optuna, a
    /// log-scaled parameter's density is taken in the log space (no Jacobian), and a stepped
    /// one's is the probability of its grid cell.
    pub fn log_pdf(&self, points: &[Vec<f64>]) -> Vec<f64> {
        self.density.log_pdf(points)
    }
}

/// The indices of `values` in ascending order (`total_cmp`), equal values by index: what a
/// stable sort of the indices gives, but sorting plain integer keys instead of comparing
/// through the indices.
fn sorted_order(values: &[f64]) -> Vec<usize> {
    // The integer whose order is `f64::total_cmp`'s (the transformation it uses itself).
    let key = |x: f64| {
        let b = x.to_bits() as i64;
        b ^ ((((b >> 63) as u64) >> 1) as i64)
    };
    let mut keyed: Vec<(i64, usize)> = values
        .iter()
        .enumerate()
        .map(|(i, &v)| (key(v), i))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// A numeric parameter's kernels of observations in the order of their centres (the prior, if
/// any, not among them), as the one-parameter evaluation walks them.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ByCentre {
    /// The kernels' indices: `order[j]` has the j-th smallest centre (equal ones by index).
    pub(super) order: Vec<usize>,
    /// Their centres, ascending.
    pub(super) mu: Vec<f64>,
    /// Their bandwidths.
    pub(super) sigma: Vec<f64>,
    /// Their ln masses on the sampling interval.
    pub(super) log_mass: Vec<f64>,
}

/// The kernels of a numeric parameter, and the same kernels (but the prior) by centre.
fn numeric_kernels(
    space: NumericSpace,
    obs: &[f64],
    prior: bool,
    opts: &ParzenOptions,
) -> (Kernels, ByCentre) {
    let (lo, hi) = (space.adapted_low(), space.adapted_high());
    let log_mass_of = |m: f64, s: f64| truncnorm::log_gauss_mass((lo - m) / s, (hi - m) / s);
    let mut mu: Vec<f64> = obs.iter().map(|&v| space.transform(v)).collect();
    let n = mu.len();
    let order = sorted_order(&mu);
    let mut sigma = vec![0.0; n];
    let mut log_mass = vec![0.0; n];
    // Room for the prior, which the one-parameter evaluation appends.
    let mut by_centre = ByCentre {
        mu: Vec::with_capacity(n + 1),
        sigma: Vec::with_capacity(n + 1),
        log_mass: Vec::with_capacity(n + 1),
        order,
    };
    if n > 0 {
        // Bandwidth: the larger gap to the neighbouring centres (or interval ends), sorted.
        let mut ext = Vec::with_capacity(n + 2);
        ext.push(lo);
        ext.extend(by_centre.order.iter().map(|&i| mu[i]));
        ext.push(hi);
        let gap = |j: usize| (ext[j] - ext[j - 1]).max(ext[j + 1] - ext[j]);
        let max_sigma = hi - lo;
        let min_sigma = if opts.consider_magic_clip {
            let kernels = n + usize::from(prior);
            (hi - lo) / (100f64).min(1.0 + kernels as f64)
        } else {
            1e-12
        };
        let ends = !opts.consider_endpoints && n >= 2;
        for (j, &k) in by_centre.order.iter().enumerate() {
            let raw = match j {
                0 if ends => ext[2] - ext[1],
                _ if ends && j == n - 1 => ext[n] - ext[n - 1],
                _ => gap(j + 1),
            };
            let (m, s) = (ext[j + 1], raw.clamp(min_sigma, max_sigma));
            let lm = log_mass_of(m, s);
            (sigma[k], log_mass[k]) = (s, lm);
            by_centre.mu.push(m);
            by_centre.sigma.push(s);
            by_centre.log_mass.push(lm);
        }
    }
    if prior {
        let (m, s) = (0.5 * (lo + hi), hi - lo);
        mu.push(m);
        sigma.push(s);
        log_mass.push(log_mass_of(m, s));
    }
    let kernels = Kernels::Numeric {
        space,
        mu,
        sigma,
        log_mass,
    };
    (kernels, by_centre)
}

fn categorical_kernels(
    n_choices: usize,
    obs: &[f64],
    prior: bool,
    opts: &ParzenOptions,
) -> Kernels {
    if obs.is_empty() {
        return Kernels::Categorical {
            weights: vec![vec![1.0 / n_choices as f64; n_choices]],
        };
    }
    // Every choice gets prior_weight / kernels, the observed one 1 more; rows normalised.
    let kernels = obs.len() + usize::from(prior);
    let fill = opts.prior_weight / kernels as f64;
    let mut weights: Vec<Vec<f64>> = obs
        .iter()
        .map(|&c| {
            let mut row = vec![fill; n_choices];
            row[(c as usize).min(n_choices - 1)] += 1.0;
            row
        })
        .collect();
    if prior {
        weights.push(vec![fill; n_choices]);
    }
    for row in &mut weights {
        let s: f64 = row.iter().sum();
        for p in row.iter_mut() {
            // A prior of weight 0 leaves its row empty: make it uniform instead of NaN.
            *p = if s > 0.0 {
                *p / s
            } else {
                1.0 / n_choices as f64
            };
        }
    }
    Kernels::Categorical { weights }
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    use super::*;
    use crate::distributions::{
        CategoricalDistribution, Choice, FloatDistribution, IntDistribution,
    };

    /// The straightforward evaluation that [`ParzenEstimator::log_pdf`] speeds up (every
    /// kernel's term computed, kinds found per call, libm's exp, a sequential sum): the oracle
    /// its results must agree with. `has_prior`: whether the last kernel is the prior.
    fn plain_log_pdf(pe: &ParzenEstimator, points: &[Vec<f64>], has_prior: bool) -> Vec<f64> {
        let nk = pe.weights.len();
        // acc[i * nk + k]: ln(weight_k · kernel_k(point_i)).
        let log_weights: Vec<f64> = pe.weights.iter().map(|w| w.ln()).collect();
        let mut acc: Vec<f64> = Vec::with_capacity(points.len() * nk);
        for _ in points {
            acc.extend_from_slice(&log_weights);
        }
        for (p, kern) in pe.kernels.iter().enumerate() {
            match kern {
                Kernels::Categorical { weights } => {
                    // ln weights[k][c], per choice c, computed once.
                    let n_choices = weights.first().map_or(0, Vec::len);
                    let by_choice: Vec<Vec<f64>> = (0..n_choices)
                        .map(|c| weights.iter().map(|row| row[c].ln()).collect())
                        .collect();
                    for (i, x) in points.iter().enumerate() {
                        let column = &by_choice[(x[p] as usize).min(n_choices - 1)];
                        for (a, b) in acc[i * nk..(i + 1) * nk].iter_mut().zip(column) {
                            *a += b;
                        }
                    }
                }
                Kernels::Numeric {
                    space,
                    mu,
                    sigma,
                    log_mass,
                } => match space.step {
                    None => {
                        // Per kernel: −ln σ − ln mass − ln √(2π), then −z²/2 per point.
                        let c: Vec<f64> = (0..nk)
                            .map(|k| truncnorm::ln_pdf(0.0) - sigma[k].ln() - log_mass[k])
                            .collect();
                        let inv: Vec<f64> = sigma.iter().map(|s| 1.0 / s).collect();
                        for (i, x) in points.iter().enumerate() {
                            let t = space.transform(x[p]);
                            let row = &mut acc[i * nk..(i + 1) * nk];
                            for k in 0..nk {
                                let z = (t - mu[k]) * inv[k];
                                row[k] += c[k] - 0.5 * z * z;
                            }
                        }
                    }
                    Some(step) => {
                        // The probability of the cell [x − step/2, x + step/2]. Candidates
                        // repeat grid values and kernels repeat (centre, bandwidth) pairs, so
                        // each distinct pair of them is computed once (as Optuna does).
                        let (kinds, kind_of) = distinct_kernels(mu, sigma, log_mass);
                        let mut cache: Vec<(f64, Vec<f64>)> = Vec::new();
                        for (i, x) in points.iter().enumerate() {
                            let v = x[p];
                            let idx = match cache.iter().position(|(u, _)| *u == v) {
                                Some(j) => j,
                                None => {
                                    let (l, r) = if space.log {
                                        ((v - step / 2.0).ln(), (v + step / 2.0).ln())
                                    } else {
                                        (v - step / 2.0, v + step / 2.0)
                                    };
                                    let row = kinds
                                        .iter()
                                        .map(|&(m, s, lm)| {
                                            let (a, b) = ((l - m) / s, (r - m) / s);
                                            // A cell 40 bandwidths out has mass below e⁻⁸⁰⁰:
                                            // beside the prior kernel's share it is nothing.
                                            if has_prior && (a > 40.0 || b < -40.0) {
                                                f64::NEG_INFINITY
                                            } else {
                                                truncnorm::log_gauss_mass(a, b) - lm
                                            }
                                        })
                                        .collect();
                                    cache.push((v, row));
                                    cache.len() - 1
                                }
                            };
                            let per_kind = &cache[idx].1;
                            for (a, &kind) in acc[i * nk..(i + 1) * nk].iter_mut().zip(&kind_of) {
                                *a += per_kind[kind];
                            }
                        }
                    }
                },
            }
        }
        acc.chunks(nk.max(1))
            .map(|row| {
                let m = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if m == f64::NEG_INFINITY {
                    return m;
                }
                // A term below e⁻³⁷ (1e-16) of the largest is under its rounding error.
                let sum: f64 = row
                    .iter()
                    .map(|v| v - m)
                    .filter(|d| *d > -37.0)
                    .map(f64::exp)
                    .sum();
                m + sum.ln()
            })
            .collect()
    }

    /// The distinct (centre, bandwidth, log-mass) kernels and, per kernel, the index of its kind.
    fn distinct_kernels(
        mu: &[f64],
        sigma: &[f64],
        log_mass: &[f64],
    ) -> (Vec<(f64, f64, f64)>, Vec<usize>) {
        let mut order: Vec<usize> = (0..mu.len()).collect();
        order.sort_by(|&a, &b| mu[a].total_cmp(&mu[b]).then(sigma[a].total_cmp(&sigma[b])));
        let mut kinds: Vec<(f64, f64, f64)> = Vec::new();
        let mut kind_of = vec![0; mu.len()];
        for k in order {
            match kinds.last() {
                Some(&(m, s, _)) if m == mu[k] && s == sigma[k] => {}
                _ => kinds.push((mu[k], sigma[k], log_mass[k])),
            }
            kind_of[k] = kinds.len() - 1;
        }
        (kinds, kind_of)
    }

    fn spaces() -> Vec<Distribution> {
        vec![
            Distribution::Float(FloatDistribution::new("f", -5.0, 5.0, false, None).unwrap()),
            Distribution::Float(FloatDistribution::new("l", 1e-5, 1e-2, true, None).unwrap()),
            Distribution::Float(
                FloatDistribution::new("g", 0.9, 0.999, false, Some(0.001)).unwrap(),
            ),
            Distribution::Int(IntDistribution::new("e", 1, 20, false, 1).unwrap()),
            Distribution::Int(IntDistribution::new("b", 4, 1024, true, 1).unwrap()),
            Distribution::Int(IntDistribution::new("s", 2, 20, false, 3).unwrap()),
            Distribution::Categorical(
                CategoricalDistribution::new("c", vec![Choice::from("a"), Choice::from("b")])
                    .unwrap(),
            ),
        ]
    }

    /// Uniform internal values of `d` (grid values for stepped ones).
    fn draws(d: &Distribution, rng: &mut Xoshiro256PlusPlus, n: usize) -> Vec<f64> {
        (0..n)
            .map(|_| match d.numeric_space() {
                Some(s) => {
                    let (lo, hi) = (s.adapted_low(), s.adapted_high());
                    s.round(lo + rng.random::<f64>() * (hi - lo))
                }
                None => f64::from(rng.random_range(0..2u8)),
            })
            .collect()
    }

    /// The fast evaluation (kernels laid out per parameter, far ones left out unseen, another
    /// summation order) agrees with the plain one to 1e-12 (relative, absolute below
    /// 1), alone and jointly (all parameters, only stepped ones, none stepped), for small and
    /// large histories, clustered observations, without the prior and without the magic clip
    /// (bandwidths down to 1e-12 of the range), at points drawn from the estimator and across
    /// the whole space.
    #[test]
    fn log_pdf_is_the_plain_evaluation_to_1e_12() {
        let spaces = spaces();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let variants = [
            (false, true, true),
            (true, true, true),
            (false, false, true),
            (true, true, false),
            (false, false, false),
        ];
        for n in [0, 1, 3, 30, 1000] {
            for (clustered, consider_prior, consider_magic_clip) in variants {
                let opts = ParzenOptions {
                    consider_prior,
                    consider_magic_clip,
                    ..ParzenOptions::default()
                };
                let obs: Vec<Vec<f64>> = spaces
                    .iter()
                    .map(|d| {
                        let mut v = draws(d, &mut rng, n);
                        if clustered {
                            // Most observations on a few values: many equal kernels.
                            for j in 3..v.len() {
                                v[j] = v[rng.random_range(0..3)];
                            }
                        }
                        v
                    })
                    .collect();
                let weights = crate::sampler::tpe::default_weights(n);
                let has_prior = consider_prior || n == 0;
                let mut check = |pe: &ParzenEstimator, dims: &[&Distribution]| {
                    let mut points = pe.sample(&mut rng, 24);
                    for _ in 0..8 {
                        points.push(dims.iter().map(|d| draws(d, &mut rng, 1)[0]).collect());
                    }
                    let fast = pe.log_pdf(&points);
                    let plain = plain_log_pdf(pe, &points, has_prior);
                    for (a, b) in fast.iter().zip(&plain) {
                        assert!(
                            a == b || (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                            "n {n}, {} parameters, prior {consider_prior}, clip \
                             {consider_magic_clip}: {a} vs {b}",
                            dims.len()
                        );
                    }
                };
                for (d, o) in spaces.iter().zip(&obs) {
                    let pe = ParzenEstimator::new(std::slice::from_ref(o), &[d], &weights, &opts);
                    check(&pe, &[d]);
                }
                for subset in [&[0, 1, 2, 3, 4, 5, 6][..], &[2, 3, 4, 5], &[0, 1, 6]] {
                    let dims: Vec<&Distribution> = subset.iter().map(|&j| &spaces[j]).collect();
                    let o: Vec<Vec<f64>> = subset.iter().map(|&j| obs[j].clone()).collect();
                    check(&ParzenEstimator::new(&o, &dims, &weights, &opts), &dims);
                }
            }
        }
    }
}
