//! PPO's objective of one minibatch (thesis §3.1.1): the clipped surrogate loss plus the
//! weighted value loss, and the update's diagnostics. On the Flex backend it is one graph
//! operation ([`host_ops::ppo_loss`]); other backends compose it of tensor operations.

use crate::distribution::to_vec;
use crate::host_ops;
pub use crate::host_ops::ppo_loss::{Coefficients, Samples, Terms};
use burn::tensor::{Tensor, TensorData};

/// A minibatch's loss, before its backward pass, and the way to its terms.
pub struct Objective {
    /// `policy_gradient + vf_coef · value`, `[1]`.
    pub loss: Tensor<1>,
    terms: Pending,
}

enum Pending {
    Known(Terms),
    /// The composed loss's tensors, read after the backward pass: reading a tensor out of the
    /// graph before it would consume its tape.
    Composed(Box<ComposedTerms>),
}

struct ComposedTerms {
    log_ratio: Tensor<1>,
    ratio: Tensor<1>,
    policy_gradient: Tensor<1>,
    value: Tensor<1>,
    clip: f32,
}

impl Objective {
    /// The loss of `log_prob` and `values` (`[batch]`, the current policy's) on `samples`.
    pub fn new(log_prob: Tensor<1>, values: Tensor<1>, samples: Samples, c: Coefficients) -> Self {
        if host_ops::on_flex(&log_prob) {
            let (loss, terms) = host_ops::ppo_loss::loss(log_prob, values, samples, c);
            return Objective {
                loss,
                terms: Pending::Known(terms),
            };
        }
        Self::composed(log_prob, values, samples, c)
    }

    /// The same loss of burn tensor operations, for every backend.
    fn composed(log_prob: Tensor<1>, values: Tensor<1>, samples: Samples, c: Coefficients) -> Self {
        let (m, device) = (log_prob.dims()[0], log_prob.device());
        let tensor = |v: &[f32]| Tensor::<1>::from_data(TensorData::new(v.to_vec(), [m]), &device);
        let log_ratio = log_prob - tensor(samples.old_log_prob);
        let ratio = log_ratio.clone().exp();
        let policy_gradient =
            clipped_surrogate_loss(ratio.clone(), tensor(samples.advantages), c.clip);
        let values = match c.clip_vf {
            Some(vf) => {
                let old = tensor(samples.old_values);
                old.clone() + (values - old).clamp(-vf, vf)
            }
            None => values,
        };
        let value = (tensor(samples.returns) - values).square().mean();
        Objective {
            loss: policy_gradient.clone() + value.clone().mul_scalar(c.vf_coef),
            terms: Pending::Composed(Box::new(ComposedTerms {
                log_ratio,
                ratio,
                policy_gradient,
                value,
                clip: c.clip,
            })),
        }
    }

    /// The loss's terms and diagnostics; call after the backward pass.
    pub fn terms(self) -> Terms {
        match self.terms {
            Pending::Known(terms) => terms,
            Pending::Composed(composed) => {
                let ComposedTerms {
                    log_ratio,
                    ratio,
                    policy_gradient,
                    value,
                    clip,
                } = *composed;
                let (ratio, log_ratio) = (to_vec(&ratio), to_vec(&log_ratio));
                let m = ratio.len() as f64;
                Terms {
                    policy_gradient: f64::from(policy_gradient.into_scalar::<f32>()),
                    value: f64::from(value.into_scalar::<f32>()),
                    approx_kl: (ratio.iter().zip(&log_ratio))
                        .map(|(r, l)| f64::from((r - 1.0) - l))
                        .sum::<f64>()
                        / m,
                    clip_fraction: ratio.iter().filter(|r| (*r - 1.0).abs() > clip).count() as f64
                        / m,
                }
            }
        }
    }
}

