//! `cli render`: the top view of one episode of a scenario set as a PNG (thesis Figure 5.1),
//! driven by a policy or the baseline, in the 2D model or the simulated robot.

use super::eval::{ControllerKind, RunArgs};
use crate::plot::episode::{EpisodeTrace, PlanOverlay, draw_episode};
use anyhow::bail;
use baseline::{BaselineController, PlanView};
use env::evaluation::trace::trace_in;
use env::evaluation::{Controller, Percept};
use std::io::Write;
use std::path::PathBuf;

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
    let loaded = run.load(&set)?;
    let mut recording = RecordingBaseline {
        baseline: BaselineController::new(run.baseline.params()?, loaded.env.walk_params()),
        at_step: args.plan_step,
        overlay: None,
    };
    let (mut policy, baseline) = (
        loaded.controller,
        run.controller == ControllerKind::Baseline,
    );
    let controller: &mut dyn Controller = if baseline {
        &mut recording
    } else {
        policy.as_mut()
    };
    let trace = trace_in(&loaded.env, &set, args.index, run.seed, controller)?;
    let (outcome, steps) = (trace.outcome, trace.steps());
    let title = format!(
        "{} in {}, scenario {} of {}: {} after {steps} steps",
        loaded.label,
        loaded.env.name,
        args.index,
        run.scenarios.display(),
        outcome.name(),
    );
    let mut figure = EpisodeTrace::new(set.scenarios[args.index].clone(), trace, title);
    figure.overlay = recording.overlay.filter(|_| baseline);
    draw_episode(&figure, &args.out)?;
    writeln!(
        out,
        "scenario {}: {} after {steps} steps; figure in {}",
        args.index,
        outcome.name(),
        args.out.display()
    )?;
    Ok(())
}
