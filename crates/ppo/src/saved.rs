//! Saved policies: a directory with the weights (`policy.bpk`, burn's burnpack format) and a
//! description (`policy.json`: the policy's shape, the observation normaliser, the
//! environment it was trained on). Evaluation, `--init-from` and export read these.

use crate::distribution::to_vec;
use crate::export::ExportedPolicy;
use crate::normalize::ObsNormalizer;
use crate::policy::{ActorCritic, PolicySpec};
use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::{Device, Tensor, TensorData};
use env::EnvConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The value of `policy.json`'s `format` field.
pub const FORMAT: &str = "footstep-rl policy";
/// The weights file in a policy directory.
pub const WEIGHTS_FILE: &str = "policy.bpk";
/// The description file in a policy directory.
pub const META_FILE: &str = "policy.json";

/// `policy.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyMeta {
    /// Always [`FORMAT`].
    pub format: String,
    /// Format version, 1.
    pub version: u32,
    /// The network's shape and action mapping.
    pub spec: PolicySpec,
    /// Observation statistics, if training normalised observations.
    pub normalizer: Option<ObsNormalizer>,
    /// The training environment (policies of before the typed configuration recorded only
    /// its name, obstacles and noise; the other options read as their defaults).
    pub env: EnvConfig,
    /// Environment steps the policy was trained for in its own run.
    pub timesteps: u64,
    /// Environment steps behind the policy its run started from (`--init-from`), in all; 0 for
    /// a run from scratch.
    #[serde(default)]
    pub initial_timesteps: u64,
    /// For a mean of policies ([`Policy::averaged`]): the training steps of each member, in
    /// the order given; empty for a policy of one training.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub averaged_over: Vec<u64>,
}

impl PolicyMeta {
    /// Environment steps behind this policy, its initial policy's included.
    pub fn total_timesteps(&self) -> u64 {
        self.initial_timesteps + self.timesteps
    }

