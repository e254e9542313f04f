//! PPO hyperparameters with stable-baselines3 / rl-baselines3-zoo names and defaults, so a
//! user's zoo hyperparameters carry over (`learning_rate = "lin_3e-4"` included).

use crate::distribution::DistributionKind;
use crate::policy::Activation;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use thiserror::Error;

/// A value that is constant or decays linearly to 0 over training, as rl-zoo's `lin_<x>`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Schedule {
    /// The same value throughout.
    Constant(f64),
    /// From the value at the start down to 0 at the end of training.
    Linear(f64),
}

impl Schedule {
    /// The value when `progress_remaining` (1 at the start, 0 at the end) of training is left.
    pub fn value(&self, progress_remaining: f64) -> f64 {
        match *self {
            Schedule::Constant(v) => v,
            Schedule::Linear(v) => v * progress_remaining,
        }
    }

    /// The value at the start of training.
    pub fn initial(&self) -> f64 {
        self.value(1.0)
    }
}

impl Serialize for Schedule {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            Schedule::Constant(v) => s.serialize_f64(v),
            Schedule::Linear(v) => s.serialize_str(&format!("lin_{v}")),
        }
    }
}

impl<'de> Deserialize<'de> for Schedule {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(f64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Number(v) => Ok(Schedule::Constant(v)),
            Raw::Text(t) => t
                .strip_prefix("lin_")
                .and_then(|v| v.parse::<f64>().ok())
                .map(Schedule::Linear)
                .ok_or_else(|| {
                    serde::de::Error::custom(format!(
                        "{t:?} is neither a number nor \"lin_<number>\""
                    ))
                }),
        }
    }
}

/// The CPU tensor backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// burn's pure-Rust SIMD backend (the faster one here).
    Flex,
    /// burn's ndarray backend (only in builds with the `ndarray` feature).
    Ndarray,
}

impl Backend {
    /// Whether this build has the backend (ndarray needs the `ndarray` feature).
    pub fn available(self) -> bool {
        self == Backend::Flex || cfg!(feature = "ndarray")
    }

    /// The device for inference. A backend this build does not have is refused by
    /// [`PpoConfig::validate`]; asking for its device anyway panics.
    #[allow(deprecated)] // burn 0.22 deprecates ndarray in favour of flex; we keep it selectable
    pub fn device(self) -> burn::tensor::Device {
        match self {
            Backend::Flex => burn::tensor::Device::flex(),
            #[cfg(feature = "ndarray")]
            Backend::Ndarray => burn::tensor::Device::ndarray(),
            #[cfg(not(feature = "ndarray"))]
            Backend::Ndarray => panic!("this build has no ndarray backend (feature `ndarray`)"),
        }
    }
}

/// PPO's hyperparameters. Every field has stable-baselines3's default unless noted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Adam step size; a number or `"lin_<x>"` for a linear decay to 0. Default 3e-4.
    pub learning_rate: Schedule,
    /// Steps per environment per rollout. Default 2048.
    pub n_steps: usize,
    /// Minibatch size. Default 64.
    pub batch_size: usize,
    /// Passes over each rollout. Default 10.
    pub n_epochs: usize,
    /// Discount factor. Default 0.99.
    pub gamma: f64,
    /// GAE λ. Default 0.95.
    pub gae_lambda: f64,
    /// Surrogate clipping ε; a number or `"lin_<x>"`. Default 0.2.
    pub clip_range: Schedule,
    /// Value clipping around the rollout's values; none by default.
    pub clip_range_vf: Option<f64>,
    /// Normalise advantages per minibatch. Default true.
    pub normalize_advantage: bool,
    /// Entropy bonus coefficient. Default 0.
    pub ent_coef: f64,
    /// Value loss coefficient. Default 0.5.
    pub vf_coef: f64,
    /// Global gradient-norm clip. Default 0.5.
    pub max_grad_norm: f64,
    /// Stop an update's epochs early when the approximate KL exceeds 1.5 × this; none by default.
    pub target_kl: Option<f64>,
    /// Parallel environments. Default 1.
    pub n_envs: usize,
    /// Running observation normalisation (rl-zoo's `normalize`). Default false.
    pub normalize: bool,
    /// Total environment steps of a training run (rl-zoo's `n_timesteps`). Default 1 000 000.
    pub n_timesteps: u64,
    /// Hidden layer sizes of actor and critic. Default [64, 64].
    pub net_arch: Vec<usize>,
    /// Hidden activation, `tanh` or `relu` (rl-zoo's `activation_fn`). Default tanh.
    pub activation_fn: Activation,
    /// Action distribution, `beta` or `gaussian`. Default beta (the thesis' choice, §6.3).
    pub distribution: DistributionKind,
    /// Tensor backend, `flex` or `ndarray`. Default flex.
    pub backend: Backend,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            learning_rate: Schedule::Constant(3e-4),
            n_steps: 2048,
            batch_size: 64,
            n_epochs: 10,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: Schedule::Constant(0.2),
            clip_range_vf: None,
            normalize_advantage: true,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            target_kl: None,
            n_envs: 1,
            normalize: false,
            n_timesteps: 1_000_000,
            net_arch: vec![64, 64],
            activation_fn: Activation::Tanh,
            distribution: DistributionKind::Beta,
            backend: Backend::Flex,
        }
    }
}

