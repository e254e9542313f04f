//! [`Study`]: a named optimisation of one objective, composed of a storage, a sampler and a
//! pruner; it hands out trials ([`Study::ask`]), records their outcomes ([`Study::tell`]) and runs
//! whole searches on threads ([`Study::optimize`]).

mod builder;
mod export;
mod run;

pub use builder::StudyBuilder;

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use serde_json::{Map, Value, json};

use crate::distributions::ParamValue;
use crate::error::{Error, Result};
use crate::frozen::{Direction, FrozenTrial, TrialState};
use crate::pruner::Pruner;
use crate::sampler::tpe::relative_params_attrs;
use crate::sampler::{Context, Sampler};
use crate::storage::{Committed, JournalOp, Storage, TrialTemplate, now_iso};
use crate::trial::{Trial, TrialError};
use run::{host_name, pid_space};

/// The system attribute naming the process that runs a trial (`{"host": …, "pid": …,
/// "pid_space": …}`), by which a resumed study recognises trials whose worker died.
pub const WORKER_ATTR: &str = "hpo:worker";

/// The system attribute a running trial's worker refreshes with the time (Unix seconds) every
/// heartbeat interval, by which any worker, on any host, recognises a trial whose worker died
/// (in storages without a heartbeat table: an SQL storage uses Optuna's `trial_heartbeats`).
pub const HEARTBEAT_ATTR: &str = "hpo:heartbeat";

/// How often running trials beat, and how long a silent one is still taken to be alive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heartbeat {
    /// Between two beats.
    pub interval: std::time::Duration,
    /// After the last beat, before the trial is failed.
    pub grace: std::time::Duration,
}

struct Inner {
    name: String,
    study_id: usize,
    direction: Direction,
    storage: Arc<dyn Storage>,
    sampler: Arc<dyn Sampler>,
    pruner: Arc<dyn Pruner>,
    stop: AtomicBool,
    heartbeat: Option<Heartbeat>,
    /// The cap of [`Study::limit_trials`]; `usize::MAX` for none.
    limit: AtomicUsize,
}

/// A study; cheap to clone (clones share everything).
#[derive(Clone)]
pub struct Study {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for Study {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Study")
            .field("name", &self.inner.name)
            .field("study_id", &self.inner.study_id)
            .field("direction", &self.inner.direction)
            .finish()
    }
}
/// A callback run after every finished trial of [`Study::optimize_with_callback`].
pub type Callback<'a> = &'a (dyn Fn(&Study, &FrozenTrial) + Sync);

impl Study {
    /// The study's name.
    pub fn name(&self) -> &str {
        &self.inner.name
    }

    /// The study's id in its storage.
    pub fn study_id(&self) -> usize {
        self.inner.study_id
    }

    /// Minimise or maximise.
    pub fn direction(&self) -> Direction {
        self.inner.direction
    }

    /// The storage.
    pub fn storage(&self) -> &dyn Storage {
        self.inner.storage.as_ref()
    }

    /// The sampler.
    pub fn sampler(&self) -> &dyn Sampler {
        self.inner.sampler.as_ref()
    }

    /// The pruner.
    pub fn pruner(&self) -> &dyn Pruner {
        self.inner.pruner.as_ref()
    }

    /// All trials, by number.
    pub fn trials(&self) -> Result<Vec<Arc<FrozenTrial>>> {
        self.storage().trials(self.study_id())
    }

    /// The complete trial with the best value (the first of equals), if any.
    pub fn best_trial(&self) -> Result<Option<Arc<FrozenTrial>>> {
        let d = self.direction();
        let mut best: Option<Arc<FrozenTrial>> = None;
        for t in self.trials()? {
            if t.state != TrialState::Complete {
                continue;
            }
            let Some(v) = t.value() else { continue };
            if best
                .as_ref()
                .and_then(|b| b.value())
                .is_none_or(|b| d.better(v, b))
            {
                best = Some(t);
            }
        }
        Ok(best)
    }

    /// The best value, if any trial completed.
    pub fn best_value(&self) -> Result<Option<f64>> {
        Ok(self.best_trial()?.and_then(|t| t.value()))
    }

    /// The best trial's parameters as the objective saw them.
    pub fn best_params(&self) -> Result<Option<BTreeMap<String, ParamValue>>> {
        Ok(self.best_trial()?.map(|t| {
            t.params
                .keys()
                .filter_map(|k| Some((k.clone(), t.param(k)?)))
                .collect()
        }))
    }

    /// Sets a user attribute of the study.
    pub fn set_user_attr(&self, key: &str, value: Value) -> Result<()> {
        self.storage().commit(JournalOp::SetStudyUserAttr {
            study_id: self.study_id(),
            key: key.to_owned(),
            value,
        })?;
        Ok(())
    }

    /// Queues a trial whose listed parameters are fixed (Optuna's `enqueue_trial`); the next
    /// [`Study::ask`] of any worker takes it. Values are given as JSON (numbers, choices).
    pub fn enqueue_trial(&self, params: Map<String, Value>) -> Result<()> {
        let mut system_attrs = Map::new();
        system_attrs.insert("fixed_params".into(), Value::Object(params));
        self.storage().commit(JournalOp::CreateTrial {
            study_id: self.study_id(),
            datetime_start: None,
            template: Some(Box::new(TrialTemplate {
                state: TrialState::Waiting,
                values: None,
                params: BTreeMap::new(),
                distributions: BTreeMap::new(),
                intermediate_values: BTreeMap::new(),
                user_attrs: Map::new(),
                system_attrs,
                datetime_complete: None,
            })),
            limit: None,
        })?;
        Ok(())
    }

