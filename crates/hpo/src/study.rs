//! [`Study`]: a named optimisation of one objective, composed of a storage, a sampler and a
//! pruner; it hands out trials ([`Study::ask`]), records their outcomes ([`Study::tell`]) and runs
//! whole searches on threads ([`Study::optimize`]).

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use serde_json::{Map, Value, json};

use crate::distributions::ParamValue;
use crate::error::{Error, Result};
use crate::frozen::{Direction, FrozenTrial, TrialState};
use crate::pruner::{MedianPruner, Pruner};
use crate::sampler::tpe::relative_params_attrs;
use crate::sampler::{Context, Sampler, TpeSampler};
use crate::storage::{Committed, InMemoryStorage, JournalOp, Storage, TrialTemplate, now_iso};
use crate::trial::{Trial, TrialError};

/// The system attribute naming the process that runs a trial (`{"host": …, "pid": …}`), by
/// which a resumed study recognises trials whose worker died.
pub const WORKER_ATTR: &str = "hpo:worker";

struct Inner {
    name: String,
    study_id: usize,
    direction: Direction,
    storage: Arc<dyn Storage>,
    sampler: Arc<dyn Sampler>,
    pruner: Arc<dyn Pruner>,
    stop: AtomicBool,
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

/// Builds a [`Study`]: by default in memory, minimising, with a clock-seeded TPE sampler and the
/// median pruner, as Optuna's `create_study`.
pub struct StudyBuilder {
    name: Option<String>,
    direction: Direction,
    storage: Option<Arc<dyn Storage>>,
    sampler: Option<Arc<dyn Sampler>>,
    pruner: Option<Arc<dyn Pruner>>,
    load_if_exists: bool,
}

impl StudyBuilder {
    /// The study's name (default: `no-name-` and a random id).
    pub fn name(mut self, name: impl Into<String>) -> Self {
        self.name = Some(name.into());
        self
    }

    /// Minimise or maximise.
    pub fn direction(mut self, direction: Direction) -> Self {
        self.direction = direction;
        self
    }

    /// Where the study lives.
    pub fn storage(mut self, storage: impl Storage + 'static) -> Self {
        self.storage = Some(Arc::new(storage));
        self
    }

    /// Where the study lives, shared with other studies.
    pub fn shared_storage(mut self, storage: Arc<dyn Storage>) -> Self {
        self.storage = Some(storage);
        self
    }

    /// The sampler.
    pub fn sampler(mut self, sampler: impl Sampler + 'static) -> Self {
        self.sampler = Some(Arc::new(sampler));
        self
    }

    /// The sampler, chosen at run time (e.g. from a command-line flag).
    pub fn shared_sampler(mut self, sampler: Arc<dyn Sampler>) -> Self {
        self.sampler = Some(sampler);
        self
    }

    /// The pruner.
    pub fn pruner(mut self, pruner: impl Pruner + 'static) -> Self {
        self.pruner = Some(Arc::new(pruner));
        self
    }

    /// The pruner, chosen at run time.
    pub fn shared_pruner(mut self, pruner: Arc<dyn Pruner>) -> Self {
        self.pruner = Some(pruner);
        self
    }

    /// Resume a study of the same name if the storage has one (else that is an error).
    pub fn load_if_exists(mut self, load: bool) -> Self {
        self.load_if_exists = load;
        self
    }

