//! Evaluation over a scenario set (spec §8, thesis §6.2): every scenario run once with a
//! deterministic controller, outcomes counted, success times summarised as in Tables 6.1/6.2.
//!
//! Episodes run side by side so that a controller sees all active observations as one batch
//! (one forward pass of a policy per step instead of one per episode).
//!
//! - [`suite`]: the whole evaluation of the thesis (sets × noise × approaches × environments)
//!   and its tables ([`tables`], with the thesis' own figures);
//! - [`trace`]: one episode recorded step by step, for figures; [`film`]: one footstep3d
//!   episode as frames of the simulated robot, for animations.

pub mod film;
pub mod suite;
pub mod tables;
pub mod trace;

use crate::api::{Env, EnvError, Outcome};
use crate::config::{EnvConfig, FootstepEnv};
use crate::footstep::task::{DOUBLE_STEP_PERIOD, RewardTerms, goal_geometry};
use crate::footstep::{FootstepTask, Scenario};
use crate::footstep3d::STANDING_FOOTPRINT;
use crate::seeding::derive_seed;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use walk::{Feet, Pose2};

/// What every environment of the footstep task shares, 2D or 3D: starting an episode in a
/// given scenario, and the state that evaluation, rendering and replay read.
pub trait ScenarioEnv: Env {
    /// Starts an episode in `scenario`, with `seed` for the noise; writes the first observation.
    fn reset_to(&mut self, scenario: Scenario, seed: u64, obs: &mut [f32]) -> Result<(), EnvError>;

    /// The task state: scenario, steps, the pose behind the last observation.
    fn task(&self) -> &FootstepTask;

    /// The robot's true navigation pose now.
    fn pose(&self) -> Pose2;

    /// Where the feet are now.
    fn feet(&self) -> Feet;

    /// The terms of the last step's reward.
    fn last_reward_terms(&self) -> RewardTerms;

    /// Whether a part of the robot touched an obstacle during the last step (footstep3d,
    /// where obstacles are bodies and touching one does not end the episode).
    fn touched_obstacle(&self) -> bool;
}

/// What a controller is told about one episode besides its observation: the state a robot
/// would know (its pose estimate, the goal and the obstacles), for classical planners.
#[derive(Clone, Copy, Debug)]
pub struct TaskState<'a> {
    /// The pose the observation was computed from (noisy if the task has noise).
    pub pose_estimate: Pose2,
    /// The episode's scenario.
    pub scenario: &'a Scenario,
    /// Steps taken so far.
    pub steps: u32,
}

/// One episode's input to a controller at one step.
#[derive(Clone, Copy, Debug)]
pub struct Percept<'a> {
    /// Index of the episode in the batch run (the scenario index in a scenario set).
    pub episode: usize,
    /// The observation vector.
    pub observation: &'a [f32],
    /// The task state, for footstep environments.
    pub task: Option<TaskState<'a>>,
}

/// Decides the actions of a batch of episodes: a learned policy or a classical planner.
pub trait Controller {
    /// Writes one action per percept (row-major, the environment's action dimension each).
    fn act(&mut self, percepts: &[Percept<'_>], actions: &mut [f32]);
}

/// How one scenario's episode went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Index of the scenario in the set.
    pub scenario: usize,
    /// How it ended.
    pub outcome: Outcome,
    /// Environment steps (double steps) taken.
    pub steps: u32,
    /// Walking time: steps × the double-step period [s].
    pub time: f64,
    /// Sum of rewards.
    pub episode_return: f64,
    /// Where the robot stood at the end, from the goal (footstep tasks; results written before
    /// it was recorded read as `None`).
    #[serde(default)]
    pub end: Option<GoalOffset>,
    /// The first step (counted from 1) during which the robot touched an obstacle, if it did
    /// ([`ScenarioEnv::touched_obstacle`]; footstep tasks).
    #[serde(default)]
    pub first_touch: Option<u32>,
}

/// How far from its goal an episode of the footstep task ended, by the true pose: what a
/// timeout missed by (spec §2: success needs d < 0.05 m and |α| < 10°).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalOffset {
    /// Distance d from the goal position [m].
    pub distance: f64,
    /// |α|, the heading's difference from the goal heading [rad], in [0, π].
    pub heading: f64,
}