    /// Caps the study at `total` trials of any state, as the storage counts them: once it
    /// holds that many, [`Study::ask`] refuses with [`Error::TrialLimit`] and
    /// [`Study::optimize`] ends, in every worker that sets the same cap — Optuna's
    /// `MaxTrialsCallback` without its overshoot, since the count is checked in the same
    /// commit that creates the trial. Workers sharing a study thus split its trials by speed,
    /// not in fixed shares. `None` lifts the cap.
    pub fn limit_trials(&self, total: Option<usize>) {
        self.inner
            .limit
            .store(total.unwrap_or(usize::MAX), Ordering::SeqCst);
    }

    /// The cap set by [`Study::limit_trials`].
    fn trial_limit(&self) -> Option<usize> {
        Some(self.inner.limit.load(Ordering::SeqCst)).filter(|&l| l != usize::MAX)
    }

    /// Asks the stop of [`Study::optimize`]: trials under way finish, no new one starts.
    pub fn stop(&self) {
        self.inner.stop.store(true, Ordering::SeqCst);
    }

    /// Starts a trial: takes a waiting (enqueued) trial if there is one, else creates one, and
    /// lets the sampler draw its relative sample.
    pub fn ask(&self) -> Result<Trial> {
        let storage = self.storage();
        let mut trial_id = None;
        for t in self
            .trials()?
            .iter()
            .filter(|t| t.state == TrialState::Waiting)
        {
            let popped = storage.commit(JournalOp::SetState {
                trial_id: t.trial_id,
                state: TrialState::Running,
                values: None,
                datetime: Some(now_iso()),
            });
            match popped {
                Ok(_) => {
                    trial_id = Some(t.trial_id);
                    break;
                }
                // Another worker took it first.
                Err(Error::InvalidValue(_) | Error::TrialFinished(_)) => continue,
                Err(e) => return Err(e),
            }
        }
        let trial_id = match trial_id {
            Some(id) => id,
            None => match storage.commit(JournalOp::CreateTrial {
                study_id: self.study_id(),
                datetime_start: Some(now_iso()),
                template: None,
                limit: self.trial_limit(),
            })? {
                Committed::Trial(id) => id,
                other => {
                    return Err(Error::InvalidValue(format!(
                        "the storage answered {other:?} to creating a trial"
                    )));
                }
            },
        };
        storage.commit(JournalOp::SetTrialSystemAttr {
            trial_id,
            key: WORKER_ATTR.into(),
            value: json!({
                "host": host_name(),
                "pid": std::process::id(),
                "pid_space": pid_space(),
            }),
        })?;
        let trials = self.trials()?;
        let me = storage.trial(trial_id)?;
        let ctx = Context {
            direction: self.direction(),
            trials: &trials,
        };
        let space = self.sampler().infer_relative_search_space(&ctx, &me);
        let relative = self.sampler().sample_relative(&ctx, &me, &space)?;
        if !relative.is_empty() && self.sampler().records_relative_params() {
            for (key, value) in relative_params_attrs(&relative, &space) {
                storage.commit(JournalOp::SetTrialSystemAttr {
                    trial_id,
                    key,
                    value,
                })?;
            }
        }
        let fixed = me
            .system_attrs
            .get("fixed_params")
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default();
        Ok(Trial::new(
            self.clone(),
            trial_id,
            me.number,
            space,
            relative,
            fixed,
        ))
    }

    /// Finishes `trial` with the objective's outcome: a value completes it (NaN fails it), a
    /// prune keeps its last report as value, a failure records the reason.
    pub fn tell(&self, trial: Trial, outcome: Result<f64, TrialError>) -> Result<Arc<FrozenTrial>> {
        let id = trial.trial_id();
        let (state, values, reason) = match outcome {
            Ok(v) if v.is_nan() => (
                TrialState::Fail,
                None,
                Some("the objective returned NaN".to_owned()),
            ),
            Ok(v) => (TrialState::Complete, Some(vec![v]), None),
            Err(TrialError::Pruned) => {
                let last = trial
                    .frozen()?
                    .intermediate_values
                    .values()
                    .next_back()
                    .copied();
                (
                    TrialState::Pruned,
                    last.filter(|v| !v.is_nan()).map(|v| vec![v]),
                    None,
                )
            }
            Err(TrialError::Failed(m)) => (TrialState::Fail, None, Some(m)),
        };
        self.finish(id, state, values, reason)?;
        self.storage().trial(id)
    }

    fn finish(
        &self,
        trial_id: usize,
        state: TrialState,
        values: Option<Vec<f64>>,
        reason: Option<String>,
    ) -> Result<()> {
        if let Some(r) = reason {
            self.storage().commit(JournalOp::SetTrialSystemAttr {
                trial_id,
                key: "fail_reason".into(),
                value: Value::String(r),
            })?;
        }
        self.storage().commit(JournalOp::SetState {
            trial_id,
            state,
            values,
            datetime: Some(now_iso()),
        })?;
        Ok(())
    }
}