/// A hyperparameter outside its allowed range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{key} = {value}: {rule}")]
pub struct ConfigError {
    /// The key, as written in the configuration file.
    pub key: &'static str,
    /// Its value.
    pub value: String,
    /// What it must satisfy.
    pub rule: String,
}

impl PpoConfig {
    /// Transitions per rollout: `n_steps × n_envs`.
    pub fn rollout_size(&self) -> usize {
        self.n_steps * self.n_envs
    }

    /// Checks every value; the first violation is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |key, value: &dyn std::fmt::Display, rule: &str| {
            Err(ConfigError {
                key,
                value: value.to_string(),
                rule: rule.to_string(),
            })
        };
        if !self.backend.available() {
            return err(
                "backend",
                &"ndarray",
                "needs a build with the ndarray feature (e.g. `cargo run -p cli --features ndarray -- train`); flex is the default",
            );
        }
        let positive = |s: &Schedule| s.initial() > 0.0 && s.initial().is_finite();
        if !positive(&self.learning_rate) {
            return err(
                "learning_rate",
                &self.learning_rate.initial(),
                "must be a positive number",
            );
        }
        if !positive(&self.clip_range) {
            return err(
                "clip_range",
                &self.clip_range.initial(),
                "must be a positive number",
            );
        }
        for (key, v, max) in [
            ("n_steps", self.n_steps, MAX_ROLLOUT),
            ("batch_size", self.batch_size, MAX_ROLLOUT),
            ("n_epochs", self.n_epochs, MAX_EPOCHS),
            ("n_envs", self.n_envs, MAX_ENVS),
        ] {
            if !(1..=max).contains(&v) {
                return err(key, &v, &format!("must be from 1 to {max}"));
            }
        }
        if self.n_steps * self.n_envs > MAX_ROLLOUT {
            return err(
                "n_steps",
                &self.n_steps,
                &format!(
                    "× n_envs {} is a rollout of {} steps; at most {MAX_ROLLOUT} fit in memory",
                    self.n_envs,
                    self.n_steps * self.n_envs
                ),
            );
        }
        if self.batch_size > self.rollout_size() {
            return err(
                "batch_size",
                &self.batch_size,
                &format!(
                    "is larger than a rollout (n_steps {} × n_envs {} = {}); lower it or collect more per rollout",
                    self.n_steps,
                    self.n_envs,
                    self.rollout_size()
                ),
            );
        }
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return err("gamma", &self.gamma, "must be in (0, 1]");
        }
        if !(0.0..=1.0).contains(&self.gae_lambda) {
            return err("gae_lambda", &self.gae_lambda, "must be in [0, 1]");
        }
        if let Some(v) = self.clip_range_vf
            && v.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            return err(
                "clip_range_vf",
                &v,
                "must be positive (or left out for no value clipping)",
            );
        }
        for (key, v) in [("ent_coef", self.ent_coef), ("vf_coef", self.vf_coef)] {
            if !(v >= 0.0 && v.is_finite()) {
                return err(key, &v, "must be a non-negative number");
            }
        }
        if self.max_grad_norm.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return err("max_grad_norm", &self.max_grad_norm, "must be positive");
        }
        if let Some(v) = self.target_kl
            && v.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        {
            return err(
                "target_kl",
                &v,
                "must be positive (or left out for no early stopping)",
            );
        }
        if self.n_timesteps == 0 {
            return err("n_timesteps", &0, "must be at least 1");
        }
        let widths_ok = self.net_arch.iter().all(|w| (1..=MAX_WIDTH).contains(w));
        if self.net_arch.is_empty() || self.net_arch.len() > MAX_LAYERS || !widths_ok {
            return err(
                "net_arch",
                &format!("{:?}", self.net_arch),
                &format!("needs 1 to {MAX_LAYERS} hidden layers, each of 1 to {MAX_WIDTH} units"),
            );
        }
        Ok(())
    }
}

