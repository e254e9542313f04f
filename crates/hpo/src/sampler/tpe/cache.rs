//! What the sampler keeps of a study's history between suggestions. Each finished trial is read
//! once: its parameter values go into columns by name and trial number, its distributions into
//! the intersection search space. Without this, every suggestion at 1000 trials looked up each
//! parameter of each trial by name (string comparisons in the trials' maps), which was most of
//! its time and put it well above a millisecond.

use std::sync::Arc;

use crate::frozen::{FrozenTrial, TrialState};
use crate::sampler::SearchSpace;

/// The history's values and search space, kept incrementally. A finished trial never changes,
/// so reading resumes at a cursor: the first trial that was not finished at the last read
/// (Optuna's `IntersectionSearchSpace` keeps a cursor too). Reading a trial twice changes
/// nothing, so resuming there is exact.
#[derive(Debug, Default)]
pub(super) struct HistoryCache {
    /// The study's identity and the id of the trial before the cursor, to notice another
    /// history.
    anchor: Anchor,
    cursor: usize,
    /// The length of the longest history read: parallel workers hand in snapshots of
    /// different lengths, and a shorter one must not cut the columns.
    len: usize,
    /// The parameter names met so far.
    names: Vec<String>,
    /// `columns[j][i]`: trial i's value of `names[j]`, if trial i was finished when read and
    /// has that parameter.
    columns: Vec<Vec<Option<f64>>>,
    /// The intersection of the finished trials' distributions (`None` before the first).
    space: Option<SearchSpace>,
}

/// Where the cache stands in a history: the study's identity and the id of the trial before the
/// cursor (`None` for an empty history).
type Anchor = Option<((usize, usize), Option<usize>)>;

/// The anchor of `trials` at `cursor`.
fn anchor_at(trials: &[Arc<FrozenTrial>], cursor: usize) -> Anchor {
    trials.first()?;
    let before = cursor.checked_sub(1).and_then(|i| trials.get(i));
    Some((study_identity(trials), before.map(|t| t.trial_id)))
}

/// Tells one study's history from another's, even with equal trial ids (two in-memory
/// storages): the first trial's id and the address of its record, which the storage shares
/// with every snapshot and never changes once the trial has finished.
pub(super) fn study_identity(trials: &[Arc<FrozenTrial>]) -> (usize, usize) {
    trials
        .first()
        .map_or((0, 0), |t| (t.trial_id, Arc::as_ptr(t) as usize))
}

impl HistoryCache {
    /// Reads the trials finished since the last call; false (and nothing kept) if the trials
    /// are not indexed by number, which the columns rely on.
    pub(super) fn update(&mut self, trials: &[Arc<FrozenTrial>]) -> bool {
        if self.cursor > trials.len() || self.anchor != anchor_at(trials, self.cursor) {
            *self = Self::default();
        }
        if trials.len() > self.len {
            self.len = trials.len();
            for column in &mut self.columns {
                column.resize(self.len, None);
            }
        }
        let mut next_cursor = trials.len();
        for (i, t) in trials.iter().enumerate().skip(self.cursor) {
            if t.number != i {
                *self = Self::default();
                return false;
            }
            match t.state {
                TrialState::Complete | TrialState::Pruned => {
                    for (k, &v) in &t.params {
                        let j = self.column_of(k);
                        self.columns[j][i] = Some(v);
                    }
                    match &mut self.space {
                        None => self.space = Some(t.distributions.clone()),
                        Some(s) => s.retain(|k, d| t.distributions.get(k) == Some(d)),
                    }
                }
                TrialState::Running | TrialState::Waiting => next_cursor = next_cursor.min(i),
                TrialState::Fail => {}
            }
        }
        self.cursor = next_cursor;
        self.anchor = anchor_at(trials, next_cursor);
        true
    }

    /// The index of the column of `name`, added if new.
    fn column_of(&mut self, name: &str) -> usize {
        match self.names.iter().position(|n| n == name) {
            Some(j) => j,
            None => {
                self.names.push(name.to_owned());
                self.columns.push(vec![None; self.len]);
                self.names.len() - 1
            }
        }
    }

    /// The column of `name`: per trial number, its value.
    pub(super) fn column(&self, name: &str) -> Option<&[Option<f64>]> {
        let j = self.names.iter().position(|n| n == name)?;
        Some(&self.columns[j])
    }

