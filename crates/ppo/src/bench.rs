//! The training benchmark behind `cli bench train`: one training run timed (steps per second,
//! rollout against update time, when the training episodes first reached a success rate),
//! then its deterministic policy evaluated on a scenario set; and the rate of a training
//! rollout with the policy in the loop (`cli bench footstep3d`).

use crate::callbacks::SuccessTarget;
use crate::config::PpoConfig;
use crate::learn::{Callback, Control, LearnError, learn};
use crate::trainer::{IterationLog, Trainer};
use env::evaluation::run_set;
use env::footstep::task::EVALUATION_MAX_STEPS;
use env::{Env, EnvConfig, ScenarioSet, Summary};

/// What one timed training run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingBench {
    /// Environment steps trained.
    pub steps: u64,
    /// Wall seconds of training.
    pub wall: f64,
    /// Seconds in rollouts.
    pub rollout: f64,
    /// Seconds in updates.
    pub update: f64,
    /// Steps and seconds when the training episodes first reached the target success rate.
    pub learned: Option<(u64, f64)>,
    /// The final deterministic policy on the scenario set (100 s limit).
    pub evaluation: Summary,
}

/// Adds up where a run's time went.
#[derive(Default)]
struct Times {
    rollout: f64,
    update: f64,
}

impl<E: Env> Callback<E> for Times {
    fn on_iteration(
        &mut self,
        _: &Trainer<E>,
        log: &IterationLog,
        _: u64,
    ) -> Result<Control, LearnError> {
        self.rollout += log.time_rollout;
        self.update += log.time_update;
        Ok(Control::Continue)
    }
}

/// Trains `config` in `env` for `steps` steps (its `n_timesteps`, which schedules decay over)
/// from `seed`, noting when the training success rate first reached `target`, and evaluates
/// the result on `set`.
pub fn training(
    mut config: PpoConfig,
    env: &EnvConfig,
    steps: u64,
    seed: u64,
    target: f64,
    set: &ScenarioSet,
) -> Result<TrainingBench, LearnError> {
    config.n_timesteps = steps;
    let envs = env
        .build_many(config.n_envs)
        .map_err(crate::TrainError::from)?;
    let mut trainer = Trainer::new(config, envs, seed)?;
    let mut times = Times::default();
    let mut learned = SuccessTarget {
        target,
        stop: false,
        reached: None,
    };
    learn(&mut trainer, steps, &mut [&mut times, &mut learned])?;
    let wall = trainer.elapsed();
    let eval_env = env.with_max_steps(EVALUATION_MAX_STEPS);
    let results = run_set(&eval_env, &set.scenarios, 0, &mut trainer.policy())
        .map_err(crate::TrainError::from)?;
    Ok(TrainingBench {
        steps: trainer.num_timesteps(),
        wall,
        rollout: times.rollout,
        update: times.update,
        learned: learned.reached,
        evaluation: Summary::new(&results),
    })
}

/// Steps per second of a PPO training rollout in `env`: `n_envs` environments (the
/// environment's tuned configuration otherwise) on the current rayon pool, `n_steps` steps
/// each, the policy sampling every action; the update is not timed.
pub fn rollout_rate(
    env: &EnvConfig,
    n_envs: usize,
    n_steps: usize,
    seed: u64,
) -> Result<f64, crate::TrainError> {
    let config = PpoConfig {
        n_envs,
        n_steps,
        batch_size: n_envs * n_steps,
        ..crate::defaults::tuned(env)
    };
    let mut trainer = Trainer::new(config, env.build_many(n_envs)?, seed)?;
    let start = std::time::Instant::now();
    trainer.collect_rollout()?;
    Ok((n_envs * n_steps) as f64 / start.elapsed().as_secs_f64())
}
