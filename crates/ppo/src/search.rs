//! rl-baselines3-zoo's PPO search space (spec §6, thesis §5.6) as data: the table of
//! parameters and ranges ([`RL_ZOO_SPACE`], printed in the docs with `hpo::space::markdown`)
//! and how a trial's values become a [`PpoConfig`].

use crate::config::{PpoConfig, Schedule};
use crate::distribution::DistributionKind;
use crate::policy::Activation;
use hpo::{Param, Range, Trial};

/// The parameters rl-zoo samples for PPO, in its order. Powers of two are sampled as their
/// exponent; γ and λ as 1 − value, log-uniform.
pub const RL_ZOO_SPACE: [Param; 12] = [
    Param::int("batch_size_pow", 2, 10),
    Param::int("n_steps_pow", 5, 12),
    Param::float_log("one_minus_gamma", 1e-4, 0.03),
    Param::float_log("one_minus_gae_lambda", 1e-4, 0.1),
    Param::float_log("learning_rate", 1e-5, 2e-3),
    Param::float_log("ent_coef", 1e-8, 0.1),
    Param {
        name: "clip_range",
        range: Range::Floats(&[0.1, 0.2, 0.3, 0.4]),
    },
    Param {
        name: "n_epochs",
        range: Range::Ints(&[1, 5, 10, 20]),
    },
    Param::float("max_grad_norm", 0.3, 2.0),
    Param::names("net_arch", &["small", "medium"]),
    Param::names("activation_fn", &["tanh", "relu"]),
    Param::names("distribution", &["beta", "gaussian"]),
];

/// A trial's configuration: `base` with every parameter of the space sampled. The smallest
/// minibatch is `2^min_batch_pow` (rl-zoo: 2^2); a minibatch larger than the rollout becomes
/// the whole rollout (recorded in the trial's `batch_size_clamped_to`), and the resolved
/// configuration is recorded as the trial's `config` attribute.
pub fn sample(trial: &mut Trial, base: &PpoConfig, min_batch_pow: i64) -> hpo::Result<PpoConfig> {
    let mut space = RL_ZOO_SPACE;
    space[0].range = Range::Int {
        low: min_batch_pow,
        high: 10,
        log: false,
    };
    let mut v = Vec::with_capacity(space.len());
    for p in &space {
        v.push(p.suggest(trial)?);
    }
    let mut c = base.clone();
    c.batch_size = 1 << v[0].int();
    c.n_steps = 1 << v[1].int();
    c.gamma = 1.0 - v[2].float();
    c.gae_lambda = 1.0 - v[3].float();
    c.learning_rate = Schedule::Constant(v[4].float());
    c.ent_coef = v[5].float();
    c.clip_range = Schedule::Constant(v[6].float());
    c.n_epochs = v[7].int() as usize;
    c.max_grad_norm = v[8].float();
    c.net_arch = if v[9].name() == "small" {
        vec![64, 64]
    } else {
        vec![256, 256]
    };
    c.activation_fn = if v[10].name() == "tanh" {
        Activation::Tanh
    } else {
        Activation::Relu
    };
    c.distribution = if v[11].name() == "beta" {
        DistributionKind::Beta
    } else {
        DistributionKind::Gaussian
    };
    if c.batch_size > c.rollout_size() {
        c.batch_size = c.rollout_size();
        trial.set_user_attr("batch_size_clamped_to", serde_json::json!(c.batch_size))?;
    }
    let json = serde_json::to_value(&c).expect("a configuration always serialises");
    trial.set_user_attr("config", json)?;
    Ok(c)
}
