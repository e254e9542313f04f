//! `cli render`: the top view of one episode of a scenario set as a PNG (thesis Figure 5.1),
//! driven by a policy or the baseline, in the 2D model or the simulated robot.

use super::eval::{ControllerKind, RunArgs, Setting};
use crate::plot::episode::{EpisodeTrace, PlanOverlay, draw_episode};
use anyhow::{Context, bail};
use baseline::{BaselineController, PlanView};
use env::evaluation::{Controller, Percept, TaskState};
use env::seeding::derive_seed;
use env::{
    Footstep2d, Footstep2dConfig, Footstep3d, Footstep3dConfig, Outcome, ScenarioEnv, ScenarioSet,
};
use std::io::Write;
use std::path::PathBuf;
use walk::{Feet, Pose2};

/// Options of `cli render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The controller, scenarios and environment (in footstep3d the footsteps drawn are where
    /// the simulated feet landed).
    #[command(flatten)]
    pub run: RunArgs,
    /// Which scenario of the set (0-based).
    #[arg(long, default_value_t = 0)]
    pub index: usize,
    /// Baseline only: draw the costmap, global path and carrot of the plan made at this step.
    #[arg(long, default_value_t = 0)]
    pub plan_step: u32,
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

impl Drawable for Footstep3d {
    fn feet_now(&self) -> Feet {
        self.feet()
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
    let scenario = set
        .scenarios
        .get(index)
        .cloned()
        .with_context(|| format!("scenario {index} is not in the set"))?;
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

/// [`trace_episode`] in the environment `setting` names, built as `cli eval` builds it.
pub fn trace_in(
    setting: &Setting<'_>,
    set: &ScenarioSet,
    index: usize,
    controller: &mut dyn Controller,
) -> anyhow::Result<(Vec<Feet>, Vec<Pose2>, Outcome)> {
    match setting.env {
        "footstep2d" => {
            let mut config = Footstep2dConfig::new(setting.obstacles, setting.noise);
            config.task.max_steps = setting.max_steps;
            let mut env = Footstep2d::new(config);
            trace_episode(&mut env, set, index, setting.seed, controller)
        }
        "footstep3d" => {
            let mut config = Footstep3dConfig::new(setting.obstacles, setting.noise);
            config.task.max_steps = setting.max_steps;
            let mut env = Footstep3d::new(config)?;
            trace_episode(&mut env, set, index, setting.seed, controller)
        }
        other => bail!("--env {other}: the footstep task runs in footstep2d or footstep3d"),
    }
}

/// The baseline, keeping a copy of the plan it made at one step for the figure.
struct RecordingBaseline {
    baseline: BaselineController,
    at_step: u32,
    overlay: Option<PlanOverlay>,
}

impl Controller for RecordingBaseline {
    fn act(&mut self, percepts: &[Percept<'_>], actions: &mut [f32]) {
        self.baseline.act(percepts, actions);
        for p in percepts {
            if p.task.is_some_and(|t| t.steps == self.at_step)
                && let Some(view) = self.baseline.last_plan(p.episode)
            {
                self.overlay = Some(overlay(&view));
            }
        }
    }
}

/// The costmap (cells with a cost, scaled to [0, 1]), the path and the carrot of a plan.
fn overlay(view: &PlanView<'_>) -> PlanOverlay {
    let map = view.costmap;
    let (nx, ny) = map.size();
    let cells = (0..nx)
        .flat_map(|i| (0..ny).map(move |j| (i, j)))
        .filter(|&c| map.cost(c) > 0)
        .map(|c| {
            let (x, y) = map.cell_centre(c);
            (x, y, map.resolution(), f64::from(map.cost(c)) / 254.0)
        })
        .collect();
    PlanOverlay {
        cells,
        path: view.plan.path.clone(),
        carrot: Some(view.plan.carrot),
    }
}

/// Renders the episode and says where the figure went.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let run = &args.run;
    let set = run.scenario_set()?;
    if args.index >= set.scenarios.len() {
        bail!(
            "--index {}: the set has {} scenarios (0 to {})",
            args.index,
            set.scenarios.len(),
            set.scenarios.len().saturating_sub(1)
        );
    }
    let (mut policy, mut baseline) = (None, None);
    let (obstacles, label, trained_in) = match run.controller {
        ControllerKind::Policy => {
            let (loaded, obstacles, label, trained_in) = run.load_policy()?;
            policy = Some(loaded);
            (obstacles, label, trained_in)
        }
        ControllerKind::Baseline => {
            let (controller, obstacles) = run.baseline.controller(&set)?;
            baseline = Some(RecordingBaseline {
                baseline: controller,
                at_step: args.plan_step,
                overlay: None,
            });
            (obstacles, run.baseline.label(), "footstep2d".into())
        }
    };
    let controller: &mut dyn Controller = match (&mut policy, &mut baseline) {
        (Some(p), _) => p,
        (_, Some(b)) => b,
        (None, None) => unreachable!("one controller was built above"),
    };
    let setting = run.setting(&trained_in, obstacles);
    let env_name = setting.env;
    let (feet, poses, outcome) = trace_in(&setting, &set, args.index, controller)?;
    let steps = poses.len() - 1;
    let trace = EpisodeTrace {
        scenario: set.scenarios[args.index].clone(),
        feet,
        poses,
        outcome,
        title: format!(
            "{label} in {env_name}, scenario {} of {}: {} after {steps} steps",
            args.index,
            run.scenarios.display(),
            outcome.name(),
        ),
        overlay: baseline.and_then(|b| b.overlay),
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
