//! One episode recorded step by step: where the feet and the robot were after every step, for
//! figures of paths and footsteps (thesis Figures 5.1 and 6.4).

use super::{Controller, Percept, TaskState};
use crate::api::{EnvError, Outcome};
use crate::config::EnvConfig;
use crate::evaluation::ScenarioEnv;
use crate::footstep::ScenarioSet;
use crate::seeding::derive_seed;
use walk::{Feet, Pose2};

/// An episode's feet and true poses, from the start (index 0) to after the last step.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// Where the feet were.
    pub feet: Vec<Feet>,
    /// The robot's true navigation pose.
    pub poses: Vec<Pose2>,
    /// How the episode ended.
    pub outcome: Outcome,
}

impl Trace {
    /// Steps the episode took.
    pub fn steps(&self) -> usize {
        self.poses.len() - 1
    }
}

/// Runs scenario `index` of `set` in `env` with `controller`, its noise seeded as
/// [`super::run_scenarios`] seeds that scenario, and records every step.
pub fn trace_episode(
    env: &mut dyn ScenarioEnv,
    set: &ScenarioSet,
    index: usize,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<Trace, EnvError> {
    trace_with(env, set, index, seed, controller, |_| {})
}

/// [`trace_episode`], calling `after_step` with the environment after every step.
pub(crate) fn trace_with<E: ScenarioEnv + ?Sized>(
    env: &mut E,
    set: &ScenarioSet,
    index: usize,
    seed: u64,
    controller: &mut dyn Controller,
    mut after_step: impl FnMut(&E),
) -> Result<Trace, EnvError> {
    let scenario = set.scenarios.get(index).cloned().ok_or_else(|| {
        EnvError::Config(format!(
            "scenario {index} is not in the set (it has {})",
            set.scenarios.len()
        ))
    })?;
    let mut obs = vec![0.0; env.spec().observation.dim()];
    let mut action = vec![0.0; env.spec().action.dim()];
    env.reset_to(scenario, derive_seed(seed, index as u64), &mut obs)?;
    let (mut feet, mut poses) = (vec![env.feet()], vec![env.pose()]);
    loop {
        let task = env.task();
        let percept = Percept {
            episode: index,
            observation: &obs,
            task: Some(TaskState {
                pose_estimate: task.observed_pose(),
                scenario: task.scenario(),
                steps: task.steps(),
            }),
        };
        controller.act(&[percept], &mut action);
        let t = env.step(&action, &mut obs)?;
        after_step(env);
        feet.push(env.feet());
        poses.push(env.pose());
        if let Some(outcome) = t.outcome {
            return Ok(Trace {
                feet,
                poses,
                outcome,
            });
        }
    }
}

/// [`trace_episode`] in an environment built from `config`.
pub fn trace_in(
    config: &EnvConfig,
    set: &ScenarioSet,
    index: usize,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<Trace, EnvError> {
    let mut env = config.build_footstep()?;
    trace_episode(&mut env, set, index, seed, controller)
}
