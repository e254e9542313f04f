//! The Gaussian head's log-density as one graph operation: each row's value and its
//! derivatives with respect to the means and to the state-independent log σ in one host pass,
//! where the composed expression took ten tensor operations forward and as many backward.

use super::{binary, contiguous, f32s, flex, into_flex};
use burn::backend::Flex;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::tensor::Tensor;

/// ln √(2π), in the f32 the composed density subtracts.
const HALF_LN_TWO_PI: f32 = 0.918_938_5;

/// ln N(a; μ, σ) summed over the action dimensions, `[batch]`, from the means `[batch,
/// act_dim]`, log σ `[1, act_dim]` and the actions `[batch, act_dim]`: with z = (a − μ)/σ,
/// each dimension gives −z²/2 − ln σ − ln √(2π), ∂/∂μ = z/σ and ∂/∂ln σ = z² − 1.
pub fn log_prob(mean: &Tensor<2>, log_std: &Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
    let actions = contiguous(into_flex(actions.without_autodiff().into_dispatch()));
    let actions = f32s(&actions);
    let inputs = [
        mean.clone().into_dispatch(),
        log_std.clone().into_dispatch(),
    ];
    binary(DensityBackward, inputs, |[mean, log_std], keep| {
        let [rows, act_dim] = mean.layout().shape().dims::<2>();
        let (mean, log_std) = (f32s(mean), f32s(log_std));
        assert_eq!(
            log_std.len(),
            act_dim,
            "Gaussian head: one log σ per action dimension"
        );
        assert_eq!(
            actions.len(),
            mean.len(),
            "Gaussian head: actions differ in shape from μ"
        );
        let inv_std: Vec<f32> = log_std.iter().map(|l| (-l).exp()).collect();
        let mut sums = Vec::with_capacity(rows);
        let mut derivatives = Vec::with_capacity(if keep { mean.len() } else { 0 });
        for (row_mean, row_actions) in mean.chunks(act_dim).zip(actions.chunks(act_dim)) {
            let mut sum = 0.0f32;
            for j in 0..act_dim {
                let z = (row_actions[j] - row_mean[j]) * inv_std[j];
                sum += (z * z * -0.5 - log_std[j]) - HALF_LN_TWO_PI;
                if keep {
                    derivatives.push([z * inv_std[j], z * z - 1.0]);
                }
            }
            sums.push(sum);
        }
        (flex(sums, [rows]), keep.then_some((derivatives, act_dim)))
    })
}

/// The backward step: ∂L/∂μ[i, j] = g[i]·z/σ, and ∂L/∂ln σ[j] = Σᵢ g[i]·(z² − 1).
#[derive(Debug)]
struct DensityBackward;

impl Backward<Flex, 2> for DensityBackward {
    type State = (Vec<[f32; 2]>, usize);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let (derivatives, act_dim) = ops.state;
        let g = contiguous(grads.consume::<Flex>(&ops.node));
        let g = f32s(&g);
        let rows = derivatives.len() / act_dim;
        let [mean, log_std] = &ops.parents;
        if let Some(mean) = mean {
            let grad = (derivatives.iter().enumerate())
                .map(|(k, d)| g[k / act_dim] * d[0])
                .collect();
            grads.register::<Flex>(mean.id, flex(grad, [rows, act_dim]));
        }
        if let Some(log_std) = log_std {
            let mut grad = vec![0.0f32; act_dim];
            for (k, d) in derivatives.iter().enumerate() {
                grad[k % act_dim] += g[k / act_dim] * d[1];
            }
            grads.register::<Flex>(log_std.id, flex(grad, [1, act_dim]));
        }
    }
}
