//! [`InMemoryStorage`]: a study store that lives as long as the process.

use std::sync::Mutex;

use super::Storage;
use super::replay::{Committed, JournalOp, Replay};
use crate::error::Result;

/// Keeps studies in memory; the default storage of a [`crate::Study`].
#[derive(Debug, Default)]
pub struct InMemoryStorage {
    state: Mutex<Replay>,
}

impl InMemoryStorage {
    /// An empty store.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Storage for InMemoryStorage {
    fn commit(&self, op: JournalOp) -> Result<Committed> {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        s.apply(&op)
    }

    fn view(&self, f: &mut dyn FnMut(&Replay)) -> Result<()> {
        let s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        f(&s);
        Ok(())
    }
}
