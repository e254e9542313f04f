//! Action distributions behind one interface (spec §5, thesis §5.3): Beta and Gaussian.
//!
//! A policy's actor outputs the distribution's parameters; this module turns them into
//! log-probabilities, entropies and the deterministic action as tensors (so autodiff sees
//! them), and samples on the CPU with our own generator (so rollouts are reproducible).
//!
//! Actions live in the *distribution space*: u ∈ (0, 1) for Beta, a ∈ ℝ for Gaussian, and are
//! mapped to the environment's box by [`DistributionKind::to_env`].

use crate::host_ops;
use crate::special::{digamma, lgamma};
use burn::tensor::Tensor;
use burn::tensor::activation::softplus;
use rand::RngExt;
use rand_distr::{Beta as BetaSampler, Distribution as _, StandardNormal};
use serde::{Deserialize, Serialize};

/// Beta samples are kept this far from 0 and 1 before any logarithm (spec §5).
pub const BETA_EPS: f32 = 1e-6;
/// The actor's raw Beta outputs are clamped to ±this before softplus, so α, β ≤ 31 stay finite.
pub const BETA_LOGIT_LIMIT: f64 = 30.0;

/// Which distribution a policy's actor parameterises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DistributionKind {
    /// Beta(α, β) per dimension on (0, 1), scaled to the action box (Chou et al.).
    Beta,
    /// Normal(μ, σ) per dimension with a state-independent log σ, clipped to the box.
    Gaussian,
}

impl DistributionKind {
    /// Number of actor outputs for `act_dim` action dimensions.
    pub fn param_dim(self, act_dim: usize) -> usize {
        match self {
            DistributionKind::Beta => 2 * act_dim,
            DistributionKind::Gaussian => act_dim,
        }
    }

    /// Maps a distribution-space action to the environment's box [low, high].
    pub fn to_env(self, action: f32, low: f32, high: f32) -> f32 {
        let unit = match self {
            DistributionKind::Beta => action,
            DistributionKind::Gaussian => 0.5 * (action.clamp(-1.0, 1.0) + 1.0),
        };
        low + unit * (high - low)
    }

    /// The name used in configuration files.
    pub fn name(self) -> &'static str {
        match self {
            DistributionKind::Beta => "beta",
            DistributionKind::Gaussian => "gaussian",
        }
    }
}

/// A batch of distributions, as tensors of shape `[batch, act_dim]`.
#[derive(Clone, Debug)]
pub enum ActionDistribution {
    /// Beta with concentration parameters α, β > 1.
    Beta {
        /// α per sample and dimension.
        alpha: Tensor<2>,
        /// β per sample and dimension.
        beta: Tensor<2>,
    },
    /// Normal with a mean per sample and one log σ per dimension (broadcast over the batch).
    Gaussian {
        /// μ per sample and dimension.
        mean: Tensor<2>,
        /// log σ, shape `[1, act_dim]`.
        log_std: Tensor<2>,
    },
}

impl ActionDistribution {
    /// Beta parameters from the actor's raw outputs `[batch, 2·act_dim]`:
    /// α = softplus(z_α) + 1, β = softplus(z_β) + 1 (spec §5), so the mode exists.
    pub fn beta_from_logits(z: Tensor<2>) -> Self {
        let act_dim = z.dims()[1] / 2;
        let concentrations = if host_ops::on_flex(&z) {
            host_ops::beta::concentrations(z)
        } else {
            softplus(z.clamp(-BETA_LOGIT_LIMIT, BETA_LOGIT_LIMIT), 1.0).add_scalar(1.0)
        };
        let alpha = concentrations.clone().narrow(1, 0, act_dim);
        let beta = concentrations.narrow(1, act_dim, act_dim);
        ActionDistribution::Beta { alpha, beta }
    }

    /// Log-density of distribution-space `actions` `[batch, act_dim]`, summed over dimensions.
    /// The Beta density is taken on u ∈ (0, 1), with u clamped to [ε, 1 − ε].
    pub fn log_prob(&self, actions: Tensor<2>) -> Tensor<1> {
        match self {
            ActionDistribution::Beta { alpha, beta } => {
                if host_ops::on_flex(alpha) {
                    host_ops::beta::log_prob(alpha, beta, actions)
                } else {
                    let (density, _) = beta_log_density(alpha.clone(), beta.clone(), actions);
                    sum_dims(density)
                }
            }
            ActionDistribution::Gaussian { mean, log_std } if host_ops::on_flex(mean) => {
                host_ops::gaussian::log_prob(mean, log_std, actions)
            }
            ActionDistribution::Gaussian { mean, log_std } => {
                gaussian_log_density(mean.clone(), log_std.clone(), actions)
            }
        }
    }

