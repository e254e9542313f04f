//! Where studies live. A [`Storage`] records [`JournalOp`]s and serves the [`Replay`] they build:
//! [`InMemoryStorage`] for one process, [`JournalStorage`] for an append-only file in Optuna's
//! JournalStorage format that survives kills and is shared between processes, [`SqlStorage`]
//! for a database in Optuna's RDB schema (a SQLite file, or a PostgreSQL server that workers on
//! many hosts share).

mod format;
mod journal;
mod lock;
mod memory;
mod replay;
mod sql;

use std::collections::BTreeMap;
use std::sync::Arc;

use serde_json::{Map, Value};

pub use format::{decode as decode_line, encode as encode_line};
pub use journal::JournalStorage;
pub use memory::InMemoryStorage;
pub use replay::{Committed, JournalOp, Replay, StudyRecord, TrialTemplate};
pub use sql::SqlStorage;

use crate::error::{Error, Result};
use crate::frozen::{Direction, FrozenTrial, TrialState};
use crate::study::HEARTBEAT_ATTR;

/// The storage `address` names: an SQL database for a URL (`sqlite:///study.db`,
/// `postgresql://user:password@host/db`), else the journal file at that path; a fresh
/// in-memory storage without one.
pub fn open(address: Option<&str>) -> Result<Arc<dyn Storage>> {
    Ok(match address {
        Some(url) if sql::is_url(url) => Arc::new(SqlStorage::open(url)?),
        Some(path) => Arc::new(JournalStorage::open(path)?),
        None => Arc::new(InMemoryStorage::new()),
    })
}

/// A store of studies and trials, safe to share between threads.
pub trait Storage: Send + Sync {
    /// Catches up with other writers, checks `op` against the current state and, if accepted,
    /// records and applies it. A refused operation changes nothing and returns its error.
    fn commit(&self, op: JournalOp) -> Result<Committed>;

    /// Catches up with other writers and calls `f` with the current state.
    fn view(&self, f: &mut dyn FnMut(&Replay)) -> Result<()>;

    /// Records that the worker of running trial `trial_id` is alive now. Storages without a
    /// heartbeat table keep the time (by this machine's clock) as the trial's system
    /// attribute [`HEARTBEAT_ATTR`]; a trial that has just finished refuses it, which is no
    /// error.
    fn record_heartbeat(&self, trial_id: usize) -> Result<()> {
        let beat = JournalOp::SetTrialSystemAttr {
            trial_id,
            key: HEARTBEAT_ATTR.into(),
            value: serde_json::json!(unix_now()),
        };
        match self.commit(beat) {
            Ok(_) | Err(Error::TrialFinished(_)) => Ok(()),
            Err(e) => Err(e),
        }
    }

    /// Seconds since the last heartbeat of each running trial of study `study_id` that has
    /// recorded one, by trial id.
    fn heartbeat_silences(&self, study_id: usize) -> Result<BTreeMap<usize, f64>> {
        let now = unix_now();
        let mut out = BTreeMap::new();
        self.view(&mut |r| {
            for t in r.trials(study_id).unwrap_or_default() {
                let last = t.system_attrs.get(HEARTBEAT_ATTR).and_then(|v| v.as_f64());
                if let (TrialState::Running, Some(last)) = (t.state, last) {
                    out.insert(t.trial_id, now - last);
                }
            }
        })?;
        Ok(out)
    }
}

/// Seconds since the Unix epoch, by this machine's clock.
pub(crate) fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

impl dyn Storage + '_ {
    /// Runs `f` on the current state and returns its result.
    pub fn read<T>(&self, f: impl FnOnce(&Replay) -> T) -> Result<T> {
        let mut f = Some(f);
        let mut out = None;
        self.view(&mut |r| {
            if let Some(f) = f.take() {
                out = Some(f(r));
            }
        })?;
        out.ok_or_else(|| crate::Error::InvalidValue("the storage's view did not call back".into()))
    }

    /// The id and direction of the study named `name`, if it exists.
    pub fn find_study(&self, name: &str) -> Result<Option<(usize, Direction)>> {
        self.read(|r| {
            r.studies().find(|s| s.name == name).map(|s| {
                (
                    s.study_id,
                    s.directions.first().copied().unwrap_or(Direction::Minimize),
                )
            })
        })
    }

    /// A study's trials by number.
    pub fn trials(&self, study_id: usize) -> Result<Vec<Arc<FrozenTrial>>> {
        self.read(|r| r.trials(study_id))?
    }

    /// One trial by id.
    pub fn trial(&self, trial_id: usize) -> Result<Arc<FrozenTrial>> {
        self.read(|r| r.trial(trial_id).cloned())?
    }

    /// A study's user attributes.
    pub fn study_user_attrs(&self, study_id: usize) -> Result<Map<String, Value>> {
        self.read(|r| r.study(study_id).map(|s| s.user_attrs.clone()))?
    }
}

/// The current time as Optuna 5 writes it: ISO 8601 with microseconds and a UTC offset.
pub(crate) fn now_iso() -> String {
    chrono::Utc::now()
        .format("%Y-%m-%dT%H:%M:%S%.6f+00:00")
        .to_string()
}

/// A random worker id prefix in the shape Optuna uses (a UUID 4 and a dash).
pub(crate) fn worker_prefix() -> String {
    use rand::{RngExt, SeedableRng};
    let seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
        ^ (u64::from(std::process::id()) << 32);
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut b: [u8; 16] = rng.random();
    b[6] = (b[6] & 0x0f) | 0x40;
    b[8] = (b[8] & 0x3f) | 0x80;
    let h: String = b.iter().map(|x| format!("{x:02x}")).collect();
    format!(
        "{}-{}-{}-{}-{}-",
        &h[0..8],
        &h[8..12],
        &h[12..16],
        &h[16..20],
        &h[20..32]
    )
}

/// A number for the calling thread, to finish a worker id as Optuna does.
pub(crate) fn thread_number() -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    std::thread::current().id().hash(&mut h);
    h.finish() >> 16
}
