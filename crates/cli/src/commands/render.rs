//! `cli render`: the top view of one episode of a scenario set as a PNG (thesis Figure 5.1).

use super::eval::load_footstep_policy;
use super::train::policy_dir;
use crate::plot::episode::{EpisodeTrace, draw_episode};
use anyhow::{Context, bail};
use env::evaluation::{Controller, Percept, TaskState};
use env::footstep::task::EVALUATION_MAX_STEPS;
use env::seeding::derive_seed;
use env::{Footstep2d, Footstep2dConfig, Outcome, ScenarioEnv, ScenarioSet};
use std::io::Write;
use std::path::PathBuf;
use walk::{Feet, Pose2};

/// Options of `cli render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The policy: a run directory (its final/, best/ or checkpoint/) or a policy directory.
    #[arg(long)]
    pub policy: PathBuf,
    /// The scenario set (from `cli scenarios`).
    #[arg(long)]
    pub scenarios: PathBuf,
    /// Which scenario of the set (0-based).
    #[arg(long, default_value_t = 0)]
    pub index: usize,
    /// Add localization noise to the observed pose.
    #[arg(long)]
    pub noise: bool,
    /// Seed of the noise: the same as `cli eval --seed` gives the same episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episode time limit in steps [default: 196, i.e. 100 s of walking].
    #[arg(long, default_value_t = EVALUATION_MAX_STEPS)]
    pub max_steps: u32,
    /// The PNG to write.
    #[arg(long, default_value = "episode.png")]
    pub out: PathBuf,
}

/// A footstep environment whose feet and pose can be drawn.
pub trait Drawable: ScenarioEnv {
    /// Where the feet are now.
    fn feet_now(&self) -> Feet;
    /// The true navigation pose now.
    fn pose_now(&self) -> Pose2;
}

impl Drawable for Footstep2d {
    fn feet_now(&self) -> Feet {
        *self.feet()
    }
    fn pose_now(&self) -> Pose2 {
        self.pose()
    }
}

/// Runs scenario `index` of the set in `env` with `controller` (noise seeded as `cli eval`
/// seeds that scenario) and records the feet and poses after every step.
pub fn trace_episode<E: Drawable>(
    env: &mut E,
    set: &ScenarioSet,
    index: usize,
    seed: u64,
    controller: &mut dyn Controller,
) -> anyhow::Result<(Vec<Feet>, Vec<Pose2>, Outcome)> {
    let scenario = set.scenarios.get(index).cloned().with_context(|| {
        format!(
            "--index {index}: the set has {} scenarios (0 to {})",
            set.scenarios.len(),
            set.scenarios.len().saturating_sub(1)
        )
    })?;
    let mut obs = vec![0.0; env.spec().observation.dim()];
    let mut action = vec![0.0; env.spec().action.dim()];
    env.reset_to(scenario, derive_seed(seed, index as u64), &mut obs)?;
    let (mut feet, mut poses) = (vec![env.feet_now()], vec![env.pose_now()]);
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
        feet.push(env.feet_now());
        poses.push(env.pose_now());
        if let Some(outcome) = t.outcome {
            return Ok((feet, poses, outcome));
        }
    }
}

/// Renders the episode and says where the figure went.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.max_steps == 0 {
        bail!("--max-steps 0: an episode needs at least one step");
    }
    let dir = policy_dir(&args.policy)?;
    let set = ScenarioSet::load(&args.scenarios)?;
    let (mut policy, _, obstacles) = load_footstep_policy(&dir)?;
    let mut config = Footstep2dConfig::new(obstacles, args.noise);
    config.task.max_steps = args.max_steps;
    let mut env = Footstep2d::new(config);
    let (feet, poses, outcome) = trace_episode(&mut env, &set, args.index, args.seed, &mut policy)?;
    let steps = poses.len() - 1;
    let trace = EpisodeTrace {
        scenario: set.scenarios[args.index].clone(),
        feet,
        poses,
        outcome,
        title: format!(
            "footstep2d, scenario {} of {}: {} after {steps} steps ({})",
            args.index,
            args.scenarios.display(),
            outcome.name(),
            dir.display()
        ),
        overlay: None,
    };
    draw_episode(&trace, &args.out)?;
    writeln!(
        out,
        "scenario {}: {} after {steps} steps; figure in {}",
        args.index,
        outcome.name(),
        args.out.display()
    )?;
    Ok(())
}