    /// The same distributions without autodiff: what is computed from them records no
    /// operations and takes no gradient (`detach` would still record every operation).
    pub fn without_autodiff(&self) -> Self {
        match self {
            ActionDistribution::Beta { alpha, beta } => ActionDistribution::Beta {
                alpha: alpha.clone().without_autodiff(),
                beta: beta.clone().without_autodiff(),
            },
            ActionDistribution::Gaussian { mean, log_std } => ActionDistribution::Gaussian {
                mean: mean.clone().without_autodiff(),
                log_std: log_std.clone().without_autodiff(),
            },
        }
    }

    /// Differential entropy, summed over dimensions, `[batch]`.
    pub fn entropy(&self) -> Tensor<1> {
        match self {
            ActionDistribution::Beta { alpha, beta } => {
                if host_ops::on_flex(alpha) {
                    host_ops::beta::entropy_sum(alpha, beta)
                } else {
                    sum_dims(beta_entropy(alpha.clone(), beta.clone()))
                }
            }
            ActionDistribution::Gaussian { mean, log_std } => {
                let batch = mean.dims()[0];
                let per_dim = log_std.clone().add_scalar(0.5 + HALF_LN_TWO_PI);
                per_dim.sum_dim(1).squeeze_dim::<1>(1).repeat_dim(0, batch)
            }
        }
    }

    /// The deterministic action in distribution space: the Beta mode (α − 1)/(α + β − 2)
    /// (0.5 for the uniform α = β = 1), or the Gaussian mean.
    pub fn mode(&self) -> Tensor<2> {
        match self {
            ActionDistribution::Beta { alpha, beta } => {
                let spread = (alpha.clone() + beta.clone()).sub_scalar(2.0);
                let mode = alpha.clone().sub_scalar(1.0) / spread.clone();
                // α = β = 1 (both softplus terms underflow in f32) is the uniform Beta, which
                // has no single mode: take the middle rather than 0 / 0.
                mode.mask_fill(spread.lower_equal_elem(0.0), 0.5)
            }
            ActionDistribution::Gaussian { mean, .. } => mean.clone(),
        }
    }

    /// Samples one distribution-space action per row on the CPU with `rng`, row-major.
    pub fn sample(&self, rng: &mut impl rand::Rng) -> Vec<f32> {
        match self {
            ActionDistribution::Beta { alpha, beta } => {
                let a = to_vec(alpha);
                let b = to_vec(beta);
                a.iter()
                    .zip(&b)
                    .map(|(&a, &b)| {
                        // α, β ≥ 1 always make a valid Beta; NaN parameters give a NaN
                        // sample, which the trainer reports instead of acting on.
                        let u: f32 = BetaSampler::new(a, b).map_or(f32::NAN, |d| d.sample(rng));
                        u.clamp(BETA_EPS, 1.0 - BETA_EPS)
                    })
                    .collect()
            }
            ActionDistribution::Gaussian { mean, log_std } => {
                let m = to_vec(mean);
                let s: Vec<f32> = to_vec(log_std).iter().map(|l| l.exp()).collect();
                m.iter()
                    .enumerate()
                    .map(|(i, mu)| mu + s[i % s.len()] * rng.sample::<f32, _>(StandardNormal))
                    .collect()
            }
        }
    }
}

const HALF_LN_TWO_PI: f64 = 0.918_938_533_204_672_8;

/// The Gaussian log-density of `actions`, summed over dimensions, composed of tensor
/// operations.
fn gaussian_log_density(mean: Tensor<2>, log_std: Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
    let z = (actions - mean) * log_std.clone().neg().exp();
    let density = (z.square().mul_scalar(-0.5) - log_std).sub_scalar(HALF_LN_TWO_PI);
    sum_dims(density)
}

/// Sums `[batch, act_dim]` over the action dimensions.
fn sum_dims(t: Tensor<2>) -> Tensor<1> {
    t.sum_dim(1).squeeze_dim::<1>(1)
}

