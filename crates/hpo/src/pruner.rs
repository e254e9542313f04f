//! Pruners stop unpromising trials early from their reported intermediate values.

use std::sync::Arc;

use crate::frozen::{Direction, FrozenTrial, TrialState};

/// Decides whether a running trial should stop.
pub trait Pruner: Send + Sync {
    /// Whether `trial` (with its reports so far) should be pruned, given the study's `trials`.
    fn prune(&self, direction: Direction, trials: &[Arc<FrozenTrial>], trial: &FrozenTrial)
    -> bool;
}

/// Never prunes.
#[derive(Debug, Clone, Copy, Default)]
pub struct NopPruner;

impl Pruner for NopPruner {
    fn prune(&self, _: Direction, _: &[Arc<FrozenTrial>], _: &FrozenTrial) -> bool {
        false
    }
}

/// Optuna's `MedianPruner`: prunes a trial whose best report so far is worse than the median of
/// the complete trials' reports at the same step.
///
/// The rule is checked only once `n_startup_trials` trials are complete, from step
/// `n_warmup_steps` on, at the first report in each interval of `interval_steps` steps, and only
/// where at least `n_min_trials` complete trials reported at that step. A trial whose reports
/// are all NaN is pruned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MedianPruner {
    /// Complete trials needed before pruning starts (Optuna: 5).
    pub n_startup_trials: usize,
    /// Steps before which a trial is never pruned (Optuna: 0).
    pub n_warmup_steps: i64,
    /// Pruning is checked at most once per this many steps (Optuna: 1).
    pub interval_steps: i64,
    /// Reports from at least this many complete trials are needed at a step (Optuna: 1).
    pub n_min_trials: usize,
}

impl Default for MedianPruner {
    fn default() -> Self {
        Self {
            n_startup_trials: 5,
            n_warmup_steps: 0,
            interval_steps: 1,
            n_min_trials: 1,
        }
    }
}

/// The median of the non-NaN values (linear interpolation between the middle two, as numpy's
/// `nanpercentile(…, 50)`); `None` when none is left.
fn nan_median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| !x.is_nan());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

impl Pruner for MedianPruner {
    fn prune(
        &self,
        direction: Direction,
        trials: &[Arc<FrozenTrial>],
        trial: &FrozenTrial,
    ) -> bool {
        let complete: Vec<&FrozenTrial> = trials
            .iter()
            .map(Arc::as_ref)
            .filter(|t| t.state == TrialState::Complete)
            .collect();
        if complete.is_empty() || complete.len() < self.n_startup_trials {
            return false;
        }
        let Some(step) = trial.last_step() else {
            return false;
        };
        if step < self.n_warmup_steps {
            return false;
        }
        // Check only at the first report of each interval: the report before this one must lie
        // before the interval's first step.
        let interval = self.interval_steps.max(1);
        let interval_start =
            (step - self.n_warmup_steps).div_euclid(interval) * interval + self.n_warmup_steps;
        let previous = trial
            .intermediate_values
            .keys()
            .copied()
            .filter(|&s| s != step)
            .max()
            .unwrap_or(-1);
        if previous >= interval_start {
            return false;
        }
        let reports: Vec<f64> = trial
            .intermediate_values
            .values()
            .copied()
            .filter(|v| !v.is_nan())
            .collect();
        if reports.is_empty() {
            return true;
        }
        let best = match direction {
            Direction::Minimize => reports.iter().copied().fold(f64::INFINITY, f64::min),
            Direction::Maximize => reports.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        };
        let at_step: Vec<f64> = complete
            .iter()
            .filter_map(|t| t.intermediate_values.get(&step).copied())
            .collect();
        if at_step.len() < self.n_min_trials {
            return false;
        }
        match nan_median(at_step) {
            Some(median) => direction.better(median, best),
            None => false,
        }
    }
}
