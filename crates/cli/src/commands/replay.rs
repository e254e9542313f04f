//! `cli replay`: run one scenario with a given action sequence, printing every step.
//!
//! The tool to debug a reward with: it runs exactly the environment that training runs and
//! prints, per step, the action, the observation, each reward term, the reward, the flags and
//! the outcome as one JSON object per line (step 0 is the reset observation).

use super::EnvName;
use anyhow::{Context, anyhow, bail};
use env::footstep::RewardTerms;
use env::footstep::task::TRAINING_MAX_STEPS;
use env::{Footstep2d, Footstep2dConfig, Footstep3d, Footstep3dConfig};
use env::{Outcome, Scenario, ScenarioEnv, ScenarioSet};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use walk::Pose2;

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

/// One printed line.
#[derive(Serialize)]
struct StepLine<'a> {
    step: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    action: Option<&'a [f32]>,
    observation: &'a [f32],
    pose: Pose2,
    #[serde(skip_serializing_if = "Option::is_none")]
    reward_terms: Option<RewardTerms>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reward: Option<f32>,
    terminated: bool,
    truncated: bool,
    outcome: Option<Outcome>,
}

/// Reads the action rows of a CSV file, with errors naming the line and column.
pub fn read_actions(path: &Path, dim: usize) -> anyhow::Result<Vec<Vec<f32>>> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .flexible(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot read actions from {}", path.display()))?;
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.with_context(|| format!("{}: malformed CSV", path.display()))?;
        let line = record.position().map_or(0, |p| p.line());
        if record.len() != dim {
            bail!(
                "{}: line {line}: expected {dim} values per row, found {}",
                path.display(),
                record.len()
            );
        }
        let row = record
            .iter()
            .enumerate()
            .map(|(col, field)| match field.parse::<f32>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(anyhow!(
                    "{}: line {line}, column {}: {field:?} is not a finite number",
                    path.display(),
                    col + 1
                )),
                Err(_) => Err(anyhow!(
                    "{}: line {line}, column {}: {field:?} is not a number{}",
                    path.display(),
                    col + 1,
                    if line == 1 {
                        " (a header? start it with '#' to make it a comment)"
                    } else {
                        ""
                    }
                )),
            })
            .collect::<anyhow::Result<Vec<f32>>>()?;
        rows.push(row);
    }
    if rows.is_empty() {
        bail!(
            "{}: no actions (one row of {dim} numbers per step)",
            path.display()
        );
    }
    Ok(rows)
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
    match args.env {
        EnvName::Footstep2d => {
            let mut config = Footstep2dConfig::new(args.task.obstacles, args.task.noise);
            config.foot_collision = args.foot_collision;
            config.task.max_steps = args.max_steps;
            replay(args, Footstep2d::new(config), scenario, out)
        }
        EnvName::Footstep3d => {
            if args.foot_collision {
                eprintln!("note: footstep3d's walking engine always keeps the feet 0.12 m apart");
            }
            let mut config = Footstep3dConfig::new(args.task.obstacles, args.task.noise);
            config.task.max_steps = args.max_steps;
            replay(args, Footstep3d::new(config)?, scenario, out)
        }
        EnvName::Pendulum => bail!(
            "--env {}: replay runs footstep environments (scenarios, reward terms)",
            args.env.name()
        ),
    }
}

/// What replay reads from a footstep environment besides the `ScenarioEnv` protocol.
trait Replayable: ScenarioEnv {
    fn pose(&self) -> Pose2;
    fn last_reward_terms(&self) -> RewardTerms;
}

impl Replayable for Footstep2d {
    fn pose(&self) -> Pose2 {
        Footstep2d::pose(self)
    }
    fn last_reward_terms(&self) -> RewardTerms {
        *Footstep2d::last_reward_terms(self)
    }
}

impl Replayable for Footstep3d {
    fn pose(&self) -> Pose2 {
        Footstep3d::pose(self)
    }
    fn last_reward_terms(&self) -> RewardTerms {
        *Footstep3d::last_reward_terms(self)
    }
}

/// Runs the episode in `env` and prints one line per step.
fn replay<E: Replayable>(
    args: &Args,
    mut env: E,
    scenario: Scenario,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let actions = read_actions(&args.actions, env.spec().action.dim())?;
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset_to(scenario, args.seed, &mut obs)?;
    let mut line = StepLine {
        step: 0,
        action: None,
        observation: &obs,
        pose: env.pose(),
        reward_terms: None,
        reward: None,
        terminated: false,
        truncated: false,
        outcome: None,
    };
    serde_json::to_writer(&mut *out, &line)?;
    writeln!(out)?;
    for (i, action) in actions.iter().enumerate() {
        let t = env
            .step(action, &mut obs)
            .with_context(|| format!("{}: action row {}", args.actions.display(), i + 1))?;
        line = StepLine {
            step: i as u32 + 1,
            action: Some(action),
            observation: &obs,
            pose: env.pose(),
            reward_terms: Some(env.last_reward_terms()),
            reward: Some(t.reward),
            terminated: t.terminated,
            truncated: t.truncated,
            outcome: t.outcome,
        };
        serde_json::to_writer(&mut *out, &line)?;
        writeln!(out)?;
        if t.done() {
            if i + 1 < actions.len() {
                eprintln!(
                    "note: the episode ended at step {}; {} actions were not used",
                    i + 1,
                    actions.len() - i - 1
                );
            }
            break;
        }
    }
    Ok(())
}
