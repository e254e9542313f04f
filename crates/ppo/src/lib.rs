//! PPO with Beta and Gaussian policies on burn (SPEC §5; thesis §3.1.1, §5.3).
//!
//! - [`config`]: the hyperparameters, with stable-baselines3 / rl-zoo names and defaults.
//! - [`policy`]: separate actor and critic MLPs; [`distribution`]: the Beta and Gaussian
//!   heads behind one interface; [`special`]: ln Γ and ψ as tensor expressions for the Beta.
//! - [`buffer`]: the rollout buffer and GAE; [`normalize`]: running observation statistics.
//! - [`trainer`]: the loop — rollout on the plain device, clipped update with autodiff.
//! - [`saved`]: policy directories (weights + description) and the deterministic controller.
//! - [`checkpoint`]: whole-directory checkpoints a killed run resumes from.
//! - [`export`]: the deterministic actor as safetensors + JSON for robot-side programs.
//! - [`grad_clip`]: global gradient-norm clipping; [`init`]: orthogonal initialisation.

pub mod buffer;
pub mod checkpoint;
pub mod config;
pub mod distribution;
pub mod export;
pub mod grad_clip;
pub mod init;
pub mod normalize;
pub mod policy;
pub mod saved;
pub mod special;
pub mod trainer;

pub use config::PpoConfig;
pub use distribution::DistributionKind;
pub use policy::{ActorCritic, PolicySpec};
pub use trainer::{IterationLog, TrainError, Trainer};
