//! [`JournalStorage`]: Optuna's JournalStorage on a local file.
//!
//! Every change is one line appended under the inter-process [`lock`](super::lock), flushed and
//! synced before the lock is released, so a kill loses at most the operation being written.
//! Every read first replays the lines other writers appended since the last read. A last line
//! without its newline is being written (or was cut by a kill) and is not read; the next writer
//! removes such a tail before appending.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

use super::format::{decode, encode, is_cut};
use super::lock::{DEFAULT_GRACE, SymlinkLock};
use super::replay::{Committed, JournalOp, Replay};
use super::{Storage, thread_number, worker_prefix};
use crate::error::{Error, Result};

#[derive(Debug, Default)]
struct Cursor {
    replay: Replay,
    /// Bytes of complete lines read so far.
    offset: u64,
    /// Complete lines read so far.
    lines: usize,
}

/// A study store in an append-only journal file that Optuna's `JournalFileBackend` (and so
/// `optuna-dashboard`) reads and writes too.
#[derive(Debug)]
pub struct JournalStorage {
    path: PathBuf,
    worker_prefix: String,
    grace: Duration,
    cursor: Mutex<Cursor>,
}

impl JournalStorage {
    /// Opens (creating if needed) the journal at `path` and replays it; a malformed line is an
    /// error naming the line.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_owned();
        OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| io(&path, e))?;
        let s = Self {
            path,
            worker_prefix: worker_prefix(),
            grace: DEFAULT_GRACE,
            cursor: Mutex::new(Cursor::default()),
        };
        s.view(&mut |_| {})?;
        Ok(s)
    }

    /// Sets how long a lock may stay unchanged before it is taken to be stale (Optuna: 30 s).
    pub fn with_grace_period(mut self, grace: Duration) -> Self {
        self.grace = grace;
        self
    }

    /// The journal's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn worker_id(&self) -> String {
        format!("{}{}", self.worker_prefix, thread_number())
    }

    /// Reads and applies the complete lines appended since the last read.
    fn sync(&self, c: &mut Cursor) -> Result<()> {
        let mut f = File::open(&self.path).map_err(|e| io(&self.path, e))?;
        f.seek(SeekFrom::Start(c.offset))
            .map_err(|e| io(&self.path, e))?;
        let mut buf = Vec::new();
        f.read_to_end(&mut buf).map_err(|e| io(&self.path, e))?;
        let mut start = 0;
        while let Some(n) = buf[start..].iter().position(|&b| b == b'\n') {
            let raw = &buf[start..start + n];
            let number = c.lines + 1;
            let malformed = |reason: String| Error::MalformedJournal {
                path: self.path.clone(),
                line: number,
                reason,
            };
            let text = std::str::from_utf8(raw)
                .map_err(|e| malformed(format!("not UTF-8: {e}")))?
                .trim_end_matches('\r');
            match decode(text) {
                // Operations other writers got refused are skipped, as Optuna's replay does.
                Ok((Some(op), _worker)) => {
                    let _ = c.replay.apply(&op);
                }
                Ok((None, _)) => {}
                // A write cut short by a killed writer, which a later writer closed with a
                // newline: nothing in it was committed.
                Err(_) if is_cut(text) => {}
                Err(e) => return Err(malformed(e)),
            }
            start += n + 1;
            c.offset += n as u64 + 1;
            c.lines += 1;
        }
        Ok(())
    }
}

fn io(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_owned(),
        source,
    }
}

impl Storage for JournalStorage {
    fn commit(&self, op: JournalOp) -> Result<Committed> {
        let mut c = self.cursor.lock().unwrap_or_else(|e| e.into_inner());
        let _lock = SymlinkLock::acquire(&self.path, self.grace)?;
        self.sync(&mut c)?;
        c.replay.check(&op)?;
        let mut line = encode(&op, &self.worker_id());
        line.push('\n');
        // Append only, as Optuna does: nothing another writer put in the file is ever
        // overwritten, even by a writer whose lock was broken while it stalled. A write cut
        // short by a kill is closed with a newline first, so the new line stands on its own
        // (the fragment is skipped on replay).
        let mut f = OpenOptions::new()
            .read(true)
            .append(true)
            .open(&self.path)
            .map_err(|e| io(&self.path, e))?;
        // `sync` read every complete line, so what lies past the cursor is a fragment.
        let len = f.metadata().map_err(|e| io(&self.path, e))?.len();
        let fragment = len > c.offset;
        if fragment {
            f.write_all(b"\n").map_err(|e| io(&self.path, e))?;
        }
        f.write_all(line.as_bytes())
            .map_err(|e| io(&self.path, e))?;
        f.sync_data().map_err(|e| io(&self.path, e))?;
        if fragment {
            // The closed fragment is a line of its own, skipped like any cut write.
            c.offset = len + 1;
            c.lines += 1;
        }
        c.offset += line.len() as u64;
        c.lines += 1;
        c.replay.apply(&op)
    }

    fn view(&self, f: &mut dyn FnMut(&Replay)) -> Result<()> {
        let mut c = self.cursor.lock().unwrap_or_else(|e| e.into_inner());
        self.sync(&mut c)?;
        f(&c.replay);
        Ok(())
    }
}