/// PPO's clipped surrogate loss, −mean(min(r·A, clip(r, 1 − ε, 1 + ε)·A)) (thesis §3.1.1).
pub fn clipped_surrogate_loss(ratio: Tensor<1>, adv: Tensor<1>, clip: f32) -> Tensor<1> {
    let surrogate = adv.clone() * ratio.clone();
    let clipped = adv * ratio.clamp(1.0 - clip, 1.0 + clip);
    surrogate.min_pair(clipped).mean().neg()
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;

    /// The host operation's loss, terms and gradients (with respect to the log-probabilities
    /// and the values) against the composed loss differentiated by autodiff, with ratios in
    /// and beyond the clip range, advantages of both signs, and the value clip on and off.
    #[test]
    fn the_host_loss_matches_the_composed_loss_and_its_gradients() {
        let ad = Device::flex().autodiff();
        let m = 64;
        let wave =
            |i: usize, k: usize, scale: f32| ((i * k) % 97) as f32 / 97.0 * scale - scale / 2.0;
        let log_prob: Vec<f32> = (0..m).map(|i| wave(i, 31, 3.0) - 1.0).collect();
        let old_log_prob: Vec<f32> = (0..m).map(|i| log_prob[i] + wave(i, 17, 0.8)).collect();
        let advantages: Vec<f32> = (0..m).map(|i| wave(i, 53, 4.0)).collect();
        let values: Vec<f32> = (0..m).map(|i| wave(i, 11, 6.0)).collect();
        let old_values: Vec<f32> = (0..m).map(|i| values[i] + wave(i, 29, 1.0)).collect();
        let returns: Vec<f32> = (0..m).map(|i| wave(i, 41, 8.0)).collect();
        let samples = Samples {
            old_log_prob: &old_log_prob,
            advantages: &advantages,
            returns: &returns,
            old_values: &old_values,
        };
        for clip_vf in [None, Some(0.2)] {
            let c = Coefficients {
                clip: 0.2,
                clip_vf,
                vf_coef: 0.5,
            };
            let run = |host: bool| {
                let tracked = |v: &[f32]| {
                    Tensor::<1>::from_data(TensorData::new(v.to_vec(), [m]), &ad).require_grad()
                };
                let (lp, v) = (tracked(&log_prob), tracked(&values));
                let objective = if host {
                    Objective::new(lp.clone(), v.clone(), samples, c)
                } else {
                    Objective::composed(lp.clone(), v.clone(), samples, c)
                };
                let grads = objective.loss.backward();
                let (d_lp, d_v) = (
                    to_vec(&lp.grad(&grads).unwrap()),
                    to_vec(&v.grad(&grads).unwrap()),
                );
                let loss = f64::from(objective.loss.clone().into_scalar::<f32>());
                (loss, objective.terms(), d_lp, d_v)
            };
            let (loss, terms, d_lp, d_v) = run(true);
            let (want_loss, want, want_d_lp, want_d_v) = run(false);
            let close = |a: f64, b: f64, what: &str| {
                assert!(
                    (a - b).abs() <= 1e-5 * b.abs().max(1.0),
                    "{what}: {a} against {b} ({clip_vf:?})"
                );
            };
            close(loss, want_loss, "loss");
            close(
                terms.policy_gradient,
                want.policy_gradient,
                "policy-gradient loss",
            );
            close(terms.value, want.value, "value loss");
            close(terms.approx_kl, want.approx_kl, "approximate KL");
            assert_eq!(terms.clip_fraction, want.clip_fraction);
            assert!(
                want.clip_fraction > 0.1 && want.clip_fraction < 0.9,
                "both branches"
            );
            for (what, got, want, clipped) in [
                ("log-probability", &d_lp, &want_d_lp, true),
                ("value", &d_v, &want_d_v, clip_vf.is_some()),
            ] {
                for (g, w) in got.iter().zip(want.iter()) {
                    close(f64::from(*g), f64::from(*w), what);
                }
                assert!(
                    want.iter().any(|w| w.abs() > 1e-3),
                    "{what}: a real gradient"
                );
                assert_eq!(want.contains(&0.0), clipped, "{what}: clipped samples");
            }
        }
    }
}
