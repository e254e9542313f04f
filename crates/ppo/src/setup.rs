//! Setting a training run up as `cli train` does, for any program: a new run directory
//! from the tuned defaults, a training file and overrides ([`start`]), or a run continued
//! from its checkpoint with its logs cut back to it ([`resume`]).

use crate::checkpoint::CheckpointError;
use crate::defaults::{self, EnvChoice};
use crate::run_dir::{RunDir, policy_dir};
use crate::trainer::{TrainError, Trainer};
use env::{AnyEnv, EnvConfig};
use std::path::{Path, PathBuf};

/// What a new run is made of; `None` fields keep the resolved configuration's value.
#[derive(Clone, Copy, Debug, Default)]
pub struct NewRun<'a> {
    /// The environment asked for (a training file's `[env]` may set it instead).
    pub env: EnvChoice,
    /// A training file (rl-zoo keys and an `[env]` table) over the tuned defaults.
    pub config_file: Option<&'a Path>,
    /// Total environment steps.
    pub steps: Option<u64>,
    /// Parallel environments.
    pub envs: Option<usize>,
    /// Seed of the weights, the environments and the action sampling.
    pub seed: u64,
    /// The run directory [default: `runs/<env slug>_<k>`, the first free `k`].
    pub out: Option<&'a Path>,
    /// A run or policy directory whose weights (and architecture) the run starts from.
    pub init_from: Option<&'a Path>,
}

impl NewRun<'_> {
    /// Whether anything but the environment, the seed and the directory is asked for: a
    /// training file, a starting policy, the steps or the environments (what a resumed run
    /// keeps as it was).
    pub fn overrides(&self) -> bool {
        self.config_file.is_some()
            || self.init_from.is_some()
            || self.steps.is_some()
            || self.envs.is_some()
    }
}

/// Why a run could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The run directory is taken.
    #[error("{} already exists: resume that run, or choose another directory", .0.display())]
    Exists(PathBuf),
    /// The training file or the resolved configuration is invalid.
    #[error("{0}")]
    Config(String),
    /// The starting policy does not fit, or a checkpoint cannot be read.
    #[error("{}: {source}", path.display())]
    Policy {
        /// The directory given.
        path: PathBuf,
        /// What went wrong.
        source: CheckpointError,
    },
    /// The trainer could not be built.
    #[error(transparent)]
    Train(#[from] TrainError),
    /// A file of the run could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
}

/// A run set up by [`start`].
pub struct Started {
    /// The trainer, at step 0 of this run.
    pub trainer: Trainer<AnyEnv>,
    /// The environment it trains in.
    pub env: EnvConfig,
    /// The run's directory, with `config.toml` written.
    pub dir: RunDir,
    /// With `init_from`, the configuration's network that the starting policy's replaced, in
    /// words, if they differ.
    pub replaced_network: Option<String>,
    /// With `init_from`, how many observations the environment has after the starting
    /// policy's own (they start with zero weights).
    pub appended_inputs: usize,
}

impl Started {
    /// A note for the user if the starting policy's network replaced the configuration's, or
    /// takes observations it did not have with zero weights.
    pub fn note(&self) -> Option<String> {
        let c = self.trainer.config();
        let replaced = self.replaced_network.as_ref().map(|replaced| {
            format!(
                "note: the starting policy keeps its net_arch {:?}, activation_fn {} and distribution {} (not {replaced})",
                c.net_arch,
                c.activation_fn.name(),
                c.distribution.name()
            )
        });
        let appended = (self.appended_inputs > 0).then(|| {
            let all = self.trainer.model().spec().obs_dim;
            format!(
                "note: {} observes {all} values, the starting policy the first {}: the other {} start with zero weights",
                self.env.describe(),
                all - self.appended_inputs,
                self.appended_inputs
            )
        });
        let notes: Vec<String> = replaced.into_iter().chain(appended).collect();
        (!notes.is_empty()).then(|| notes.join("\n"))
    }
}

/// A new run: the configuration resolved, validated and recorded in `config.toml`, the
/// trainer fresh or from `init_from` (whose architecture it keeps).
pub fn start(run: &NewRun) -> Result<Started, SetupError> {
    let (config, env) = defaults::resolve(run.env, run.config_file).map_err(SetupError::Config)?;
    start_resolved(config, env, run)
}

/// [`start`] with the configuration and environment already resolved (a stage of a
/// [`crate::recipe::Recipe`]); `run.env` and `run.config_file` are not read.
pub fn start_resolved(
    mut config: crate::PpoConfig,
    env: EnvConfig,
    run: &NewRun,
) -> Result<Started, SetupError> {
    let dir = match run.out {
        Some(dir) => RunDir::new(dir),
        None => RunDir::first_free(&env.slug()),
    };
    if dir.root.exists() {
        return Err(SetupError::Exists(dir.root));
    }
    config.n_timesteps = run.steps.unwrap_or(config.n_timesteps);
    config.n_envs = run.envs.unwrap_or(config.n_envs);
    config
        .validate()
        .map_err(|e| SetupError::Config(format!("invalid hyperparameter {e}")))?;
    let envs = env
        .build_many(config.n_envs)
        .map_err(|e| SetupError::Train(e.into()))?;
    let network = |c: &crate::PpoConfig| {
        format!(
            "net_arch {:?}, activation_fn {}, distribution {}",
            c.net_arch,
            c.activation_fn.name(),
            c.distribution.name()
        )
    };
    let asked = network(&config);
    let (trainer, appended_inputs) = match run.init_from {
        None => (Trainer::new(config, envs, run.seed)?, 0),
        Some(path) => {
            let policy = |source| SetupError::Policy {
                path: path.to_path_buf(),
                source,
            };
            let from = policy_dir(path).map_err(|e| SetupError::Io {
                path: path.to_path_buf(),
                source: e,
            })?;
            Trainer::starting_from(config, envs, run.seed, &from, &env.observation_labels())
                .map_err(policy)?
        }
    };
    let io = |path: PathBuf| move |source| SetupError::Io { path, source };
    std::fs::create_dir_all(&dir.root).map_err(io(dir.root.clone()))?;
    env::files::write_atomic(
        &dir.config(),
        defaults::to_toml(trainer.config(), Some(&env)).as_bytes(),
    )
    .map_err(io(dir.config()))?;
    let kept = network(trainer.config());
    Ok(Started {
        trainer,
        env,
        dir,
        replaced_network: (kept != asked).then_some(asked),
        appended_inputs,
    })
}

/// The run in `dir` continued from its checkpoint, in the environment and with the
/// hyperparameters it started with; rows of its logs written after the checkpoint (work about
/// to be redone) are cut.
pub fn resume(dir: &RunDir) -> Result<(Trainer<AnyEnv>, EnvConfig), SetupError> {
    let (trainer, env) =
        Trainer::resume_run(&dir.checkpoint()).map_err(|source| SetupError::Policy {
            path: dir.root.clone(),
            source,
        })?;
    dir.truncate_logs(trainer.num_timesteps())
        .map_err(|source| SetupError::Io {
            path: dir.root.clone(),
            source,
        })?;
    Ok((trainer, env))
}
