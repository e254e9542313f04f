//! The operations a storage records ([`JournalOp`], one per JournalStorage line) and the state
//! they replay to ([`Replay`]). Both storages share this model: the in-memory one applies
//! operations directly, the journal one appends them to a file and replays everyone's lines.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde_json::{Map, Value};

use crate::distributions::Distribution;
use crate::error::{Error, Result};
use crate::frozen::{Direction, FrozenTrial, TrialState};

/// The fields of a trial created whole (Optuna's `create_new_trial` with a template, used by
/// `enqueue_trial` and `add_trial`).
#[derive(Debug, Clone, PartialEq)]
pub struct TrialTemplate {
    /// The state the trial starts in (WAITING for an enqueued trial).
    pub state: TrialState,
    /// Objective values, if finished.
    pub values: Option<Vec<f64>>,
    /// Parameters in internal representation.
    pub params: BTreeMap<String, f64>,
    /// Their distributions.
    pub distributions: BTreeMap<String, Distribution>,
    /// Reported values by step.
    pub intermediate_values: BTreeMap<i64, f64>,
    /// User attributes.
    pub user_attrs: Map<String, Value>,
    /// System attributes (e.g. `fixed_params`).
    pub system_attrs: Map<String, Value>,
    /// Completion time, if finished.
    pub datetime_complete: Option<String>,
}

/// One storage operation: Optuna's JournalStorage op codes 0–9.
#[derive(Debug, Clone, PartialEq)]
pub enum JournalOp {
    /// 0: create a study.
    CreateStudy {
        /// Its unique name.
        name: String,
        /// One direction per objective.
        directions: Vec<Direction>,
    },
    /// 1: delete a study.
    DeleteStudy {
        /// The study's id.
        study_id: usize,
    },
    /// 2: set a study's user attribute.
    SetStudyUserAttr {
        /// The study's id.
        study_id: usize,
        /// Attribute name.
        key: String,
        /// Attribute value.
        value: Value,
    },
    /// 3: set a study's system attribute.
    SetStudySystemAttr {
        /// The study's id.
        study_id: usize,
        /// Attribute name.
        key: String,
        /// Attribute value.
        value: Value,
    },
    /// 4: create a trial, RUNNING unless a template says otherwise.
    CreateTrial {
        /// The study's id.
        study_id: usize,
        /// Start time (none for an enqueued trial).
        datetime_start: Option<String>,
        /// Fields of a trial created whole.
        template: Option<Box<TrialTemplate>>,
        /// Refused (with [`Error::TrialLimit`]) if the study already holds this many trials:
        /// workers sharing a study stop at a total count without ever overshooting it. A
        /// precondition of the commit only, not written to the journal or the database.
        limit: Option<usize>,
    },
    /// 5: set a parameter.
    SetParam {
        /// The trial's id.
        trial_id: usize,
        /// Parameter name.
        name: String,
        /// Value in internal representation.
        internal: f64,
        /// Its distribution.
        distribution: Distribution,
    },
    /// 6: set a trial's state and values (RUNNING pops a waiting trial).
    SetState {
        /// The trial's id.
        trial_id: usize,
        /// The new state.
        state: TrialState,
        /// Objective values, if any.
        values: Option<Vec<f64>>,
        /// Start time for RUNNING, completion time for a finished state.
        datetime: Option<String>,
    },
    /// 7: report an intermediate value.
    SetIntermediate {
        /// The trial's id.
        trial_id: usize,
        /// The step.
        step: i64,
        /// The value.
        value: f64,
    },
    /// 8: set a trial's user attribute.
    SetTrialUserAttr {
        /// The trial's id.
        trial_id: usize,
        /// Attribute name.
        key: String,
        /// Attribute value.
        value: Value,
    },
    /// 9: set a trial's system attribute.
    SetTrialSystemAttr {
        /// The trial's id.
        trial_id: usize,
        /// Attribute name.
        key: String,
        /// Attribute value.
        value: Value,
    },
}

/// What a committed operation created, if anything.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Committed {
    /// A study with this id.
    Study(usize),
    /// A trial with this id.
    Trial(usize),
    /// Nothing new (an update).
    Updated,
}

/// One study's record.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRecord {
    /// The study's id (the order of its creation line).
    pub study_id: usize,
    /// Its unique name.
    pub name: String,
    /// One direction per objective.
    pub directions: Vec<Direction>,
    /// User attributes.
    pub user_attrs: Map<String, Value>,
    /// System attributes.
    pub system_attrs: Map<String, Value>,
    /// Ids of its trials, by trial number.
    pub trial_ids: Vec<usize>,
}