    /// The intersection search space of the finished trials, single-valued parameters left
    /// out, as [`super::intersection_search_space`] gives it.
    pub(super) fn space(&self) -> SearchSpace {
        let mut space = self.space.clone().unwrap_or_default();
        space.retain(|_, d| !d.single());
        space
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distributions::{Distribution, FloatDistribution, IntDistribution};
    use crate::sampler::tpe::history::observations;
    use crate::sampler::tpe::intersection_search_space;

    /// Through a history where trials finish out of order (a running one gaining a parameter),
    /// parameter sets and ranges differ, a parallel worker hands in an older, shorter snapshot
    /// and another study's history comes, the cache gives the observations of fresh lookups and
    /// the search space of a full intersection.
    #[test]
    fn the_cache_agrees_with_reading_the_history_afresh() {
        let x = Distribution::Float(FloatDistribution::new("x", 0.0, 1.0, false, None).unwrap());
        let x2 = Distribution::Float(FloatDistribution::new("x", 0.0, 2.0, false, None).unwrap());
        let n = Distribution::Int(IntDistribution::new("n", 1, 9, false, 1).unwrap());
        let spaces: [&[(&str, &Distribution)]; 4] = [
            &[("x", &x)],
            &[("n", &n)],
            &[("n", &n), ("x", &x)],
            &[("z", &x)],
        ];
        let make = |i: usize, state: TrialState, names: &[&str]| {
            let mut t = FrozenTrial::new(i, i, state);
            for (j, k) in names.iter().enumerate() {
                let d = match *k {
                    "n" => &n,
                    "x" if i == 8 => &x2,
                    _ => &x,
                };
                t.distributions.insert((*k).to_owned(), d.clone());
                t.params.insert((*k).to_owned(), ((i * 37) % 7 + j) as f64);
            }
            Arc::new(t)
        };
        let observed = |trials: &[Arc<FrozenTrial>], cache: &HistoryCache| {
            let group: Vec<&FrozenTrial> = trials.iter().map(Arc::as_ref).collect();
            for space in spaces {
                assert_eq!(
                    observations(&group, space, Some(cache)),
                    observations(&group, space, None),
                    "{space:?}"
                );
            }
        };
        let mut cache = HistoryCache::default();
        let check = |trials: &[Arc<FrozenTrial>], cache: &mut HistoryCache| {
            assert!(cache.update(trials));
            assert_eq!(cache.space(), intersection_search_space(trials));
            observed(trials, cache);
        };
        let mut trials: Vec<Arc<FrozenTrial>> = Vec::new();
        for i in 0..12 {
            let (state, names): (TrialState, &[&str]) = match i % 5 {
                1 => (TrialState::Running, &["x"]),
                2 => (TrialState::Pruned, &["x", "n"]),
                3 => (TrialState::Fail, &["n"]),
                4 => (TrialState::Complete, &["n", "x", "z"]),
                _ => (TrialState::Complete, &["n", "x"]),
            };
            trials.push(make(i, state, names));
            check(&trials, &mut cache);
        }
        // Running trials gain a parameter, then finish.
        trials[1] = make(1, TrialState::Running, &["n", "x"]);
        check(&trials, &mut cache);
        trials[1] = make(1, TrialState::Complete, &["n", "x"]);
        trials[6] = make(6, TrialState::Pruned, &["x", "z"]);
        check(&trials, &mut cache);
        trials[11] = make(11, TrialState::Complete, &["n", "x"]);
        check(&trials, &mut cache);
        // An older, shorter snapshot after the longer one, then the longer one again: no value
        // is lost or left stale.
        let older: Vec<Arc<FrozenTrial>> = trials[..7]
            .iter()
            .enumerate()
            .map(|(i, t)| match i {
                6 => make(6, TrialState::Running, &["x"]),
                _ => t.clone(),
            })
            .collect();
        assert!(cache.update(&older));
        observed(&older, &cache);
        check(&trials, &mut cache);
        // Another study's history starts afresh.
        let other: Vec<Arc<FrozenTrial>> = (0..3)
            .map(|i| make(i, TrialState::Complete, &["x"]))
            .collect();
        check(&other, &mut cache);
        // Trials not indexed by number are not cached.
        assert!(!cache.update(&[trials[1].clone(), trials[0].clone()]));
    }
}
