//! Replaying an episode: one scenario driven by a given action sequence, every step recorded
//! with its observation, pose, reward terms and flags — the tool to debug a reward with, on
//! exactly the environment training runs.

use crate::api::{EnvError, Outcome};
use crate::evaluation::ScenarioEnv;
use crate::footstep::Scenario;
use crate::footstep::task::RewardTerms;
use serde::Serialize;
use std::path::Path;
use walk::Pose2;

/// One step of a replay (step 0 is the reset observation, without action or reward).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepRecord {
    /// The step, from 0.
    pub step: u32,
    /// The action taken (as given, before clipping).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub action: Option<Vec<f32>>,
    /// The observation after the step.
    pub observation: Vec<f32>,
    /// The robot's true navigation pose after the step.
    pub pose: Pose2,
    /// The reward's terms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reward_terms: Option<RewardTerms>,
    /// The reward.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reward: Option<f32>,
    /// Whether the episode ended in a terminal state.
    pub terminated: bool,
    /// Whether the episode was cut off by its time limit.
    pub truncated: bool,
    /// How the episode ended, once it has.
    pub outcome: Option<Outcome>,
}

/// Runs `scenario` in `env` (noise seeded with `seed`) with `actions` until they run out or
/// the episode ends, handing every step to `record`; returns how many actions were used.
pub fn replay(
    env: &mut dyn ScenarioEnv,
    scenario: Scenario,
    seed: u64,
    actions: &[Vec<f32>],
    record: &mut dyn FnMut(&StepRecord) -> std::io::Result<()>,
) -> Result<usize, EnvError> {
    let io = |e: std::io::Error| EnvError::Config(format!("cannot write a step: {e}"));
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset_to(scenario, seed, &mut obs)?;
    record(&StepRecord {
        step: 0,
        action: None,
        observation: obs.clone(),
        pose: env.pose(),
        reward_terms: None,
        reward: None,
        terminated: false,
        truncated: false,
        outcome: None,
    })
    .map_err(io)?;
    for (i, action) in actions.iter().enumerate() {
        let t = env
            .step(action, &mut obs)
            .map_err(|e| EnvError::Config(format!("action row {}: {e}", i + 1)))?;
        record(&StepRecord {
            step: i as u32 + 1,
            action: Some(action.clone()),
            observation: obs.clone(),
            pose: env.pose(),
            reward_terms: Some(env.last_reward_terms()),
            reward: Some(t.reward),
            terminated: t.terminated,
            truncated: t.truncated,
            outcome: t.outcome,
        })
        .map_err(io)?;
        if t.done() {
            return Ok(i + 1);
        }
    }
    Ok(actions.len())
}

/// Reads an action file: CSV rows of `dim` finite numbers, `#` comments; errors name the
/// file, line and column.
pub fn read_actions(path: &Path, dim: usize) -> Result<Vec<Vec<f32>>, EnvError> {
    let bad = |message: String| EnvError::Config(format!("{}: {message}", path.display()));
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .flexible(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| bad(format!("cannot read actions: {e}")))?;
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| bad(format!("malformed CSV: {e}")))?;
        let line = record.position().map_or(0, |p| p.line());
        if record.len() != dim {
            return Err(bad(format!(
                "line {line}: expected {dim} values per row, found {}",
                record.len()
            )));
        }
        let row = record
            .iter()
            .enumerate()
            .map(|(col, field)| match field.parse::<f32>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(bad(format!(
                    "line {line}, column {}: {field:?} is not a finite number",
                    col + 1
                ))),
                Err(_) => Err(bad(format!(
                    "line {line}, column {}: {field:?} is not a number{}",
                    col + 1,
                    if line == 1 {
                        " (a header? start it with '#' to make it a comment)"
                    } else {
                        ""
                    }
                ))),
            })
            .collect::<Result<Vec<f32>, _>>()?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(bad(format!(
            "no actions (one row of {dim} numbers per step)"
        )));
    }
    Ok(rows)
}