/// The most parallel environments a configuration may ask for.
pub const MAX_ENVS: usize = 1024;
/// The most steps a rollout (n_steps × n_envs) may hold: about 1 GB of observations of the
/// footstep task with obstacles.
pub const MAX_ROLLOUT: usize = 1 << 22;
/// The most epochs per update.
pub const MAX_EPOCHS: usize = 1000;
/// The most hidden layers of a network.
pub const MAX_LAYERS: usize = 8;
/// The widest hidden layer.
pub const MAX_WIDTH: usize = 4096;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_bounded_so_no_configuration_allocates_without_limit() {
        let bad = |c: PpoConfig| c.validate().unwrap_err().to_string();
        let base = PpoConfig::default();
        let e = bad(PpoConfig {
            n_envs: 1_000_000,
            ..base.clone()
        });
        assert!(e.contains("n_envs") && e.contains("1 to 1024"), "{e}");
        let e = bad(PpoConfig {
            n_steps: 8192,
            n_envs: 1024,
            ..base.clone()
        });
        assert!(e.contains("n_steps") && e.contains("8388608"), "{e}");
        let e = bad(PpoConfig {
            net_arch: vec![64, 100_000],
            ..base.clone()
        });
        assert!(e.contains("net_arch") && e.contains("4096"), "{e}");
        let e = bad(PpoConfig {
            net_arch: vec![8; 9],
            ..base.clone()
        });
        assert!(e.contains("net_arch"), "{e}");
        PpoConfig {
            n_steps: 2048,
            n_envs: 1024,
            batch_size: 1 << 16,
            ..base
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn defaults_are_valid_and_schedules_parse_like_the_zoo() {
        PpoConfig::default().validate().unwrap();
        let c: PpoConfig =
            serde_json::from_str(r#"{"learning_rate": "lin_0.001", "clip_range": 0.3}"#).unwrap();
        assert_eq!(c.learning_rate, Schedule::Linear(0.001));
        assert_eq!(c.learning_rate.value(0.25), 0.00025);
        assert_eq!(c.clip_range, Schedule::Constant(0.3));
        assert_eq!(
            serde_json::to_string(&Schedule::Linear(0.5)).unwrap(),
            "\"lin_0.5\""
        );
        let bad = serde_json::from_str::<PpoConfig>(r#"{"learning_rate": "fast"}"#).unwrap_err();
        assert!(
            bad.to_string().contains("\"fast\" is neither a number"),
            "{bad}"
        );
        let typo = serde_json::from_str::<PpoConfig>(r#"{"n_step": 8}"#).unwrap_err();
        assert!(
            typo.to_string().contains("unknown field `n_step`"),
            "{typo}"
        );
    }

    #[test]
    fn validation_names_the_key_and_the_rule() {
        let check = |c: PpoConfig| c.validate().unwrap_err();
        let e = check(PpoConfig {
            batch_size: 4096,
            n_steps: 128,
            n_envs: 8,
            ..Default::default()
        });
        assert_eq!(e.key, "batch_size");
        assert!(
            e.to_string()
                .contains("larger than a rollout (n_steps 128 × n_envs 8 = 1024)"),
            "{e}"
        );
        assert_eq!(
            check(PpoConfig {
                learning_rate: Schedule::Constant(-1.0),
                ..Default::default()
            })
            .key,
            "learning_rate"
        );
        assert_eq!(
            check(PpoConfig {
                gamma: 1.5,
                ..Default::default()
            })
            .key,
            "gamma"
        );
        assert_eq!(
            check(PpoConfig {
                net_arch: vec![],
                ..Default::default()
            })
            .key,
            "net_arch"
        );
        assert_eq!(
            check(PpoConfig {
                n_epochs: 0,
                ..Default::default()
            })
            .key,
            "n_epochs"
        );
        assert_eq!(
            check(PpoConfig {
                target_kl: Some(0.0),
                ..Default::default()
            })
            .key,
            "target_kl"
        );
    }

    #[test]
    fn a_backend_the_build_lacks_is_refused_by_name() {
        let config = PpoConfig {
            backend: Backend::Ndarray,
            ..PpoConfig::default()
        };
        if cfg!(feature = "ndarray") {
            config.validate().unwrap();
        } else {
            let err = config.validate().unwrap_err().to_string();
            assert!(
                err.contains("backend") && err.contains("ndarray feature"),
                "{err}"
            );
        }
    }
}
