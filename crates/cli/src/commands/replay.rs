//! `cli replay`: run one scenario with a given action sequence, printing every step.
//!
//! The tool to debug a reward with: it runs exactly the environment that training runs and
//! prints, per step, the action, the observation, each reward term, the reward, the flags and
//! the outcome as one JSON object per line (step 0 is the reset observation).

use super::EnvName;
use anyhow::{Context, anyhow, bail};
use env::footstep::replay::{read_actions, replay};
use env::footstep::task::TRAINING_MAX_STEPS;
use env::{Env, ScenarioSet};
use std::io::Write;
use std::path::PathBuf;

/// Options of `cli replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The environment.
    #[arg(long, value_enum, default_value = "footstep2d")]
    pub env: EnvName,
    /// The footstep task's options.
    #[command(flatten)]
    pub task: super::TaskArgs,
    /// Keep the feet at least 0.12 m apart laterally.
    #[arg(long)]
    pub foot_collision: bool,
    /// Seed of the noise generator.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episode length after which the episode is truncated.
    #[arg(long, default_value_t = TRAINING_MAX_STEPS)]
    pub max_steps: u32,
    /// The scenario set (from `cli scenarios`).
    #[arg(long)]
    pub scenarios: PathBuf,
    /// Index of the scenario in the set, from 0.
    #[arg(long)]
    pub index: usize,
    /// CSV file with one action per row: 6 numbers (x1, y1, θ1, x2, y2, θ2) in [−1, 1];
    /// values outside are clipped. Lines starting with '#' are comments.
    #[arg(long)]
    pub actions: PathBuf,
}

/// Runs the replay.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let set = ScenarioSet::load(&args.scenarios)?;
    let scenario = set.scenarios.get(args.index).cloned().ok_or_else(|| {
        anyhow!(
            "{} holds {} scenarios (indices 0 to {}); --index {} is out of range",
            args.scenarios.display(),
            set.scenarios.len(),
            set.scenarios.len().saturating_sub(1),
            args.index
        )
    })?;
    if args.max_steps == 0 {
        bail!("--max-steps 0: an episode needs at least one step");
    }
    if !args.task.obstacles && (!scenario.obstacles.is_empty() || scenario.ball.is_some()) {
        eprintln!(
            "note: scenario {} has obstacles but --obstacles is off: the observation has no rays, \
             but collisions still end the episode",
            args.index
        );
    }
    if args.foot_collision && args.env == EnvName::Footstep3d {
        eprintln!("note: footstep3d's walking engine always keeps the feet 0.12 m apart");
    }
    let mut config = args.task.env(args.env).with_max_steps(args.max_steps);
    if let Some(options) = &mut config.footstep2d {
        options.foot_collision = args.foot_collision;
    }
    let env = config.build_footstep().with_context(|| {
        format!(
            "--env {}: replay runs footstep environments (scenarios, reward terms)",
            args.env
        )
    })?;
    let mut env = env;
    let actions = read_actions(&args.actions, env.spec().action.dim())?;
    let used = replay(&mut env, scenario, args.seed, &actions, &mut |step| {
        serde_json::to_writer(&mut *out, step)?;
        writeln!(out)
    })
    .with_context(|| args.actions.display().to_string())?;
    if used < actions.len() {
        eprintln!(
            "note: the episode ended at step {used}; {} actions were not used",
            actions.len() - used
        );
    }
    Ok(())
}