    /// Creates or loads the study. Loading marks failed the running trials whose worker process
    /// on this machine has died (see [`Study::fail_stale_trials`]).
    pub fn build(self) -> Result<Study> {
        let storage = self
            .storage
            .unwrap_or_else(|| Arc::new(InMemoryStorage::new()));
        let name = self.name.unwrap_or_else(|| {
            format!(
                "no-name-{}",
                crate::storage::worker_prefix().trim_end_matches('-')
            )
        });
        let existing = match storage.find_study(&name)? {
            Some(found) => Some(found),
            None => match storage.commit(JournalOp::CreateStudy {
                name: name.clone(),
                directions: vec![self.direction],
            }) {
                Ok(Committed::Study(id)) => {
                    return Ok(Self::assemble(
                        name,
                        id,
                        self.direction,
                        storage,
                        self.sampler,
                        self.pruner,
                    ));
                }
                // Another process created it in between.
                Err(Error::StudyExists(_)) => storage.find_study(&name)?,
                Ok(_) => None,
                Err(e) => return Err(e),
            },
        };
        let Some((id, stored)) = existing else {
            return Err(Error::StudyNotFound(name));
        };
        let objectives = storage.read(|r| r.study(id).map(|s| s.directions.len()))??;
        if objectives != 1 {
            return Err(Error::InvalidValue(format!(
                "study `{name}` has {objectives} objectives; only single-objective studies are supported"
            )));
        }
        if !self.load_if_exists {
            return Err(Error::StudyExists(name));
        }
        if stored != self.direction {
            return Err(Error::DirectionMismatch {
                name,
                stored,
                requested: self.direction,
            });
        }
        let study = Self::assemble(name, id, stored, storage, self.sampler, self.pruner);
        study.fail_stale_trials()?;
        Ok(study)
    }

