//! The inter-process lock of Optuna's `JournalFileSymlinkLock`: a writer owns the journal while
//! the symbolic link `<journal>.lock` exists. Creating a link is atomic, so exactly one process
//! wins; others retry with backoff, and a lock unchanged for the grace period is taken to belong
//! to a dead process and is removed. Optuna's own writers follow the same protocol, so both can
//! append to one journal at once.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use crate::error::{Error, Result};

/// Optuna's default grace period before a lock is considered stale.
pub const DEFAULT_GRACE: Duration = Duration::from_secs(30);

/// The held lock; dropping it releases the lock.
#[derive(Debug)]
pub struct SymlinkLock {
    link: PathBuf,
}

fn io(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_owned(),
        source,
    }
}

#[cfg(unix)]
fn make_link(target: &Path, link: &Path) -> std::io::Result<()> {
    std::os::unix::fs::symlink(target, link)
}

#[cfg(not(unix))]
fn make_link(_target: &Path, link: &Path) -> std::io::Result<()> {
    // Without symbolic links, an exclusively created file plays the same role (Optuna's
    // `JournalFileOpenLock`).
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(link)
        .map(|_| ())
}

impl SymlinkLock {
    /// Blocks until the lock on `journal` is held.
    pub fn acquire(journal: &Path, grace: Duration) -> Result<Self> {
        let mut link = journal.as_os_str().to_owned();
        link.push(".lock");
        let link = PathBuf::from(link);
        let mut sleep = Duration::from_millis(1);
        let mut seen: Option<SystemTime> = None;
        let mut seen_since = Instant::now();
        loop {
            match make_link(journal, &link) {
                Ok(()) => return Ok(Self { link }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    // Note the lock's age; a lock that does not change for the grace period
                    // belongs to a writer that died while holding it.
                    if let Ok(m) = std::fs::symlink_metadata(&link).and_then(|m| m.modified()) {
                        if seen != Some(m) {
                            seen = Some(m);
                            seen_since = Instant::now();
                        } else if seen_since.elapsed() > grace {
                            remove_link(&link);
                            sleep = Duration::from_millis(1);
                            continue;
                        }
                    }
                    std::thread::sleep(sleep);
                    sleep = (sleep * 2).min(Duration::from_millis(100));
                }
                Err(e) => return Err(io(&link, e)),
            }
        }
    }
}

/// Removes a lock link by renaming it to a unique name first, so that two processes breaking
/// the same stale lock cannot remove a fresh one.
fn remove_link(link: &Path) {
    let mut unique = link.as_os_str().to_owned();
    unique.push(format!(
        "{}{}.rename",
        std::process::id(),
        super::thread_number()
    ));
    if std::fs::rename(link, &unique).is_ok() {
        let _ = std::fs::remove_file(&unique);
    }
}

impl Drop for SymlinkLock {
    fn drop(&mut self) {
        remove_link(&self.link);
    }
}