/// The state a sequence of operations replays to, with Optuna's rules: ids are implicit (the
/// order of creation lines), a finished trial cannot change, a parameter keeps the kind of
/// distribution it first had in a study, and a second pop of a waiting trial is refused.
///
/// A state read from a database ([`Replay::from_records`]) keeps the database's ids, which
/// need not be dense (deleted studies leave gaps).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Replay {
    studies: BTreeMap<usize, StudyRecord>,
    next_study_id: usize,
    trials: BTreeMap<usize, Arc<FrozenTrial>>,
    trial_study: BTreeMap<usize, usize>,
    next_trial_id: usize,
}

impl Replay {
    /// All live (not deleted) studies, by id.
    pub fn studies(&self) -> impl Iterator<Item = &StudyRecord> {
        self.studies.values()
    }

    /// A study by id.
    pub fn study(&self, study_id: usize) -> Result<&StudyRecord> {
        self.studies
            .get(&study_id)
            .ok_or_else(|| Error::StudyNotFound(format!("id {study_id}")))
    }

    /// A trial by id.
    pub fn trial(&self, trial_id: usize) -> Result<&Arc<FrozenTrial>> {
        self.trials
            .get(&trial_id)
            .ok_or(Error::TrialNotFound(trial_id))
    }

    /// A state made of records read from a database: `studies` with their trial ids in number
    /// order, and every trial with its study's id.
    pub fn from_records(
        studies: Vec<StudyRecord>,
        trials: impl IntoIterator<Item = (usize, Arc<FrozenTrial>)>,
    ) -> Self {
        let mut r = Replay::default();
        for (study_id, t) in trials {
            r.trial_study.insert(t.trial_id, study_id);
            r.next_trial_id = r.next_trial_id.max(t.trial_id + 1);
            r.trials.insert(t.trial_id, t);
        }
        for s in studies {
            r.next_study_id = r.next_study_id.max(s.study_id + 1);
            r.studies.insert(s.study_id, s);
        }
        r
    }

    /// A study's trials, by number (cheap: the trials are shared).
    pub fn trials(&self, study_id: usize) -> Result<Vec<Arc<FrozenTrial>>> {
        let s = self.study(study_id)?;
        Ok(s.trial_ids
            .iter()
            .filter_map(|id| self.trials.get(id).map(Arc::clone))
            .collect())
    }

    fn updatable(&self, trial_id: usize) -> Result<&Arc<FrozenTrial>> {
        let t = self.trial(trial_id)?;
        if t.state.is_finished() {
            return Err(Error::TrialFinished(t.number));
        }
        Ok(t)
    }

    /// Checks that `op` would be accepted, without applying it.
    pub fn check(&self, op: &JournalOp) -> Result<()> {
        match op {
            JournalOp::CreateStudy { name, .. } => {
                if self.studies.values().any(|s| &s.name == name) {
                    return Err(Error::StudyExists(name.clone()));
                }
            }
            JournalOp::DeleteStudy { study_id }
            | JournalOp::SetStudyUserAttr { study_id, .. }
            | JournalOp::SetStudySystemAttr { study_id, .. } => {
                self.study(*study_id)?;
            }
            JournalOp::CreateTrial {
                study_id, limit, ..
            } => {
                let held = self.study(*study_id)?.trial_ids.len();
                if let Some(limit) = *limit
                    && held >= limit
                {
                    return Err(Error::TrialLimit(limit));
                }
            }
            JournalOp::SetParam {
                trial_id,
                name,
                internal,
                distribution,
            } => {
                self.updatable(*trial_id)?;
                if !distribution.contains(*internal) {
                    return Err(Error::InvalidValue(format!(
                        "parameter `{name}`: value {internal} lies outside {}",
                        distribution.to_optuna_json()
                    )));
                }
                let study = self.study(self.trial_study[trial_id])?;
                let earlier = study
                    .trial_ids
                    .iter()
                    .filter_map(|id| self.trials.get(id))
                    .find_map(|t| t.distributions.get(name));
                if let Some(old) = earlier
                    && !old.compatible(distribution)
                {
                    return Err(Error::IncompatibleDistribution {
                        param: name.clone(),
                        old: old.to_optuna_json(),
                        new: distribution.to_optuna_json(),
                    });
                }
            }
            JournalOp::SetState {
                trial_id, state, ..
            } => {
                let t = self.updatable(*trial_id)?;
                if *state == TrialState::Running && t.state == TrialState::Running {
                    return Err(Error::InvalidValue(format!(
                        "trial {} is already running",
                        t.number
                    )));
                }
            }
            JournalOp::SetIntermediate { trial_id, .. }
            | JournalOp::SetTrialUserAttr { trial_id, .. }
            | JournalOp::SetTrialSystemAttr { trial_id, .. } => {
                self.updatable(*trial_id)?;
            }
        }
        Ok(())
    }

