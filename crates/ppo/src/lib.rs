//! PPO with Beta and Gaussian policies on burn (spec §5; thesis §3.1.1, §5.3).
//!
//! ```text
//!   cli ──► ppo ──► env (EnvConfig, VecEnv, evaluation), hpo (search spaces)
//!
//!   defaults/setup ──► Trainer ──learn(callbacks)──► rollout (VecEnv) ──► GAE ──► update
//!                         │            └── ProgressLog, EvalCallback, CheckpointCallback,
//!                         │                SnapshotCallback, StopFlag
//!                         └──► Policy (networks + distribution + normaliser) ──► save, export, act
//! ```
//!
//! - [`config`]: the hyperparameters, with stable-baselines3 / rl-zoo names and defaults.
//! - [`policy`]: separate actor and critic MLPs; [`distribution`]: the Beta and Gaussian
//!   heads behind one interface; [`host_ops`]: on the Flex backend the networks and the Beta
//!   terms as single autodiff operations with hand-written backward passes (issue 19);
//!   [`special`]: ln Γ and ψ as tensor expressions for the Beta on other backends.
//! - [`buffer`]: the rollout buffer and GAE; [`normalize`]: running observation statistics.
//! - [`trainer`]: one iteration — rollout on the plain device, clipped update with autodiff —
//!   and what it logged ([`iteration_log`]).
//! - [`learn`]: the training loop over iterations with [`callbacks`] (progress log,
//!   evaluation and best policy, checkpoints, snapshots, stopping); [`run_dir`]: a run's files.
//! - [`saved`]: policy directories (weights + description) and the deterministic controller.
//! - [`checkpoint`]: whole-directory checkpoints a killed run resumes from.
//! - [`export`]: the deterministic actor as safetensors + JSON for robot-side programs, and
//!   as one ONNX graph ([`onnx`]) for ONNX runtimes.
//! - [`defaults`]: the tuned hyperparameters per environment and training files with an
//!   `[env]` table.
//! - [`search`]: rl-zoo's PPO search space as a table, and a trial's configuration from it.
//! - [`grad_clip`]: global gradient-norm clipping; [`init`]: orthogonal initialisation;
//!   [`adam`]: Adam with each parameter's step in one host pass.
//! - [`bench`]: a timed training run and its evaluation (`cli bench train`).

pub mod adam;
pub mod averaging;
pub mod bench;
pub mod buffer;
pub mod callbacks;
pub mod checkpoint;
pub mod config;
pub mod defaults;
pub mod distribution;
pub mod export;
pub mod grad_clip;
pub mod host_ops;
pub mod init;
pub mod iteration_log;
pub mod learn;
pub mod learning_curve;
pub mod normalize;
pub mod objective;
pub mod onnx;
pub mod policy;
pub mod recipe;
pub mod run_dir;
pub mod saved;
pub mod search;
pub mod setup;
pub mod special;
pub mod tensorboard;
pub mod trainer;

pub use callbacks::{
    CheckpointCallback, EvalCallback, EvalSchedule, Evaluator, ProgressLog, SnapshotCallback,
    StopFlag, SuccessTarget,
};
pub use config::PpoConfig;
pub use distribution::DistributionKind;
pub use learn::{Callback, Control, LearnError, Learned, Stop, learn};
pub use policy::{ActorCritic, PolicySpec};
pub use run_dir::{RunDir, policy_dir};
pub use trainer::{IterationLog, TrainError, Trainer};
