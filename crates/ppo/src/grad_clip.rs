//! Global gradient-norm clipping, as `torch.nn.utils.clip_grad_norm_` (SB3's `max_grad_norm`).
//!
//! burn's `GradientClippingConfig::Norm` clips each parameter tensor on its own; PPO's rule
//! scales all gradients together so that their joint L2 norm is at most the limit.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::Tensor;

struct SquaredNorm<'a> {
    grads: &'a GradientsParams,
    total: f64,
}

impl ModuleVisitor for SquaredNorm<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.get::<D>(param.id) {
            self.total += crate::host_ops::squared_sum(&g)
                .unwrap_or_else(|| f64::from(g.square().sum().into_scalar::<f32>()));
        }
    }
}

struct Scale<'a> {
    grads: &'a mut GradientsParams,
    factor: f64,
}

impl ModuleVisitor for Scale<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.remove::<D>(param.id) {
            self.grads
                .register::<D>(param.id, g.mul_scalar(self.factor));
        }
    }
}

/// Scales `grads` so that their global L2 norm is at most `max_norm`; returns the norm
/// before clipping.
pub fn clip_global_norm<M: Module>(module: &M, grads: &mut GradientsParams, max_norm: f64) -> f64 {
    let mut norm = SquaredNorm { grads, total: 0.0 };
    module.visit(&mut norm);
    let total = norm.total.sqrt();
    if total > max_norm {
        // torch adds 1e-6 to the norm in the denominator.
        module.visit(&mut Scale {
            grads,
            factor: max_norm / (total + 1e-6),
        });
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distribution::DistributionKind;
    use crate::policy::{Activation, ActorCritic, PolicySpec};
    use burn::tensor::Device;

    /// Every gradient filled with its parameter's index + 1: the global norm is known, a
    /// limit below it scales every gradient by the same factor to it, one above leaves them.
    #[test]
    fn the_global_norm_is_measured_over_all_gradients_and_clipped_to_the_limit() {
        struct Fill<'a>(&'a mut GradientsParams, usize, Vec<(usize, f64)>);
        impl ModuleVisitor for Fill<'_> {
            fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                self.1 += 1;
                let g = param.val().ones_like().mul_scalar(self.1 as f32);
                self.2.push((g.shape().num_elements(), self.1 as f64));
                self.0.register::<D>(param.id, g);
            }
        }
        struct Read<'a>(&'a GradientsParams, Vec<f32>);
        impl ModuleVisitor for Read<'_> {
            fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                let g = self.0.get::<D>(param.id).expect("a gradient");
                self.1
                    .extend(crate::distribution::to_vec(&g.flatten::<1>(0, D - 1)));
            }
        }
        let spec = PolicySpec {
            obs_dim: 3,
            act_dim: 2,
            net_arch: vec![4, 4],
            activation: Activation::Tanh,
            distribution: DistributionKind::Gaussian,
            action_low: vec![-1.0; 2],
            action_high: vec![1.0; 2],
        };
        let model = ActorCritic::new(spec, 0, &Device::flex());
        for limit in [0.5, 1e3] {
            let mut grads = GradientsParams::new();
            let mut fill = Fill(&mut grads, 0, Vec::new());
            model.visit(&mut fill);
            let sizes = fill.2;
            let want = sizes
                .iter()
                .map(|(n, k)| *n as f64 * k * k)
                .sum::<f64>()
                .sqrt();
            let norm = clip_global_norm(&model, &mut grads, limit);
            assert!((norm - want).abs() < 1e-9 * want, "{norm} against {want}");
            let mut read = Read(&grads, Vec::new());
            model.visit(&mut read);
            let after = read
                .1
                .iter()
                .map(|g| f64::from(*g).powi(2))
                .sum::<f64>()
                .sqrt();
            let expected = if want > limit { limit } else { want };
            assert!(
                (after - expected).abs() < 1e-4 * expected,
                "{after} against {expected}"
            );
        }
    }
}
