//! The update's optimiser: Adam (β₁ 0.9, β₂ 0.999, ε 1e-5, as stable-baselines3 sets it) with
//! each parameter tensor's step as one pass over host buffers, where burn's `Adam` records a
//! dozen tensor operations per parameter (15 % of a minibatch step of 64 samples, issue 19).
//!
//! It keeps burn's `AdamState` and computes what burn's `Adam` computes, in the same f32
//! operations in the same order, so its steps are burn's to the bit (test) and checkpoints
//! written by either load in the other.

use burn::optim::{AdamState, AdaptiveMomentumState, LearningRate, ModuleOptimizer, Optimizer};
use burn::tensor::{Device, Tensor, TensorData};

/// Adam with the step of one parameter tensor in one host pass.
#[derive(Clone, Debug)]
pub struct HostAdam {
    beta_1: f32,
    beta_2: f32,
    epsilon: f32,
}

impl HostAdam {
    /// The PPO update's optimiser over a whole module.
    pub fn module_optimizer() -> ModuleOptimizer {
        ModuleOptimizer::from(HostAdam {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-5,
        })
    }
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .try_into_vec::<f32>()
        .expect("Adam: f32 parameters")
}

impl Optimizer for HostAdam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<AdamState<D>>,
    ) -> (Tensor<D>, Option<AdamState<D>>) {
        let (device, shape) = (tensor.device(), tensor.shape());
        let mut param = values(tensor);
        let grad = values(grad);
        let (b1, b2) = (self.beta_1, self.beta_2);
        let (f1, f2) = (1.0 - b1, 1.0 - b2);
        // burn's AdaptiveMomentum::transform, element by element.
        let (time, m1, m2) = match state {
            Some(state) => {
                let (mut m1, mut m2) = (
                    values(state.momentum.moment_1),
                    values(state.momentum.moment_2),
                );
                for ((m1, m2), g) in m1.iter_mut().zip(&mut m2).zip(&grad) {
                    *m1 = *m1 * b1 + g * f1;
                    *m2 = *m2 * b2 + g * g * f2;
                }
                (state.momentum.time + 1, m1, m2)
            }
            None => (
                1,
                grad.iter().map(|g| g * f1).collect(),
                grad.iter().map(|g| g * g * f2).collect(),
            ),
        };
        let bias_correction2_sqrt = (1.0 - b2.powi(time as i32)).sqrt();
        let combined_factor = bias_correction2_sqrt / (1.0 - b1.powi(time as i32));
        let epsilon = self.epsilon * bias_correction2_sqrt;
        let lr = lr as f32;
        for ((p, m1), m2) in param.iter_mut().zip(&m1).zip(&m2) {
            *p -= (m1 * combined_factor) / (m2.sqrt() + epsilon) * lr;
        }
        let tensor = |v: Vec<f32>| Tensor::from_data(TensorData::new(v, shape.clone()), &device);
        let momentum = AdaptiveMomentumState::new(time, tensor(m1), tensor(m2));
        (tensor(param), Some(AdamState::new(momentum)))
    }

    fn to_device<const D: usize>(state: AdamState<D>, device: &Device) -> AdamState<D> {
        AdamState::new(state.momentum.to_device(device))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::optim::AdamConfig;

    /// Five steps of both optimisers from the same parameters and gradients: the same
    /// parameters and moments to the bit.
    #[test]
    fn steps_are_burns_adam_to_the_bit() {
        let device = Device::flex();
        let burn_adam = AdamConfig::new().with_epsilon(1e-5).build();
        let host = HostAdam {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-5,
        };
        let t = |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v, [5]), &device);
        let (mut a, mut b) = (
            t(vec![0.3, -1.2, 4.0, 0.0, 1e-3]),
            t(vec![0.3, -1.2, 4.0, 0.0, 1e-3]),
        );
        let (mut sa, mut sb) = (None, None);
        for step in 0..5 {
            let g: Vec<f32> = (0..5)
                .map(|i| ((i * 7 + step * 3) % 11) as f32 / 3.0 - 1.5)
                .collect();
            let lr = 3e-4 * (1.0 + step as f64);
            (a, sa) = burn_adam.step(lr, a, t(g.clone()), sa);
            (b, sb) = host.step(lr, b, t(g), sb);
            assert_eq!(values(a.clone()), values(b.clone()), "step {step}");
            let (ma, mb) = (
                &sa.as_ref().unwrap().momentum,
                &sb.as_ref().unwrap().momentum,
            );
            assert_eq!(ma.time, mb.time);
            assert_eq!(values(ma.moment_1.clone()), values(mb.moment_1.clone()));
            assert_eq!(values(ma.moment_2.clone()), values(mb.moment_2.clone()));
        }
    }
}
