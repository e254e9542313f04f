//! The baseline keeping a copy of the plan it made at one step, for figures of its costmap,
//! global path and carrot (`cli render --plan-step K`).

use crate::controller::{BaselineController, LastPlan, PlanView};
use env::evaluation::{Controller, Percept};
use nav::Costmap;

/// A [`BaselineController`] that copies the plan of the step `at_step` of any episode it
/// drives (the last such episode's wins).
pub struct PlanRecorder {
    baseline: BaselineController,
    at_step: u32,
    recorded: Option<(Costmap, LastPlan)>,
}

impl PlanRecorder {
    /// Drives with `baseline` and records the plan made at step `at_step` (0: the first).
    pub fn new(baseline: BaselineController, at_step: u32) -> Self {
        PlanRecorder {
            baseline,
            at_step,
            recorded: None,
        }
    }

    /// The recorded plan, once that step has been planned.
    pub fn plan(&self) -> Option<PlanView<'_>> {
        self.recorded
            .as_ref()
            .map(|(costmap, plan)| PlanView { costmap, plan })
    }
}

impl Controller for PlanRecorder {
    fn act(&mut self, percepts: &[Percept<'_>], actions: &mut [f32]) {
        self.baseline.act(percepts, actions);
        for p in percepts {
            if p.task.is_some_and(|t| t.steps == self.at_step)
                && let Some(view) = self.baseline.last_plan(p.episode)
            {
                self.recorded = Some((view.costmap.clone(), view.plan.clone()));
            }
        }
    }
}
