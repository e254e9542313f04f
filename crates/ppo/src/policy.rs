//! The actor–critic: separate actor and critic MLPs (thesis §5.3, Fig. 5.4) and the action
//! distribution the actor parameterises.

use crate::distribution::{ActionDistribution, DistributionKind, to_vec};
use crate::host_ops;
use crate::init::orthogonal;
use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::{relu, sigmoid};
use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// The hidden layers' activation function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// Hyperbolic tangent (stable-baselines3's default).
    Tanh,
    /// Rectified linear unit.
    Relu,
}

impl Activation {
    /// The name used in configuration files.
    pub fn name(self) -> &'static str {
        match self {
            Activation::Tanh => "tanh",
            Activation::Relu => "relu",
        }
    }

    fn apply<const D: usize>(self, x: Tensor<D>) -> Tensor<D> {
        match self {
            // tanh(x) = 2σ(2x) − 1: the CPU backend's tanh is libm's scalar tanhf (10 ns an
            // element here, 57 % of a default training), its sigmoid an expf (4 ns).
            Activation::Tanh => sigmoid(x.mul_scalar(2.0)).mul_scalar(2.0).sub_scalar(1.0),
            Activation::Relu => relu(x),
        }
    }
}

/// Everything that fixes a policy's shape and meaning; saved with every checkpoint and export.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicySpec {
    /// Observation dimension.
    pub obs_dim: usize,
    /// Action dimension.
    pub act_dim: usize,
    /// Hidden layer sizes, the same for actor and critic.
    pub net_arch: Vec<usize>,
    /// Hidden activation.
    pub activation: Activation,
    /// The action distribution.
    pub distribution: DistributionKind,
    /// Lower bound of each environment action.
    pub action_low: Vec<f32>,
    /// Upper bound of each environment action.
    pub action_high: Vec<f32>,
}

impl PolicySpec {
    /// Maps distribution-space actions (row-major, `act_dim` per row) to environment actions.
    pub fn to_env_actions(&self, actions: &[f32]) -> Vec<f32> {
        actions
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                let d = i % self.act_dim;
                self.distribution
                    .to_env(a, self.action_low[d], self.action_high[d])
            })
            .collect()
    }
}

/// A multilayer perceptron with the activation between layers and a linear output.
#[derive(Module, Debug)]
pub struct Mlp {
    layers: Vec<Linear>,
    #[module(skip)]
    activation: Activation,
}

impl Mlp {
    /// Layers of the given sizes, orthogonally initialised with gain √2 for hidden layers and
    /// `out_gain` for the output, zero biases (stable-baselines3's `ortho_init`).
    fn new(
        sizes: &[usize],
        activation: Activation,
        out_gain: f64,
        rng: &mut impl rand::Rng,
        device: &Device,
    ) -> Self {
        let last = sizes.len() - 2;
        let layers = sizes
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let gain = if i == last {
                    out_gain
                } else {
                    std::f64::consts::SQRT_2
                };
                let weight = orthogonal(w[0], w[1], gain, rng);
                Linear {
                    weight: Param::from_tensor(Tensor::from_data(
                        TensorData::new(weight, [w[0], w[1]]),
                        device,
                    )),
                    bias: Some(Param::from_tensor(Tensor::zeros([w[1]], device))),
                }
            })
            .collect();
        Mlp { layers, activation }
    }

    /// The same network with `extra` inputs after its own, whose weights are zero: its outputs
    /// do not depend on them.
    fn with_inputs_appended(mut self, extra: usize) -> Self {
        let first = &mut self.layers[0];
        let weight = first.weight.val();
        let (outputs, device) = (weight.dims()[1], weight.device());
        let zeros = Tensor::zeros([extra, outputs], &device);
        first.weight = Param::from_tensor(Tensor::cat(vec![weight, zeros], 0));
        self
    }

    /// The layer-by-layer mean of `nets`' weights and biases (all of one shape).
    fn averaged(nets: &[&Mlp]) -> Mlp {
        let layers = (0..nets[0].layers.len())
            .map(|i| {
                let bias = nets[0].layers[i].bias.as_ref().map(|_| {
                    let biases = nets.iter().map(|n| match &n.layers[i].bias {
                        Some(bias) => bias.val(),
                        None => unreachable!("one shape: every layer has a bias or none"),
                    });
                    Param::from_tensor(mean(biases))
                });
                Linear {
                    weight: Param::from_tensor(mean(nets.iter().map(|n| n.layers[i].weight.val()))),
                    bias,
                }
            })
            .collect();
        Mlp {
            layers,
            activation: nets[0].activation,
        }
    }

    /// The layers' weights and biases for [`host_ops::mlp`], if `x` is on its backend and every
    /// layer has a bias.
    fn fusable(&self, x: &Tensor<2>) -> Option<Vec<(Tensor<2>, Tensor<1>)>> {
        let layers = self.layers.iter().map(|layer| {
            let bias = layer.bias.as_ref()?;
            Some((layer.weight.val(), bias.val()))
        });
        host_ops::on_flex(x).then(|| layers.collect()).flatten()
    }

    /// The layers' parameters as plain numbers, input layer first.
    pub fn dense_layers(&self) -> Vec<DenseLayer> {
        self.layers
            .iter()
            .map(|layer| {
                // burn stores W as [inputs, outputs]; transpose to [outputs, inputs].
                let [inputs, outputs] = layer.weight.val().dims();
                let weight = to_vec(&layer.weight.val().transpose());
                let bias = layer
                    .bias
                    .as_ref()
                    .map_or_else(|| vec![0.0; outputs], |b| to_vec(&b.val()));
                DenseLayer {
                    inputs,
                    outputs,
                    weight,
                    bias,
                }
            })
            .collect()
    }

    /// The network's output for a batch `[batch, inputs]`: on the Flex backend one fused
    /// operation ([`crate::host_ops::mlp`]), elsewhere burn's layers.
    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        if let Some(layers) = self.fusable(&x) {
            return host_ops::mlp::forward(x, &[&layers], self.activation);
        }
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if i < last {
                x = self.activation.apply(x);
            }
        }
        x
    }
}

