//! Checkpoints: everything a training run needs to continue — weights, optimiser state,
//! normaliser, hyperparameters, counters, the sampling generator and the episode statistics.
//!
//! A checkpoint is a directory written as a whole: into `<dir>.tmp`, then swapped in by two
//! renames, so a run killed at any moment leaves either the old or the new checkpoint. On
//! resume the environments continue their episodes exactly where they were if they can save
//! their state ([`env::Env::save_state`]; `Footstep2d`, `Footstep3d` — its simulated robot
//! and walking engine included — and Pendulum can), so the run goes on bit for bit as if it
//! had never stopped; environments that cannot start fresh episodes, seeded from the run seed
//! and the iteration. A `Footstep3d` adds about 0.2 MB per environment to `trainer.json`.

use crate::config::PpoConfig;
use crate::normalize::ObsNormalizer;
use crate::saved::{FORMAT, Policy, PolicyIoError, PolicyMeta};
use crate::trainer::{TrainError, Trainer};
use env::{AnyEnv, Env, EnvConfig, EpisodeInfo, VecEnv, VecEnvState};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The optimiser state file in a checkpoint.
pub const OPTIMIZER_FILE: &str = "optimizer.bpk";
/// The trainer state file in a checkpoint.
pub const STATE_FILE: &str = "trainer.json";

/// `trainer.json`.
#[derive(Serialize, Deserialize)]
struct TrainerState {
    config: PpoConfig,
    seed: u64,
    num_timesteps: u64,
    iteration: u64,
    rng: Xoshiro256PlusPlus,
    normalizer: Option<ObsNormalizer>,
    episodes: Vec<EpisodeInfo>,
    elapsed: f64,
    /// The environments mid-episode, if they can save their state.
    #[serde(default)]
    envs: Option<VecEnvState>,
}

/// A checkpoint that cannot be written or used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading or writing a file failed, or a file is malformed.
    #[error(transparent)]
    Io(#[from] PolicyIoError),
    /// The checkpoint does not fit the environments given.
    #[error("{}: {message}", path.display())]
    Mismatch {
        /// The checkpoint.
        path: PathBuf,
        /// What does not fit.
        message: String,
    },
    /// Rebuilding the trainer failed.
    #[error(transparent)]
    Train(#[from] TrainError),
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> PolicyIoError + '_ {
    move |source| PolicyIoError::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl<E: Env> Trainer<E> {
    /// The policy directory description for this trainer's current policy.
    pub fn policy_meta(&self, env: &EnvConfig) -> PolicyMeta {
        PolicyMeta {
            format: FORMAT.into(),
            version: 1,
            spec: self.policy.spec().clone(),
            normalizer: self.normalizer.clone(),
            env: *env,
            timesteps: self.num_timesteps,
            initial_timesteps: self.initial_timesteps,
            averaged_over: Vec::new(),
        }
    }

    /// Saves the current policy into the policy directory `dir`, described as trained in
    /// `env`.
    pub fn save_policy(&self, dir: &Path, env: &EnvConfig) -> Result<(), PolicyIoError> {
        self.policy().save(dir, &self.policy_meta(env))
    }

    /// Writes a checkpoint to `dir`, replacing any previous one there as a whole.
    pub fn save_checkpoint(&self, dir: &Path, env: &EnvConfig) -> Result<(), CheckpointError> {
        let tmp = dir.with_extension("tmp");
        let old = dir.with_extension("old");
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(io_error(&tmp))?;
        }
        self.save_policy(&tmp, env)?;
        let optimizer = tmp.join(OPTIMIZER_FILE);
        let bytes = self.optim.into_bytes().map_err(|e| PolicyIoError::Format {
            path: optimizer.clone(),
            message: e.to_string(),
        })?;
        env::files::write_atomic(&optimizer, &bytes).map_err(io_error(&optimizer))?;
        let state = TrainerState {
            config: self.config.clone(),
            seed: self.seed,
            num_timesteps: self.num_timesteps,
            iteration: self.iteration,
            rng: self.rng.clone(),
            normalizer: self.normalizer.clone(),
            episodes: self.episodes.iter().copied().collect(),
            elapsed: self.elapsed(),
            envs: self.venv.save_state(),
        };
        let state_path = tmp.join(STATE_FILE);
        let json = serde_json::to_vec_pretty(&state).expect("trainer state always serialises");
        env::files::write_atomic(&state_path, &json).map_err(io_error(&state_path))?;
        if dir.exists() {
            if old.exists() {
                std::fs::remove_dir_all(&old).map_err(io_error(&old))?;
            }
            std::fs::rename(dir, &old).map_err(io_error(dir))?;
        }
        std::fs::rename(&tmp, dir).map_err(io_error(dir))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(io_error(&old))?;
        }
        Ok(())
    }

    /// Continues the run checkpointed in `dir` with fresh `envs` of the same kind.
    pub fn resume(dir: &Path, envs: Vec<E>) -> Result<Self, CheckpointError> {
        let (dir, state) = read_state(dir)?;
        let dir = dir.as_path();
        state.config.validate().map_err(TrainError::from)?;
        let device = state.config.backend.device().autodiff();
        let (policy, meta) = Policy::load(dir, &device)?;
        let policy = policy.into_model();
        let spec = envs
            .first()
            .ok_or(env::EnvError::NoEnvironments)
            .map_err(TrainError::from)?
            .spec();
        if spec.observation.dim() != meta.spec.obs_dim || spec.action.dim() != meta.spec.act_dim {
            return Err(CheckpointError::Mismatch {
                path: dir.to_path_buf(),
                message: format!(
                    "the checkpoint's policy takes {} observations and gives {} actions, the environment has {} and {}",
                    meta.spec.obs_dim,
                    meta.spec.act_dim,
                    spec.observation.dim(),
                    spec.action.dim()
                ),
            });
        }
        if envs.len() != state.config.n_envs {
            return Err(CheckpointError::Mismatch {
                path: dir.to_path_buf(),
                message: format!(
                    "the run used n_envs = {}, not {}",
                    state.config.n_envs,
                    envs.len()
                ),
            });
        }
        let optimizer_path = dir.join(OPTIMIZER_FILE);
        let bytes = std::fs::read(&optimizer_path).map_err(io_error(&optimizer_path))?;
        let optim = crate::adam::HostAdam::module_optimizer()
            .from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
            .map_err(|e| PolicyIoError::Format {
                path: optimizer_path,
                message: e.to_string(),
            })?;
        let env_seed = env::seeding::derive_seed(state.seed, state.iteration);
        let mut trainer = Trainer::with_policy(state.config, envs, state.seed, policy)?;
        trainer.venv = VecEnv::new(trainer.venv.into_envs(), env_seed).map_err(TrainError::from)?;
        if let Some(envs) = state.envs {
            trainer.venv.load_state(envs).map_err(TrainError::from)?;
        }
        trainer.optim = optim;
        trainer.rng = state.rng;
        trainer.normalizer = state.normalizer;
        trainer.episodes = state.episodes.into_iter().collect();
        trainer.num_timesteps = state.num_timesteps;
        trainer.iteration = state.iteration;
        trainer.elapsed_before = state.elapsed;
        trainer.initial_timesteps = meta.initial_timesteps;
        Ok(trainer)
    }
}