impl GoalOffset {
    /// The offset of the robot at `pose` from `goal`.
    pub fn of(pose: &Pose2, goal: &Pose2) -> Self {
        let (distance, alpha, _) = goal_geometry(pose, goal);
        GoalOffset {
            distance,
            heading: alpha.abs(),
        }
    }
}

/// Runs every scenario once with `controller`, `envs[i]` for scenario `i`; the noise of
/// scenario `i` is seeded with `derive_seed(seed, i)`. Environments step in parallel.
pub fn run_scenarios<E: ScenarioEnv>(
    envs: &mut [E],
    scenarios: &[Scenario],
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<Vec<EpisodeResult>, EnvError> {
    assert_eq!(envs.len(), scenarios.len(), "one environment per scenario");
    run_batch(
        envs,
        |i, env, obs| env.reset_to(scenarios[i].clone(), derive_seed(seed, i as u64), obs),
        |env| {
            let task = env.task();
            Some(TaskState {
                pose_estimate: task.observed_pose(),
                scenario: task.scenario(),
                steps: task.steps(),
            })
        },
        |env| Some(GoalOffset::of(&env.pose(), &env.task().scenario().goal)),
        |env| env.touched_obstacle(),
        controller,
    )
}

/// Runs every scenario once in its own environment built from `env` (see [`run_scenarios`]):
/// the evaluation of a controller on a scenario set in a given environment.
pub fn run_set(
    env: &EnvConfig,
    scenarios: &[Scenario],
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<Vec<EpisodeResult>, EnvError> {
    let mut envs = (0..scenarios.len())
        .map(|_| env.build_footstep())
        .collect::<Result<Vec<FootstepEnv>, _>>()?;
    run_scenarios(&mut envs, scenarios, seed, controller)
}

/// Runs one episode in each environment, environment `i` reset with `derive_seed(seed, i)`
/// (for the footstep task this samples the scenario from that seed).
pub fn run_seeded<E: Env>(
    envs: &mut [E],
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<Vec<EpisodeResult>, EnvError> {
    run_batch(
        envs,
        |i, env, obs| env.reset(Some(derive_seed(seed, i as u64)), obs),
        |_| None,
        |_| None,
        |_| false,
        controller,
    )
}

/// Resets environment `i` with `reset(i, env, obs)`, then steps all of them with one batched
/// controller call per step until every episode has ended; `state` tells the controller
/// what the environment knows beyond the observation, `end` where an episode ended,
/// `touched` whether the robot touched an obstacle in the last step.
fn run_batch<E: Env>(
    envs: &mut [E],
    mut reset: impl FnMut(usize, &mut E, &mut [f32]) -> Result<(), EnvError>,
    state: impl for<'e> Fn(&'e E) -> Option<TaskState<'e>>,
    end: impl Fn(&E) -> Option<GoalOffset>,
    touched: impl Fn(&E) -> bool,
    controller: &mut dyn Controller,
) -> Result<Vec<EpisodeResult>, EnvError> {
    let Some(first) = envs.first() else {
        return Ok(Vec::new());
    };
    let (obs_dim, act_dim) = (first.spec().observation.dim(), first.spec().action.dim());
    let n = envs.len();
    let mut obs = vec![0.0f32; n * obs_dim];
    for (i, (env, o)) in envs
        .iter_mut()
        .zip(obs.chunks_exact_mut(obs_dim))
        .enumerate()
    {
        reset(i, env, o)?;
    }
    let mut results: Vec<Option<EpisodeResult>> = vec![None; n];
    let mut returns = vec![0.0f64; n];
    let mut steps = vec![0u32; n];
    let mut first_touch: Vec<Option<u32>> = vec![None; n];
    let mut actions = vec![0.0f32; n * act_dim];
    loop {
        let percepts: Vec<Percept<'_>> = envs
            .iter()
            .zip(obs.chunks_exact(obs_dim))
            .enumerate()
            .filter(|(i, _)| results[*i].is_none())
            .map(|(episode, (env, observation))| Percept {
                episode,
                observation,
                task: state(env),
            })
            .collect();
        let active = percepts.len();
        if active == 0 {
            break;
        }
        let batch_actions = &mut actions[..active * act_dim];
        controller.act(&percepts, batch_actions);
        drop(percepts);
        // Step the active environments in parallel; each writes only its own slots.
        let slots: Vec<(usize, &mut E, &mut [f32])> = envs
            .iter_mut()
            .zip(obs.chunks_exact_mut(obs_dim))
            .enumerate()
            .filter(|(i, _)| results[*i].is_none())
            .map(|(i, (env, o))| (i, env, o))
            .collect();
        let transitions: Vec<(usize, crate::Transition)> = slots
            .into_par_iter()
            .zip(batch_actions.par_chunks(act_dim))
            .map(|((i, env, o), a)| env.step(a, o).map(|t| (i, t)))
            .collect::<Result<_, _>>()?;
        for (i, t) in transitions {
            returns[i] += f64::from(t.reward);
            steps[i] += 1;
            if first_touch[i].is_none() && touched(&envs[i]) {
                first_touch[i] = Some(steps[i]);
            }
            if let Some(outcome) = t.outcome {
                results[i] = Some(EpisodeResult {
                    scenario: i,
                    outcome,
                    steps: steps[i],
                    time: f64::from(steps[i]) * DOUBLE_STEP_PERIOD,
                    episode_return: returns[i],
                    end: end(&envs[i]),
                    first_touch: first_touch[i],
                });
            }
        }
    }
    Ok(results.into_iter().flatten().collect())
}

/// Mean and (population) standard deviation.
fn mean_std(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    (
        mean,
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

/// The figures of one row of Tables 6.1/6.2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of episodes.
    pub episodes: usize,
    /// Share of each outcome, in [`Outcome::ALL`] order: success, timeout, fall, collision,
    /// blow-up (summaries of before blow-ups were counted read it as 0).
    #[serde(deserialize_with = "rates_of_any_age")]
    pub rates: [f64; 5],
    /// Mean and standard deviation of the walking time of successful episodes [s].
    pub success_time: (f64, f64),
    /// Mean and standard deviation of the steps of successful episodes.
    pub success_steps: (f64, f64),
    /// Mean return over all episodes.
    pub mean_return: f64,
}

impl Summary {
    /// Summarises a list of episode results.
    pub fn new(results: &[EpisodeResult]) -> Self {
        let n = results.len().max(1) as f64;
        let rates =
            Outcome::ALL.map(|o| results.iter().filter(|r| r.outcome == o).count() as f64 / n);
        let successes: Vec<&EpisodeResult> = results
            .iter()
            .filter(|r| r.outcome == Outcome::Success)
            .collect();
        let times: Vec<f64> = successes.iter().map(|r| r.time).collect();
        let steps: Vec<f64> = successes.iter().map(|r| f64::from(r.steps)).collect();
        Summary {
            episodes: results.len(),
            rates,
            success_time: mean_std(&times),
            success_steps: mean_std(&steps),
            mean_return: results.iter().map(|r| r.episode_return).sum::<f64>() / n,
        }
    }

    /// The share of successful episodes.
    pub fn success_rate(&self) -> f64 {
        self.rates[0]
    }

    /// The share of episodes that ended with `outcome`.
    pub fn rate(&self, outcome: Outcome) -> f64 {
        let i = Outcome::ALL.iter().position(|o| *o == outcome);
        self.rates[i.expect("every outcome is in Outcome::ALL")]
    }

    /// The markdown table header matching [`Summary::markdown_row`].
    pub fn markdown_header() -> &'static str {
        "| approach | episodes | success | timeout | fall | collision | blow-up | success time [s] | success steps |\n\
         |---|---|---|---|---|---|---|---|---|"
    }

    /// One markdown table row, labelled `label`; "–" for the success time and steps when no
    /// episode succeeded.
    pub fn markdown_row(&self, label: &str) -> String {
        let [s, t, f, c, b] = self.rates;
        format!(
            "| {label} | {} | {s:.3} | {t:.3} | {f:.3} | {c:.3} | {b:.3} | {} | {} |",
            self.episodes,
            mean_std_cell(self.success_time, 2),
            mean_std_cell(self.success_steps, 1),
        )
    }
}

/// Reads four rates (summaries written before blow-ups had their own outcome) or five.
fn rates_of_any_age<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 5], D::Error> {
    let v: Vec<f64> = Deserialize::deserialize(d)?;
    match v.len() {
        4 => Ok([v[0], v[1], v[2], v[3], 0.0]),
        5 => Ok([v[0], v[1], v[2], v[3], v[4]]),
        n => Err(serde::de::Error::invalid_length(n, &"4 or 5 rates")),
    }
}

/// A table cell "mean ± std" with `digits` decimals, or "–" if there is no mean (no
/// successful episode).
pub fn mean_std_cell((mean, std): (f64, f64), digits: usize) -> String {
    if mean.is_finite() {
        format!("{mean:.digits$} ± {std:.digits$}")
    } else {
        "–".to_string()
    }
}

/// The columns of one episode in the episode files of `cli eval` and `cli report`, as
/// [`episode_row`] fills them: the scenario's goal and how close it lies to an obstacle (from
/// the goal position, and from the simulated robot's standing body at the goal and at the
/// start, [`STANDING_FOOTPRINT`], negative where it overlaps one), the outcome, where the robot
/// ended, from the goal (`end_heading` in degrees), and the first step in which it touched an
/// obstacle (`first_touch`, footstep3d; empty if it never did).
pub const EPISODE_COLUMNS: [&str; 14] = [
    "scenario",
    "goal_x",
    "goal_y",
    "goal_theta",
    "goal_obstacle_gap",
    "goal_body_clearance",
    "start_body_clearance",
    "outcome",
    "steps",
    "time",
    "return",
    "end_distance",
    "end_heading",
    "first_touch",
];

/// One episode's cells of [`EPISODE_COLUMNS`], run in `scenario`; a cell is empty where the
/// scenario has no obstacles or the result no end pose.
pub fn episode_row(r: &EpisodeResult, scenario: &Scenario) -> [String; 14] {
    let cell = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
    let goal = scenario.goal;
    [
        r.scenario.to_string(),
        cell(Some(goal.x)),
        cell(Some(goal.y)),
        cell(Some(goal.theta)),
        cell(scenario.goal_obstacle_gap()),
        cell(scenario.body_clearance(&goal, &STANDING_FOOTPRINT)),
        cell(scenario.body_clearance(&Scenario::START, &STANDING_FOOTPRINT)),
        r.outcome.name().into(),
        r.steps.to_string(),
        cell(Some(r.time)),
        cell(Some(r.episode_return)),
        cell(r.end.map(|e| e.distance)),
        cell(r.end.map(|e| e.heading.to_degrees())),
        r.first_touch.map_or(String::new(), |s| s.to_string()),
    ]
}

/// Writes per-episode results of a run over `scenarios` as CSV ([`EPISODE_COLUMNS`]),
/// atomically.
pub fn write_episodes_csv(
    path: &Path,
    results: &[EpisodeResult],
    scenarios: &[Scenario],
) -> std::io::Result<()> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(EPISODE_COLUMNS)?;
    for r in results {
        writer.write_record(episode_row(r, &scenarios[r.scenario]))?;
    }
    let bytes = writer.into_inner().map_err(|e| e.into_error())?;
    crate::files::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Footstep2d, Footstep2dConfig};
    use walk::Pose2;

    /// Always full speed ahead.
    struct Forward;
    impl Controller for Forward {
        fn act(&mut self, percepts: &[Percept<'_>], actions: &mut [f32]) {
            assert_eq!(percepts.len(), actions.len() / 6);
            assert!(
                percepts
                    .iter()
                    .all(|p| p.observation.len() == 17 && p.task.is_some())
            );
            for a in actions.chunks_exact_mut(6) {
                a.copy_from_slice(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
            }
        }
    }

    #[test]
    fn scenarios_end_as_scripted_and_the_summary_counts_them() {
        // One full forward double step advances the robot 0.312 after the first (0.234).
        let scenarios = vec![
            Scenario::open(Pose2::new(0.234, 0.0, 0.0)), // success after 1 step
            Scenario::open(Pose2::new(0.234 + 0.312, 0.0, 0.0)), // success after 2 steps
            Scenario::open(Pose2::new(-1.0, 0.0, 0.0)),  // behind: timeout
            Scenario {
                obstacles: vec![crate::footstep::Circle {
                    x: 0.5,
                    y: 0.0,
                    radius: 0.2,
                }],
                ..Scenario::open(Pose2::new(2.0, 0.0, 0.0))
            }, // collision at step 1
        ];
        let mut config = Footstep2dConfig::new(false, false);
        config.task.max_steps = 5;
        let mut envs: Vec<Footstep2d> = (0..4).map(|_| Footstep2d::new(config)).collect();
        let results = run_scenarios(&mut envs, &scenarios, 0, &mut Forward).unwrap();
        let outcomes: Vec<(Outcome, u32)> = results.iter().map(|r| (r.outcome, r.steps)).collect();
        assert_eq!(
            outcomes,
            [
                (Outcome::Success, 1),
                (Outcome::Success, 2),
                (Outcome::Timeout, 5),
                (Outcome::Collision, 1)
            ]
        );
        let s = Summary::new(&results);
        assert_eq!(s.rates, [0.5, 0.25, 0.0, 0.25, 0.0]);
        assert!((s.success_steps.0 - 1.5).abs() < 1e-12 && (s.success_steps.1 - 0.5).abs() < 1e-12);
        assert!((s.success_time.0 - 1.5 * DOUBLE_STEP_PERIOD).abs() < 1e-12);
        assert!(
            s.markdown_row("forward").starts_with(
                "| forward | 4 | 0.500 | 0.250 | 0.000 | 0.250 | 0.000 | 0.76 ± 0.25 |"
            )
        );
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("e.csv");
        write_episodes_csv(&csv, &results, &scenarios).unwrap();
        let text = std::fs::read_to_string(csv).unwrap();
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows[0], EPISODE_COLUMNS.join(","));
        // Reached: the end lies within the success radius.
        let end = |r: &EpisodeResult| r.end.expect("a footstep episode records its end");
        assert!(end(&results[0]).distance < 0.05 && end(&results[1]).distance < 0.05);
        // Walked 0.234 + 4 × 0.312 = 1.482 m away from the goal 1 m behind, never turning.
        assert!(rows[3].starts_with("2,-1.0000,0.0000,0.0000,,,,timeout,5,2.5467,"));
        // and never touching an obstacle (the 2D model has no bodies): `first_touch` empty.
        assert!(rows[3].ends_with(",2.4820,0.0000,"), "{}", rows[3]);
        // The obstacle's surface is 1.3 m from that scenario's goal; the standing body, which
        // reaches 0.161 m back and 0.129 m ahead, would be 1.139 m from it there and 0.171 m
        // at the start.
        assert!(rows[4].starts_with("3,2.0000,0.0000,0.0000,1.3000,1.1390,0.1710,collision,1,"));
    }
}