/// The element-wise mean of one or more tensors of one shape.
fn mean<const D: usize>(tensors: impl Iterator<Item = Tensor<D>>) -> Tensor<D> {
    let mut count = 0;
    let sum = tensors.inspect(|_| count += 1).reduce(|a, b| a + b);
    sum.expect("at least one tensor").div_scalar(count as f32)
}

/// Actor and critic, plus the Gaussian head's state-independent log σ.
#[derive(Module, Debug)]
pub struct ActorCritic {
    actor: Mlp,
    critic: Mlp,
    log_std: Option<Param<Tensor<1>>>,
    #[module(skip)]
    spec: PolicySpec,
}

impl ActorCritic {
    /// A freshly initialised policy; `seed` fixes the weights.
    pub fn new(spec: PolicySpec, seed: u64, device: &Device) -> Self {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let sizes = |out: usize| [&[spec.obs_dim][..], &spec.net_arch, &[out]].concat();
        let actor = Mlp::new(
            &sizes(spec.distribution.param_dim(spec.act_dim)),
            spec.activation,
            0.01,
            &mut rng,
            device,
        );
        let critic = Mlp::new(&sizes(1), spec.activation, 1.0, &mut rng, device);
        let log_std = (spec.distribution == DistributionKind::Gaussian)
            .then(|| Param::from_tensor(Tensor::zeros([spec.act_dim], device)));
        ActorCritic {
            actor,
            critic,
            log_std,
            spec,
        }
    }

    /// The same policy for an observation that appends `extra` values to its own: the actor's
    /// and critic's first layers take them with zero weights, so that the policy acts and
    /// values as before whatever they are (`--init-from` into an environment that observes
    /// more, such as the IMU).
    pub fn with_inputs_appended(self, extra: usize) -> Self {
        let spec = PolicySpec {
            obs_dim: self.spec.obs_dim + extra,
            ..self.spec
        };
        ActorCritic {
            actor: self.actor.with_inputs_appended(extra),
            critic: self.critic.with_inputs_appended(extra),
            log_std: self.log_std,
            spec,
        }
    }

    /// The parameter-wise mean of `models` (stochastic weight averaging, Izmailov et al. 2018):
    /// the centre of the policies a run wanders through late in training, rather than any one
    /// of them. `None` unless there is at least one model and all have one spec.
    pub fn averaged(models: &[&ActorCritic]) -> Option<ActorCritic> {
        let first = models.first()?;
        if models.iter().any(|m| m.spec != first.spec) {
            return None;
        }
        let nets =
            |pick: fn(&ActorCritic) -> &Mlp| models.iter().map(|m| pick(m)).collect::<Vec<_>>();
        let log_std = first.log_std.as_ref().map(|_| {
            let all = models
                .iter()
                .map(|m| m.log_std.as_ref().expect("one spec").val());
            Param::from_tensor(mean(all))
        });
        Some(ActorCritic {
            actor: Mlp::averaged(&nets(|m| &m.actor)),
            critic: Mlp::averaged(&nets(|m| &m.critic)),
            log_std,
            spec: first.spec.clone(),
        })
    }

    /// The policy's shape and meaning.
    pub fn spec(&self) -> &PolicySpec {
        &self.spec
    }

    /// The action distribution for a batch of (normalised) observations.
    pub fn distribution(&self, obs: Tensor<2>) -> ActionDistribution {
        self.head(self.actor.forward(obs))
    }

    /// The action distribution and the state values `[batch]` of one batch, as the PPO update
    /// needs both: on the Flex backend the actor and the critic are one operation, run on both
    /// cores.
    pub fn distribution_and_value(&self, obs: Tensor<2>) -> (ActionDistribution, Tensor<1>) {
        match (self.actor.fusable(&obs), self.critic.fusable(&obs)) {
            (Some(actor), Some(critic)) => {
                let width = actor.last().expect("layers").0.dims()[1];
                let activation = self.actor.activation;
                let both = host_ops::mlp::forward(obs, &[&actor, &critic], activation);
                let value = both.clone().narrow(1, width, 1).squeeze_dim::<1>(1);
                (self.head(both.narrow(1, 0, width)), value)
            }
            _ => (self.distribution(obs.clone()), self.value(obs)),
        }
    }

    /// The distribution the actor's outputs `out` parameterise.
    fn head(&self, out: Tensor<2>) -> ActionDistribution {
        match &self.log_std {
            None => ActionDistribution::beta_from_logits(out),
            Some(log_std) => ActionDistribution::Gaussian {
                mean: out,
                log_std: log_std.val().unsqueeze_dim(0),
            },
        }
    }

    /// The actor network, whose outputs parameterise the action distribution.
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }

    /// The state values for a batch of (normalised) observations, `[batch]`.
    pub fn value(&self, obs: Tensor<2>) -> Tensor<1> {
        self.critic.forward(obs).squeeze_dim::<1>(1)
    }
}

/// One dense layer's parameters as plain numbers: `y = W x + b`.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseLayer {
    /// Input size.
    pub inputs: usize,
    /// Output size.
    pub outputs: usize,
    /// `W`, row-major `[outputs][inputs]` (the PyTorch / ONNX convention).
    pub weight: Vec<f32>,
    /// `b`, `[outputs]`.
    pub bias: Vec<f32>,
}
