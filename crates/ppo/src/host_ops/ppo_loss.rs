//! PPO's loss of a minibatch as one graph operation (thesis §3.1.1): the clipped surrogate of
//! the probability ratios plus the weighted, optionally clipped, value loss, with each sample's
//! derivatives with respect to its log-probability and its value found in the same pass. The
//! composed loss was about 20 tensor operations forward and as many backward (issue 19), and
//! its diagnostics (approximate KL, clip fraction) read the ratios back from the graph.
//!
//! Its values and gradients are those of the composed loss
//! ([`crate::objective`]), whose branches it takes in the same cases: `min_pair` keeps the
//! unclipped surrogate unless the clipped one is strictly lower, and a clamp passes the
//! gradient where its bounds hold the value, bounds included.

use super::{binary, contiguous, f32s, flex};
use burn::backend::Flex;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::tensor::Tensor;

/// What a minibatch's loss needs besides the current policy's outputs, one value per sample.
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a> {
    /// ln π_old(a|s), stored when the action was sampled.
    pub old_log_prob: &'a [f32],
    /// The advantages, normalised or not as the configuration says.
    pub advantages: &'a [f32],
    /// The returns the critic regresses on.
    pub returns: &'a [f32],
    /// The values stored in the rollout (the centre of the value clip).
    pub old_values: &'a [f32],
}

/// The coefficients of one update's loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    /// The ratio clip ε.
    pub clip: f32,
    /// The value clip around the rollout's values, if any (SB3's `clip_range_vf`).
    pub clip_vf: Option<f32>,
    /// The value loss's weight.
    pub vf_coef: f32,
}

/// The loss's terms and the update's diagnostics, as numbers.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Terms {
    /// The clipped surrogate loss, −mean(min(r·A, clip(r, 1 − ε, 1 + ε)·A)).
    pub policy_gradient: f64,
    /// The value loss, mean((R − V)²).
    pub value: f64,
    /// Schulman's k3 estimate of KL(π_old ‖ π), mean((r − 1) − ln r).
    pub approx_kl: f64,
    /// The share of samples whose ratio is farther than ε from 1.
    pub clip_fraction: f64,
}

/// The loss `policy_gradient + vf_coef · value` of `log_prob` and `values` (`[batch]` each), a
/// `[1]` tensor whose backward pass reaches both, and its terms.
pub fn loss(
    log_prob: Tensor<1>,
    values: Tensor<1>,
    samples: Samples,
    c: Coefficients,
) -> (Tensor<1>, Terms) {
    let mut terms = Terms::default();
    let inputs = [log_prob.into_dispatch(), values.into_dispatch()];
    let loss = binary(LossBackward, inputs, |[lp, v], keep| {
        let e = evaluate(f32s(lp), f32s(v), samples, c);
        terms = e.terms;
        (
            flex(vec![e.loss], [1]),
            keep.then_some([e.d_log_prob, e.d_value]),
        )
    });
    (loss, terms)
}

/// The loss's value, terms and per-sample derivatives.
struct Evaluated {
    loss: f32,
    terms: Terms,
    d_log_prob: Vec<f32>,
    d_value: Vec<f32>,
}

fn evaluate(log_prob: &[f32], values: &[f32], s: Samples, c: Coefficients) -> Evaluated {
    let m = log_prob.len();
    for (what, len) in [
        ("values", values.len()),
        ("old log-probabilities", s.old_log_prob.len()),
        ("advantages", s.advantages.len()),
        ("returns", s.returns.len()),
        ("old values", s.old_values.len()),
    ] {
        assert_eq!(
            len, m,
            "PPO loss: {what} differ in length from the log-probabilities"
        );
    }
    let scale = 1.0 / m as f32;
    let (low, high) = (1.0 - c.clip, 1.0 + c.clip);
    let (mut surrogate_sum, mut squared_sum, mut kl_sum) = (0.0f64, 0.0f64, 0.0f64);
    let mut clipped = 0usize;
    let mut d_log_prob = Vec::with_capacity(m);
    let mut d_value = Vec::with_capacity(m);
    for i in 0..m {
        let log_ratio = log_prob[i] - s.old_log_prob[i];
        let ratio = log_ratio.exp();
        let advantage = s.advantages[i];
        let surrogate = advantage * ratio;
        let bounded = advantage * ratio.clamp(low, high);
        // ∂r/∂ln π = r; the clipped branch passes it only where the clamp does not hold r.
        let (kept, passes) = if bounded < surrogate {
            (bounded, (low..=high).contains(&ratio))
        } else {
            (surrogate, true)
        };
        surrogate_sum += f64::from(kept);
        d_log_prob.push(if passes {
            -scale * advantage * ratio
        } else {
            0.0
        });
        kl_sum += f64::from((ratio - 1.0) - log_ratio);
        clipped += usize::from((ratio - 1.0).abs() > c.clip);

        let (value, passes) = match c.clip_vf {
            Some(vf) => {
                let step = values[i] - s.old_values[i];
                (
                    s.old_values[i] + step.clamp(-vf, vf),
                    (-vf..=vf).contains(&step),
                )
            }
            None => (values[i], true),
        };
        let error = s.returns[i] - value;
        squared_sum += f64::from(error * error);
        d_value.push(if passes {
            -2.0 * error * scale * c.vf_coef
        } else {
            0.0
        });
    }
    let terms = Terms {
        policy_gradient: -surrogate_sum / m as f64,
        value: squared_sum / m as f64,
        approx_kl: kl_sum / m as f64,
        clip_fraction: clipped as f64 / m as f64,
    };
    Evaluated {
        loss: (terms.policy_gradient + f64::from(c.vf_coef) * terms.value) as f32,
        terms,
        d_log_prob,
        d_value,
    }
}

/// The backward step: ∂L/∂ln π and ∂L/∂V, each sample's derivative times the upstream one.
#[derive(Debug)]
struct LossBackward;

impl Backward<Flex, 2> for LossBackward {
    type State = [Vec<f32>; 2];

    fn backward(self, ops: Ops<[Vec<f32>; 2], 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let g = contiguous(grads.consume::<Flex>(&ops.node));
        let g = f32s(&g)[0];
        for (parent, derivatives) in ops.parents.iter().zip(ops.state) {
            if let Some(parent) = parent {
                let m = derivatives.len();
                let grad = derivatives.into_iter().map(|d| d * g).collect();
                grads.register::<Flex>(parent.id, flex(grad, [m]));
            }
        }
    }
}