    /// Applies `op` if [`Replay::check`] accepts it.
    pub fn apply(&mut self, op: &JournalOp) -> Result<Committed> {
        self.check(op)?;
        Ok(match op {
            JournalOp::CreateStudy { name, directions } => {
                let study_id = self.next_study_id;
                self.next_study_id += 1;
                self.studies.insert(
                    study_id,
                    StudyRecord {
                        study_id,
                        name: name.clone(),
                        directions: directions.clone(),
                        user_attrs: Map::new(),
                        system_attrs: Map::new(),
                        trial_ids: Vec::new(),
                    },
                );
                Committed::Study(study_id)
            }
            JournalOp::DeleteStudy { study_id } => {
                self.studies.remove(study_id);
                Committed::Updated
            }
            JournalOp::SetStudyUserAttr {
                study_id,
                key,
                value,
            } => {
                let s = self.studies.get_mut(study_id).expect("checked");
                s.user_attrs.insert(key.clone(), value.clone());
                Committed::Updated
            }
            JournalOp::SetStudySystemAttr {
                study_id,
                key,
                value,
            } => {
                let s = self.studies.get_mut(study_id).expect("checked");
                s.system_attrs.insert(key.clone(), value.clone());
                Committed::Updated
            }
            JournalOp::CreateTrial {
                study_id,
                datetime_start,
                template,
                ..
            } => {
                let trial_id = self.next_trial_id;
                self.next_trial_id += 1;
                let s = self.studies.get_mut(study_id).expect("checked");
                let mut t = FrozenTrial::new(trial_id, s.trial_ids.len(), TrialState::Running);
                t.datetime_start = datetime_start.clone();
                if let Some(tpl) = template {
                    t.state = tpl.state;
                    t.values = tpl.values.clone();
                    t.params = tpl.params.clone();
                    t.distributions = tpl.distributions.clone();
                    t.intermediate_values = tpl.intermediate_values.clone();
                    t.user_attrs = tpl.user_attrs.clone();
                    t.system_attrs = tpl.system_attrs.clone();
                    t.datetime_complete = tpl.datetime_complete.clone();
                }
                s.trial_ids.push(trial_id);
                self.trials.insert(trial_id, Arc::new(t));
                self.trial_study.insert(trial_id, *study_id);
                Committed::Trial(trial_id)
            }
            JournalOp::SetParam {
                trial_id,
                name,
                internal,
                distribution,
            } => {
                let t = Arc::make_mut(self.trials.get_mut(trial_id).expect("checked"));
                t.params.insert(name.clone(), *internal);
                t.distributions.insert(name.clone(), distribution.clone());
                Committed::Updated
            }
            JournalOp::SetState {
                trial_id,
                state,
                values,
                datetime,
            } => {
                let t = Arc::make_mut(self.trials.get_mut(trial_id).expect("checked"));
                if *state == TrialState::Running {
                    t.datetime_start = datetime.clone();
                } else if state.is_finished() {
                    t.datetime_complete = datetime.clone();
                }
                t.state = *state;
                if values.is_some() {
                    t.values = values.clone();
                }
                Committed::Updated
            }
            JournalOp::SetIntermediate {
                trial_id,
                step,
                value,
            } => {
                let t = Arc::make_mut(self.trials.get_mut(trial_id).expect("checked"));
                t.intermediate_values.insert(*step, *value);
                Committed::Updated
            }
            JournalOp::SetTrialUserAttr {
                trial_id,
                key,
                value,
            } => {
                let t = Arc::make_mut(self.trials.get_mut(trial_id).expect("checked"));
                t.user_attrs.insert(key.clone(), value.clone());
                Committed::Updated
            }
            JournalOp::SetTrialSystemAttr {
                trial_id,
                key,
                value,
            } => {
                let t = Arc::make_mut(self.trials.get_mut(trial_id).expect("checked"));
                t.system_attrs.insert(key.clone(), value.clone());
                Committed::Updated
            }
        })
    }
}