/// The Beta log-density per dimension of distribution-space `actions` (clamped to [ε, 1 − ε]),
/// composed of tensor operations (autodiff differentiates it through ln Γ's series), with
/// (ln u, ln(1 − u)).
fn beta_log_density(
    alpha: Tensor<2>,
    beta: Tensor<2>,
    actions: Tensor<2>,
) -> (Tensor<2>, [Tensor<2>; 2]) {
    let u = actions.clamp(BETA_EPS, 1.0 - BETA_EPS);
    let ln_one_minus = u.clone().neg().add_scalar(1.0).log();
    let ln_u = u.log();
    let density = alpha.clone().sub_scalar(1.0) * ln_u.clone()
        + beta.clone().sub_scalar(1.0) * ln_one_minus.clone()
        - ln_beta(alpha, beta);
    (density, [ln_u, ln_one_minus])
}

/// The Beta entropy per dimension, ln B(α, β) − (α−1)ψ(α) − (β−1)ψ(β) + (α+β−2)ψ(α+β).
fn beta_entropy(alpha: Tensor<2>, beta: Tensor<2>) -> Tensor<2> {
    let total = alpha.clone() + beta.clone();
    ln_beta(alpha.clone(), beta.clone())
        - alpha.clone().sub_scalar(1.0) * digamma(alpha)
        - beta.clone().sub_scalar(1.0) * digamma(beta)
        + total.clone().sub_scalar(2.0) * digamma(total)
}

/// ln B(α, β) = ln Γ(α) + ln Γ(β) − ln Γ(α + β).
fn ln_beta(alpha: Tensor<2>, beta: Tensor<2>) -> Tensor<2> {
    let total = alpha.clone() + beta.clone();
    lgamma(alpha) + lgamma(beta) - lgamma(total)
}