/// The hyperparameters and the environment a checkpoint was trained with (to build its
/// environments).
pub fn saved_run(dir: &Path) -> Result<(PpoConfig, EnvConfig), CheckpointError> {
    let (dir, state) = read_state(dir)?;
    Ok((state.config, crate::saved::load_meta(&dir)?.env))
}

impl<E: Env> Trainer<E> {
    /// A learner starting from the weights of the policy in `dir` (`--init-from`): its
    /// architecture replaces the configuration's, and the policies this run saves count the
    /// steps behind it. The policy must fit the environments' spaces, or take an observation
    /// that `observation` (what each of the environments' values is) extends at its end, as
    /// the IMU's values extend footstep3d's: the added inputs start with zero weights, so the
    /// policy first acts as it did and learns what they are worth. Returns the learner and
    /// how many inputs it added.
    pub fn starting_from(
        config: PpoConfig,
        envs: Vec<E>,
        seed: u64,
        dir: &Path,
        observation: &[String],
    ) -> Result<(Self, usize), CheckpointError> {
        config.validate().map_err(TrainError::from)?;
        let (policy, meta) = Policy::load(dir, &config.backend.device())?;
        let spec = envs
            .first()
            .ok_or(env::EnvError::NoEnvironments)
            .map_err(TrainError::from)?
            .spec()
            .clone();
        let (had, has) = (meta.spec.obs_dim, spec.observation.dim());
        let mismatch = |message: String| CheckpointError::Mismatch {
            path: dir.to_path_buf(),
            message,
        };
        if meta.spec.act_dim != spec.action.dim() || has < had {
            return Err(mismatch(format!(
                "the policy takes {had} observations and gives {} actions, {} needs {has} and {}",
                meta.spec.act_dim,
                spec.name,
                spec.action.dim()
            )));
        }
        let mut model = policy.into_model();
        if has > had {
            let own = meta.env.observation_labels();
            if own.len() != had || !observation.starts_with(&own) {
                return Err(mismatch(format!(
                    "the policy takes {had} observations and {} has {has}, which do not begin with the policy's own ({})",
                    spec.name,
                    own.join(", ")
                )));
            }
            if meta.normalizer.is_some() {
                return Err(mismatch(format!(
                    "the policy normalises its {had} observations; {} has {has}, and a normalised policy cannot take more",
                    spec.name
                )));
            }
            model = model.with_inputs_appended(has - had);
        }
        let mut trainer = Trainer::with_policy(config, envs, seed, model)?;
        trainer.set_initial_timesteps(meta.total_timesteps());
        Ok((trainer, has - had))
    }
}

impl Trainer<AnyEnv> {
    /// Continues the run checkpointed in `dir` in the environment it was started in (built
    /// from the checkpoint's [`EnvConfig`]); returns that configuration too.
    pub fn resume_run(dir: &Path) -> Result<(Self, EnvConfig), CheckpointError> {
        let (config, env) = saved_run(dir)?;
        let envs = env.build_many(config.n_envs).map_err(TrainError::from)?;
        Ok((Trainer::resume(dir, envs)?, env))
    }
}

/// The checkpoint directory actually holding the checkpoint (a run killed between the two
/// renames of a save leaves only `<dir>.old`) and its trainer state.
fn read_state(dir: &Path) -> Result<(PathBuf, TrainerState), CheckpointError> {
    let old = dir.with_extension("old");
    let dir = if !dir.exists() && old.exists() {
        old
    } else {
        dir.to_path_buf()
    };
    let state_path = dir.join(STATE_FILE);
    let text = std::fs::read_to_string(&state_path).map_err(io_error(&state_path))?;
    let state: TrainerState = serde_json::from_str(&text).map_err(|e| PolicyIoError::Format {
        path: state_path.clone(),
        message: format!("not a trainer state: {e}"),
    })?;
    Ok((dir, state))
}