    /// The policy in words: `beta policy, tanh [64, 64], trained 1000448 steps in footstep2d,
    /// with obstacles`.
    pub fn describe(&self) -> String {
        let before = match self.initial_timesteps {
            0 => String::new(),
            steps => format!(
                " from a policy trained {steps} steps before ({} in all)",
                self.total_timesteps()
            ),
        };
        let averaged = match self.averaged_over.as_slice() {
            [] => String::new(),
            steps => format!(
                ", the mean of its policies after {} steps",
                steps
                    .iter()
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let env = &self.env;
        let route = env
            .route
            .map_or(String::new(), |r| format!(", {}", r.describe()));
        let shield = env
            .shield
            .map_or(String::new(), |s| format!(", {}", s.describe()));
        format!(
            "{:?} policy, {:?} {:?}, trained {} steps{before}{averaged} in {}{}{}{route}{shield}",
            self.spec.distribution,
            self.spec.activation,
            self.spec.net_arch,
            self.timesteps,
            env.name,
            if env.obstacles {
                ", with obstacles"
            } else {
                ""
            },
            if env.noise { ", with noise" } else { "" },
        )
        .to_lowercase()
    }
}

/// The footstep policy at `path` (a run or policy directory) as an approach of an evaluation
/// suite: it runs the sets that match what it observes, in `envs` (none given: the
/// environment it was trained in).
pub fn policy_approach(
    path: &Path,
    envs: &[env::EnvName],
) -> Result<env::evaluation::suite::Approach, PolicyIoError> {
    let dir = crate::run_dir::policy_dir(path).map_err(|source| PolicyIoError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let (policy, meta) = Policy::load_footstep(&dir)?;
    let envs = if envs.is_empty() {
        vec![meta.env.name]
    } else {
        envs.to_vec()
    };
    if meta.env.observes_imu() && envs.iter().any(|e| *e != env::EnvName::Footstep3d) {
        return Err(PolicyIoError::Format {
            path: dir.join(META_FILE),
            message: "the policy observes the simulated robot's IMU, which only footstep3d has: \
                      evaluate it in footstep3d alone (--envs footstep3d)"
                .into(),
        });
    }
    Ok(env::evaluation::suite::Approach {
        label: dir.display().to_string(),
        description: meta.describe(),
        controller: Box::new(move |_| Box::new(policy.clone())),
        obstacles: Some(meta.env.obstacles),
        route: meta.env.route,
        imu: meta.env.observes_imu(),
        shield: meta.env.shield,
        envs,
        baseline: false,
        run_dir: env::evaluation::suite::run_dir_of(path, &dir),
    })
}

/// A policy directory that cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum PolicyIoError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// A file's content is not what a policy directory holds.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Reads and checks a policy directory's description (`policy.json`), without its weights.
pub fn load_meta(dir: &Path) -> Result<PolicyMeta, PolicyIoError> {
    let meta_path = dir.join(META_FILE);
    let text = std::fs::read_to_string(&meta_path).map_err(|source| PolicyIoError::Io {
        path: meta_path.clone(),
        source,
    })?;
    let meta: PolicyMeta = serde_json::from_str(&text).map_err(|e| PolicyIoError::Format {
        path: meta_path.clone(),
        message: format!("not a policy description: {e}"),
    })?;
    if meta.format != FORMAT || meta.version != 1 {
        return Err(PolicyIoError::Format {
            path: meta_path,
            message: format!(
                "format {:?} version {} is not {FORMAT:?} version 1",
                meta.format, meta.version
            ),
        });
    }
    Ok(meta)
}

/// A policy that acts: the actor-critic networks with their action distribution (in the
/// [`PolicySpec`]) and the observation normaliser, on one device. Training produces it
/// ([`crate::Trainer::policy`]), a policy directory holds it, export writes it out, and it
/// drives environments deterministically (Beta mode or Gaussian mean) as an
/// [`env::Controller`].
#[derive(Clone)]
pub struct Policy {
    model: ActorCritic,
    normalizer: Option<ObsNormalizer>,
    device: Device,
}

impl Policy {
    /// A model (moved to `device`) and its normaliser.
    pub fn new(model: ActorCritic, normalizer: Option<ObsNormalizer>, device: Device) -> Self {
        Policy {
            model: model.to_device(&device),
            normalizer,
            device,
        }
    }

    /// Reads a policy directory onto `device`, with its description.
    pub fn load(dir: &Path, device: &Device) -> Result<(Self, PolicyMeta), PolicyIoError> {
        let meta = load_meta(dir)?;
        let weights = dir.join(WEIGHTS_FILE);
        let bytes = std::fs::read(&weights).map_err(|source| PolicyIoError::Io {
            path: weights.clone(),
            source,
        })?;
        let record =
            ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes)).map_err(|e| {
                PolicyIoError::Format {
                    path: weights.clone(),
                    message: e.to_string(),
                }
            })?;
        let model = ActorCritic::new(meta.spec.clone(), 0, device)
            .try_load_record(record)
            .map_err(|e| PolicyIoError::Format {
                path: weights,
                message: format!("weights do not fit {META_FILE}: {e}"),
            })?;
        let policy = Policy {
            model,
            normalizer: meta.normalizer.clone(),
            device: device.clone(),
        };
        Ok((policy, meta))
    }

    /// Loads a policy of the footstep task for deterministic control (on the default
    /// backend), with its description, whose `env` says what it observes (obstacles, route).
    pub fn load_footstep(dir: &Path) -> Result<(Self, PolicyMeta), PolicyIoError> {
        let (policy, meta) = Policy::load(dir, &crate::config::Backend::Flex.device())?;
        let format = |message: String| PolicyIoError::Format {
            path: dir.to_path_buf(),
            message,
        };
        if !meta.env.name.is_footstep() {
            return Err(format(format!(
                "trained on {}; footstep scenario sets need a footstep policy",
                meta.env.name
            )));
        }
        let expected = meta.env.observation_labels().len();
        if meta.spec.obs_dim != expected {
            return Err(format(format!(
                "the policy takes {} observations, but the environment it records ({}) gives \
                 {expected}: policy.json's \"spec\" and \"env\" disagree, so the file was edited \
                 or belongs to another policy; restore it from the run directory",
                meta.spec.obs_dim,
                meta.env.describe()
            )));
        }
        Ok((policy, meta))
    }

    /// The description of the mean of policies described by `metas` (in that order): the last
    /// one's, with every member's training steps.
    pub fn averaged_meta(metas: &[PolicyMeta]) -> Option<PolicyMeta> {
        let mut meta = metas.last()?.clone();
        meta.averaged_over = metas.iter().map(|m| m.timesteps).collect();
        Some(meta)
    }

    /// The parameter-wise mean of `policies` ([`ActorCritic::averaged`]), on the first one's
    /// device. They must have one shape and one observation normaliser (or none), as the
    /// policies of one run's later training with a fixed normaliser have; `None` otherwise.
    pub fn averaged(policies: &[Policy]) -> Option<Policy> {
        let first = policies.first()?;
        if policies.iter().any(|p| p.normalizer != first.normalizer) {
            return None;
        }
        let models: Vec<&ActorCritic> = policies.iter().map(|p| &p.model).collect();
        let model = ActorCritic::averaged(&models)?;
        Some(Policy::new(
            model,
            first.normalizer.clone(),
            first.device.clone(),
        ))
    }

    /// Writes the policy into `dir` (created if needed) with its description `meta`, whose
    /// shape and normaliser must be this policy's; each file is written atomically.
    pub fn save(&self, dir: &Path, meta: &PolicyMeta) -> Result<(), PolicyIoError> {
        let io = |path: PathBuf| move |source| PolicyIoError::Io { path, source };
        if meta.spec != *self.spec() || meta.normalizer != self.normalizer {
            return Err(PolicyIoError::Format {
                path: dir.join(META_FILE),
                message: "the description's shape or normaliser is not the policy's".into(),
            });
        }
        std::fs::create_dir_all(dir).map_err(io(dir.to_path_buf()))?;
        let weights = dir.join(WEIGHTS_FILE);
        let bytes =
            self.model
                .clone()
                .into_record()
                .into_bytes()
                .map_err(|e| PolicyIoError::Format {
                    path: weights.clone(),
                    message: e.to_string(),
                })?;
        env::files::write_atomic(&weights, &bytes).map_err(io(weights.clone()))?;
        let meta_path = dir.join(META_FILE);
        let json = serde_json::to_vec_pretty(meta).expect("policy metadata always serialises");
        env::files::write_atomic(&meta_path, &json).map_err(io(meta_path))?;
        Ok(())
    }

    /// Writes the deterministic part for robot-side programs into `out` (see
    /// [`crate::export`]), its observation labelled from `meta`'s environment.
    pub fn export(&self, meta: &PolicyMeta, out: &Path) -> Result<ExportedPolicy, PolicyIoError> {
        crate::export::export(&self.model, meta, meta.env.observation_labels(), out)
    }

    /// The networks.
    pub fn model(&self) -> &ActorCritic {
        &self.model
    }

    /// The networks, to train on.
    pub fn into_model(self) -> ActorCritic {
        self.model
    }

    /// The observation normaliser, if the policy was trained with one.
    pub fn normalizer(&self) -> Option<&ObsNormalizer> {
        self.normalizer.as_ref()
    }

    /// The policy's shape.
    pub fn spec(&self) -> &PolicySpec {
        self.model.spec()
    }

    /// Environment actions for a batch of raw observations (row-major).
    pub fn actions(&self, obs: &[f32]) -> Vec<f32> {
        let spec = self.model.spec();
        let mut x = obs.to_vec();
        if let Some(n) = &self.normalizer {
            n.normalize(&mut x);
        }
        let rows = x.len() / spec.obs_dim;
        let t = Tensor::<2>::from_data(TensorData::new(x, [rows, spec.obs_dim]), &self.device);
        spec.to_env_actions(&to_vec(&self.model.distribution(t).mode()))
    }
}

impl env::Controller for Policy {
    fn act(&mut self, percepts: &[env::Percept<'_>], actions: &mut [f32]) {
        let obs: Vec<f32> = percepts
            .iter()
            .flat_map(|p| p.observation.iter().copied())
            .collect();
        actions.copy_from_slice(&self.actions(&obs));
    }
}
