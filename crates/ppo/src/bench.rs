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
    /// Minibatch steps the updates took.
    pub minibatches: u64,
    /// Steps and seconds when the training episodes first reached the target success rate.
    pub learned: Option<(u64, f64)>,
    /// The final deterministic policy on the scenario set (100 s limit).
    pub evaluation: Summary,
}

/// stable-baselines3's default PPO, the workload issue 19 timed stable-baselines3 2.9.2 on
/// (2 077 steps/s on the 2-core machine): 8 environments × 256 steps, minibatches of 64,
/// 10 epochs, 2×64 tanh, a Gaussian head, learning rate 3e-4, every other field SB3's default.
pub fn sb3_default() -> PpoConfig {
    PpoConfig {
        n_envs: 8,
        n_steps: 256,
        distribution: crate::DistributionKind::Gaussian,
        ..PpoConfig::default()
    }
}

/// Steps of the stable-baselines3-default workload: 25 iterations of [`sb3_default`].
pub const SB3_DEFAULT_STEPS: u64 = 51_200;

impl TrainingBench {
    /// The header of [`TrainingBench::markdown_row`]'s table, whose time-to-success column
    /// names the `target` success rate.
    pub fn markdown_header(target: f64) -> String {
        format!(
            "| workload | backend | steps | wall s | steps/s | rollout s | update s (share) | \
             update ms per minibatch | steps to {target} training success | s to it | \
             eval success | eval time [s] |\n{}|",
            "|---".repeat(12)
        )
    }

    /// This run as a markdown table row after the cells in `label` (workload and backend).
    pub fn markdown_row(&self, label: &str) -> String {
        let (to_steps, to_secs) = self.learned.map_or(("never".into(), "–".into()), |(s, t)| {
            (s.to_string(), format!("{t:.1}"))
        });
        let e = &self.evaluation;
        format!(
            "| {label} | {} | {:.1} | {:.0} | {:.1} | {:.1} ({:.0} %) | {:.2} | {to_steps} | \
             {to_secs} | {:.3} | {:.2} ± {:.2} |",
            self.steps,
            self.wall,
            self.steps as f64 / self.wall,
            self.rollout,
            self.update,
            100.0 * self.update / self.wall,
            1e3 * self.update / self.minibatches.max(1) as f64,
            e.success_rate(),
            e.success_time.0,
            e.success_time.1,
        )
    }
}

/// Adds up where a run's time went.
#[derive(Default)]
struct Times {
    rollout: f64,
    update: f64,
    minibatches: u64,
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
        self.minibatches += log.minibatches;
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
        minibatches: times.minibatches,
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

/// Steps per second of footstep3d three ways ([`footstep3d_speed`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footstep3dSpeed {
    /// Environments of the `VecEnv` and the rollout.
    pub envs: usize,
    /// Their threads.
    pub threads: usize,
    /// One environment on one thread.
    pub single: f64,
    /// A `VecEnv` of `envs` on `threads` threads.
    pub vectorised: f64,
    /// A PPO training rollout of that `VecEnv`, the policy sampling every action.
    pub rollout: f64,
}

impl Footstep3dSpeed {
    /// The three rates as a markdown table, with simulated seconds per wall second.
    pub fn markdown(&self) -> String {
        let mut table = "| footstep3d | envs | threads | env steps/s | simulated s per wall s |\n\
                         |---|---|---|---|---|\n"
            .to_string();
        for (label, envs, threads, rate) in [
            ("Env", 1, 1, self.single),
            ("VecEnv", self.envs, self.threads, self.vectorised),
            (
                "PPO rollout (policy sampling)",
                self.envs,
                self.threads,
                self.rollout,
            ),
        ] {
            let simulated = rate * env::footstep::task::DOUBLE_STEP_PERIOD;
            table += &format!("| {label} | {envs} | {threads} | {rate:.0} | {simulated:.1} |\n");
        }
        table
    }
}

/// Measures footstep3d built from `config` ([`env::speed`] and [`rollout_rate`]), each over
/// about `steps` environment steps.
pub fn footstep3d_speed(
    config: &EnvConfig,
    envs: usize,
    threads: usize,
    steps: usize,
) -> Result<Footstep3dSpeed, crate::TrainError> {
    // The VecEnv measurement checks the counts first.
    let vectorised = env::speed::vectorised(config, envs, threads, steps)?;
    let single = env::speed::single(config, steps)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| env::EnvError::Config(format!("thread pool: {e}")))?;
    let rollout = pool.install(|| rollout_rate(config, envs, steps.div_ceil(envs), 0))?;
    Ok(Footstep3dSpeed {
        envs,
        threads,
        single,
        vectorised,
        rollout,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn training_rows_fill_every_column_of_the_header() {
        let cells = |line: &str| line.matches('|').count();
        let header = TrainingBench::markdown_header(0.99);
        let bench = TrainingBench {
            steps: 51_200,
            wall: 4.0,
            rollout: 1.0,
            update: 3.0,
            minibatches: 8_000,
            learned: None,
            evaluation: Summary::new(&[]),
        };
        let row = bench.markdown_row("SB3 default | Flex");
        let mut lines = header.lines();
        let (names, rule) = (lines.next().unwrap(), lines.next().unwrap());
        assert_eq!(cells(names), cells(rule));
        assert_eq!(cells(row.as_str()), cells(names), "{row}");
        // 3 s of 4 in the update, 3 000 ms over 8 000 minibatches.
        assert!(row.contains("| 3.0 (75 %) | 0.38 |"), "{row}");
    }
}
