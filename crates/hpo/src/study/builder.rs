//! [`StudyBuilder`]: creating a study in its storage or loading one of the same name, with
//! Optuna's defaults for what is left unsaid.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};

use super::{Heartbeat, Inner, Study};
use crate::error::{Error, Result};
use crate::frozen::Direction;
use crate::pruner::{MedianPruner, Pruner};
use crate::sampler::{Sampler, TpeSampler};
use crate::storage::{Committed, InMemoryStorage, JournalOp, Storage};

/// Builds a [`Study`]: by default in memory, minimising, with a clock-seeded TPE sampler and the
/// median pruner, as Optuna's `create_study`.
pub struct StudyBuilder {
    name: Option<String>,
    direction: Direction,
    storage: Option<Arc<dyn Storage>>,
    sampler: Option<Arc<dyn Sampler>>,
    pruner: Option<Arc<dyn Pruner>>,
    load_if_exists: bool,
    heartbeat: Option<Heartbeat>,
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

    /// Running trials beat every `interval`; a running trial whose last beat is older than
    /// `grace` is failed by whichever worker starts a trial next, on any host (Optuna's
    /// `heartbeat_interval` and `grace_period`; off by default, as there).
    pub fn heartbeat(mut self, interval: std::time::Duration, grace: std::time::Duration) -> Self {
        self.heartbeat = Some(Heartbeat { interval, grace });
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
                        self.heartbeat,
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
        let study = Self::assemble(
            name,
            id,
            stored,
            storage,
            self.sampler,
            self.pruner,
            self.heartbeat,
        );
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
        heartbeat: Option<Heartbeat>,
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
                heartbeat,
                limit: AtomicUsize::new(usize::MAX),
            }),
        }
    }
}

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
            heartbeat: None,
        }
    }
}