/// A tensor's values as a row-major `Vec<f32>`.
pub fn to_vec<const D: usize>(t: &Tensor<D>) -> Vec<f32> {
    t.to_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .expect("f32 tensor data")
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};
    use rand::SeedableRng;

    fn t2(v: Vec<f32>, rows: usize, cols: usize) -> Tensor<2> {
        Tensor::from_data(TensorData::new(v, [rows, cols]), &Device::flex())
    }

    /// Reference values from ln Γ (Python's math.lgamma) and numerical integration of −p ln p.
    const BETA_CASES: [(f32, f32, f32, f64, f64); 3] = [
        (
            2.5,
            4.0,
            0.3,
            0.710_135_681_851_062_5,
            -0.341_106_699_619_693_75,
        ),
        (
            1.2,
            1.7,
            0.9,
            -0.848_830_270_567_704_5,
            -0.077_976_970_974_055_07,
        ),
        (
            8.0,
            3.0,
            0.75,
            1.099_740_802_047_906,
            -0.675_389_745_735_845_8,
        ),
    ];

    fn beta_case_dist() -> (ActionDistribution, Tensor<2>) {
        let alpha = t2(BETA_CASES.iter().map(|c| c.0).collect(), 3, 1);
        let beta = t2(BETA_CASES.iter().map(|c| c.1).collect(), 3, 1);
        let u = t2(BETA_CASES.iter().map(|c| c.2).collect(), 3, 1);
        (ActionDistribution::Beta { alpha, beta }, u)
    }

    /// The host operations' log-probability and entropy of tracked parameters against the
    /// composed expressions differentiated by autodiff: values and gradients (with respect to
    /// the actor's logits, through softplus) within 1e-5 (the entropy's values 2e-5), from
    /// α = β = 1 to 31 and actions at and beyond the ends.
    #[test]
    fn host_beta_log_prob_and_entropy_match_the_composed_expressions_and_their_gradients() {
        let ad = Device::flex().autodiff();
        let (rows, act_dim) = (40, 3);
        let z: Vec<f32> = (0..rows * 2 * act_dim)
            .map(|i| match i % 17 {
                0 => -40.0,
                1 => 40.0,
                k => ((i * 7919) % 1000) as f32 / 1000.0 * 24.0 - 12.0 + k as f32 * 0.01,
            })
            .collect();
        let u: Vec<f32> = (0..rows * act_dim)
            .map(|i| match i % 13 {
                0 => 0.0,
                1 => 1.0,
                2 => -0.5,
                _ => ((i * 104_729) % 997) as f32 / 997.0,
            })
            .collect();
        let weights: Vec<f32> = (0..rows)
            .map(|i| ((i * 31) % 11) as f32 / 5.0 - 1.0)
            .collect();
        type Head = fn(&Tensor<2>, &Tensor<2>, Tensor<2>) -> Tensor<1>;
        let fused_lp: Head = |a, b, u| host_ops::beta::log_prob(a, b, u);
        let composed_lp: Head = |a, b, u| sum_dims(beta_log_density(a.clone(), b.clone(), u).0);
        let fused_h: Head = |a, b, _| host_ops::beta::entropy_sum(a, b);
        let composed_h: Head = |a, b, _| sum_dims(beta_entropy(a.clone(), b.clone()));
        // The host path from the logits (concentrations, then the head) against burn's
        // softplus and the composed head.
        let run = |head: Head, host: bool| {
            let logits =
                Tensor::<2>::from_data(TensorData::new(z.clone(), [rows, 2 * act_dim]), &ad)
                    .require_grad();
            let (alpha, beta) = if host {
                let ActionDistribution::Beta { alpha, beta } =
                    ActionDistribution::beta_from_logits(logits.clone())
                else {
                    unreachable!()
                };
                (alpha, beta)
            } else {
                let c = softplus(
                    logits.clone().clamp(-BETA_LOGIT_LIMIT, BETA_LOGIT_LIMIT),
                    1.0,
                )
                .add_scalar(1.0);
                (
                    c.clone().narrow(1, 0, act_dim),
                    c.narrow(1, act_dim, act_dim),
                )
            };
            assert!(alpha.is_tracked());
            let actions = Tensor::<2>::from_data(TensorData::new(u.clone(), [rows, act_dim]), &ad);
            let value = head(&alpha, &beta, actions);
            let w = Tensor::<1>::from_data(TensorData::new(weights.clone(), [rows]), &ad);
            let grads = (value.clone() * w).sum().backward();
            (to_vec(&value), to_vec(&logits.grad(&grads).unwrap()))
        };
        // The entropy's bound is 2e-5: at α = β = 31 the composed f32 series round the ln Γ
        // terms of about 190 that cancel in it to 1.1e-5 (the host's f64 values are exact to
        // f32 precision there).
        for (what, fused, composed, value_bound) in [
            ("log-probability", fused_lp, composed_lp, 1e-5),
            ("entropy", fused_h, composed_h, 2e-5),
        ] {
            let (value, grad) = run(fused, true);
            let (want_value, want_grad) = run(composed, false);
            let worst = |a: &[f32], b: &[f32]| {
                a.iter()
                    .zip(b)
                    .map(|(g, w)| (g - w).abs() / w.abs().max(1.0))
                    .fold(0.0f32, f32::max)
            };
            let values = worst(&value, &want_value);
            assert!(values < value_bound, "{what}: values differ by {values}");
            let grads = worst(&grad, &want_grad);
            assert!(grads < 1e-5, "{what}: gradients differ by {grads}");
            assert!(
                want_grad.iter().any(|g| g.abs() > 0.1),
                "{what}: a real gradient"
            );
        }
    }

    /// The host operation's Gaussian log-density against the composed expression
    /// differentiated by autodiff: values and the gradients with respect to the means and to
    /// the parameter log σ (through its broadcast over the batch) within 1e-5.
    #[test]
    fn host_gaussian_log_prob_matches_the_composed_expression_and_its_gradients() {
        let ad = Device::flex().autodiff();
        let (rows, act_dim) = (40, 3);
        let wave =
            |i: usize, k: usize, scale: f32| ((i * k) % 101) as f32 / 101.0 * scale - scale / 2.0;
        let weights: Vec<f32> = (0..rows).map(|i| wave(i, 31, 2.0)).collect();
        let run = |host: bool| {
            let mean = Tensor::<2>::from_data(
                TensorData::new(
                    (0..rows * act_dim)
                        .map(|i| wave(i, 7, 2.0))
                        .collect::<Vec<_>>(),
                    [rows, act_dim],
                ),
                &ad,
            )
            .require_grad();
            let log_std =
                Tensor::<1>::from_data(TensorData::new(vec![-0.7f32, 0.0, 0.4], [act_dim]), &ad)
                    .require_grad();
            let actions = Tensor::<2>::from_data(
                TensorData::new(
                    (0..rows * act_dim)
                        .map(|i| wave(i, 13, 5.0))
                        .collect::<Vec<_>>(),
                    [rows, act_dim],
                ),
                &ad,
            );
            let (m, l) = (mean.clone(), log_std.clone().unsqueeze_dim(0));
            let value = if host {
                host_ops::gaussian::log_prob(&m, &l, actions)
            } else {
                gaussian_log_density(m, l, actions)
            };
            let w = Tensor::<1>::from_data(TensorData::new(weights.clone(), [rows]), &ad);
            let grads = (value.clone() * w).sum().backward();
            let grad = |t: &Tensor<2>| to_vec(&t.grad(&grads).unwrap());
            (
                to_vec(&value),
                grad(&mean),
                to_vec(&log_std.grad(&grads).unwrap()),
            )
        };
        let (got, want) = (run(true), run(false));
        for (what, got, want) in [
            ("values", &got.0, &want.0),
            ("∂/∂μ", &got.1, &want.1),
            ("∂/∂ln σ", &got.2, &want.2),
        ] {
            assert_eq!(got.len(), want.len(), "{what}");
            for (g, w) in got.iter().zip(want.iter()) {
                assert!(
                    (g - w).abs() <= 1e-5 * w.abs().max(1.0),
                    "{what}: {g} against {w}"
                );
            }
            assert!(want.iter().any(|w| w.abs() > 0.1), "{what}: a real value");
        }
    }

    #[test]
    fn the_uniform_beta_acts_in_the_middle_instead_of_nan() {
        // Logits at the lower limit make both softplus terms vanish next to 1 in f32.
        let z = t2(vec![-100.0, -100.0, -100.0, 3.0], 2, 2);
        let dist = ActionDistribution::beta_from_logits(z);
        let mode = to_vec(&dist.mode());
        assert_eq!(mode[0], 0.5);
        assert!(mode[1].is_finite() && mode[1] < 1e-3, "{}", mode[1]);
    }

    #[test]
    fn beta_log_prob_entropy_and_mode_match_reference_values() {
        let (dist, u) = beta_case_dist();
        let lp = to_vec(&dist.log_prob(u));
        let h = to_vec(&dist.entropy());
        let mode = to_vec(&dist.mode());
        for (i, (a, b, _, want_lp, want_h)) in BETA_CASES.iter().enumerate() {
            assert!(
                (f64::from(lp[i]) - want_lp).abs() < 2e-5,
                "log p {i}: {} vs {want_lp}",
                lp[i]
            );
            assert!(
                (f64::from(h[i]) - want_h).abs() < 2e-5,
                "entropy {i}: {} vs {want_h}",
                h[i]
            );
            let _ = (a, b);
        }
        // The mode is where the density peaks: 1e-3 to either side it is lower.
        let (dist, _) = beta_case_dist();
        let at =
            |shift: f32| to_vec(&dist.log_prob(t2(mode.iter().map(|m| m + shift).collect(), 3, 1)));
        let (peak, left, right) = (at(0.0), at(-1e-3), at(1e-3));
        for i in 0..3 {
            assert!(
                peak[i] > left[i] && peak[i] > right[i],
                "mode {i} = {}: {peak:?} {left:?} {right:?}",
                mode[i]
            );
        }
        // Summed over dimensions: one row with the three cases side by side.
        let alpha = t2(BETA_CASES.iter().map(|c| c.0).collect(), 1, 3);
        let beta = t2(BETA_CASES.iter().map(|c| c.1).collect(), 1, 3);
        let u = t2(BETA_CASES.iter().map(|c| c.2).collect(), 1, 3);
        let joint = to_vec(&ActionDistribution::Beta { alpha, beta }.log_prob(u))[0];
        let want: f64 = BETA_CASES.iter().map(|c| c.3).sum();
        assert!((f64::from(joint) - want).abs() < 5e-5);
    }

    #[test]
    fn beta_parameters_come_from_softplus_plus_one_and_stay_finite() {
        let z = t2(vec![0.0, 2.0, -1e9, 1e9], 1, 4); // two dims: z_α = (0, 2), z_β = (−∞, +∞)
        let ActionDistribution::Beta { alpha, beta } = ActionDistribution::beta_from_logits(z)
        else {
            unreachable!()
        };
        let (a, b) = (to_vec(&alpha), to_vec(&beta));
        assert!((a[0] - (2f32.ln() + 1.0)).abs() < 1e-6);
        assert!((a[1] - ((1.0 + 2f32.exp()).ln() + 1.0)).abs() < 1e-5);
        assert!(
            (b[0] - 1.0).abs() < 1e-6 && (b[1] - 31.0).abs() < 1e-4,
            "{b:?}"
        );
        let dist = ActionDistribution::Beta { alpha, beta };
        let lp = to_vec(&dist.log_prob(t2(vec![0.0, 1.0], 1, 2)));
        assert!(
            lp[0].is_finite(),
            "u at the bounds is clamped before the logarithm"
        );
    }

    #[test]
    fn beta_samples_have_the_right_moments_and_bounds() {
        let (a, b) = (2.5f32, 4.0f32);
        let dist = ActionDistribution::Beta {
            alpha: t2(vec![a; 20_000], 20_000, 1),
            beta: t2(vec![b; 20_000], 20_000, 1),
        };
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
        let s = dist.sample(&mut rng);
        let n = s.len() as f64;
        let mean = s.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = s
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n;
        let (a, b) = (f64::from(a), f64::from(b));
        assert!((mean - a / (a + b)).abs() < 0.005, "{mean}");
        assert!(
            (var - a * b / ((a + b).powi(2) * (a + b + 1.0))).abs() < 0.002,
            "{var}"
        );
        assert!(s.iter().all(|&u| (BETA_EPS..=1.0 - BETA_EPS).contains(&u)));
    }

    #[test]
    fn gaussian_log_prob_entropy_mode_and_samples() {
        let log_std = t2(vec![0.5f32.ln(), 0.0], 1, 2);
        let mean = t2(vec![0.1, -0.2, 0.3, 0.4], 2, 2);
        let dist = ActionDistribution::Gaussian { mean, log_std };
        let x = t2(vec![0.6, -0.2, 0.3, 1.4], 2, 2);
        let lp = to_vec(&dist.log_prob(x));
        let norm = |z: f64, s: f64| -0.5 * z * z - s.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln();
        let want0 = norm(1.0, 0.5) + norm(0.0, 1.0);
        let want1 = norm(0.0, 0.5) + norm(1.0, 1.0);
        assert!(
            (f64::from(lp[0]) - want0).abs() < 1e-5 && (f64::from(lp[1]) - want1).abs() < 1e-5,
            "{lp:?}"
        );
        let h = to_vec(&dist.entropy());
        let want_h = 2.0 * (0.5 + 0.5 * (2.0 * std::f64::consts::PI).ln()) + 0.5f64.ln();
        assert_eq!(h.len(), 2);
        assert!((f64::from(h[1]) - want_h).abs() < 1e-5);
        assert_eq!(to_vec(&dist.mode()), vec![0.1, -0.2, 0.3, 0.4]);

        let wide = ActionDistribution::Gaussian {
            mean: t2(vec![1.0; 40_000], 20_000, 2),
            log_std: t2(vec![0.5f32.ln(), 0.0], 1, 2),
        };
        let s = wide.sample(&mut rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1));
        for (d, sd) in [(0usize, 0.5f64), (1, 1.0)] {
            let col: Vec<f64> = s.iter().skip(d).step_by(2).map(|&v| f64::from(v)).collect();
            let m = col.iter().sum::<f64>() / col.len() as f64;
            let v = col.iter().map(|x| (x - m).powi(2)).sum::<f64>() / col.len() as f64;
            assert!(
                (m - 1.0).abs() < 0.02 && (v.sqrt() - sd).abs() < 0.02,
                "dim {d}: {m} {v}"
            );
        }
    }

    #[test]
    fn actions_map_to_the_environment_box() {
        assert_eq!(DistributionKind::Beta.to_env(0.25, -2.0, 2.0), -1.0);
        assert_eq!(DistributionKind::Gaussian.to_env(0.5, -1.0, 1.0), 0.5);
        assert_eq!(DistributionKind::Gaussian.to_env(7.0, -2.0, 2.0), 2.0);
    }
}
