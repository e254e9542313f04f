//! Running a search: trials on threads, a failing or panicking objective recorded as a failed
//! trial, and the running trials of workers that died marked failed on resume.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::{Callback, Study, WORKER_ATTR};
use crate::error::{Error, Result};
use crate::frozen::TrialState;
use crate::trial::{Trial, TrialError};

impl Study {
    /// Marks failed every running trial whose worker process ran on this machine and no longer
    /// exists (killed, crashed); returns their numbers. Trials of live or remote workers are
    /// left alone.
    ///
    /// With heartbeats on, a running trial whose last beat is older than the grace period is
    /// failed too, whatever host ran it.
    pub fn fail_stale_trials(&self) -> Result<Vec<usize>> {
        let (host, space) = (host_name(), pid_space());
        let mut failed = Vec::new();
        let silences = match self.inner.heartbeat {
            Some(_) => self.storage().heartbeat_silences(self.study_id())?,
            None => Default::default(),
        };
        for t in self.trials()? {
            if t.state != TrialState::Running {
                continue;
            }
            // Silent past its grace: failed, whatever host ran it. Within its grace, a dead
            // worker on this machine is still known at once below.
            let grace = self.inner.heartbeat.map(|b| b.grace.as_secs_f64());
            if let (Some(grace), Some(&silent)) = (grace, silences.get(&t.trial_id))
                && silent > grace
            {
                let reason = format!("no heartbeat for {silent:.0} s while the trial was running");
                match self.finish(t.trial_id, TrialState::Fail, None, Some(reason)) {
                    Ok(()) => failed.push(t.number),
                    Err(Error::TrialFinished(_)) => {}
                    Err(e) => return Err(e),
                }
                continue;
            }
            let Some(w) = t.system_attrs.get(WORKER_ATTR) else {
                continue;
            };
            let (Some(h), Some(pid)) = (w["host"].as_str(), w["pid"].as_u64()) else {
                continue;
            };
            // Containers may share a host name but not their process ids: a pid is only
            // looked up where it means the same process (attributes of older versions have
            // no pid space, and the host name decides).
            let same_space = w["pid_space"].as_str().is_none_or(|s| s == space);
            if h != host
                || !same_space
                || pid == u64::from(std::process::id())
                || process_alive(pid)
            {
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
    /// sampler), fewer if the study reaches its cap ([`Study::limit_trials`]) first. A trial
    /// whose objective fails, panics or returns NaN is marked failed and the search goes on; a
    /// storage error stops it and is returned.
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
                match self.run_one(&objective, callback) {
                    Ok(()) => {}
                    // The study is full (see `limit_trials`): this worker is done.
                    Err(Error::TrialLimit(_)) => break,
                    Err(e) => {
                        self.stop();
                        error
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .get_or_insert(e);
                    }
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
                // A failed beat is no reason to stop the trial; the next one may get through.
                let _ = self.inner.storage.record_heartbeat(trial_id);
                last = Some(std::time::Instant::now());
            }
            std::thread::sleep(tick);
        }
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
pub(super) fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_owned())
        .unwrap_or_else(|_| "unknown-host".into())
}

/// Which process-id space this process lives in: the kernel's boot id and the pid namespace
/// (two containers with one host name differ in the namespace, two machines in the boot id);
/// empty where the system does not tell.
pub(super) fn pid_space() -> String {
    let boot = std::fs::read_to_string("/proc/sys/kernel/random/boot_id").unwrap_or_default();
    let namespace = std::fs::read_link("/proc/self/ns/pid").unwrap_or_default();
    format!("{}/{}", boot.trim(), namespace.display())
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
