//! The recorded state of studies and trials: [`Direction`], [`TrialState`], [`FrozenTrial`].

use std::collections::BTreeMap;

use serde_json::{Map, Value};

use crate::distributions::{Distribution, ParamValue};

/// Whether a study minimises or maximises its objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Smaller values are better (Optuna's code 1).
    Minimize,
    /// Larger values are better (Optuna's code 2).
    Maximize,
}

impl Direction {
    /// Optuna's integer code for the direction.
    pub fn code(self) -> i64 {
        match self {
            Direction::Minimize => 1,
            Direction::Maximize => 2,
        }
    }

    /// The direction of an Optuna code, if valid.
    pub fn from_code(code: i64) -> Option<Self> {
        match code {
            1 => Some(Direction::Minimize),
            2 => Some(Direction::Maximize),
            _ => None,
        }
    }

    /// Whether `a` is strictly better than `b` in this direction.
    pub fn better(self, a: f64, b: f64) -> bool {
        match self {
            Direction::Minimize => a < b,
            Direction::Maximize => a > b,
        }
    }

    /// `value` turned into a loss (smaller is better) for this direction.
    pub fn as_loss(self, value: f64) -> f64 {
        match self {
            Direction::Minimize => value,
            Direction::Maximize => -value,
        }
    }
}

/// The life-cycle state of a trial, with Optuna's codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TrialState {
    /// Being evaluated (code 0).
    Running,
    /// Finished with a value (code 1).
    Complete,
    /// Stopped early by the pruner (code 2).
    Pruned,
    /// The objective failed, panicked or returned NaN, or the worker died (code 3).
    Fail,
    /// Enqueued, waiting for a worker (code 4).
    Waiting,
}

impl TrialState {
    /// Optuna's integer code for the state.
    pub fn code(self) -> i64 {
        match self {
            TrialState::Running => 0,
            TrialState::Complete => 1,
            TrialState::Pruned => 2,
            TrialState::Fail => 3,
            TrialState::Waiting => 4,
        }
    }

    /// The state of an Optuna code, if valid.
    pub fn from_code(code: i64) -> Option<Self> {
        match code {
            0 => Some(TrialState::Running),
            1 => Some(TrialState::Complete),
            2 => Some(TrialState::Pruned),
            3 => Some(TrialState::Fail),
            4 => Some(TrialState::Waiting),
            _ => None,
        }
    }

    /// Whether the trial is over (complete, pruned or failed).
    pub fn is_finished(self) -> bool {
        matches!(
            self,
            TrialState::Complete | TrialState::Pruned | TrialState::Fail
        )
    }

    /// Optuna's name of the state, as its tables and CSV exports show it.
    pub fn name(self) -> &'static str {
        match self {
            TrialState::Running => "RUNNING",
            TrialState::Complete => "COMPLETE",
            TrialState::Pruned => "PRUNED",
            TrialState::Fail => "FAIL",
            TrialState::Waiting => "WAITING",
        }
    }
}

/// A snapshot of one trial as the storage holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct FrozenTrial {
    /// The storage-wide trial id (Optuna's `trial_id`).
    pub trial_id: usize,
    /// The trial's index within its study (Optuna's `number`).
    pub number: usize,
    /// The life-cycle state.
    pub state: TrialState,
    /// The objective values of a finished trial (one for single-objective studies).
    pub values: Option<Vec<f64>>,
    /// Parameter values in internal representation (see [`crate::distributions`]).
    pub params: BTreeMap<String, f64>,
    /// The distribution each parameter was drawn from.
    pub distributions: BTreeMap<String, Distribution>,
    /// Values reported during the trial, by step.
    pub intermediate_values: BTreeMap<i64, f64>,
    /// Attributes set by the user.
    pub user_attrs: Map<String, Value>,
    /// Attributes set by the library (e.g. `fixed_params`, `fail_reason`).
    pub system_attrs: Map<String, Value>,
    /// When the trial started, as ISO 8601 text.
    pub datetime_start: Option<String>,
    /// When the trial finished, as ISO 8601 text.
    pub datetime_complete: Option<String>,
}

impl FrozenTrial {
    /// A fresh trial record with nothing set.
    pub fn new(trial_id: usize, number: usize, state: TrialState) -> Self {
        Self {
            trial_id,
            number,
            state,
            values: None,
            params: BTreeMap::new(),
            distributions: BTreeMap::new(),
            intermediate_values: BTreeMap::new(),
            user_attrs: Map::new(),
            system_attrs: Map::new(),
            datetime_start: None,
            datetime_complete: None,
        }
    }

    /// The objective value of a single-objective trial, if it has one.
    pub fn value(&self) -> Option<f64> {
        self.values.as_ref().and_then(|v| v.first().copied())
    }

    /// A parameter's value as the objective saw it.
    pub fn param(&self, name: &str) -> Option<ParamValue> {
        let d = self.distributions.get(name)?;
        self.params.get(name).map(|&v| d.to_external(v))
    }

    /// The last step at which a value was reported.
    pub fn last_step(&self) -> Option<i64> {
        self.intermediate_values.keys().next_back().copied()
    }
}
