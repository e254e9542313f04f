//! Running a search: trials on threads, a failing or panicking objective recorded as a failed
//! trial, and the running trials of workers that died marked failed on resume.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::{Callback, HEARTBEAT_ATTR, Study, WORKER_ATTR};
use crate::error::{Error, Result};
use crate::frozen::TrialState;
use crate::storage::JournalOp;
use crate::trial::{Trial, TrialError};

impl Study {
    /// Marks failed every running trial whose worker process ran on this machine and no longer
    /// exists (killed, crashed); returns their numbers. Trials of live or remote workers are
    /// left alone.
    ///
    /// With heartbeats on, a running trial whose last beat is older than the grace period is
    /// failed too, whatever host ran it.
    pub fn fail_stale_trials(&self) -> Result<Vec<usize>> {
        let host = host_name();
        let mut failed = Vec::new();
        for t in self.trials()? {
            if t.state != TrialState::Running {
                continue;
            }
            if let (Some(beat), Some(last)) = (
                self.inner.heartbeat,
                t.system_attrs.get(HEARTBEAT_ATTR).and_then(|v| v.as_f64()),
            ) {
                let silent = unix_now() - last;
                if silent > beat.grace.as_secs_f64() {
                    let reason =
                        format!("no heartbeat for {silent:.0} s while the trial was running");
                    match self.finish(t.trial_id, TrialState::Fail, None, Some(reason)) {
                        Ok(()) => failed.push(t.number),
                        Err(Error::TrialFinished(_)) => {}
                        Err(e) => return Err(e),
                    }
                    continue;
                }
                // Still within its grace: a dead worker on this machine is known at once below.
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
        if self.inner.heartbeat.is_some() {
            // As Optuna does before each trial: a worker that died anywhere loses its trial.
            self.fail_stale_trials()?;
        }
        let mut trial = self.ask()?;
        let done = AtomicBool::new(false);
        let trial_id = trial.trial_id();
        let outcome = std::thread::scope(|s| {
            if let Some(beat) = self.inner.heartbeat {
                let done = &done;
                s.spawn(move || self.beat(trial_id, beat.interval, done));
            }
            let outcome = catch_unwind(AssertUnwindSafe(|| objective(&mut trial)))
                .unwrap_or_else(|panic| Err(TrialError::Failed(panic_message(&panic))));
            done.store(true, Ordering::SeqCst);
            outcome
        });
        let frozen = self.tell(trial, outcome)?;
        callback(self, &frozen);
        Ok(())
    }
}

impl Study {
    /// Records the time as trial `trial_id`'s heartbeat now and every `interval` until `done`.
    fn beat(&self, trial_id: usize, interval: std::time::Duration, done: &AtomicBool) {
        let tick = std::time::Duration::from_millis(20).min(interval);
        let mut last = None::<std::time::Instant>;
        while !done.load(Ordering::SeqCst) {
            if last.is_none_or(|t| t.elapsed() >= interval) {
                let beat = JournalOp::SetTrialSystemAttr {
                    trial_id,
                    key: HEARTBEAT_ATTR.into(),
                    value: serde_json::json!(unix_now()),
                };
                // A trial that has just finished refuses the beat; nothing to do then.
                let _ = self.inner.storage.commit(beat);
                last = Some(std::time::Instant::now());
            }
            std::thread::sleep(tick);
        }
    }
}

/// Seconds since the Unix epoch.
fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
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
pub(super) fn host_name() -> String {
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