    fn assemble(
        name: String,
        study_id: usize,
        direction: Direction,
        storage: Arc<dyn Storage>,
        sampler: Option<Arc<dyn Sampler>>,
        pruner: Option<Arc<dyn Pruner>>,
    ) -> Study {
        Study {
            inner: Arc::new(Inner {
                name,
                study_id,
                direction,
                storage,
                sampler: sampler.unwrap_or_else(|| Arc::new(TpeSampler::new(Default::default()))),
                pruner: pruner.unwrap_or_else(|| Arc::new(MedianPruner::default())),
                stop: AtomicBool::new(false),
            }),
        }
    }
}

/// A callback run after every finished trial of [`Study::optimize_with_callback`].
pub type Callback<'a> = &'a (dyn Fn(&Study, &FrozenTrial) + Sync);

impl Study {
    /// A builder with Optuna's defaults.
    pub fn builder() -> StudyBuilder {
        StudyBuilder {
            name: None,
            direction: Direction::Minimize,
            storage: None,
            sampler: None,
            pruner: None,
            load_if_exists: false,
        }
    }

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
        })?;
        Ok(())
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
            value: json!({ "host": host_name(), "pid": std::process::id() }),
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

    /// Marks failed every running trial whose worker process ran on this machine and no longer
    /// exists (killed, crashed); returns their numbers. Trials of live or remote workers are
    /// left alone.
    pub fn fail_stale_trials(&self) -> Result<Vec<usize>> {
        let host = host_name();
        let mut failed = Vec::new();
        for t in self.trials()? {
            if t.state != TrialState::Running {
                continue;
            }
            let Some(w) = t.system_attrs.get(WORKER_ATTR) else {
                continue;
            };
            let (Some(h), Some(pid)) = (w["host"].as_str(), w["pid"].as_u64()) else {
                continue;
            };
            if h != host || pid == u64::from(std::process::id()) || process_alive(pid) {
                continue;
            }
            let reason = format!("worker process {pid} on {h} died while the trial was running");
            match self.finish(t.trial_id, TrialState::Fail, None, Some(reason)) {
                Ok(()) => failed.push(t.number),
                Err(Error::TrialFinished(_)) => {}
                Err(e) => return Err(e),
            }
        }
        Ok(failed)
    }

    /// Runs `n_trials` trials of `objective` on `n_jobs` threads (1 is deterministic for a seeded
    /// sampler). A trial whose objective fails, panics or returns NaN is marked failed and the
    /// search goes on; a storage error stops it and is returned.
    pub fn optimize<F>(&self, objective: F, n_trials: usize, n_jobs: usize) -> Result<()>
    where
        F: Fn(&mut Trial) -> Result<f64, TrialError> + Sync,
    {
        self.optimize_with_callback(objective, n_trials, n_jobs, &|_, _| {})
    }

    /// [`Study::optimize`] calling `callback` after each finished trial (for progress display;
    /// it may call [`Study::stop`]).
    pub fn optimize_with_callback<F>(
        &self,
        objective: F,
        n_trials: usize,
        n_jobs: usize,
        callback: Callback<'_>,
    ) -> Result<()>
    where
        F: Fn(&mut Trial) -> Result<f64, TrialError> + Sync,
    {
        self.inner.stop.store(false, Ordering::SeqCst);
        let started = AtomicUsize::new(0);
        let error: Mutex<Option<Error>> = Mutex::new(None);
        let worker = || {
            while !self.inner.stop.load(Ordering::SeqCst)
                && started.fetch_add(1, Ordering::SeqCst) < n_trials
            {
                if let Err(e) = self.run_one(&objective, callback) {
                    self.stop();
                    error
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .get_or_insert(e);
                }
            }
        };
        std::thread::scope(|s| {
            for _ in 1..n_jobs.max(1) {
                s.spawn(worker);
            }
            worker();
        });
        match error.into_inner().unwrap_or_else(|p| p.into_inner()) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn run_one<F>(&self, objective: &F, callback: Callback<'_>) -> Result<()>
    where
        F: Fn(&mut Trial) -> Result<f64, TrialError> + Sync,
    {
        let mut trial = self.ask()?;
        let outcome = catch_unwind(AssertUnwindSafe(|| objective(&mut trial)))
            .unwrap_or_else(|panic| Err(TrialError::Failed(panic_message(&panic))));
        let frozen = self.tell(trial, outcome)?;
        callback(self, &frozen);
        Ok(())
    }

    /// Writes the trials as CSV, one row per trial with Optuna's `trials_dataframe` columns:
    /// `number, value, datetime_start, datetime_complete, params_*, user_attrs_*, state`.
    pub fn write_csv<W: std::io::Write>(&self, out: W) -> Result<()> {
        let trials = self.trials()?;
        let params: std::collections::BTreeSet<&String> =
            trials.iter().flat_map(|t| t.params.keys()).collect();
        let attrs: std::collections::BTreeSet<&String> =
            trials.iter().flat_map(|t| t.user_attrs.keys()).collect();
        let mut w = csv::Writer::from_writer(out);
        let mut header = vec![
            "number".to_owned(),
            "value".into(),
            "datetime_start".into(),
            "datetime_complete".into(),
        ];
        header.extend(params.iter().map(|p| format!("params_{p}")));
        header.extend(attrs.iter().map(|a| format!("user_attrs_{a}")));
        header.push("state".into());
        w.write_record(&header)?;
        for t in &trials {
            let mut row = vec![
                t.number.to_string(),
                t.value().map(|v| v.to_string()).unwrap_or_default(),
                t.datetime_start.clone().unwrap_or_default(),
                t.datetime_complete.clone().unwrap_or_default(),
            ];
            row.extend(
                params
                    .iter()
                    .map(|p| t.param(p).map(|v| v.to_string()).unwrap_or_default()),
            );
            row.extend(attrs.iter().map(|a| match t.user_attrs.get(*a) {
                Some(Value::String(s)) => s.clone(),
                Some(v) => v.to_string(),
                None => String::new(),
            }));
            row.push(t.state.name().to_owned());
            w.write_record(&row)?;
        }
        w.flush().map_err(|e| Error::Csv(e.into()))?;
        Ok(())
    }

    /// Writes the CSV export to `path` atomically (a temporary file renamed into place).
    pub fn export_csv(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let io = |e| Error::Io {
            path: path.to_owned(),
            source: e,
        };
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(format!(".tmp{}", std::process::id()));
        let tmp = std::path::PathBuf::from(tmp);
        let file = std::fs::File::create(&tmp).map_err(io)?;
        self.write_csv(std::io::BufWriter::new(&file))?;
        file.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    let text = panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic payload".into());
    format!("the objective panicked: {text}")
}

/// This machine's name, to tell local workers from remote ones.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_owned())
        .unwrap_or_else(|_| "unknown-host".into())
}

/// Whether process `pid` exists and is not a zombie. Without `/proc` every process is taken to
/// be alive, so no trial is failed on a guess.
fn process_alive(pid: u64) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the parenthesised command name.
        Ok(stat) => stat
            .rsplit_once(')')
            .is_none_or(|(_, rest)| !rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}
